"""Placeholders for the names a generated module defines around the template text.

Imported only by the template files above their marker line (so that ruff sees
every name defined); the generated module defines the real ones: the sizes, the
numba decorators of ``header.py``, the kernels and their fused composition.
"""

from __future__ import annotations

from typing import Any

from .._engine import STATUS_CODES

N_X = N_C = N_U = N_R = 0
EST_LO = EST_HI = 0
HAS_DISTURBANCE = False

ST_OK = STATUS_CODES["OK"]
ST_STATE_BOUND = STATUS_CODES["STATE_BOUND"]
ST_SINGULAR = STATUS_CODES["SINGULAR"]
ST_NON_FINITE = STATUS_CODES["NON_FINITE"]
ST_STEP_TOO_SMALL = STATUS_CODES["STEP_TOO_SMALL"]
ST_MAX_STEPS = STATUS_CODES["MAX_STEPS"]
ST_EVENT = STATUS_CODES["EVENT"]
ST_INTERRUPTED = STATUS_CODES["INTERRUPTED"]

RHS_SIG = CONTROL_SIG = GUARD_SIG = STOPS_SIG = SIGNALS_SIG = None
INTEGRATE_SIG = EVALUATE_SIG = BATCH_SIG = BATCH_FINAL_SIG = None


def _jit(func: Any) -> Any:
    return func


_ijit = _pjit = _jit
prange = range


def _sjit(sig: Any) -> Any:
    return _jit


_isjit = _sjit


def _compiled(func: Any, sig: Any) -> Any:
    return func


def _unprovided(*args: Any) -> Any:
    raise NotImplementedError("a template placeholder: the generated module defines it")


reference = disturbance = plant_rhs = control = controller_rhs = _unprovided
error = lyapunov = guard = output = stops = _unprovided
_rhs_into = _control_into = _guard_at = _stops_at = _signals_into = _unprovided
# the step loop's parameters, as the specialized entry points name them
rhs = signals = _unprovided
dims: Any = None
