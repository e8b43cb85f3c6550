"""Validation of synthesis options: one message template, every problem collected.

Every synthesis function checks its options here before it builds anything.
The rules:

- unknown option names are errors, with the allowed names and the closest
  match ("unknown option 'gama' for mrac (did you mean 'Gamma'?; allowed: ...)");
- ``Gamma``, ``P0`` and ``Q`` are symmetric positive definite matrices of the
  right size, or positive scalars meaning that multiple of the identity;
- scalars such as ``a0`` are finite and positive;
- vectors (``phat``, ``phat0``) have one finite entry per unknown parameter.

Problems are collected in a list and raised once, as one :class:`OptionsError`.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import sympy as sp

from .._errors import AdaptrackError, ProblemsError

__all__ = [
    "OptionsError",
    "SynthesisError",
    "check_unknown",
    "finite_vector",
    "positive_scalar",
    "raise_problems",
    "spd_matrix",
]

# relative tolerance of the symmetry test: values typed by hand or computed in
# double precision are symmetric to ~1e-16 relative; 1e-10 rejects real asymmetry.
_SYMMETRY_RTOL = 1e-10


class OptionsError(ProblemsError):
    """Options of a synthesis method are invalid (unknown key, wrong size, not SPD, ...)."""

    def __init__(self, problems: list[str] | str, *, method: str | None = None):
        self.method = method
        super().__init__(problems, where=method)


class SynthesisError(AdaptrackError, ValueError):
    """The plant does not allow the requested method (relative degree, inputs, Y_p != 0, ...)."""


def raise_problems(problems: list[str], method: str) -> None:
    """Raise one :class:`OptionsError` with every collected problem (no-op when empty)."""
    if problems:
        raise OptionsError(problems, method=method)


def check_unknown(method: str, given: Iterable[str], allowed: Sequence[str]) -> list[str]:
    """One problem line per option name in ``given`` that is not in ``allowed``."""
    out = []
    for name in given:
        if name in allowed:
            continue
        close = difflib.get_close_matches(name, allowed, n=1, cutoff=0.6)
        if not close:  # case slips ("gamma" for "Gamma") score low in difflib
            close = [a for a in allowed if a.lower() == name.lower()]
        hint = f"did you mean {close[0]!r}?; " if close else ""
        out.append(f"unknown option {name!r} for {method} ({hint}allowed: {', '.join(allowed)})")
    return out


def _fmt(values: Iterable[float]) -> str:
    """``[-1.0, 2.0]``: floats to 6 significant digits, printed as Python floats."""
    return str([float(f"{float(v):.6g}") for v in values])


def spd_matrix(name: str, value: Any, size: int, problems: list[str]) -> np.ndarray | None:
    """``value`` as a symmetric positive definite ``size x size`` array.

    A scalar ``s`` means ``s I`` and must be positive. On a problem, a line is
    appended to ``problems`` and None returned.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        problems.append(f"{name} must be a number or a {size} x {size} matrix; got {value!r}")
        return None
    if arr.ndim == 0:
        if not np.isfinite(arr) or arr <= 0:
            problems.append(
                f"{name} must be symmetric positive definite; got the scalar {float(arr):.6g} "
                "(a scalar means that multiple of the identity and must be > 0)"
            )
            return None
        return float(arr) * np.eye(size)
    if arr.shape != (size, size):
        problems.append(f"{name} must be {size} x {size}; got shape {arr.shape}")
        return None
    if not np.all(np.isfinite(arr)):
        problems.append(f"{name} must be finite; got {arr.tolist()}")
        return None
    scale = max(float(np.max(np.abs(arr))), 1e-300)
    if np.max(np.abs(arr - arr.T)) > _SYMMETRY_RTOL * scale:
        problems.append(f"{name} must be symmetric; got {arr.tolist()}")
        return None
    eig = np.linalg.eigvalsh(arr)
    if eig[0] <= 0:
        problems.append(f"{name} must be symmetric positive definite; got eigenvalues {_fmt(eig)}")
        return None
    return arr


def positive_scalar(name: str, value: Any, problems: list[str]) -> float | None:
    """``value`` as a finite float > 0, else a problem line."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        problems.append(f"{name} must be a positive number; got {value!r}")
        return None
    if not np.isfinite(v) or v <= 0:
        problems.append(f"{name} must be a positive number; got {v:.6g}")
        return None
    return v


def finite_vector(
    name: str,
    value: Any,
    parameters: Sequence[sp.Symbol],
    problems: list[str],
) -> np.ndarray | None:
    """One finite value per parameter, from a sequence or a mapping ``{p or 'p': value}``."""
    q = len(parameters)
    if isinstance(value, Mapping):
        by_name = {str(k): v for k, v in value.items()}
        names = [str(p) for p in parameters]
        extra = sorted(set(by_name) - set(names))
        missing = [nm for nm in names if nm not in by_name]
        if extra or missing:
            bits = []
            if missing:
                bits.append(f"missing {', '.join(missing)}")
            if extra:
                bits.append(f"unknown {', '.join(extra)}")
            problems.append(
                f"{name} must give a value for each parameter ({', '.join(names)}); "
                + "; ".join(bits)
            )
            return None
        value = [by_name[nm] for nm in names]
    try:
        arr = np.atleast_1d(np.array(value, dtype=float))
    except (TypeError, ValueError):
        problems.append(f"{name} must be {q} numbers; got {value!r}")
        return None
    if arr.shape != (q,):
        problems.append(f"{name} must have {q} entries (one per parameter); got shape {arr.shape}")
        return None
    if not np.all(np.isfinite(arr)):
        problems.append(f"{name} must be finite; got {_fmt(arr)}")
        return None
    return arr


def adaptation_options(Gamma: Any, phat0: Any, model: Any, problems: list[str]) -> dict[str, Any]:
    """Validate the options every adaptive law shares: Gamma (q x q SPD) and phat0.

    ``phat0`` defaults to the true parameter values. Problems are appended to
    ``problems``; returns the valid values (``{}`` entries are left out when q = 0).
    """
    q = model.n_parameters
    out: dict[str, Any] = {}
    if Gamma is None:
        problems.append("option 'Gamma' is required: the adaptation gain, q x q SPD or a scalar")
    elif q:
        out["Gamma"] = spd_matrix("Gamma", Gamma, q, problems)
    if q:
        out["phat0"] = finite_vector(
            "phat0",
            model.true_values if phat0 is None else phat0,
            model.parameter_symbols,
            problems,
        )
    return out
