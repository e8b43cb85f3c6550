"""The generic engine's entry points: one compiled loop, the design's functions by pointer."""

from ._provided import EVALUATE_SIG, INTEGRATE_SIG, _sjit
from .steps import _evaluate_rows, _integrate


# ---- generated module text below ----
# ---------------------------------------------------------------------------
# The generic engine: compiled once per machine for the first-class function
# types of the signatures, shared by every design.
# ---------------------------------------------------------------------------
@_sjit(INTEGRATE_SIG)
def scaffold_integrate(
    rhs, control, guard, stops, dims, t0, t_final, X0, p, d, t_eval, rtol, atol, max_step,
    first_step, Ts, u_min, u_max, state_bound, guard_min, max_steps, X_out, U_out, X_last, aux,
):  # fmt: skip
    """One closed-loop run from (t0, X0) to t_final (see _integrate)."""
    return _integrate(
        rhs, control, guard, stops, dims, t0, t_final, X0, p, d, t_eval, rtol, atol, max_step,
        first_step, Ts, u_min, u_max, state_bound, guard_min, max_steps, X_out, U_out, X_last,
        aux,
    )  # fmt: skip


@_sjit(EVALUATE_SIG)
def scaffold_evaluate(signals, t, X, p, d, R, Y, E, V, G):
    """Signals on the grid: R = r(t), Y = outputs, E = error, V = Lyapunov, G = guard."""
    _evaluate_rows(signals, t, X, p, d, R, Y, E, V, G, t.shape[0])
