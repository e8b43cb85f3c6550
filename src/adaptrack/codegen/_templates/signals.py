"""The signals at one grid point, a first-class function of every design."""

from ._provided import N_X, SIGNALS_SIG, _sjit, error, guard, lyapunov, output, reference


# ---- generated module text below ----
# ---------------------------------------------------------------------------
# The signals at one grid point, a first-class function for the step loop's
# evaluate and batch.
# ---------------------------------------------------------------------------
@_sjit(SIGNALS_SIG)
def _signals_into(t, Xk, p, d, Rk, Yk, Ek, vg):
    """The signals at one grid point: r(t), y, e, and (V, guard) into vg."""
    x = Xk[:N_X]
    c = Xk[N_X:]
    reference(t, Rk)
    output(x, Yk)
    error(t, x, c, Rk, d, Ek)
    vg[0] = lyapunov(t, x, c, Rk, d, p)
    vg[1] = guard(t, x, c, Rk, d)
