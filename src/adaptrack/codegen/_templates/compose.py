"""The closed-loop composition over the separate kernels (the NumPy backend).

The numba backend generates the same functions with the kernel bodies inlined
(``adaptrack.codegen._fused``: the same statements, read from X and written to
out by index), so the step loop creates no array views.
"""

from ._provided import (
    HAS_DISTURBANCE,
    N_C,
    N_R,
    N_U,
    N_X,
    _jit,
    control,
    controller_rhs,
    disturbance,
    guard,
    plant_rhs,
    reference,
    stops,
)


# ---- generated module text below ----
# ---------------------------------------------------------------------------
# The closed-loop composition over the separate kernels.
# ---------------------------------------------------------------------------
@_jit
def _saturate(u, u_min, u_max):
    # comparisons keep a NaN as NaN (it is then reported as NON_FINITE)
    for i in range(u.shape[0]):
        if u[i] < u_min[i]:
            u[i] = u_min[i]
        elif u[i] > u_max[i]:
            u[i] = u_max[i]


@_jit
def _control_into(t, X, d, u_min, u_max, wk, u):
    """u = sat(control(t, x, c, r(t), d)); r(t) into wk[:N_R]."""
    r = wk[:N_R]
    reference(t, r)
    control(t, X[:N_X], X[N_X : N_X + N_C], r, d, u)
    _saturate(u, u_min, u_max)


@_jit
def _guard_at(t, X, d, wk):
    """guard(t, x, c, r(t), d); r(t) into wk[:N_R]."""
    r = wk[:N_R]
    reference(t, r)
    return guard(t, X[:N_X], X[N_X : N_X + N_C], r, d)


@_jit
def _stops_at(t, X, out):
    """The stop functions (domain, then user events) at (t, x) into out."""
    stops(t, X[:N_X], out)


@_jit
def _rhs_into(t, X, p, d, hold, u_held, u_min, u_max, wk, out, io):
    """X' = [x', c'] at (t, X) into out[io:io + N_X + N_C].

    wk is scratch of length N_R + 3 N_U (r, u, w, u + w).
    """
    x = X[:N_X]
    c = X[N_X : N_X + N_C]
    r = wk[:N_R]
    u = wk[N_R : N_R + N_U]
    w = wk[N_R + N_U : N_R + 2 * N_U]
    uw = wk[N_R + 2 * N_U : N_R + 3 * N_U]
    reference(t, r)
    if hold:
        for i in range(N_U):
            u[i] = u_held[i]
    else:
        control(t, x, c, r, d, u)
        _saturate(u, u_min, u_max)
    if HAS_DISTURBANCE:
        disturbance(t, w)
        for i in range(N_U):
            uw[i] = u[i] + w[i]
    else:
        for i in range(N_U):
            uw[i] = u[i]
    plant_rhs(t, x, uw, p, out[io : io + N_X])
    controller_rhs(t, x, c, u, r, d, out[io + N_X : io + N_X + N_C])
