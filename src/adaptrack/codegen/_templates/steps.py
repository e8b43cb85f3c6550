"""The closed-loop step loop: Dormand-Prince 5(4) with RK45's step control.

One text serves both engines. The design's functions are arguments (``rhs``,
``control``, ``guard``, ``stops``, ``signals``) and the sizes a run-time array
``dims``: the generic engine passes numba first-class functions (one compiled
loop for every design), the specialized engine its own module's functions (a
loop compiled per design, the calls inlined). See ``adaptrack.codegen._engine``.
"""

import math

import numpy as np

from ._provided import (
    ST_EVENT,
    ST_INTERRUPTED,
    ST_MAX_STEPS,
    ST_NON_FINITE,
    ST_OK,
    ST_SINGULAR,
    ST_STATE_BOUND,
    ST_STEP_TOO_SMALL,
    _ijit,
    _jit,
)

# ---- generated module text below ----
# ---------------------------------------------------------------------------
# Closed-loop integrator: Dormand-Prince 5(4) with scipy.integrate.RK45 step
# control and dense output. The ST_* status codes are defined above this text.
# ---------------------------------------------------------------------------
_RK_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])  # last: the new point
_RK_A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1 / 5, 0.0, 0.0, 0.0, 0.0],
        [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
        [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    ]
)
_RK_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_RK_E = np.array(
    [
        -71 / 57600,
        0.0,
        71 / 16695,
        -71 / 1920,
        17253 / 339200,
        -22 / 525,
        1 / 40,
    ]
)
_RK_P = np.array(
    [
        [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
        [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
        [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
        [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
        [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
    ]
)
# the tableau as scalars (numba folds module-level floats into the code)
_C1 = _RK_C[1]
_A10 = _RK_A[1, 0]
_C2 = _RK_C[2]
_A20 = _RK_A[2, 0]
_A21 = _RK_A[2, 1]
_C3 = _RK_C[3]
_A30 = _RK_A[3, 0]
_A31 = _RK_A[3, 1]
_A32 = _RK_A[3, 2]
_C4 = _RK_C[4]
_A40 = _RK_A[4, 0]
_A41 = _RK_A[4, 1]
_A42 = _RK_A[4, 2]
_A43 = _RK_A[4, 3]
_C5 = _RK_C[5]
_A50 = _RK_A[5, 0]
_A51 = _RK_A[5, 1]
_A52 = _RK_A[5, 2]
_A53 = _RK_A[5, 3]
_A54 = _RK_A[5, 4]
_B0 = _RK_B[0]
_B2 = _RK_B[2]
_B3 = _RK_B[3]
_B4 = _RK_B[4]
_B5 = _RK_B[5]
_SAFETY = 0.9
_MIN_FACTOR = 0.2
_MAX_FACTOR = 10.0
_ERROR_EXPONENT = -1.0 / 5.0  # -1 / (error estimator order + 1)
# what _integrate and _step need of the method (DOP853 has its own: dop853.py)
_RK_ROWS = 7  # rows of K: the six stages and f(t_new, y_new)
_RK_LAST = 6  # the row of f(t_new, y_new), the next step's K_0
_RK_DENSE = 4  # columns of the dense output's Q
_RK_STAGE_EVALS = 6  # rhs evaluations of one step attempt
_RK_DENSE_EVALS = 0  # rhs evaluations of the dense output of a step with grid points
_RK_INITIAL_EXPONENT = 1.0 / 5.0  # select_initial_step: 1 / (error estimator order + 1)
# the error estimate(s) of _error_norm: RK45 has one (E, on rows 0-6 of K); DOP853 two
_RK_ERROR_ROWS = 7
_RK_E3 = np.zeros(7)  # no second estimate
_RK_TWO_ESTIMATES = False

# aux[] slots written by integrate (read by adaptrack.sim for the reason line)
AUX_H = 0  # last step size tried
AUX_VALUE = 1  # the offending value (state norm, guard, minimum step)
AUX_PREVIOUS = 2  # guard at the previous accepted step (sign-change test); event index
AUX_T_OLD = 3  # time of the previous accepted step
# slots shared with the caller while a run is in progress (used when aux has them):
AUX_CANCEL = 4  # set non-zero by the caller (another thread): stop with ST_INTERRUPTED
AUX_T_NOW = 5  # the time reached, written before each step (progress)


@_ijit
def _all_finite_at(v, lo, hi):
    for i in range(lo, hi):
        if not math.isfinite(v[i]):
            return False
    return True


@_ijit
def _spacing(t):
    # |nextafter(t, +inf) - t| as in SciPy's minimum step, without np.nextafter
    a = abs(t)
    if a == 0.0:
        return 5e-324
    m, e = math.frexp(a)
    if t < 0.0 and m == 0.5:
        return math.ldexp(1.0, e - 54)
    return math.ldexp(1.0, e - 53)


@_ijit
def _events(guard, stops, dims, t, y, d, state_bound, guard_min, g_prev, wk, s0, sv, aux):
    """Stop tests at an accepted point: (status, guard value).

    dims = (N_X, N_U, N_R, EST_LO, EST_HI, N_S); s0 holds the N_S stop functions
    (the model's domain, then the user's events) at t0, sv is their scratch.
    """
    # the bound watches the plant state and the estimates: controller internals such
    # as P1 (3.4.3) grow legitimately (to 1e9 on Ex 6.3.1) without the loop diverging
    norm = 0.0
    N_X = dims[0]
    for i in range(N_X):
        a = abs(y[i])
        if a > norm:
            norm = a
    for i in range(N_X + dims[3], N_X + dims[4]):
        a = abs(y[i])
        if a > norm:
            norm = a
    if norm > state_bound:
        aux[AUX_VALUE] = norm
        return ST_STATE_BOUND, g_prev
    # a stop function that changed sign since t0 (or reached zero): the domain was left
    # or an event happened. Checked before the guard, which often fails just after
    # the state leaves the model's domain and would name no state.
    if dims[5] > 0:
        stops(t, y, sv)
        for k in range(dims[5]):
            if sv[k] * s0[k] <= 0.0:  # NaN compares False: left to the other tests
                aux[AUX_VALUE] = sv[k]
                aux[AUX_PREVIOUS] = k
                return ST_EVENT, g_prev
    g = guard(t, y, d, wk)
    if not math.isfinite(g):
        aux[AUX_VALUE] = g
        return ST_NON_FINITE, g
    if abs(g) < guard_min or g * g_prev < 0.0:
        aux[AUX_VALUE] = g
        aux[AUX_PREVIOUS] = g_prev
        return ST_SINGULAR, g
    return ST_OK, g


@_ijit
def _initial_step(
    rhs,
    t0,
    y0,
    f0,
    t_bound,
    max_step,
    rtol,
    atol,
    p,
    d,
    hold,
    u_held,
    u_min,
    u_max,
    wk,
    y1,
    f1,
    exponent,
):
    """scipy.integrate._ivp.common.select_initial_step (one rhs evaluation); exponent is
    1 / (error estimator order + 1)."""
    n = y0.shape[0]
    interval_length = abs(t_bound - t0)
    if interval_length == 0.0:
        return 0.0
    s0 = 0.0
    s1 = 0.0
    for i in range(n):
        sc = atol[i] + abs(y0[i]) * rtol
        s0 += (y0[i] / sc) ** 2
        s1 += (f0[i] / sc) ** 2
    d0 = math.sqrt(s0) / n**0.5  # SciPy's norm(): 2-norm / sqrt(n)
    d1 = math.sqrt(s1) / n**0.5
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    if interval_length < h0:
        h0 = interval_length
    for i in range(n):
        y1[i] = y0[i] + h0 * f0[i]
    # np.int64(0), not 0: a literal would make numba compile a second _rhs_into
    rhs(t0 + h0, y1, p, d, hold, u_held, u_min, u_max, wk, f1, np.int64(0))
    s2 = 0.0
    for i in range(n):
        sc = atol[i] + abs(y0[i]) * rtol
        s2 += ((f1[i] - f0[i]) / sc) ** 2
    d2 = math.sqrt(s2) / n**0.5 / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        dm = d2 if d2 > d1 else d1  # Python's max(d1, d2)
        h1 = (0.01 / dm) ** exponent
    h = 100 * h0
    if h1 < h:
        h = h1
    if interval_length < h:
        h = interval_length
    if max_step < h:
        h = max_step
    return h


@_ijit
def _rk_step(rhs, t, h, y, K, y_stage, y_new, p, d, hold, u_held, u_min, u_max, wk):
    """One Dormand-Prince step as scipy.integrate._ivp.rk.rk_step (K_0 = f(t, y) given).

    K is flat, stage q in K[q n:(q + 1) n] (no row views in the loop). Stage 6 is the
    new point: y_new = y + h sum_q B_q K_q, K_6 = f(t + h, y_new). The stage sums are
    written out with the tableau's constants (zero entries dropped, the order of the
    terms kept: the same floating-point results as a loop over q), each one loop over
    i that the compiler can vectorise. One call site of the closed-loop derivative
    keeps the inlined code (and the compile time) small.
    """
    n = y.shape[0]
    for s in range(1, 7):
        if s == 1:
            ts = t + _C1 * h
            for i in range(n):
                y_stage[i] = y[i] + (K[i] * _A10) * h
        elif s == 2:
            ts = t + _C2 * h
            for i in range(n):
                y_stage[i] = y[i] + (K[i] * _A20 + K[1 * n + i] * _A21) * h
        elif s == 3:
            ts = t + _C3 * h
            for i in range(n):
                y_stage[i] = y[i] + (K[i] * _A30 + K[1 * n + i] * _A31 + K[2 * n + i] * _A32) * h
        elif s == 4:
            ts = t + _C4 * h
            for i in range(n):
                y_stage[i] = (
                    y[i]
                    + (
                        K[i] * _A40
                        + K[1 * n + i] * _A41
                        + K[2 * n + i] * _A42
                        + K[3 * n + i] * _A43
                    )
                    * h
                )
        elif s == 5:
            ts = t + _C5 * h
            for i in range(n):
                y_stage[i] = (
                    y[i]
                    + (
                        K[i] * _A50
                        + K[1 * n + i] * _A51
                        + K[2 * n + i] * _A52
                        + K[3 * n + i] * _A53
                        + K[4 * n + i] * _A54
                    )
                    * h
                )
        else:
            ts = t + h
            for i in range(n):
                y_stage[i] = y[i] + h * (
                    K[i] * _B0
                    + K[2 * n + i] * _B2
                    + K[3 * n + i] * _B3
                    + K[4 * n + i] * _B4
                    + K[5 * n + i] * _B5
                )
                y_new[i] = y_stage[i]
        rhs(ts, y_stage, p, d, hold, u_held, u_min, u_max, wk, K, s * n)


@_ijit
def _error_norm(K, h, y, y_new, rtol, atol):
    """The step's error norm from the method's error estimate(s) (rows of K times E).

    RK45 (one estimate E): the RMS of h K^T E / (atol + rtol max(|y|, |y_new|)), as
    RK45._estimate_error_norm. DOP853 (E5 and E3): |h| |e5|^2 / sqrt((|e5|^2 +
    0.01 |e3|^2) n), as DOP853._estimate_error_norm. The coefficients are module
    constants (the DOP853 copy of this function reads DOP853's), so the zero entries
    and the untaken branch cost nothing; the terms are added in the order of q.
    """
    n = y.shape[0]
    s5 = 0.0
    s3 = 0.0
    for i in range(n):
        e5 = 0.0
        e3 = 0.0
        for q in range(_RK_ERROR_ROWS):
            if _RK_E[q] != 0.0:
                e5 += K[q * n + i] * _RK_E[q]
            if _RK_E3[q] != 0.0:
                e3 += K[q * n + i] * _RK_E3[q]
        ay = abs(y[i])
        ayn = abs(y_new[i])
        sc = atol[i] + (ayn if ayn > ay else ay) * rtol
        if _RK_TWO_ESTIMATES:
            s5 += (e5 / sc) ** 2
            s3 += (e3 / sc) ** 2
        else:
            e = e5 * h / sc
            s5 += e * e
    if not _RK_TWO_ESTIMATES:
        return math.sqrt(s5) / n**0.5
    if s5 == 0.0 and s3 == 0.0:
        return 0.0
    return abs(h) * s5 / math.sqrt((s5 + 0.01 * s3) * n)


@_ijit
def _dense_coefficients(
    rhs, t_old, h, y, y_new, y_stage, K, Q, p, d, hold, u_held, u_min, u_max, wk, xd
):
    """RK45's dense output of the step from t_old: Q = K^T P (n x 4, the quartic's).

    The arguments are those DOP853's version needs for its extra stages (unused here).
    """
    n = y.shape[0]
    for m in range(4):
        p0 = _RK_P[0, m]
        p2 = _RK_P[2, m]
        p3 = _RK_P[3, m]
        p4 = _RK_P[4, m]
        p5 = _RK_P[5, m]
        p6 = _RK_P[6, m]
        for i in range(n):  # row 1 of P is zero; the order of the terms is the loop's
            Q[i, m] = (
                K[i] * p0
                + K[2 * n + i] * p2
                + K[3 * n + i] * p3
                + K[4 * n + i] * p4
                + K[5 * n + i] * p5
                + K[6 * n + i] * p6
            )


@_ijit
def _dense_state(Q, h, x, y, xd):
    """RK45's dense state at x = (t - t_old) / h of the step: xd = y + h Q (x, x^2, x^3, x^4)."""
    x1 = x
    x2 = x1 * x1
    x3 = x2 * x1
    x4 = x3 * x1
    for i in range(y.shape[0]):
        xd[i] = h * (Q[i, 0] * x1 + Q[i, 1] * x2 + Q[i, 2] * x3 + Q[i, 3] * x4) + y[i]


@_ijit
def _fill(
    rhs,
    control,
    N_U,
    j,
    t_eval,
    t_old,
    h,
    t_new,
    inclusive,
    y,
    y_new,
    y_stage,
    K,
    Q,
    p,
    hold,
    u_held,
    d,
    u_min,
    u_max,
    wk,
    X_out,
    U_out,
    xd,
    ud,
):
    """The dense output on the grid points of [t_old, t_new) (or ] when inclusive).

    Returns the next grid index. Only a step with grid points builds its interpolant
    (``_dense_coefficients`` into Q: DOP853's costs three more stages, as solve_ivp,
    which builds it only then); ``_dense_state`` evaluates it into xd, and ud (N_U)
    takes the input sampled there. Both are the method's (DOP853's copy of this
    function calls DOP853's).
    """
    n = y.shape[0]
    n_eval = t_eval.shape[0]
    if j >= n_eval or not (t_eval[j] < t_new or (inclusive and t_eval[j] <= t_new)):
        return j
    _dense_coefficients(
        rhs, t_old, h, y, y_new, y_stage, K, Q, p, d, hold, u_held, u_min, u_max, wk, xd
    )
    while j < n_eval and (t_eval[j] < t_new or (inclusive and t_eval[j] <= t_new)):
        _dense_state(Q, h, (t_eval[j] - t_old) / h, y, xd)
        for i in range(n):
            X_out[j, i] = xd[i]
        if hold:
            for i in range(N_U):
                U_out[j, i] = u_held[i]
        else:
            control(t_eval[j], xd, d, u_min, u_max, wk, ud)
            for i in range(N_U):
                U_out[j, i] = ud[i]
        j += 1
    return j


@_ijit
def _fill_point(control, N_U, j, t, y, hold, u_held, d, u_min, u_max, wk, t_eval, X_out, U_out):
    """The grid points at exactly t (an initial stop) get the state y."""
    while j < t_eval.shape[0] and t_eval[j] <= t:
        for i in range(y.shape[0]):
            X_out[j, i] = y[i]
        if not hold:
            control(t_eval[j], y, d, u_min, u_max, wk, u_held)
        for i in range(N_U):
            U_out[j, i] = u_held[i]
        j += 1
    return j


# counters kept in one int64 array by integrate and _step
C_NFEV = 0
C_NSTEPS = 1
C_NATTEMPTS = 2


@_ijit
def _step(
    rhs,
    t,
    t_end,
    last,
    h_abs,
    max_step,
    max_steps,
    y,
    K,
    y_stage,
    y_new,
    p,
    d,
    hold,
    u_held,
    u_min,
    u_max,
    wk,
    rtol,
    atol,
    counts,
    aux,
):
    """One accepted step from t (at most to t_end): (status, t_new, h, next h_abs).

    The step control of scipy.integrate._ivp.rk.RungeKutta._step_impl; K_0 = f(t, y)
    on entry, y_new and K_6 = f(t_new, y_new) on return. A non-OK status (step too
    small, non-finite, step budget) means no step was accepted. K is flat (7 n).
    """
    min_step = 10.0 * _spacing(t)
    if h_abs > max_step:
        h_abs = max_step
    elif h_abs < min_step:
        h_abs = min_step
    rejected = False
    nonfinite = False
    while True:
        if h_abs < min_step:
            aux[AUX_H] = h_abs
            aux[AUX_VALUE] = min_step
            status = ST_NON_FINITE if nonfinite else ST_STEP_TOO_SMALL
            return status, t, h_abs, h_abs
        if counts[C_NATTEMPTS] >= max_steps:
            aux[AUX_H] = h_abs
            return ST_MAX_STEPS, t, h_abs, h_abs
        h_prop = h_abs
        t_new = t + h_abs
        clipped = t_new - t_end > 0.0
        if clipped:
            t_new = t_end
        h = t_new - t
        h_abs = abs(h)
        _rk_step(rhs, t, h, y, K, y_stage, y_new, p, d, hold, u_held, u_min, u_max, wk)
        counts[C_NFEV] += _RK_STAGE_EVALS
        counts[C_NATTEMPTS] += 1
        error_norm = _error_norm(K, h, y, y_new, rtol, atol)
        if error_norm < 1.0:
            if error_norm == 0.0:
                factor = _MAX_FACTOR
            else:
                factor = _SAFETY * error_norm**_ERROR_EXPONENT
                if not factor < _MAX_FACTOR:  # min(MAX_FACTOR, .)
                    factor = _MAX_FACTOR
            if rejected and not factor < 1.0:  # min(1, .)
                factor = 1.0
            h_abs *= factor
            # a step cut short by a sample instant says little about the next one:
            # resume with the step proposed before the cut
            if clipped and not last and factor >= 1.0 and h_abs < h_prop:
                h_abs = h_prop
            aux[AUX_H] = h
            return ST_OK, t_new, h, h_abs
        if not math.isfinite(error_norm):
            nonfinite = True
        factor = _SAFETY * error_norm**_ERROR_EXPONENT
        if not factor > _MIN_FACTOR:  # max(MIN_FACTOR, .), NaN -> MIN_FACTOR
            factor = _MIN_FACTOR
        h_abs *= factor
        rejected = True


@_ijit
def _start(
    rhs, control, guard, stops, dims, t0, t_final, y, p, d, rtol, atol, max_step, first_step,
    Ts, u_min, u_max, state_bound, guard_min, K, y_new, y_stage, wk, u_held, s0, sv, counts,
    aux,
):  # fmt: skip
    """The run's start at (t0, y): (status, t_end, last, g_prev, h_abs).

    The first sample interval [t0, t_end] (``last`` when it ends at t_final), the
    held input under a hold, K_0 = f(t0, y), the stop functions at t0 into s0, the
    stop tests there and the first step (``select_initial_step`` unless first_step
    > 0). A non-OK status: the run stops at t0.
    """
    n = y.shape[0]
    hold = Ts > 0.0
    t_end = t_final
    last = True
    if hold:
        t_end = t0 + Ts
        last = t_end >= t_final - 1e-9 * Ts
        if last:
            t_end = t_final
        control(t0, y, d, u_min, u_max, wk, u_held)
    rhs(t0, y, p, d, hold, u_held, u_min, u_max, wk, K, np.int64(0))
    counts[C_NFEV] += 1
    g_prev = 0.0
    if dims[5] > 0:
        stops(t0, y, s0)
    if not _all_finite_at(K, 0, n):
        status = ST_NON_FINITE
    else:
        status, g_prev = _events(
            guard, stops, dims, t0, y, d, state_bound, guard_min, 0.0, wk, s0, sv, aux
        )
    if status != ST_OK:
        return status, t_end, last, g_prev, 0.0
    if first_step > 0.0:
        h_abs = first_step
    else:
        h_abs = _initial_step(
            rhs, t0, y, K, t_end, max_step, rtol, atol, p, d, hold, u_held, u_min, u_max, wk,
            y_new, y_stage, _RK_INITIAL_EXPONENT,
        )  # fmt: skip
        counts[C_NFEV] += 1
    return status, t_end, last, g_prev, h_abs


@_ijit
def _advance(
    rhs, control, guard, stops, dims, t0, t_final, t_eval, rtol, atol, max_step, Ts, u_min,
    u_max, state_bound, guard_min, max_steps, X_out, U_out, X_last, aux, t_end, last, g_prev,
    h_abs, y, y_new, y_stage, K, Q, p, d, xd, ud, wk, u_held, s0, sv, counts,
):  # fmt: skip
    """The run's steps from t0 (after _start) on: (status, t, j, k).

    Adaptive steps inside each sample interval [t, t_end] (never across a sample
    instant), the stop tests at every accepted step, the grid points of each step
    filled; at a sample instant under a hold the new held input (the derivative
    jumps). Returns at the first non-OK status or at t_final: the time reached, the
    grid points filled and the index k of the last sample interval.
    """
    n = y.shape[0]
    N_U = dims[1]
    hold = Ts > 0.0
    shared = aux.shape[0] > AUX_T_NOW
    j = np.int64(0)  # not a literal 0: one compiled _fill, not two
    k = 0
    t = t0
    while True:
        while t < t_end:
            if shared:
                # one load and one store per step: the caller's thread reads the time
                # reached and may ask the run to stop (Ctrl-C, a progress hook)
                aux[AUX_T_NOW] = t
                if aux[AUX_CANCEL] != 0.0:
                    return ST_INTERRUPTED, t, j, k
            status, t_new, h, h_abs = _step(
                rhs, t, t_end, last, h_abs, max_step, max_steps, y, K, y_stage, y_new, p, d,
                hold, u_held, u_min, u_max, wk, rtol, atol, counts, aux,
            )  # fmt: skip
            if status != ST_OK:
                return status, t, j, k
            counts[C_NSTEPS] += 1
            t_old = t
            status, g_new = _events(
                guard, stops, dims, t_new, y_new, d, state_bound, guard_min, g_prev, wk, s0, sv, aux
            )
            # grid points of [t_old, t_new); under a hold the point at a sample instant
            # belongs to the next interval (it sees the new sample)
            j_new = _fill(
                rhs, control, N_U, j, t_eval, t_old, h, t_new, last or status != ST_OK, y,
                y_new, y_stage, K, Q, p, hold, u_held, d, u_min, u_max, wk, X_out, U_out, xd,
                ud,
            )  # fmt: skip
            if j_new > j:
                counts[C_NFEV] += _RK_DENSE_EVALS
            j = j_new
            t = t_new
            for i in range(n):
                y[i] = y_new[i]
                K[i] = K[_RK_LAST * n + i]
                X_last[i] = y[i]
            aux[AUX_T_OLD] = t_old
            if status != ST_OK:
                return status, t, j, k
            g_prev = g_new
        if last:
            return ST_OK, t, j, k
        # ---- next sample instant: new held input, the derivative jumps
        k += 1
        t = t0 + k * Ts
        t_end = t0 + (k + 1) * Ts
        last = t_end >= t_final - 1e-9 * Ts
        if last:
            t_end = t_final
        control(t, y, d, u_min, u_max, wk, u_held)
        rhs(t, y, p, d, hold, u_held, u_min, u_max, wk, K, np.int64(0))
        counts[C_NFEV] += 1
        if not _all_finite_at(K, 0, n):
            return ST_NON_FINITE, t, j, k


@_ijit
def _finish(control, N_U, j, k, t0, t_final, Ts, y, d, u_min, u_max, wk, ud, t_eval, U_out):
    """After a run under a hold that reached t_final: when t_final is itself a sample
    instant, the grid points there see the new sample (the control at (t_final, y))."""
    if abs(t0 + (k + 1) * Ts - t_final) <= 1e-9 * Ts:
        control(t_final, y, d, u_min, u_max, wk, ud)
        jj = j - 1
        while jj >= 0 and t_eval[jj] >= t_final:
            for i in range(N_U):
                U_out[jj, i] = ud[i]
            jj -= 1


@_jit
def _integrate(
    rhs, control, guard, stops, dims, t0, t_final, X0, p, d, t_eval, rtol, atol, max_step,
    first_step, Ts, u_min, u_max, state_bound, guard_min, max_steps, X_out, U_out, X_last, aux,
):  # fmt: skip
    """One closed-loop run from (t0, X0) to t_final.

    rhs, control, guard, stops: the design's closed-loop derivative, applied input,
    guard and stop functions (first-class functions of the signatures RHS_SIG,
    CONTROL_SIG, GUARD_SIG, STOPS_SIG, or the design module's own functions);
    dims = (N_X, N_U, N_R, EST_LO, EST_HI, N_S). Fills X_out[j], U_out[j] for the
    t_eval[j] reached and X_last with the state at the stop; returns (status,
    t_stop, n_filled, nfev, nsteps). first_step <= 0 means automatic; Ts > 0 is a
    zero-order hold of the control with period Ts.

    The run's scratch is allocated here (its helpers allocate nothing, so they are
    compiled without reference counting); the work is _start, _advance, _finish.
    """
    N_U = dims[1]
    N_R = dims[2]
    n = X0.shape[0]
    K = np.empty(_RK_ROWS * n)  # stage q in K[q n:(q + 1) n]
    Q = np.empty((n, _RK_DENSE))
    y = X0.copy()
    y_new = np.empty(n)
    y_stage = np.empty(n)
    xd = np.empty(n)
    ud = np.empty(N_U)
    wk = np.zeros(N_R + 3 * N_U)
    u_held = np.zeros(N_U)
    counts = np.zeros(3, dtype=np.int64)
    s0 = np.empty(dims[5])
    sv = np.empty(dims[5])
    for i in range(min(aux.shape[0], AUX_CANCEL)):  # not the caller's cancel flag
        aux[i] = 0.0
    for i in range(n):
        X_last[i] = y[i]
    status, t_end, last, g_prev, h_abs = _start(
        rhs, control, guard, stops, dims, t0, t_final, y, p, d, rtol, atol, max_step, first_step,
        Ts, u_min, u_max, state_bound, guard_min, K, y_new, y_stage, wk, u_held, s0, sv, counts,
        aux,
    )  # fmt: skip
    if status != ST_OK:
        j = _fill_point(
            control, N_U, np.int64(0), t0, y, Ts > 0.0, u_held, d, u_min, u_max, wk, t_eval,
            X_out, U_out,
        )  # fmt: skip
        return status, t0, j, counts[C_NFEV], counts[C_NSTEPS]
    status, t, j, k = _advance(
        rhs, control, guard, stops, dims, t0, t_final, t_eval, rtol, atol, max_step, Ts, u_min,
        u_max, state_bound, guard_min, max_steps, X_out, U_out, X_last, aux, t_end, last, g_prev,
        h_abs, y, y_new, y_stage, K, Q, p, d, xd, ud, wk, u_held, s0, sv, counts,
    )  # fmt: skip
    if status == ST_OK and Ts > 0.0:
        _finish(control, N_U, j, k, t0, t_final, Ts, y, d, u_min, u_max, wk, ud, t_eval, U_out)
    return status, t, j, counts[C_NFEV], counts[C_NSTEPS]


@_jit
def _evaluate_rows(signals, t, X, p, d, R, Y, E, V, G, n):
    """Signals at the first n grid points: R = r(t), Y = outputs, E = error, V, guard."""
    vg = np.empty(2)
    for k in range(n):
        signals(t[k], X[k], p, d, R[k], Y[k], E[k], vg)
        V[k] = vg[0]
        G[k] = vg[1]
