"""The specialized engine's entry points (written over the step loop's parameters).

``adaptrack.codegen._engine.bind`` turns this text, with ``steps.py`` and
``batch.py``, into the design module's own loop: the parameters ``rhs``,
``control``, ``guard``, ``stops``, ``signals`` and ``dims`` become that module's
functions and size tuple, which numba then calls directly and inlines.
"""

from ._provided import _jit, control, dims, guard, rhs, signals, stops
from .batch import _run_batch
from .final import _run_batch_final
from .steps import _evaluate_rows, _integrate

# ---- generated module text below ----
# ---------------------------------------------------------------------------
# The specialized engine: the step loop compiled for this design's functions.
# ---------------------------------------------------------------------------
# one closed-loop run from (t0, X0) to t_final: _integrate itself (as in generic.py)
integrate = _integrate


@_jit
def integrate_batch(
    t0, t_final, X0s, ps, ds, t_eval, rtol, atol, max_step, first_step, Ts, u_min, u_max,
    state_bound, guard_min, max_steps, X_outs, U_outs, X_lasts, auxs, infos, t_stops, Rs, Ys,
    Es, Vs, Gs,
):  # fmt: skip
    """Runs i = 0..N-1 in parallel (see _run_batch)."""
    _run_batch(
        rhs, control, guard, stops, signals, dims, t0, t_final, X0s, ps, ds, t_eval, rtol, atol,
        max_step, first_step, Ts, u_min, u_max, state_bound, guard_min, max_steps, X_outs,
        U_outs, X_lasts, auxs, infos, t_stops, Rs, Ys, Es, Vs, Gs,
    )  # fmt: skip


@_jit
def integrate_batch_final(
    t0, t_final, X0s, ps, ds, t_eval, rtol, atol, max_step, first_step, Ts, u_min, u_max,
    state_bound, guard_min, max_steps, X_outs, U_outs, X_lasts, auxs, infos, t_stops, Rs, Ys,
    Es, Vs, Gs, tail_fraction, scratch, Ms,
):  # fmt: skip
    """Runs i = 0..N-1, final state and metrics only (see _run_batch_final)."""
    _run_batch_final(
        rhs, control, guard, stops, signals, dims, t0, t_final, X0s, ps, ds, t_eval, rtol, atol,
        max_step, first_step, Ts, u_min, u_max, state_bound, guard_min, max_steps, X_outs,
        U_outs, X_lasts, auxs, infos, t_stops, Rs, Ys, Es, Vs, Gs, tail_fraction, scratch, Ms,
    )  # fmt: skip


@_jit
def evaluate(t, X, p, d, R, Y, E, V, G):
    """Signals on the grid: R = r(t), Y = outputs, E = error, V = Lyapunov, G = guard."""
    _evaluate_rows(signals, t, X, p, d, R, Y, E, V, G, t.shape[0])
