"""The generic engine's entry points: one compiled loop, the design's functions by pointer."""

from ._provided import EVALUATE_SIG, INTEGRATE_SIG, _compiled, _sjit
from .steps import _evaluate_rows, _integrate

# ---- generated module text below ----
# ---------------------------------------------------------------------------
# The generic engine: compiled once per machine for the first-class function
# types of the signatures, shared by every design.
# ---------------------------------------------------------------------------
# one closed-loop run from (t0, X0) to t_final: _integrate itself, not a function
# calling it (a wrapper's compilation costs as much as the step loop's: ~2 s)
scaffold_integrate = _compiled(_integrate, INTEGRATE_SIG)


@_sjit(EVALUATE_SIG)
def scaffold_evaluate(signals, t, X, p, d, R, Y, E, V, G):
    """Signals on the grid: R = r(t), Y = outputs, E = error, V = Lyapunov, G = guard."""
    _evaluate_rows(signals, t, X, p, d, R, Y, E, V, G, t.shape[0])
