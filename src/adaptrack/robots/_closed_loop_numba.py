"""The compiled part of the robot closed loop (:mod:`adaptrack.robots._closed_loop`).

Every function here takes the model's kernels (``M(q)``, ``tau(q, q', q'')``,
the regressors, the reference) as numba first-class functions, so the module
is compiled once per machine (cached on disk) and shared by every robot: a new
robot compiles only its own kernels. Closed-loop state ``X = (q, q', theta_hat)``;
the plant is ``q'' = M(q)^-1 (u - tau(q, q', 0))`` (``tau(q, q', 0) = C q' + g``),
one linear solve per evaluation.

Laws (``kind``): 0 computed torque and 1 Craig et al. share
``u = Y(q, q', v) theta_hat = Mhat v + Chat q' + ghat``,
``v = q_d'' - K1 e' - K2 e`` (6.2.4), (6.2.6); Craig adapts
``theta_hat' = -Gamma^-1 phi^T B^T P (e, e')`` with ``phi = Mhat^-1 Y(q, q', q'')``
(6.2.9) and the box projection. Slotine-Li:
``u = Y(q, q', qr', qr'') theta_hat - K_D s``, ``theta_hat' = -Gamma Y^T s``.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types

__all__ = [
    "inverse_dynamics_rhs",
    "inverse_dynamics_signals",
    "mass_estimate",
    "slotine_li_rhs",
    "slotine_li_signals",
]

_F8 = types.float64
_I8 = types.int64
_A1 = types.Array(types.float64, 1, "C")
_A2 = types.Array(types.float64, 2, "C")
_K1 = types.FunctionType(_A2(_A1))  # M(q), reference(t)
_K3 = types.FunctionType(_A2(_A1, _A1, _A1))  # tau(q, qd, qdd), Y(q, qd, qdd)
_K4 = types.FunctionType(_A2(_A1, _A1, _A1, _A1))  # Y(q, qd, qr', qr'')


@numba.njit(cache=True)
def _desired(ref, t, n):
    """(q_d, q_d', q_d'') from the reference vector (y_d, y_d', y_d'' per joint)."""
    tv = np.empty(1)
    tv[0] = t
    r = ref(tv)
    qd = np.empty(n)
    qdd = np.empty(n)
    qddd = np.empty(n)
    for i in range(n):
        qd[i] = r[3 * i, 0]
        qdd[i] = r[3 * i + 1, 0]
        qddd[i] = r[3 * i + 2, 0]
    return qd, qdd, qddd


@numba.njit(_A2(_K3, _A1, _A1), cache=True)
def mass_estimate(yreg, q, theta):
    """``Mhat(q) = M(q; theta)``: column j is ``(Y(q, 0, e_j) - Y(q, 0, 0)) theta``."""
    n = q.shape[0]
    zero = np.zeros(n)
    base = yreg(q, zero, zero) @ theta
    out = np.empty((n, n))
    for j in range(n):
        ej = np.zeros(n)
        ej[j] = 1.0
        col = yreg(q, zero, ej) @ theta
        for i in range(n):
            out[i, j] = col[i] - base[i]
    return out


@numba.njit(cache=True)
def _plant(mass, tau, q, qd, u):
    """``q'' = M(q)^-1 (u - C q' - g)`` of the simulated robot."""
    h = tau(q, qd, np.zeros(q.shape[0]))[:, 0]
    return np.linalg.solve(mass(q), u - h)


@numba.njit(cache=True)
def _id_control(yreg, q, qd, th, qdes, qdes_d, qdes_dd, K1, K2):
    e = q - qdes
    ed = qd - qdes_d
    v = qdes_dd - K1 @ ed - K2 @ e
    return yreg(q, qd, v) @ th, e, ed


@numba.njit(
    types.void(_K1, _K3, _K3, _K1, _I8, _F8, _A1, _A1, _A2, _A2, _A2, _A2, _A1, _A1, _I8, _A1),
    cache=True,
)
def inverse_dynamics_rhs(
    mass, tau, yreg, ref, kind, t, X, theta, K1, K2, Ginv, PB, lo, hi, proj, out
):
    """X' of computed torque (kind 0: theta_hat = theta fixed) or Craig et al. (kind 1).

    ``PB`` is ``B^T P`` (n x 2n), ``Ginv`` is ``Gamma^-1``; with ``proj`` an estimate
    at its bound ``lo_i`` / ``hi_i`` stops moving outwards (diagonal Gamma).
    """
    n = K1.shape[0]
    q = X[:n].copy()
    qd = X[n : 2 * n].copy()
    th = theta.copy() if kind == 0 else X[2 * n :].copy()
    qdes, qdes_d, qdes_dd = _desired(ref, t, n)
    u, e, ed = _id_control(yreg, q, qd, th, qdes, qdes_d, qdes_dd, K1, K2)
    qdd = _plant(mass, tau, q, qd, u)
    for i in range(n):
        out[i] = qd[i]
        out[n + i] = qdd[i]
    if kind == 0:
        return
    # Craig et al.: phi = Mhat^-1 Y(q, q', q'') with the measured acceleration
    phi = np.linalg.solve(mass_estimate(yreg, q, th), yreg(q, qd, qdd))
    E = np.empty(2 * n)
    E[:n] = e
    E[n:] = ed
    rate = -(Ginv @ (phi.T @ (PB @ E)))
    if proj:
        for k in range(rate.shape[0]):
            if (th[k] <= lo[k] and rate[k] < 0.0) or (th[k] >= hi[k] and rate[k] > 0.0):
                rate[k] = 0.0
    for k in range(rate.shape[0]):
        out[2 * n + k] = rate[k]


@numba.njit(
    types.void(_K1, _K3, _K4, _K1, _F8, _A1, _A2, _A2, _A2, _A1),
    cache=True,
)
def slotine_li_rhs(mass, tau, ysl, ref, t, X, Lam, KD, Gam, out):
    """X' of Slotine-Li: ``s = e' + Lambda e``, ``qr' = q_d' - Lambda e``."""
    n = Lam.shape[0]
    q = X[:n].copy()
    qd = X[n : 2 * n].copy()
    th = X[2 * n :].copy()
    qdes, qdes_d, qdes_dd = _desired(ref, t, n)
    e = q - qdes
    ed = qd - qdes_d
    s = ed + Lam @ e
    Y = ysl(q, qd, qdes_d - Lam @ e, qdes_dd - Lam @ ed)
    u = Y @ th - KD @ s
    qdd = _plant(mass, tau, q, qd, u)
    rate = -(Gam @ (Y.T @ s))
    for i in range(n):
        out[i] = qd[i]
        out[n + i] = qdd[i]
    for k in range(rate.shape[0]):
        out[2 * n + k] = rate[k]


@numba.njit(
    types.void(_K3, _K1, _I8, _A1, _A2, _A1, _A2, _A2, _A2, _A1),
    cache=True,
)
def inverse_dynamics_signals(yreg, ref, kind, t, X, theta, K1, K2, U, G):
    """u and the guard ``lambda_min(Mhat(q))`` on the output grid (rows of X)."""
    n = K1.shape[0]
    for j in range(t.shape[0]):
        q = X[j, :n].copy()
        qd = X[j, n : 2 * n].copy()
        th = theta.copy() if kind == 0 else X[j, 2 * n :].copy()
        qdes, qdes_d, qdes_dd = _desired(ref, t[j], n)
        u, _, _ = _id_control(yreg, q, qd, th, qdes, qdes_d, qdes_dd, K1, K2)
        U[j, :] = u
        G[j] = np.linalg.eigvalsh(mass_estimate(yreg, q, th)).min()


@numba.njit(
    types.void(_K1, _K4, _K1, _A1, _A2, _A2, _A2, _A2, _A2, _A1),
    cache=True,
)
def slotine_li_signals(mass, ysl, ref, t, X, Lam, KD, U, S, W):
    """u, s and ``s^T M(q) s`` on the output grid (rows of X)."""
    n = Lam.shape[0]
    for j in range(t.shape[0]):
        q = X[j, :n].copy()
        qd = X[j, n : 2 * n].copy()
        th = X[j, 2 * n :].copy()
        qdes, qdes_d, qdes_dd = _desired(ref, t[j], n)
        e = q - qdes
        ed = qd - qdes_d
        s = ed + Lam @ e
        Y = ysl(q, qd, qdes_d - Lam @ e, qdes_dd - Lam @ ed)
        U[j, :] = Y @ th - KD @ s
        S[j, :] = s
        W[j] = s @ (mass(q) @ s)


@numba.njit(_A2(_A1, _A1, _A1, _A1), cache=True)
def no_regressor(q, qd, a, b):
    """Stands in for the Slotine-Li regressor of an inverse-dynamics run (never called)."""
    return np.zeros((0, 0))


@numba.njit(cache=True)
def _rhs(kind, mass, tau, yreg, ysl, ref, t, X, theta, K1, K2, Ginv, PB, lo, hi, proj, out):
    if kind == 2:
        slotine_li_rhs(mass, tau, ysl, ref, t, X, K1, K2, Ginv, out)
    else:
        inverse_dynamics_rhs(
            mass, tau, yreg, ref, kind, t, X, theta, K1, K2, Ginv, PB, lo, hi, proj, out
        )


# Dormand-Prince 5(4) (the tableau of scipy.integrate.RK45)
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1 / 5, 0.0, 0.0, 0.0, 0.0],
        [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
        [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    ]
)
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])


