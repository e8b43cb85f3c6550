"""Properties after (6.2.2): M symmetric positive definite, Mdot - 2C skew, C Christoffel;
the Slotine-Li regressor; the numba and Python backends; random chains against Pinocchio."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import Phase, given, settings
from hypothesis import strategies as st

from _tolerances import FD_ATOL, FD_STEP, PIN_ATOL, PIN_RTOL
from adaptrack.robots import Joint, Link, Manipulator, from_urdf, load_robot, rotation_rpy
from robots._pin import dynamics, from_manipulator

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module", params=["chain6", "rpr"])
def dyn(request):
    return from_urdf(DATA / f"{request.param}.urdf").compile(backend="python")


def _states(n, count=4, seed=21):
    rng = np.random.default_rng(seed)
    print(f"random states: seed {seed}")
    return [rng.standard_normal((4, n)) * 1.5 for _ in range(count)]


def test_mass_matrix_symmetric_positive_definite(dyn):
    for q, *_ in _states(dyn.robot.n):
        m = dyn.mass_matrix(q)
        np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12 * np.abs(m).max())
        assert np.linalg.eigvalsh(m).min() > 0


def test_mdot_minus_2c_is_skew_and_mdot_is_the_derivative(dyn):
    n = dyn.robot.n
    for q, qd, *_ in _states(n):
        mdot = dyn.mass_matrix_derivative(q, qd)
        s = mdot - 2 * dyn.coriolis_matrix(q, qd)
        np.testing.assert_allclose(s, -s.T, rtol=0, atol=PIN_ATOL)
        fd = (dyn.mass_matrix(q + FD_STEP * qd) - dyn.mass_matrix(q - FD_STEP * qd)) / (2 * FD_STEP)
        np.testing.assert_allclose(mdot, fd, rtol=0, atol=FD_ATOL)


def test_coriolis_matrix_is_christoffel_by_finite_differences(dyn):
    n = dyn.robot.n
    for q, qd, *_ in _states(n, count=2):
        dm = []
        for k in range(n):
            e = np.eye(n)[k] * FD_STEP
            dm.append((dyn.mass_matrix(q + e) - dyn.mass_matrix(q - e)) / (2 * FD_STEP))
        c = np.zeros((n, n))
        for i in range(n):
            for j in range(n):
                c[i, j] = sum(
                    (dm[k][i, j] + dm[j][i, k] - dm[i][j, k]) / 2 * qd[k] for k in range(n)
                )
        np.testing.assert_allclose(dyn.coriolis_matrix(q, qd), c, rtol=0, atol=FD_ATOL)
        np.testing.assert_allclose(
            dyn.coriolis_matrix(q, qd) @ qd, dyn.coriolis(q, qd), rtol=0, atol=PIN_ATOL
        )


def test_slotine_li_regressor(dyn):
    for q, qd, z, zd in _states(dyn.robot.n):
        y = dyn.slotine_li_regressor(q, qd, z, zd)
        direct = dyn.mass_matrix(q) @ zd + dyn.coriolis_matrix(q, qd) @ z + dyn.gravity(q)
        np.testing.assert_allclose(y @ dyn.theta, direct, rtol=PIN_RTOL, atol=PIN_ATOL)
        # at qr' = qd, qr'' = qdd it is the regressor Y(q, qd, qdd)
        np.testing.assert_allclose(
            dyn.slotine_li_regressor(q, qd, qd, zd),
            dyn.regressor(q, qd, zd),
            rtol=PIN_RTOL,
            atol=PIN_ATOL,
        )


def test_numba_backend_equals_python_backend(tmp_path):
    robot = load_robot("arm2_ex6_4_1")
    fast = robot.compile(backend="numba", cache_dir=tmp_path)
    slow = robot.compile(backend="python")
    for q, qd, z, zd in _states(2):
        for name, args in (
            ("tau", (q, qd, z)),
            ("mass_matrix", (q,)),
            ("regressor", (q, qd, z)),
            ("slotine_li_regressor", (q, qd, z, zd)),
        ):
            a, b = getattr(fast, name)(*args), getattr(slow, name)(*args)
            np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13)
    assert list(tmp_path.glob("adaptrack_robot_*.py"))  # the module went to the cache


def test_bad_state_vector_is_a_clear_error():
    dyn = load_robot("arm2_ex6_4_1").compile(backend="python")
    with pytest.raises(ValueError, match="q must be a vector of 2 numbers; got shape"):
        dyn.mass_matrix([0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="backend must be one of numba, python"):
        load_robot("arm2_ex6_4_1").compile(backend="c")


# zero or at least 1e-3 in size: a geometry entry like 1e-285 is no robot, and its
# products underflow the base-parameter grouping's relative test
_num = st.one_of(st.just(0.0), st.floats(1e-3, 1.0), st.floats(-1.0, -1e-3))
_joint = st.tuples(
    st.sampled_from(["revolute", "prismatic"]),
    st.tuples(_num, _num, _num),  # xyz
    st.tuples(_num, _num, _num),  # rpy
    st.tuples(_num, _num, _num).filter(lambda a: sum(x * x for x in a) > 0.1),  # axis
    st.floats(0.1, 5.0),  # mass
    st.tuples(_num, _num, _num),  # com
)


# no shrinking: each example compiles a model; a failure prints its inputs and the seed
@settings(max_examples=8, deadline=None, phases=[Phase.explicit, Phase.reuse, Phase.generate])
@given(st.lists(_joint, min_size=1, max_size=3), st.integers(0, 2**16))
def test_random_chains_match_pinocchio(spec, seed):
    joints, links = [], []
    for i, (kind, xyz, rpy, axis, mass, com) in enumerate(spec):
        joints.append(
            Joint(
                name=f"j{i}",
                kind=kind,
                origin_xyz=xyz,
                origin_rotation=rotation_rpy(rpy),
                axis=axis,
            )
        )
        # a valid inertia tensor: diagonal dominance keeps it positive definite
        inertia = (0.3 + abs(com[0]), 0.05 * com[1], -0.04 * com[2], 0.4, 0.03, 0.5 + abs(com[2]))
        links.append(Link(name=f"l{i}", mass=mass, com=com, inertia=inertia))
    robot = Manipulator(name="random", joints=tuple(joints), links=tuple(links))
    dyn = robot.compile(backend="python")
    model, data = from_manipulator(robot)
    q, qd, qdd = np.random.default_rng(seed).standard_normal((3, robot.n))
    m, cqd, g, tau, y = dynamics(model, data, q, qd, qdd)
    np.testing.assert_allclose(dyn.mass_matrix(q), m, rtol=PIN_RTOL, atol=PIN_ATOL)
    np.testing.assert_allclose(dyn.coriolis(q, qd), cqd, rtol=PIN_RTOL, atol=PIN_ATOL)
    np.testing.assert_allclose(dyn.gravity(q), g, rtol=PIN_RTOL, atol=PIN_ATOL)
    np.testing.assert_allclose(dyn.standard_regressor(q, qd, qdd), y, rtol=PIN_RTOL, atol=PIN_ATOL)
    np.testing.assert_allclose(dyn.regressor(q, qd, qdd) @ dyn.theta, tau, rtol=1e-8, atol=1e-8)
