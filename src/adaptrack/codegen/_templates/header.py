"""The imports and numba decorators at the top of every generated module."""

# ---- generated module text below ----
import math  # noqa: F401 - used by the text appended after this header

import numpy as np  # noqa: F401
from numba import njit, prange, types  # noqa: F401

_jit = njit(cache=True, fastmath=False, error_model="numpy", nogil=True)
# the step loop's helpers allocate nothing: compiled without numba's reference
# counting, a call costs no atomic increments/decrements per array argument (which
# cost more than the integrator's arithmetic and serialise parallel runs)
_ijit = njit(cache=True, fastmath=False, error_model="numpy", nogil=True, _nrt=False)  # type: ignore[call-overload]
_pjit = njit(cache=True, fastmath=False, error_model="numpy", parallel=True)


def _sjit(sig):
    """Compiled now for one signature (a first-class function or an entry point)."""
    return njit(sig, cache=True, fastmath=False, error_model="numpy", nogil=True)


def _compiled(dispatcher, sig):
    """``dispatcher`` (a lazily jitted function) compiled now for ``sig``: an entry point
    without a wrapper function around it (numba generates the machine code of every
    function and of all it calls, so each wrapper level redoes the whole step loop)."""
    dispatcher.compile(sig)
    return dispatcher


def _isjit(sig):
    """As _sjit, without reference counting (functions that allocate nothing)."""
    return njit(sig, cache=True, fastmath=False, error_model="numpy", nogil=True, _nrt=False)  # type: ignore[call-overload]
