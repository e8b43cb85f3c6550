"""The flexible-joint robot on a constraint (7.6.1)-(7.6.3) and the correction control (7.6.6)."""

from __future__ import annotations

import numpy as np
import pytest

from adaptrack.robots import (
    ConstrainedPlant,
    holonomic_constraint,
    load_robot,
    simulate_constrained,
)

from .test_dae import POINT, OpenLoop

K, JM = 100.0, 1.0


@pytest.fixture(scope="module")
def line():
    robot = load_robot("arm2_ex6_4_1")
    con = holonomic_constraint(
        robot, surface="y", point=POINT, constants={"l": 0.5}, dependent=["q1"]
    )
    q0 = con.joint_position([-2 * np.arccos(0.7)], [np.arccos(0.7), 0.0])
    return robot.compile(), con, q0


def test_t_m_of_the_line_is_7_6_31(line):
    """For y = 0 with l1 = l2 (docs/errata.md K5), T_m = [[1, -0.5], [0, 1]] (7.6.31)."""
    _, con, q0 = line
    np.testing.assert_allclose(con.t_m(q0), [[1.0, -0.5], [0.0, 1.0]], atol=1e-14)


def test_static_equilibrium(line):
    """Motors at q2 = q1 + K^-1 (g - J^T lambda_d) and the torque u = K (q2 - q1) held: the arm
    stays at rest and presses with exactly lambda_d (the link equation (7.6.1) at rest is
    g + K (q1 - q2) = J^T lambda, the motor equation (7.6.2) -K (q1 - q2) = u)."""
    dyn, con, q0 = line
    lam_d = 5.0
    qm = q0 + (dyn.gravity(q0) - con.jacobian(q0)[0] * lam_d) / K
    law = OpenLoop(torque=tuple(K * (qm - q0)), lambda_d=(lam_d,))
    plant = ConstrainedPlant(constraint=con, dynamics=dyn, K=K, Jm=JM)
    run = simulate_constrained(plant, law, t_final=0.5, q0=q0, n_points=11, rtol=1e-10, atol=1e-12)
    assert run.ok
    lam = run.y[:, run.output_names.index("lambda1")]
    np.testing.assert_allclose(lam, lam_d, rtol=1e-8)
    np.testing.assert_allclose(run.x[:, :2], np.tile(q0, (11, 1)), atol=1e-9)


def test_correction_damps_the_joints(line):
    """A torque step excites the joint oscillation (about sqrt(K (1/M + 1/Jm)), 10-15 rad/s,
    lightly damped through the links only); u = u_r + Jm K2 (q1' - q2') adds the damping
    K2 (q1' - q2') to the deflection's equation: the spring deflection rate over the last
    half of the run is far smaller with it, and the torque applied is u_r plus that term."""
    dyn, con, q0 = line
    qm = q0 + (dyn.gravity(q0) - con.jacobian(q0)[0] * 5.0) / K
    law = OpenLoop(torque=tuple(K * (qm - q0) + np.array([3.0, -2.0])), lambda_d=(5.0,))
    rates = {}
    for k2 in (None, 100.0):
        plant = ConstrainedPlant(constraint=con, dynamics=dyn, K=K, Jm=JM, K2=k2)
        run = simulate_constrained(plant, law, t_final=1.0, q0=q0, n_points=201)
        assert run.ok
        defl_rate = run.x[:, 2:4] - run.x[:, 6:8]  # q1' - q2'
        rates[k2] = np.sqrt(np.mean(defl_rate[100:] ** 2))
        extra = np.zeros_like(defl_rate) if k2 is None else JM * k2 * defl_rate
        np.testing.assert_allclose(run.u, np.asarray(law.torque) + extra, rtol=1e-9, atol=1e-9)
    assert rates[100.0] < 0.1 * rates[None]
