"""``[[stop]]`` tables of a scenario file: user stop events (``SimOptions(events=...)``).

Two kinds (``docs/scenarios.md``, "Stop events")::

    [[stop]]                       [[stop]]
    label = "gap closes"           label = "current limit"
    state = "x1"                   expression = "2 - x3"
    below = 0.002                  # stops when it crosses zero

A state bound stops the run when the state crosses the value (``below``: the run stops
once ``state <= value``; ``above``: once ``state >= value``); an expression in the
plant's states, its constants and ``t`` stops it when it crosses zero. The expression
is read by the model layer's whitelisting parser; nothing is evaluated as code.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import sympy as sp

from ..model._expr import parse_expression
from ._schema import MISSING, Fields

if TYPE_CHECKING:
    from ..model import Plant
    from ..sim import StopEvent

__all__ = ["StopSpec", "parse_stops"]


@dataclass(frozen=True, kw_only=True)
class StopSpec:
    """One ``[[stop]]`` table: a label and the expression whose zero crossing stops a run.

    ``expression`` is the text as written (an ``expression`` stop) or built from a state
    bound (``x1 - 0.002`` for ``state = "x1", below = 0.002``).
    """

    label: str
    expression: str
    kind: str
    fields: dict[str, Any]

    def event(self, plant: Plant) -> StopEvent:
        """The :class:`~adaptrack.sim.StopEvent` (constants of the plant as numbers)."""
        from ..sim import StopEvent
        from ..synthesis._reference import TIME

        names: dict[str, sp.Expr] = {str(s): s for s in plant.states}
        names.update({str(s): s for s in plant.constant_symbols})
        names["t"] = TIME
        expr = parse_expression(self.expression, names, field=f"stop {self.label!r}")
        expr = expr.xreplace({s: sp.Float(v) for s, v in plant.constant_values.items()})
        return StopEvent(name=self.label, expression=expr)

    def to_dict(self) -> dict[str, Any]:
        return {"label": self.label, **self.fields, "stops_when": self.describe()}

    def describe(self) -> str:
        """When the run stops, in words."""
        if self.kind == "below":
            return f"{self.fields['state']} <= {self.fields['below']:g}"
        if self.kind == "above":
            return f"{self.fields['state']} >= {self.fields['above']:g}"
        return f"{self.expression} crosses zero"


def _parse_one(f: Fields, plant: Plant | None) -> StopSpec | None:
    f.allow(("label", "state", "below", "above", "expression"))
    n0 = len(f.problems)
    label = f.string("label", required=True)
    if isinstance(label, str) and not label.strip():
        f.fail("must not be empty", key="label")
    state = f.string("state")
    expression = f.string("expression")
    bounds = {k: f.number(k) for k in ("below", "above") if k in f.data}
    spec: StopSpec | None = None
    if expression is not MISSING and (state is not MISSING or bounds):
        f.fail("give either expression, or state with below or above; not both", key=None)
    elif expression is not MISSING:
        if isinstance(expression, str):
            spec = StopSpec(
                label=str(label),
                expression=expression,
                kind="expression",
                fields={"expression": expression},
            )
    elif state is not MISSING:
        states = [str(s) for s in plant.states] if plant is not None else []
        if plant is not None and state not in states:
            f.fail(
                f"unknown state {state!r}; the plant's states are {', '.join(states)}",
                key="state",
            )
        elif len(bounds) != 1:
            f.fail("a state bound needs exactly one of below or above", key="state")
        else:
            ((kind, value),) = bounds.items()
            if isinstance(value, float):
                text = f"{state} - ({value!r})" if kind == "below" else f"({value!r}) - {state}"
                spec = StopSpec(
                    label=str(label),
                    expression=text,
                    kind=kind,
                    fields={"state": state, kind: value},
                )
    else:
        f.fail("give expression, or state with below or above", key=None)
    if spec is None or len(f.problems) > n0 or not isinstance(label, str):
        return None
    if plant is not None:
        try:
            spec.event(plant)
        except ValueError as exc:
            f.problems.append(f"{f.where('expression')}: {exc}")
            return None
    return spec


def parse_stops(tables: list[Fields], plant: Plant | None) -> tuple[StopSpec, ...]:
    """The ``[[stop]]`` tables, each checked (labels unique); problems go to the tables'
    shared list."""
    specs = [_parse_one(f, plant) for f in tables]
    labels = [s.label for s in specs if s is not None]
    for dup in sorted({x for x in labels if labels.count(x) > 1}):
        tables[0].problems.append(f"stop: label {dup!r} is used more than once")
    return tuple(s for s in specs if s is not None)
