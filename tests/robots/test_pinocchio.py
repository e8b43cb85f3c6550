"""M, C qd, g, tau and the regressor against Pinocchio at random states.

Pinocchio parses the URDF files itself, so these tests check the URDF reading
(frames, rpy, axes, inertial origins, merged fixed links) as well as the
recursive Newton-Euler code. The bundled arm is compared through a Pinocchio
model built from its parsed data (its file is checked against the thesis's
closed forms in ``test_arm2.py``).
"""

from __future__ import annotations

import site
import sys
from pathlib import Path

import numpy as np
import pytest

from _tolerances import BASE_RTOL, PIN_ATOL, PIN_RTOL
from adaptrack.robots import from_urdf as adaptrack_from_urdf
from adaptrack.robots import load_robot
from robots._pin import dynamics, from_manipulator, from_urdf, standard_parameters

DATA = Path(__file__).parent / "data"
_ERD = "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"


def _ur5() -> Path | None:
    for root in [*site.getsitepackages(), *sys.path]:
        path = Path(root) / _ERD
        if path.is_file():
            return path
    return None


def _case(name: str):
    if name == "arm2":
        robot = load_robot("arm2_ex6_4_1")
        return robot, *from_manipulator(robot)
    if name == "ur5":
        path = _ur5()
        if path is None:
            pytest.skip("example-robot-data is not installed")
    else:
        path = DATA / f"{name}.urdf"
    return adaptrack_from_urdf(path), *from_urdf(path)


CASES = ["arm2", "chain6", "rpr", "ur5"]


@pytest.fixture(scope="module", params=CASES)
def case(request):
    robot, model, data = _case(request.param)
    return robot, robot.compile(backend="python"), model, data


def _states(n: int, count: int = 4, seed: int = 11):
    rng = np.random.default_rng(seed)
    print(f"random states: seed {seed}")
    return [
        (rng.uniform(-3, 3, n), rng.standard_normal(n), rng.standard_normal(n))
        for _ in range(count)
    ]


def test_same_joints_and_standard_parameters(case):
    robot, _, model, _ = case
    assert list(robot.joint_names) == [model.names[k] for k in range(1, model.njoints)]
    ours = np.array([float(v) for v in robot.standard_values])
    np.testing.assert_allclose(ours, standard_parameters(model), rtol=PIN_RTOL, atol=PIN_ATOL)


def test_dynamics_match_pinocchio(case):
    robot, dyn, model, data = case
    for q, qd, qdd in _states(robot.n):
        m, cqd, g, tau, y = dynamics(model, data, q, qd, qdd)
        np.testing.assert_allclose(dyn.mass_matrix(q), m, rtol=PIN_RTOL, atol=PIN_ATOL)
        np.testing.assert_allclose(dyn.coriolis(q, qd), cqd, rtol=PIN_RTOL, atol=PIN_ATOL)
        np.testing.assert_allclose(dyn.gravity(q), g, rtol=PIN_RTOL, atol=PIN_ATOL)
        np.testing.assert_allclose(dyn.tau(q, qd, qdd), tau, rtol=PIN_RTOL, atol=PIN_ATOL)
        np.testing.assert_allclose(
            dyn.standard_regressor(q, qd, qdd), y, rtol=PIN_RTOL, atol=PIN_ATOL
        )


def test_base_regressor_reproduces_rnea(case):
    """``Y_b theta_b`` equals Pinocchio's RNEA; and for any standard parameters ``theta``,
    ``Y theta = Y_b (beta theta)`` (the grouping is a property of the chain, not of its values)."""
    robot, dyn, model, data = case
    beta = np.array(robot.base_parameters.beta.tolist(), dtype=float)
    other = np.random.default_rng(5).standard_normal(10 * robot.n)
    for q, qd, qdd in _states(robot.n, seed=12):
        *_, tau, y = dynamics(model, data, q, qd, qdd)
        yb = dyn.regressor(q, qd, qdd)
        scale = max(1.0, np.abs(tau).max())
        np.testing.assert_allclose(yb @ dyn.theta, tau, rtol=0, atol=BASE_RTOL * scale)
        np.testing.assert_allclose(
            yb @ (beta @ other),
            y @ other,
            rtol=0,
            atol=BASE_RTOL * max(1.0, np.abs(y @ other).max()),
        )
    # a base set is minimal: its regressor has full column rank over random states
    # (columns scaled to unit norm: their magnitudes differ by orders of magnitude)
    stacked = np.vstack([dyn.regressor(*s) for s in _states(robot.n, count=30, seed=13)])
    s = np.linalg.svd(stacked / np.linalg.norm(stacked, axis=0), compute_uv=False)
    assert stacked.shape[1] == len(robot.base_parameters.names)
    assert s.min() > 1e-6 * s.max()
