"""Algorithm IV for square multi-input plants (§4.4), against a plain-SciPy implementation.

The test plant ``plants_aug/mimo_aug.toml`` (two inputs, relative degrees (2, 2) = n):

    x1' = x2 + p1 sin x1,  x2' = -x1 + u1 + 0.5 u2,  x3' = x4,  x4' = -x3 + 0.3 u1 + p2 u2,
    y = (x1, x3),  p = (0.8, 1.5).

Derived by hand here, not taken from the analysis: yhat = (x1, x2 + p1hat sin x1, x3, x4),
alpha_hat = (-x1 + p1hat cos x1 (x2 + p1hat sin x1), -x3), S_hat = [[1, 0.5], [0.3, p2hat]],
Y_x = [[sin x1, 0], [p1hat sin x1 cos x1, 0], [0, 0], [0, u2]] (the true minus the estimated
yhat' at fixed phat, per unit ptilde), Y_p = -d yhat / d phat = [[0, 0], [-sin x1, 0], 0, 0].
The law is written in its n x n form ``Gamma Sigma^T (I_n + Sigma Sigma^T)^{-1} xi`` (the
Design uses the q x q form: the push-through identity (4.3.32)).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from adaptrack import analyze, load_model
from adaptrack.analysis import lyapunov_check
from adaptrack.sim import SimOptions, simulate
from adaptrack.synthesis import (
    Reference,
    SynthesisError,
    augmented_error,
    augmented_error_initial_state,
    sinusoid,
)
from adaptrack.synthesis._augmented_error import augmented_error_signals

PLANT = Path(__file__).parent / "plants_aug" / "mimo_aug.toml"
P_TRUE = np.array([0.8, 1.5])
POLES = [[-2.0, -3.0], [-1 + 1j, -1 - 1j]]  # k = (-6, -5) and (-2, -2)
A1 = scipy.linalg.block_diag([[0.0, 1.0], [-6.0, -5.0]], [[0.0, 1.0], [-2.0, -2.0]])
GAMMA = np.array([[2.0, 0.3], [0.3, 1.0]])
PHAT0 = [0.5, 1.2]
X0 = [0.2, -0.1, 0.1, 0.0]
T_FINAL = 4.0
# both integrators run at rtol 1e-10 / atol 1e-12 on O(1) states over 4 s: their global
# errors are ~1e-8; 1e-5 (the brief's agreement level) leaves three digits of margin and
# is still far below any modelling difference (a wrong sign or factor changes c by O(1e-2+))
OPTS = SimOptions(rtol=1e-10, atol=1e-12)
AGREE = 1e-5


def _yd(t):
    """(yd1, yd1', yd1'') and (yd2, yd2', yd2'') of 0.5 sin t and 0.3 sin(2t + 0.4)."""
    a = 2 * t + 0.4
    return (
        0.5 * np.sin(t),
        0.5 * np.cos(t),
        -0.5 * np.sin(t),
        0.3 * np.sin(a),
        0.6 * np.cos(a),
        -1.2 * np.sin(a),
    )


def _reference():
    return Reference.stack([sinusoid(0.5, 1), sinusoid(0.3, 2, 0.4)])


def _e(t, x, ph):
    y1, y1d, _, y2, y2d, _ = _yd(t)
    return np.array([x[0] - y1, x[1] + ph[0] * np.sin(x[0]) - y1d, x[2] - y2, x[3] - y2d])


def _rhs(t, z):
    """The closed loop of §4.4 with the normalized law, written from scratch."""
    x, ph = z[:4], z[4:6]
    Sig = z[6:14].reshape(4, 2)
    w, eta, s = z[14:18], z[18:22], z[22:26]
    _, _, y1dd, _, _, y2dd = _yd(t)
    e = _e(t, x, ph)
    alpha = np.array([-x[0] + ph[0] * np.cos(x[0]) * (x[1] + ph[0] * np.sin(x[0])), -x[2]])
    S = np.array([[1.0, 0.5], [0.3, ph[1]]])
    v = np.array([y1dd - 6 * e[0] - 5 * e[1], y2dd - 2 * e[2] - 2 * e[3]])
    u = np.linalg.solve(S, v - alpha)
    p1, p2 = P_TRUE
    xdot = [
        x[1] + p1 * np.sin(x[0]),
        -x[0] + u[0] + 0.5 * u[1],
        x[3],
        -x[2] + 0.3 * u[0] + p2 * u[1],
    ]
    Yx = np.array([[np.sin(x[0]), 0], [ph[0] * np.sin(x[0]) * np.cos(x[0]), 0], [0, 0], [0, u[1]]])
    Yp = np.array([[0, 0], [-np.sin(x[0]), 0], [0, 0], [0, 0]])
    eps = Sig @ ph - w
    xi = e - s + eta - eps
    phd = GAMMA @ Sig.T @ np.linalg.solve(np.eye(4) + Sig @ Sig.T, xi)
    return np.concatenate(
        [xdot, phd, (A1 @ Sig + Yx).ravel(), A1 @ w + Yx @ ph, A1 @ eta + Yp @ phd, A1 @ s]
    )


@pytest.fixture(scope="module")
def plant():
    return load_model(PLANT)


@pytest.fixture(scope="module")
def design(plant):
    return augmented_error(
        plant, poles=POLES, Gamma=GAMMA.tolist(), phat0=PHAT0, analysis=analyze(plant)
    )


@pytest.fixture(scope="module", params=["error", "zero"])
def runs(request, design):
    """(filter init, adaptrack run, SciPy run on the same grid)."""
    ref = _reference()
    if request.param == "error":
        c0 = augmented_error_initial_state(design, X0, ref)
    else:
        c0 = np.array(design.controller_init)
    t = np.linspace(0.0, T_FINAL, 201)
    run = simulate(
        design,
        reference=ref,
        t_final=T_FINAL,
        t_eval=t,
        x0=X0,
        c0=c0,
        options=OPTS,
        backend="numpy",
    )
    z0 = np.concatenate([X0, c0])
    ref_sol = solve_ivp(_rhs, (0.0, T_FINAL), z0, method="DOP853", t_eval=t, rtol=1e-11, atol=1e-13)
    assert ref_sol.success
    return request.param, run, ref_sol


def test_layout_gains_and_P(design):
    names = [str(s) for s in design.controller_states]
    assert names[:2] == ["p1_hat", "p2_hat"]
    assert names[2:10] == [f"Sigma_{i}_{j}" for i in range(1, 5) for j in (1, 2)]
    assert names[10:] == [f"{f}_{i}" for f in ("w", "eta", "s") for i in range(1, 5)]
    np.testing.assert_allclose(design.A1, A1, atol=1e-12)
    iu = np.triu_indices(4)
    P = np.zeros((4, 4))
    P[iu] = design.gain_values[-10:]
    P = P + np.triu(P, 1).T
    np.testing.assert_allclose(P @ A1 + A1.T @ P, -np.eye(4), atol=1e-12)


def test_initial_state_mimo(design):
    c0 = augmented_error_initial_state(design, X0, _reference())
    np.testing.assert_allclose(
        c0[-4:], _e(0.0, np.array(X0), np.array(PHAT0)), rtol=1e-14, atol=1e-15
    )


def test_run_agrees_with_scipy(runs):
    _, run, ref_sol = runs
    assert run.status.name == "OK"
    np.testing.assert_allclose(run.x, ref_sol.y[:4].T, atol=AGREE, rtol=0)
    np.testing.assert_allclose(run.c, ref_sol.y[4:].T, atol=AGREE, rtol=0)
    # the estimates move (the agreement is not that of two constant runs)
    assert np.abs(run.phat[-1] - PHAT0).max() > 0.05


def test_lyapunov_and_prediction_error(runs, design):
    init, run, _ = runs
    check = lyapunov_check(run)
    assert check.checked and check.ok, check
    assert np.all(np.diff(run.V) <= check.slack)
    eps, xi = augmented_error_signals(run.c, run.e, 2)
    Sig = run.c[:, 2:10].reshape(-1, 4, 2)
    ptilde = P_TRUE - run.phat
    m = xi - np.einsum("tij,tj->ti", Sig, ptilde)
    Gi = np.linalg.inv(GAMMA)
    if init == "error":
        # (4.4.4) corrected: xi_1 = H_t(Y_xm) Omega_tilde (erratum A1), m = 0, V = pt' G^-1 pt
        assert np.abs(m).max() < 1e-6
        np.testing.assert_allclose(run.V, np.einsum("ti,ij,tj->t", ptilde, Gi, ptilde), atol=1e-8)
    else:
        # s(0) = 0: m = e^{A1 t} e(0)
        e0 = run.e[0]
        mexp = np.array([scipy.linalg.expm(A1 * t) @ e0 for t in run.t])
        assert np.abs(m - mexp).max() < 1e-6
        assert np.abs(mexp).max() > 0.1
    assert np.abs(eps).max() > 1e-4  # epsilon is not trivially zero during adaptation


def test_refuses_non_square_or_low_degree():
    with pytest.raises(SynthesisError, match="relative degree"):
        augmented_error(load_model("ex5_6_1"), poles=[-6, -6], Gamma=1.0)
