"""``[simulation.noise]`` and ``[simulation.parameter_drift]`` of a scenario file.

::

    [simulation.noise]              # the controller sees x + n(t) (SimOptions.noise)
    std = 0.001                     # RMS, or per state: { x1 = 1e-3, x2 = 0.01 }
    bandwidth = 50.0                # Hz
    seed = 7
    components = 32                 # optional: cosines per state

    [simulation.parameter_drift]    # the simulated plant's p(t) (SimOptions.parameter_drift)
    p1 = "2 + 0.5*sin(t)"

The drift expressions are read by the model layer's whitelisting parser with the single
name ``t``; nothing is evaluated as code.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..model._expr import parse_expression
from ._schema import MISSING, Fields

if TYPE_CHECKING:
    from ..model import Plant

__all__ = ["parse_drift", "parse_noise"]


def parse_noise(f: Fields, plant: Plant | None) -> dict[str, Any] | None:
    """The noise table as the keyword arguments of ``MeasurementNoise`` (checked)."""
    from ..sim import MeasurementNoise

    f.allow(("std", "bandwidth", "seed", "components"))
    n0 = len(f.problems)
    raw = f.raw("std", required=True)
    std: Any = MISSING
    if isinstance(raw, dict):
        states = [str(s) for s in plant.states] if plant is not None else list(raw)
        std = {}
        for name, value in raw.items():
            if name not in states:
                f.fail(
                    f"unknown state {name!r}; the plant's states are {', '.join(states)}",
                    key=f"std.{name}",
                )
                continue
            std[name] = f.check_number(value, f"std.{name}", nonnegative=True)
    elif raw is not MISSING:
        std = f.check_number(raw, "std", nonnegative=True)
    kw = {
        "std": std,
        "bandwidth": f.number("bandwidth", required=True, positive=True),
        "seed": f.number("seed", required=True, nonnegative=True, integer=True),
    }
    components = f.number("components", positive=True, integer=True)
    if components is not MISSING:
        kw["components"] = components
    if len(f.problems) > n0:
        return None
    try:
        MeasurementNoise(**kw)
    except ValueError as exc:
        f.fail(str(exc), key=None)
        return None
    return kw


def parse_drift(f: Fields, plant: Plant | None) -> dict[str, str] | None:
    """The drift table: ``{parameter name: expression text in t}`` (checked)."""
    from ..synthesis._reference import TIME

    names = [str(s) for s in plant.parameter_symbols] if plant is not None else list(f.data)
    f.allow(names)
    n0 = len(f.problems)
    out: dict[str, str] = {}
    for name in names:
        text = f.string(name)
        if text is MISSING or not isinstance(text, str):
            continue
        try:
            parse_expression(text, {"t": TIME}, field=f.where(name))
        except ValueError as exc:
            f.problems.append(str(exc))
            continue
        out[name] = text
    if len(f.problems) > n0:
        return None
    if not out:
        f.fail('give at least one parameter = "expression in t"', key=None)
        return None
    return out
