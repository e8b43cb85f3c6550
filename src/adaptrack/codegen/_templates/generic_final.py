"""The generic engine's final-state batch entry point (its own module, compiled on use)."""

from ._provided import BATCH_FINAL_SIG, _sjit
from .final import _run_batch_final


# ---- generated module text below ----
@_sjit(BATCH_FINAL_SIG)
def scaffold_integrate_batch_final(
    rhs, control, guard, stops, signals, dims, t0, t_final, X0s, ps, ds, t_eval, rtol, atol,
    max_step, first_step, Ts, u_min, u_max, state_bound, guard_min, max_steps, X_outs, U_outs,
    X_lasts, auxs, infos, t_stops, Rs, Ys, Es, Vs, Gs, tail_fraction, scratch, Ms,
):  # fmt: skip
    """Runs i = 0..N-1, final state and metrics only (see _run_batch_final)."""
    _run_batch_final(
        rhs, control, guard, stops, signals, dims, t0, t_final, X0s, ps, ds, t_eval, rtol, atol,
        max_step, first_step, Ts, u_min, u_max, state_bound, guard_min, max_steps, X_outs,
        U_outs, X_lasts, auxs, infos, t_stops, Rs, Ys, Es, Vs, Gs, tail_fraction, scratch, Ms,
    )  # fmt: skip
