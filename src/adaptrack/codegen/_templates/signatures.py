"""The numba signatures shared by a design module and the generic step loop."""

from numba import types

# ---- generated module text below ----
# the signatures shared by a design module and the scaffold (first-class functions)
_F8 = types.float64
_I8 = types.int64
_A1 = types.Array(types.float64, 1, "C")
_A2 = types.Array(types.float64, 2, "C")
_A3 = types.Array(types.float64, 3, "C")
_IA1 = types.Array(types.int64, 1, "C")
_IA2 = types.Array(types.int64, 2, "C")
RHS_SIG = types.void(_F8, _A1, _A1, _A1, types.boolean, _A1, _A1, _A1, _A1, _A1, _I8)
CONTROL_SIG = types.void(_F8, _A1, _A1, _A1, _A1, _A1, _A1)
GUARD_SIG = _F8(_F8, _A1, _A1, _A1)
STOPS_SIG = types.void(_F8, _A1, _A1)
SIGNALS_SIG = types.void(_F8, _A1, _A1, _A1, _A1, _A1, _A1, _A1)
_RHS_T = types.FunctionType(RHS_SIG)
_CONTROL_T = types.FunctionType(CONTROL_SIG)
_GUARD_T = types.FunctionType(GUARD_SIG)
_STOPS_T = types.FunctionType(STOPS_SIG)
_SIGNALS_T = types.FunctionType(SIGNALS_SIG)
# integrate(t0, t_final, X0, p, d, t_eval, rtol, atol, max_step, first_step, Ts, u_min,
#           u_max, state_bound, guard_min, max_steps, X_out, U_out, X_last, aux)
_RUN_ARGS = (_F8, _F8, _A1, _A1, _A1, _A1, _F8, _A1, _F8, _F8, _F8, _A1, _A1, _F8, _F8, _I8)
INTEGRATE_SIG = types.Tuple((_I8, _F8, _I8, _I8, _I8))(
    _RHS_T, _CONTROL_T, _GUARD_T, _STOPS_T, _IA1, *_RUN_ARGS, _A2, _A2, _A1, _A1
)
EVALUATE_SIG = types.void(_SIGNALS_T, _A1, _A2, _A1, _A1, _A2, _A2, _A2, _A1, _A1)
_BATCH_RUN_ARGS = (_F8, _F8, _A2, _A2, _A2, _A1, _F8, _A1, _F8, _F8, _F8, _A1, _A1, _F8, _F8, _I8)
BATCH_SIG = types.void(
    _RHS_T,
    _CONTROL_T,
    _GUARD_T,
    _STOPS_T,
    _SIGNALS_T,
    _IA1,
    *_BATCH_RUN_ARGS,
    _A3,
    _A3,
    _A2,
    _A2,
    _IA2,
    _A1,
    _A3,
    _A3,
    _A3,
    _A2,
    _A2,
)
BATCH_FINAL_SIG = types.void(
    _RHS_T,
    _CONTROL_T,
    _GUARD_T,
    _STOPS_T,
    _SIGNALS_T,
    _IA1,
    *_BATCH_RUN_ARGS,
    _A3,
    _A3,
    _A2,
    _A2,
    _IA2,
    _A1,
    _A3,
    _A3,
    _A3,
    _A2,
    _A2,
    _F8,
    _A3,
    _A2,
)
