"""Algorithm I end to end against a second, independent implementation.

The reference loops below are written by hand from the thesis equations (with
the sign corrections of docs/errata.md) in plain NumPy and integrated with SciPy's
solve_ivp. They share nothing with adaptrack's symbolic pipeline: the
transformation, regressors and alpha/beta are typed in from (3.8.4)-(3.8.9)
and (6.3.39)-(6.3.47), and P1 itself (not its inverse) is integrated, so a
slip in the P1^{-1} e solve or in code generation would show up here.

Tolerance: both runs use rtol = 1e-9, atol = 1e-12 on the same ODE; the
difference of two converged solutions is then ~1e-8 relative on these
well-conditioned windows, so 1e-6 (relative to the signal scale) leaves room
without hiding an error in the equations (which shows up at the percent level).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from adaptrack import load_model
from adaptrack.analysis import lyapunov_check
from adaptrack.sim import SimOptions, simulate
from adaptrack.synthesis import companion_matrix, mrac, sinusoid

TIGHT = SimOptions(rtol=1e-9, atol=1e-12)


def _ex381_reference_loop(t_final, x0, phat0, k, Gamma, P0, a0, t_eval):
    A1 = np.array([[0.0, 1.0], [k[0], k[1]]])
    Gi = 1.0 / Gamma

    def yd(t):
        return 0.25 * np.sin(2 * t), 0.5 * np.cos(2 * t), -np.sin(2 * t)

    def rhs(t, z):
        x1, x2, ph = z[0], z[1], z[2]
        P1 = z[3:].reshape(2, 2)
        y0, y1, y2 = yd(t)
        e = np.array([x1 - y0, ph * np.sin(x2) - y1])  # (3.8.6)
        u = x1**2 + (y2 + k[0] * e[0] + k[1] * e[1]) / (ph * np.cos(x2))  # erratum 7
        Yx = np.array([np.sin(x2), 0.0])  # (3.8.8)
        Yp = np.array([0.0, -np.sin(x2)])
        D = np.outer(Yp, Yx) * Gi  # (3.4.1)
        Q1 = (a0 + 1) * np.eye(2) + D @ D.T  # (3.4.4)
        dph = Gi * Yx @ np.linalg.solve(P1, e)  # (3.4.2), plus sign
        dP1 = P1 @ A1.T + A1 @ P1 + Q1  # (3.4.3)
        p = 1.0
        dx = [p * np.sin(x2), -(x1**2) + u]  # (3.8.1)-(3.8.2), true p = 1
        return np.concatenate([dx, [dph], dP1.ravel()])

    z0 = np.concatenate([x0, [phat0], (P0 * np.eye(2)).ravel()])
    return solve_ivp(rhs, (0, t_final), z0, rtol=1e-9, atol=1e-12, t_eval=t_eval)


@pytest.mark.parametrize("phat0", [2.0, 5.0])
def test_ex_3_8_1_matches_independent_scipy_loop(phat0):
    plant = load_model("ex3_8_1")
    k, Gamma, P0, a0 = (-100.0, -50.0), 0.1, 1.0, 1.0
    design = mrac(plant, gains=k, Gamma=Gamma, P0=P0, a0=a0, phat0=(phat0,))
    t_eval = np.linspace(0, 3, 61)
    tr = simulate(
        design,
        reference=sinusoid(0.25, 2.0),
        t_final=3.0,
        t_eval=t_eval,
        x0=(0.1, 0.0),
        options=TIGHT,
        backend="numpy",
    )
    ref = _ex381_reference_loop(3.0, np.array([0.1, 0.0]), phat0, k, Gamma, P0, a0, t_eval)
    assert tr.ok and ref.success
    np.testing.assert_allclose(tr.x, ref.y[:2].T, rtol=0, atol=1e-6)
    np.testing.assert_allclose(tr.phat[:, 0], ref.y[2], rtol=0, atol=1e-6 * phat0)
    check = lyapunov_check(tr)
    assert check.checked and check.ok


def _ex631_reference_loop(t_final, x0, phat0, kgain, Gamma, P0, a0, t_eval):
    k_s, J = 100.0, 1.0
    p_true = np.array([9.8, 1.0])
    A1 = companion_matrix(np.asarray(kgain))
    Gi = np.linalg.inv(Gamma * np.eye(2))

    def rhs(t, z):
        x1, x2, x3, x4 = z[:4]
        p1, p2 = z[4:6]
        P1 = z[6:].reshape(4, 4)
        w = 8.0
        Yd = np.array(
            [np.sin(w * t), w * np.cos(w * t), -(w**2) * np.sin(w * t), -(w**3) * np.cos(w * t)]
        )
        yd4 = w**4 * np.sin(w * t)
        yhat = np.array(
            [
                x1,
                x2,
                -p1 * np.sin(x1) - p2 * k_s * (x1 - x3),
                -p1 * x2 * np.cos(x1) - p2 * k_s * (x2 - x4),
            ]
        )  # (6.3.40)
        e = yhat - Yd
        # alpha_hat = L_fhat yhat4 and beta_hat = L_g yhat4, differentiated by hand
        alpha = (
            p1 * x2**2 * np.sin(x1)
            + (-p1 * np.cos(x1) - p2 * k_s) * (-p1 * np.sin(x1) - k_s * p2 * (x1 - x3))
            + p2 * k_s * k_s * (x1 - x3) / J
        )
        beta = p2 * k_s / J
        v = yd4 + np.dot(kgain, e)
        u = (v - alpha) / beta  # docs/errata.md L19
        c = p1 * np.cos(x1) + p2 * k_s
        Yx = np.array(
            [[0, 0], [-np.sin(x1), -k_s * (x1 - x3)], [0, 0], [np.sin(x1) * c, k_s * (x1 - x3) * c]]
        )  # (6.3.46)
        Yp = -np.array(
            [[0, 0], [0, 0], [-np.sin(x1), -k_s * (x1 - x3)], [-x2 * np.cos(x1), -k_s * (x2 - x4)]]
        )  # (6.3.47), sign of (3.3.14)
        D = Yp @ Gi @ Yx.T
        Q1 = (a0 + 1) * np.eye(4) + D @ D.T
        dph = Gi @ Yx.T @ np.linalg.solve(P1, e)
        dP1 = P1 @ A1.T + A1 @ P1 + Q1
        dx = [
            x2,
            -p_true[0] * np.sin(x1) - k_s * p_true[1] * (x1 - x3),
            x4,
            (k_s * (x1 - x3) + u) / J,
        ]
        return np.concatenate([dx, dph, dP1.ravel()])

    z0 = np.concatenate([x0, phat0, (P0 * np.eye(4)).ravel()])
    return solve_ivp(rhs, (0, t_final), z0, rtol=1e-9, atol=1e-12, t_eval=t_eval, method="DOP853")


def test_ex_6_3_1_matches_independent_scipy_loop():
    plant = load_model("ex6_3_1")
    # Gamma large (slow adaptation) keeps this short window well conditioned; the
    # thesis's unstated settings are a scenario question, not this test's.
    Gamma, P0, a0 = 100.0, 1.0, 1.0
    from adaptrack.synthesis import companion_gains

    kgain = companion_gains(poles=(-10.0,) * 4)
    design = mrac(plant, poles=(-10.0,) * 4, Gamma=Gamma, P0=P0, a0=a0, phat0=(12.0, 2.0))
    x0 = np.array([0.0, 8.0, 0.0, 8.0])  # start on the reference's velocity
    t_eval = np.linspace(0, 0.5, 26)
    tr = simulate(
        design,
        reference=sinusoid(1.0, 8.0),
        t_final=0.5,
        t_eval=t_eval,
        x0=x0,
        options=TIGHT,
        backend="numpy",
    )
    ref = _ex631_reference_loop(0.5, x0, np.array([12.0, 2.0]), kgain, Gamma, P0, a0, t_eval)
    assert tr.ok and ref.success
    scale = np.maximum(1.0, np.abs(ref.y[:4]).max(axis=1))
    np.testing.assert_allclose(tr.x / scale, (ref.y[:4].T) / scale, rtol=0, atol=1e-6)
    np.testing.assert_allclose(tr.phat, ref.y[4:6].T, rtol=0, atol=1e-6 * 12)
    assert lyapunov_check(tr).ok