@numba.njit(
    types.Tuple((_I8, _F8, _I8, _I8))(
        _I8, _K1, _K3, _K3, _K4, _K1, _A1, _A2, _A2, _A2, _A2, _A1, _A1, _I8,
        _A1, _A1, _F8, _F8, _F8, _F8, _F8, _I8, _A2,
    ),
    cache=True,
)  # fmt: skip
def integrate(
    kind, mass, tau, yreg, ysl, ref, theta, K1, K2, Ginv, PB, lo, hi, proj,
    X0, t_eval, rtol, atol, max_step, bound, guard_min, max_steps, X_out,
):  # fmt: skip
    """One run on the grid t_eval: ``(status, t_stop, n_filled, nfev)``.

    Dormand-Prince 5(4) with RK45's error norm and step factors; steps end on the
    grid points (no interpolation). Status codes: 0 OK, 1 state bound, 2 Mhat lost
    definiteness, 3 non-finite, 4 step too small, 5 step budget.
    """
    m = X0.shape[0]
    n = K1.shape[0]
    X = X0.copy()
    K = np.empty((7, m))
    Xs = np.empty(m)
    t = t_eval[0]
    for i in range(m):
        X_out[0, i] = X[i]
    _rhs(kind, mass, tau, yreg, ysl, ref, t, X, theta, K1, K2, Ginv, PB, lo, hi, proj, K[0])
    nfev = 1
    scale0 = atol + rtol * np.abs(X)
    d0 = np.sqrt(np.mean((X / scale0) ** 2))
    d1 = np.sqrt(np.mean((K[0] / scale0) ** 2))
    h = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    h = min(h, max_step)
    steps = 0
    for j in range(1, t_eval.shape[0]):
        target = t_eval[j]
        while t < target:
            if steps >= max_steps:
                return 5, t, j, nfev
            if not np.all(np.isfinite(K[0])):
                return 3, t, j, nfev
            h = min(h, max_step, target - t)
            if h < 10 * np.spacing(t):
                return 4, t, j, nfev
            for s in range(1, 6):
                for i in range(m):
                    acc = 0.0
                    for k in range(s):
                        acc += _A[s, k] * K[k, i]
                    Xs[i] = X[i] + h * acc
                _rhs(kind, mass, tau, yreg, ysl, ref, t + _C[s] * h, Xs, theta, K1, K2,
                     Ginv, PB, lo, hi, proj, K[s])  # fmt: skip
            Xn = X.copy()
            for i in range(m):
                acc = 0.0
                for k in range(6):
                    acc += _B[k] * K[k, i]
                Xn[i] = X[i] + h * acc
            _rhs(kind, mass, tau, yreg, ysl, ref, t + h, Xn, theta, K1, K2, Ginv, PB, lo, hi,
                 proj, K[6])  # fmt: skip
            nfev += 6
            steps += 1
            err = 0.0
            for i in range(m):
                acc = 0.0
                for k in range(7):
                    acc += _E[k] * K[k, i]
                sc = atol + rtol * max(abs(X[i]), abs(Xn[i]))
                err += (h * acc / sc) ** 2
            err = np.sqrt(err / m)
            if not np.isfinite(err):
                h *= 0.2
                continue
            if err <= 1.0:
                t = t + h
                X = Xn
                for i in range(m):
                    K[0, i] = K[6, i]
                factor = 10.0 if err == 0.0 else min(10.0, 0.9 * err**-0.2)
                h *= factor
                if np.max(np.abs(X)) > bound:
                    return 1, t, j, nfev
                if kind < 2:
                    th = theta if kind == 0 else X[2 * n :].copy()
                    if np.linalg.eigvalsh(mass_estimate(yreg, X[:n].copy(), th)).min() < guard_min:
                        return 2, t, j, nfev
            else:
                h *= max(0.2, 0.9 * err**-0.2)
        for i in range(m):
            X_out[j, i] = X[i]
    return 0, t, t_eval.shape[0], nfev
