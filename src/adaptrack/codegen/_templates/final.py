"""Batches that keep only the final state and metrics computed in the threads.

``output="final"`` of ``adaptrack.sim``: each thread integrates its runs into one
grid block of its own (W blocks for W threads, not one per run), evaluates the
signals there and reduces them to the run's metrics, the definitions of
``adaptrack.analysis.metrics`` and of the Lyapunov check's rise on the same grid
(trapezoid integrals, the tail window's start interpolated), so the numbers equal
those of the full grid to rounding. Memory is W grids instead of N.
"""

import math

from ._provided import _ijit, _pjit, prange
from .steps import _evaluate_rows, _integrate

# ---- generated module text below ----
# ---------------------------------------------------------------------------
# Final-state batches: metrics computed in the threads from a per-thread grid.
# ---------------------------------------------------------------------------
# the slots of a run's metrics row (adaptrack.sim._final.METRIC_NAMES, in order)
M_RMS_E1 = 0
M_RMS_E1_TAIL = 1
M_MAX_ABS_E1 = 2
M_MAX_ABS_E1_TAIL = 3
M_IAE = 4
M_ISE = 5
M_CONTROL_EFFORT = 6
M_MAX_ABS_U = 7
M_MIN_ABS_GUARD = 8
M_LYAPUNOV_RISE = 9
N_METRICS = 10


@_ijit
def _trapezoid(t, f, lo, hi):
    # analysis._signals.integral over the samples lo..hi-1
    s = 0.0
    for k in range(lo, hi - 1):
        s += (t[k + 1] - t[k]) * (f[k + 1] + f[k])
    return s / 2.0


@_ijit
def _grid_metrics(t, E, U, V, G, nf, tail_fraction, sq, ab, out):
    """The metrics of one run from its first nf grid rows into out (NaN: undefined).

    sq and ab are scratch (grid length): e1^2 and |e1|, then ||u||^2.
    """
    for m in range(out.shape[0]):
        out[m] = math.nan
    if nf == 0:
        return
    g = abs(G[0])
    rise = 0.0
    v_min = V[0]
    for k in range(nf):
        if not abs(G[k]) >= g:  # NaN propagates
            g = abs(G[k])
        if k > 0:
            r = V[k] - v_min
            if r > rise or r != r:
                rise = r
            if V[k] < v_min:
                v_min = V[k]
    out[M_MIN_ABS_GUARD] = g
    out[M_LYAPUNOV_RISE] = rise
    duration = t[nf - 1] - t[0]
    if not duration > 0.0:
        return
    a_max = 0.0
    for k in range(nf):
        e1 = E[k, 0]
        sq[k] = e1 * e1
        ab[k] = abs(e1)
        if ab[k] > a_max or ab[k] != ab[k]:
            a_max = ab[k]
    ise = _trapezoid(t, sq, 0, nf)
    out[M_ISE] = ise
    out[M_RMS_E1] = math.sqrt(ise / duration)
    out[M_MAX_ABS_E1] = a_max
    out[M_IAE] = _trapezoid(t, ab, 0, nf)
    # the tail window [t_a, T]: analysis._signals._split, integral_from, right_value
    t_end = t[nf - 1]
    t_a = t_end - tail_fraction * duration
    window = t_end - t_a
    if t_a < t[0]:
        t_a = t[0]
    k = 0
    while k + 1 < nf and t[k + 1] <= t_a:  # the last sample with t_k <= t_a
        k += 1
    w = 0.0
    if k < nf - 1 and t[k] < t_a:
        w = (t_a - t[k]) / (t[k + 1] - t[k])
    tail = 0.0
    if t_a < t_end:
        f_a = sq[k] + w * (sq[k + 1] - sq[k])
        tail = (t[k + 1] - t_a) * (f_a + sq[k + 1]) / 2.0 + _trapezoid(t, sq, k + 1, nf)
    out[M_RMS_E1_TAIL] = math.sqrt(tail / window)
    e_a = E[k, 0] if w == 0.0 else E[k, 0] + w * (E[k + 1, 0] - E[k, 0])
    m_tail = abs(e_a)
    for j in range(nf):
        if t[j] > t_a and (ab[j] > m_tail or ab[j] != ab[j]):
            m_tail = ab[j]
    out[M_MAX_ABS_E1_TAIL] = m_tail
    u_max = 0.0
    for j in range(nf):
        s = 0.0
        for i in range(U.shape[1]):
            ui = U[j, i]
            s += ui * ui
            if abs(ui) > u_max or ui != ui:
                u_max = abs(ui)
        ab[j] = s
    out[M_CONTROL_EFFORT] = _trapezoid(t, ab, 0, nf)
    if U.shape[1] > 0:
        out[M_MAX_ABS_U] = u_max


@_pjit
def _run_batch_final(
    rhs, control, guard, stops, signals, dims, t0, t_final, X0s, ps, ds, t_eval, rtol, atol,
    max_step, first_step, Ts, u_min, u_max, state_bound, guard_min, max_steps, X_outs, U_outs,
    X_lasts, auxs, infos, t_stops, Rs, Ys, Es, Vs, Gs, tail_fraction, scratch, Ms,
):  # fmt: skip
    """Runs i = 0..N-1 on W = X_outs.shape[0] threads, thread w the w-th contiguous share.

    As _run_batch, but X_outs, U_outs, Rs, Ys, Es, Vs, Gs and scratch (W, 2, n_t) have
    one block per thread, reused run after run; Ms[i] gets run i's metrics. Contiguous
    shares (numba's static schedule), not every W-th run: the loop writes X_lasts[i]
    and auxs[i] at every step, and rows of neighbouring runs share cache lines.
    """
    W = X_outs.shape[0]
    N = X0s.shape[0]
    for w in prange(W):
        for i in range(w * N // W, (w + 1) * N // W):
            status, t_stop, n_filled, nfev, nsteps = _integrate(
                rhs, control, guard, stops, dims, t0, t_final, X0s[i], ps[i], ds[i], t_eval,
                rtol, atol, max_step, first_step, Ts, u_min, u_max, state_bound, guard_min,
                max_steps, X_outs[w], U_outs[w], X_lasts[i], auxs[i],
            )  # fmt: skip
            infos[i, 0] = status
            infos[i, 1] = n_filled
            infos[i, 2] = nfev
            infos[i, 3] = nsteps
            t_stops[i] = t_stop
            _evaluate_rows(
                signals, t_eval, X_outs[w], ps[i], ds[i], Rs[w], Ys[w], Es[w], Vs[w], Gs[w],
                n_filled,
            )  # fmt: skip
            _grid_metrics(
                t_eval, Es[w], U_outs[w], Vs[w], Gs[w], n_filled, tail_fraction, scratch[w, 0],
                scratch[w, 1], Ms[i],
            )  # fmt: skip
