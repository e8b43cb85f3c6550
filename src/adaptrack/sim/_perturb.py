"""Measurement noise and time-varying true parameters as expressions for code generation.

Both are symbolic substitutions made before the kernels are compiled, on the path the
input disturbance w(t) takes (``SimOptions`` -> :func:`~._setup.setup_run` ->
``compile_kernels``): the simulated plant's parameters p become the expressions p(t)
of ``SimOptions.parameter_drift``, and the controller's measured state x becomes
``x + n(t)`` of ``SimOptions.noise``. The step loop is not touched.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import sympy as sp

from ..codegen import TIME
from ._noise import MeasurementNoise
from ._options import SimulationOptionsError

if TYPE_CHECKING:
    from ..model import Plant

__all__ = ["check_drift", "check_noise", "drift_map", "noise_expressions"]


def check_noise(noise: Any, problems: list[str]) -> None:
    """Append a problem unless ``noise`` is None or a :class:`MeasurementNoise`."""
    if noise is not None and not isinstance(noise, MeasurementNoise):
        problems.append(f"noise must be a MeasurementNoise (or None); got {type(noise).__name__}")


def check_drift(drift: Any, problems: list[str]) -> tuple[tuple[str, sp.Expr], ...] | None:
    """``{name: p(t)}`` as sorted ``(name, expression in t)`` pairs; problems appended."""
    if drift is None:
        return None
    if isinstance(drift, tuple) and all(isinstance(d, tuple) and len(d) == 2 for d in drift):
        drift = dict(drift)  # already normalised (dataclasses.replace of an option set)
    if not isinstance(drift, Mapping) or not drift:
        problems.append(
            f"parameter_drift must be a non-empty mapping {{parameter: p(t)}}; got {drift!r}"
        )
        return None
    from ..model._expr import parse_expression

    out = []
    for key, value in drift.items():
        name = str(key)
        if isinstance(value, str):
            try:
                expr = parse_expression(value, {"t": TIME}, field=f"parameter_drift.{name}")
            except ValueError as exc:
                problems.append(str(exc))
                continue
        elif isinstance(value, sp.Expr | int | float) and not isinstance(value, bool):
            expr = sp.sympify(value)
            extra = sorted(str(s) for s in expr.free_symbols if s.name != "t")
            if extra:
                problems.append(
                    f"parameter_drift.{name} may depend only on t; got {', '.join(extra)}"
                )
                continue
            expr = expr.xreplace({s: TIME for s in expr.free_symbols})
        else:
            problems.append(
                f"parameter_drift.{name} must be an expression in t (SymPy or text); got {value!r}"
            )
            continue
        out.append((name, expr))
    return tuple(sorted(out, key=lambda item: item[0]))


def drift_map(plant: Plant, drift: tuple[tuple[str, sp.Expr], ...] | None) -> dict | None:
    """``{parameter symbol: p(t)}`` for the plant, or None."""
    if drift is None:
        return None
    symbols = {str(s): s for s in plant.parameter_symbols}
    unknown = sorted(name for name, _ in drift if name not in symbols)
    if unknown:
        raise SimulationOptionsError(
            f"parameter_drift names {', '.join(unknown)}, not parameters of plant "
            f"{plant.name} ({', '.join(symbols) or 'none'})"
        )
    return {symbols[name]: expr for name, expr in drift}


def noise_expressions(plant: Plant, noise: MeasurementNoise | None) -> tuple | None:
    """``n_i(t)``, one per plant state, or None."""
    if noise is None:
        return None
    return noise.expressions(plant.states, TIME)
