"""The rigid-robot laws of section 6.2 in the robot closed loop (simulate_robot)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from _tolerances import CLOSED_FORM_FACTOR
from adaptrack.analysis import lyapunov_check
from adaptrack.robots import computed_torque, craig, load_robot, simulate_robot, slotine_li
from adaptrack.synthesis import OptionsError, Reference, sum_of_sinusoids

#: persistently exciting: two incommensurate frequencies per joint
REF = Reference.stack(
    [sum_of_sinusoids([(0.5, 1.0), (0.3, 2.3)]), sum_of_sinusoids([(0.4, 1.7), (0.2, 3.1)])]
)
THETA0 = [5.0, 0.3, 4.0, 5.0, 0.3, 4.0]
#: a box around the true (6.6, 0, 3.3, 6, 0, 3.4) inside which Mhat stays > 0
BOUNDS = [[3.0, 10.0], [-0.5, 0.5], [3.2, 5.0], [4.0, 6.4], [-0.5, 0.5], [3.3, 5.0]]
RTOL, ATOL = 1e-9, 1e-11


@pytest.fixture(scope="module")
def arm():
    return load_robot("arm2_ex6_4_1")


def _thesis_plant(q, qd, u):
    """q'' of (6.4.46)-(6.4.48) with p = (6.7, 3.4, 3, 0), e2 = 19.6 (typed from the thesis)."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    M = np.array([[6.7 + 6 * c2, 3.4 + 3 * c2], [3.4 + 3 * c2, 3.4]])
    h = -3 * s2
    C = np.array([[h * qd[1], h * (qd[0] + qd[1])], [-h * qd[0], 0.0]])
    ca = np.cos(q[0] + q[1])
    g = 19.6 * np.array([3 * ca + 3.3 * np.cos(q[0]), 3 * ca])
    return np.linalg.solve(M, u - C @ qd - g)


def test_slotine_li_against_solve_ivp(arm):
    """The compiled loop against scipy on the thesis's matrices, the law typed here."""
    lam, kd, gam = 5.0, 20.0, 2.0
    c = slotine_li(arm, Lambda=lam, K_D=kd, Gamma=gam, theta0=THETA0)
    t_eval = np.linspace(0.0, 2.0, 41)
    run = simulate_robot(c, reference=REF, t_final=2.0, t_eval=t_eval, rtol=RTOL, atol=ATOL)
    ysl = arm.compile(backend="python").kernel("Y_slotine_li")  # the same program, interpreted
    yd = REF.function_of((2, 2))

    def rhs(t, X):
        q, qd, th = X[:2], X[2:4], X[4:]
        r = np.asarray(yd(t), dtype=float).reshape(2, 3)
        e, ed = q - r[:, 0], qd - r[:, 1]
        s = ed + lam * e
        Y = ysl(q, qd, r[:, 1] - lam * e, r[:, 2] - lam * ed)
        u = Y @ th - kd * s
        return np.concatenate([qd, _thesis_plant(q, qd, u), -gam * Y.T @ s])

    X0 = np.concatenate([run.x[0], THETA0])
    ref = solve_ivp(rhs, (0, 2), X0, t_eval=t_eval, rtol=RTOL, atol=ATOL, method="DOP853")
    got = np.hstack([run.x, run.phat])
    assert run.ok
    np.testing.assert_allclose(got, ref.y.T, rtol=0, atol=CLOSED_FORM_FACTOR * 1e3 * ATOL)


def test_slotine_li_lyapunov_derivative(arm):
    """V(t) - V(0) = -int_0^t s^T K_D s along the run, and V never rises."""
    lam, kd = np.diag([5.0, 4.0]), np.diag([20.0, 15.0])
    c = slotine_li(arm, Lambda=lam, K_D=kd, Gamma=1.0, theta0=THETA0)
    t = np.linspace(0.0, 5.0, 5001)
    run = simulate_robot(c, reference=REF, t_final=5.0, t_eval=t, rtol=RTOL, atol=ATOL)
    s = run.e[:, 2:] + run.e[:, :2] @ lam.T
    power = np.einsum("ti,ij,tj->t", s, kd, s)
    dissipated = np.concatenate([[0.0], np.cumsum(np.diff(t) * (power[1:] + power[:-1]) / 2)])
    # trapezoid error on a 1 ms grid of a smooth power: ~ dt^2 / 12 max|P''| T, far below 1e-4
    np.testing.assert_allclose(run.V - run.V[0], -dissipated, atol=1e-4 * run.V[0])
    check = lyapunov_check(run)
    assert check.checked and check.ok


def test_slotine_li_tracks_persistently_exciting(arm):
    c = slotine_li(arm, Lambda=5.0, K_D=20.0, Gamma=10.0, theta0=THETA0)
    run = simulate_robot(c, reference=REF, t_final=20.0, q0=[0.3, 0.2], qd0=[0, 0])
    early = np.abs(run.e[run.t <= 4.0]).max()
    tail = np.abs(run.e[run.t >= 16.0]).max()
    assert run.ok and tail < 1e-2 and tail < 0.05 * early


def test_computed_torque_exact_is_linear_error(arm):
    """With the true theta, e'' + K1 e' + K2 e = 0 (6.2.5): e(t) of the closed form."""
    c = computed_torque(arm, K1=20.0, K2=100.0)
    t = np.linspace(0.0, 1.0, 101)
    run = simulate_robot(c, reference=REF, t_final=1.0, t_eval=t, q0=[0.1, 0.0], qd0=[0, 0])
    q_d0 = run.y_d[0]
    qd_d0 = run.r[0, 1::3]
    e0, ed0 = np.array([0.1, 0.0]) - q_d0, -qd_d0
    # double root -10: e = (e0 + (ed0 + 10 e0) t) exp(-10 t)
    closed = (e0[None, :] + (ed0 + 10 * e0)[None, :] * t[:, None]) * np.exp(-10 * t)[:, None]
    np.testing.assert_allclose(run.e[:, :2], closed, atol=CLOSED_FORM_FACTOR * 1e-8)
    assert run.V is None and run.phat.shape == (101, 0)


def test_craig_projection_keeps_mhat_definite(arm):
    """Fast adaptation without the box loses Mhat > 0 (the run stops); with it, it does not."""
    kw = dict(K1=20, K2=100, Gamma=1e-3, Q=100.0, theta0=THETA0)
    opts = dict(reference=REF, t_final=10.0, q0=[0.3, 0.2], qd0=[0, 0])
    free = simulate_robot(craig(arm, **kw), **opts)
    boxed = simulate_robot(craig(arm, **kw, bounds=BOUNDS), **opts)
    assert free.status.name == "SINGULAR" and "Mhat" in free.reason
    assert boxed.ok and boxed.guard.min() > 0
    lo, hi = np.array(BOUNDS).T
    # the projection acts on theta_hat': an estimate may cross a face by one step's motion
    slack = 1e-2 * (hi - lo)
    assert np.all(boxed.phat >= lo - slack) and np.all(boxed.phat <= hi + slack)
    assert np.abs(boxed.e[boxed.t >= 8.0, :2]).max() < 1e-2
    check = lyapunov_check(boxed)
    assert check.checked and check.ok


def test_craig_refuses_a_box_that_loses_definiteness(arm):
    with pytest.raises(OptionsError, match="positive definite"):
        craig(arm, K1=20, K2=100, Gamma=1.0, bounds=[[0.1, 10.0]] * 6)
    with pytest.raises(OptionsError, match=r"Hurwitz|positive definite"):
        computed_torque(arm, K1=-1.0, K2=1.0)
