"""Runs of one closed loop in parallel (numba ``prange``), for both engines."""

from ._provided import _pjit, prange
from .steps import _evaluate_rows, _integrate


# ---- generated module text below ----
# ---------------------------------------------------------------------------
# A batch: runs i = 0..N-1 in parallel, each with its own X0, p, d and steps.
# ---------------------------------------------------------------------------
@_pjit
def _run_batch(
    rhs, control, guard, stops, signals, dims, t0, t_final, X0s, ps, ds, t_eval, rtol, atol,
    max_step, first_step, Ts, u_min, u_max, state_bound, guard_min, max_steps, X_outs, U_outs,
    X_lasts, auxs, infos, t_stops, Rs, Ys, Es, Vs, Gs,
):  # fmt: skip
    """Runs i = 0..N-1 in parallel (prange), each with its own X0, p, d and steps.

    infos[i] = (status, n_filled, nfev, nsteps), t_stops[i] = t_stop; the signals of
    ``evaluate`` on the points reached go to Rs[i], Ys[i], Es[i], Vs[i], Gs[i] (in the
    threads too: a serial pass over N runs would cost a tenth of the batch).
    """
    for i in prange(X0s.shape[0]):
        status, t_stop, n_filled, nfev, nsteps = _integrate(
            rhs, control, guard, stops, dims, t0, t_final, X0s[i], ps[i], ds[i], t_eval, rtol,
            atol, max_step, first_step, Ts, u_min, u_max, state_bound, guard_min, max_steps,
            X_outs[i], U_outs[i], X_lasts[i], auxs[i],
        )  # fmt: skip
        infos[i, 0] = status
        infos[i, 1] = n_filled
        infos[i, 2] = nfev
        infos[i, 3] = nsteps
        t_stops[i] = t_stop
        _evaluate_rows(
            signals, t_eval, X_outs[i], ps[i], ds[i], Rs[i], Ys[i], Es[i], Vs[i], Gs[i], n_filled
        )
