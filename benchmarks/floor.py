"""The compiled floor: Ex 6.3.1 under Algorithm I, typed by hand, integrated by minimal loops.

No adaptrack code. The closed loop of Example 6.3.1 (flexible joint) under
Algorithm I, (6.3.39)-(6.3.47) with the corrections L4 and L19 of
docs/errata.md and P1 as the state, is one numba function; a minimal compiled
Dormand-Prince 5(4) loop (SciPy's ``RK45``) and a minimal DOP853 loop drive it
with SciPy's step control (the same initial step, error norms, safety factor
and step-size limits), returning the final state only. The stage sums are formed
stage by stage (the inner loop over the states vectorises; zero tableau entries
skipped; each state's terms in the order of the stages): 1.4x faster than state by
state over every column, with the same results bit for bit. Whatever adaptrack's
engine costs beyond these loops, with its output grid, events and generated
kernels, is its overhead.

Problem: Gamma = 10 I, P1(0) = 10 I, phat(0) = (12, 2), x(0) = 0, a0 = 1,
y_d = sin 8t, four poles at -10 (k = (-10000, -4000, -600, -40)), true
p = (9.8, 1), stiffness k = 100, J = 1, t in [0, 10], rtol 1e-6, atol 1e-9.

Run: ``python benchmarks/floor.py [--repeats 5] [--batch 1000]``; ``--check``
also runs SciPy's ``solve_ivp`` on the same right-hand side and prints the
differences (the RK45 loop takes exactly SciPy's steps).
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "2")

import argparse
import time

import numba as nb
import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop853
from scipy.integrate._ivp.rk import RK45 as _RK45

T_FINAL, RTOL, ATOL = 10.0, 1e-6, 1e-9
GAMMA, P0, A0 = 10.0, 10.0, 1.0
PHAT0 = (12.0, 2.0)
KS, J, P_TRUE = 100.0, 1.0, (9.8, 1.0)
# four poles at -10 in the gain convention of docs/errata.md L1: (s + 10)^4
K1, K2, K3, K4 = -10000.0, -4000.0, -600.0, -40.0
N_STATES = 22

# RK45 (Dormand-Prince 5(4)) and DOP853 tableaus, as SciPy has them
RK45_A = np.ascontiguousarray(_RK45.A)
RK45_B = np.ascontiguousarray(_RK45.B)
RK45_C = np.ascontiguousarray(_RK45.C)
RK45_E = np.ascontiguousarray(_RK45.E)
DOP_A = np.ascontiguousarray(_dop853.A[: _dop853.N_STAGES, : _dop853.N_STAGES])
DOP_B = np.ascontiguousarray(_dop853.B)
DOP_C = np.ascontiguousarray(_dop853.C[: _dop853.N_STAGES])
DOP_E3 = np.ascontiguousarray(_dop853.E3)
DOP_E5 = np.ascontiguousarray(_dop853.E5)


@nb.njit(cache=True)
def rhs(t, z, out, work):
    """Closed-loop derivative of z = (x1..x4, phat1, phat2, P1 row-major); work: 20 floats."""
    x1, x2, x3, x4, p1, p2 = z[0], z[1], z[2], z[3], z[4], z[5]
    s8, c8 = np.sin(8.0 * t), np.cos(8.0 * t)
    s1, c1 = np.sin(x1), np.cos(x1)
    d13, d24 = x1 - x3, x2 - x4
    e0 = x1 - s8
    e1 = x2 - 8.0 * c8
    e2 = -p1 * s1 - p2 * KS * d13 + 64.0 * s8
    e3 = -p1 * x2 * c1 - p2 * KS * d24 + 512.0 * c8
    cc = p1 * c1 + p2 * KS
    alpha = p1 * x2 * x2 * s1 + cc * (p1 * s1 + KS * p2 * d13) + p2 * KS * KS * d13 / J
    u = (4096.0 * s8 + K1 * e0 + K2 * e1 + K3 * e2 + K4 * e3 - alpha) / (p2 * KS / J)
    # Y_x (rows 1 and 3 non-zero) and Y_p (rows 2 and 3 non-zero), (6.3.46)-(6.3.47)
    yx10, yx11 = -s1, -KS * d13
    yx30, yx31 = s1 * cc, KS * d13 * cc
    yp20, yp21 = s1, KS * d13
    yp30, yp31 = x2 * c1, KS * d24
    # P1^{-1} e by Gaussian elimination with partial pivoting on a copy of P1
    m = work
    for i in range(16):
        m[i] = z[6 + i]
    rhs_b = work[16:]
    rhs_b[0], rhs_b[1], rhs_b[2], rhs_b[3] = e0, e1, e2, e3
    for col in range(4):
        piv = col
        best = abs(m[4 * col + col])
        for r in range(col + 1, 4):
            v = abs(m[4 * r + col])
            if v > best:
                best, piv = v, r
        if piv != col:
            for c in range(4):
                m[4 * col + c], m[4 * piv + c] = m[4 * piv + c], m[4 * col + c]
            rhs_b[col], rhs_b[piv] = rhs_b[piv], rhs_b[col]
        inv = 1.0 / m[4 * col + col]
        for r in range(col + 1, 4):
            f = m[4 * r + col] * inv
            if f != 0.0:
                for c in range(col, 4):
                    m[4 * r + c] -= f * m[4 * col + c]
                rhs_b[r] -= f * rhs_b[col]
    for r in range(3, -1, -1):
        acc = rhs_b[r]
        for c in range(r + 1, 4):
            acc -= m[4 * r + c] * rhs_b[c]
        rhs_b[r] = acc / m[4 * r + r]
    w1, w3 = rhs_b[1], rhs_b[3]
    # phat' = Gamma^{-1} Y_x^T P1^{-1} e
    out[4] = (yx10 * w1 + yx30 * w3) / GAMMA
    out[5] = (yx11 * w1 + yx31 * w3) / GAMMA
    # D = Y_p Gamma^{-1} Y_x^T: only rows 2, 3 and columns 1, 3 are non-zero
    d21 = (yp20 * yx10 + yp21 * yx11) / GAMMA
    d23 = (yp20 * yx30 + yp21 * yx31) / GAMMA
    d31 = (yp30 * yx10 + yp31 * yx11) / GAMMA
    d33 = (yp30 * yx30 + yp31 * yx31) / GAMMA
    # P1' = P1 A1^T + A1 P1 + (a0 + 1) I + D D^T, A1 the companion matrix of k
    for i in range(4):
        for j in range(4):
            # (A1 P1)_ij: rows 0-2 shift P1 up one row, row 3 is k^T P1
            if i < 3:
                a_p = z[6 + 4 * (i + 1) + j]
            else:
                a_p = K1 * z[6 + j] + K2 * z[10 + j] + K3 * z[14 + j] + K4 * z[18 + j]
            if j < 3:
                p_a = z[6 + 4 * i + j + 1]
            else:
                p_a = K1 * z[6 + 4 * i] + K2 * z[7 + 4 * i] + K3 * z[8 + 4 * i] + K4 * z[9 + 4 * i]
            out[6 + 4 * i + j] = a_p + p_a
        out[6 + 5 * i] += A0 + 1.0
    dd22 = d21 * d21 + d23 * d23
    dd23 = d21 * d31 + d23 * d33
    dd33 = d31 * d31 + d33 * d33
    out[6 + 10] += dd22
    out[6 + 11] += dd23
    out[6 + 14] += dd23
    out[6 + 15] += dd33
    out[0] = x2
    out[1] = -P_TRUE[0] * s1 - KS * P_TRUE[1] * d13
    out[2] = x4
    out[3] = (KS * d13 + u) / J


@nb.njit(cache=True)
def _rms(v, scale):
    acc = 0.0
    for i in range(v.size):
        q = v[i] / scale[i]
        acc += q * q
    return np.sqrt(acc / v.size)


@nb.njit(cache=True)
def integrate(z0, t0, t1, rtol, atol, A, B, C, E, E3, dop853):
    """SciPy-identical adaptive explicit RK loop; returns (z(t1), nfev, accepted, rejected)."""
    n = z0.size
    n_stages = B.size
    order = 7 if dop853 else 4
    exponent = -1.0 / (order + 1.0)
    work = np.empty(20)
    K = np.empty((n_stages + 1, n))
    y = z0.copy()
    y_new = np.empty(n)
    ytmp = np.empty(n)
    f = np.empty(n)
    scale = np.empty(n)
    err = np.empty(n)
    err3 = np.empty(n)
    acc_v = np.empty(n)
    rhs(t0, y, f, work)
    nfev = 1
    # initial step (Hairer, Norsett, Wanner II.4), as scipy's select_initial_step
    for i in range(n):
        scale[i] = atol + abs(y[i]) * rtol
    d0 = _rms(y, scale)
    d1 = _rms(f, scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, abs(t1 - t0))
    for i in range(n):
        ytmp[i] = y[i] + h0 * f[i]
    rhs(t0 + h0, ytmp, K[0], work)
    nfev += 1
    for i in range(n):
        err[i] = K[0, i] - f[i]
    d2 = _rms(err, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / (order + 1))
    h_abs = min(100.0 * h0, h1, abs(t1 - t0))
    t = t0
    accepted = rejected = 0
    while t < t1:
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        if h_abs < min_step:
            h_abs = min_step
        step_rejected = False
        while True:
            if h_abs < min_step:
                return y, nfev, accepted, -1
            t_new = t + h_abs
            if t_new - t1 > 0:
                t_new = t1
            h = t_new - t
            h_abs = abs(h)
            for i in range(n):
                K[0, i] = f[i]
            # the stage sums stage by stage (the inner loop over the states vectorises),
            # zero entries of the tableau skipped; per state the terms in the order of j
            for s in range(1, n_stages):
                for i in range(n):
                    acc_v[i] = K[0, i] * A[s, 0]
                for j in range(1, s):
                    a = A[s, j]
                    if a != 0.0:
                        for i in range(n):
                            acc_v[i] += K[j, i] * a
                for i in range(n):
                    ytmp[i] = y[i] + acc_v[i] * h
                rhs(t + C[s] * h, ytmp, K[s], work)
            for i in range(n):
                acc_v[i] = K[0, i] * B[0]
            for j in range(1, n_stages):
                b = B[j]
                if b != 0.0:
                    for i in range(n):
                        acc_v[i] += K[j, i] * b
            for i in range(n):
                y_new[i] = y[i] + h * acc_v[i]
            rhs(t + h, y_new, K[n_stages], work)
            nfev += n_stages
            for i in range(n):
                scale[i] = atol + max(abs(y[i]), abs(y_new[i])) * rtol
            for i in range(n):
                err[i] = 0.0
                err3[i] = 0.0
            for j in range(n_stages + 1):
                if E[j] != 0.0:
                    for i in range(n):
                        err[i] += K[j, i] * E[j]
                if dop853 and E3[j] != 0.0:
                    for i in range(n):
                        err3[i] += K[j, i] * E3[j]
            if dop853:
                e5 = 0.0
                e3 = 0.0
                for i in range(n):
                    q5 = err[i] / scale[i]
                    q3 = err3[i] / scale[i]
                    e5 += q5 * q5
                    e3 += q3 * q3
                if e5 == 0.0 and e3 == 0.0:
                    error_norm = 0.0
                else:
                    error_norm = h_abs * e5 / np.sqrt((e5 + 0.01 * e3) * n)
            else:
                for i in range(n):
                    err[i] *= h
                error_norm = _rms(err, scale)
            if error_norm < 1.0:
                factor = 10.0 if error_norm == 0.0 else min(10.0, 0.9 * error_norm**exponent)
                if step_rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            h_abs *= max(0.2, 0.9 * error_norm**exponent)
            step_rejected = True
            rejected += 1
        accepted += 1
        t = t_new
        for i in range(n):
            y[i] = y_new[i]
            f[i] = K[n_stages, i]
    return y, nfev, accepted, rejected


@nb.njit(cache=True, parallel=True)
def integrate_batch(z0, phat0s, t0, t1, rtol, atol, A, B, C, E, E3, dop853):
    """One run per row of phat0s (final states), in parallel over the rows."""
    out = np.empty((phat0s.shape[0], z0.size))
    for r in nb.prange(phat0s.shape[0]):
        z = z0.copy()
        z[4] = phat0s[r, 0]
        z[5] = phat0s[r, 1]
        y, _, _, _ = integrate(z, t0, t1, rtol, atol, A, B, C, E, E3, dop853)
        out[r] = y
    return out


def initial_state(phat0=PHAT0, p0=P0) -> np.ndarray:
    z0 = np.zeros(N_STATES)
    z0[4:6] = phat0
    z0[6:] = (p0 * np.eye(4)).ravel()
    return z0


def method(name: str):
    """Tableau arguments of ``integrate`` for 'rk45' or 'dop853'."""
    if name == "rk45":
        return RK45_A, RK45_B, RK45_C, RK45_E, RK45_E, False
    return DOP_A, DOP_B, DOP_C, DOP_E5, DOP_E3, True


def run(name: str, z0=None):
    z0 = initial_state() if z0 is None else z0
    return integrate(z0, 0.0, T_FINAL, RTOL, ATOL, *method(name))


def run_batch(name: str, phat0s: np.ndarray):
    return integrate_batch(initial_state(), phat0s, 0.0, T_FINAL, RTOL, ATOL, *method(name))


def random_phat0s(n: int, seed: int = 0) -> np.ndarray:
    """phat(0) uniform within +-20 % of (12, 2) (seeded)."""
    rng = np.random.default_rng(seed)
    return np.asarray(PHAT0) * rng.uniform(0.8, 1.2, size=(n, 2))


def _best(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def measure(repeats: int = 5, batch: int = 1000) -> dict[str, float]:
    """The floor figures: ms per run (RK45, DOP853) and batch runs per second (DOP853)."""
    figures: dict[str, float] = {}
    for name in ("rk45", "dop853"):
        run(name)  # compile or load from the numba cache
        seconds, (_, nfev, _, _) = _best(lambda name=name: run(name), repeats)
        figures[f"floor_{name}_ms"] = seconds * 1e3
        figures[f"floor_{name}_nfev"] = float(nfev)
    phat0s = random_phat0s(batch)
    run_batch("dop853", phat0s[:4])
    seconds, _ = _best(lambda: run_batch("dop853", phat0s), max(1, repeats // 2))
    figures["batch_floor_runs_per_second"] = batch / seconds
    return figures


def _check() -> None:
    from scipy.integrate import solve_ivp

    work = np.empty(20)

    def fun(t, z):
        out = np.empty_like(z)
        rhs(t, z, out, work)
        return out

    z0 = initial_state()
    for name, scipy_name in (("rk45", "RK45"), ("dop853", "DOP853")):
        y, nfev, acc, rej = run(name)
        sol = solve_ivp(fun, (0.0, T_FINAL), z0, method=scipy_name, rtol=RTOL, atol=ATOL)
        # P1 grows to ~1e9: compare relative to each component's size
        diff = (np.abs(sol.y[:, -1] - y) / np.maximum(1.0, np.abs(y))).max()
        print(
            f"{name}: nfev {nfev} (SciPy {sol.nfev}), accepted {acc}, rejected {rej}, "
            f"max |z - z_scipy| / max(1, |z|) at t = {T_FINAL}: {diff:.2e}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--check", action="store_true", help="compare with SciPy solve_ivp")
    args = ap.parse_args()
    if args.check:
        _check()
    for key, value in measure(args.repeats, args.batch).items():
        print(f"{key}: {value:.4g}")


if __name__ == "__main__":
    main()
