"""Robot actuators (thesis §8.3): the joints as subsystems (8.3.5) of the arm with DC motors.

Checked against a second implementation (the robot layer's compiled dynamics) and closed
forms: the configuration-dependent inertia (8.3.2), the nominal voltages that make q0 exact,
and the coupling R_k dtau_k of (8.3.6) recomputed from the load torques."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from _tolerances import NUMERIC_RTOL
from adaptrack import ModelError
from adaptrack.decentralized import ActuatedArm, simulate_actuators
from adaptrack.robots import load_robot

MOTORS = {"Jm": 0.005, "Bm": 0.001, "Kb": 0.5, "Km": 0.5, "R": 2.0, "r": 0.02}
XI = [[0.5, 0.5], [0.5, 0.5]]


@pytest.fixture(scope="module")
def robot():
    return load_robot("arm2_ex6_4_1")


def test_inertia_along_the_nominal_trajectory(robot):
    # d_11 = p1 + 2 p3 cos q2, d_22 = p2 with p = (6.7, 3.4, 3, 0) (6.4.46)
    arm = ActuatedArm(robot=robot, **MOTORS, nominal=("sin(t)", "0.8 + 0.4*cos(t)"))
    J1, J2 = arm.inertia()
    t = sp.Symbol("t", real=True)
    for tk in (0.0, 0.7, 2.0):
        q2 = 0.8 + 0.4 * np.cos(tk)
        assert float(J1.subs(t, tk)) == pytest.approx(0.005 + 0.02**2 * (6.7 + 6 * np.cos(q2)))
        assert float(J2.subs(t, tk)) == pytest.approx(0.005 + 0.02**2 * 3.4)
    assert arm.alpha_m == pytest.approx((0.126, 0.126)) and arm.beta == (0.25, 0.25)
    s = arm.system(XI)
    assert s.time in s.subsystems[0].A.free_symbols and s.time not in s.subsystems[1].A.free_symbols


def test_zero_offset_stays_on_the_nominal_trajectory(robot):
    # V0(t) makes q0 an exact solution (8.3.7): the deviation stays at the integration error
    arm = ActuatedArm(robot=robot, **MOTORS, nominal=("0.5*sin(t)", "0.8"))
    d = arm.design(alpha=1.0, xi=XI, horizon=2.0)
    run = simulate_actuators(arm, d, [0.0, 0.0], t_end=2.0, samples=21)
    q0 = np.column_stack([0.5 * np.sin(run.t), np.full_like(run.t, 0.8)])
    assert run.q == pytest.approx(q0, abs=1e-8)


def test_coupling_is_the_load_torque_deviation(robot):
    # R_k dtau_k = -(r/beta) [(tau_k - tau0_k) - d_kk(q0) (q_k'' - q0_k'')] (docs/errata.md D5),
    # the torques from the robot layer's own dynamics (a second code path)
    arm = ActuatedArm(robot=robot, **MOTORS, nominal=("0.5", "0.3"))
    d = arm.design(alpha=2.0, xi=XI, horizon=1.0)
    run = simulate_actuators(arm, d, [0.05, -0.05], t_end=1.0, samples=11)
    dyn = robot.compile(backend="python")
    r, beta, a_m, Jm = 0.02, 0.25, 0.126, 0.005
    q0, M0 = np.array([0.5, 0.3]), dyn.mass_matrix([0.5, 0.3])
    tau0 = dyn.gravity(q0)
    for k in range(len(run.t)):
        q, qd, V = run.q[k], run.dq[k], run.voltage[k]
        M = dyn.mass_matrix(q) + np.diag([Jm / r**2] * 2)
        qdd = np.linalg.solve(
            M, beta / r * V - dyn.coriolis(q, qd) - dyn.gravity(q) - a_m / r**2 * qd
        )
        tau = dyn.tau(q, qd, qdd)
        expected = -(r / beta) * ((tau - tau0) - np.diag(M0) * qdd)
        assert run.coupling[k] == pytest.approx(expected, rel=NUMERIC_RTOL, abs=1e-9)


def test_regulation_run_and_its_lyapunov_identity(robot):
    arm = ActuatedArm(robot=robot, **MOTORS, nominal=("0.5", "0.3"))
    d = arm.design(alpha=2.0, xi=XI, horizon=3.0)
    assert [g.rho for g in d.local] == pytest.approx([1.5, 1.5])  # (8.3.30)
    run = simulate_actuators(arm, d, [0.05, -0.05], t_end=3.0, samples=301)
    # V from its definition at the sampled deviations
    P = [g.P for g in d.local]
    V = sum(
        np.einsum("ij,jk,ik->i", run.dx[:, 2 * k : 2 * k + 2], P[k], run.dx[:, 2 * k : 2 * k + 2])
        for k in range(2)
    )
    assert run.V == pytest.approx(V, rel=NUMERIC_RTOL)
    # V' against the finite-difference slope of V along the run
    mid = np.gradient(run.V, run.t)[50:-50]
    assert run.V_dot[50:-50] == pytest.approx(mid, rel=2e-2, abs=1e-6 * run.V[0])
    assert run.status == "ok" and run.lyapunov_ok


def test_bad_input_is_one_line(robot):
    with pytest.raises(ModelError, match="nominal: give 2 expressions") as info:
        ActuatedArm(robot=robot, **MOTORS, nominal=("0.5",))
    assert "\n" not in str(info.value)
    with pytest.raises(ModelError, match="Jm must be one positive number"):
        ActuatedArm(robot=robot, **{**MOTORS, "Jm": -1.0}, nominal=("0.5", "0.3"))
    with pytest.raises(ModelError, match="unknown name"):
        ActuatedArm(robot=robot, **MOTORS, nominal=("0.5", "q1"))
