"""The generic engine's batch entry point (its own module: parallel code compiles slowly)."""

from ._provided import BATCH_SIG, _sjit
from .batch import _run_batch


# ---- generated module text below ----
# not parallel itself: _run_batch is (a parallel=True wrapper without prange warns)
@_sjit(BATCH_SIG)
def scaffold_integrate_batch(
    rhs, control, guard, stops, signals, dims, t0, t_final, X0s, ps, ds, t_eval, rtol, atol,
    max_step, first_step, Ts, u_min, u_max, state_bound, guard_min, max_steps, X_outs, U_outs,
    X_lasts, auxs, infos, t_stops, Rs, Ys, Es, Vs, Gs,
):  # fmt: skip
    """Runs i = 0..N-1 in parallel with the design's functions by pointer (see _run_batch)."""
    _run_batch(
        rhs, control, guard, stops, signals, dims, t0, t_final, X0s, ps, ds, t_eval, rtol, atol,
        max_step, first_step, Ts, u_min, u_max, state_bound, guard_min, max_steps, X_outs,
        U_outs, X_lasts, auxs, infos, t_stops, Rs, Ys, Es, Vs, Gs,
    )  # fmt: skip
