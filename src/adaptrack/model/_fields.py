"""Coercion of a Plant's fields: symbols, values, expressions and the domain.

Each function appends every problem it finds to ``problems`` (the caller raises
them together as one :class:`~adaptrack.ModelError`) and returns the field in
its canonical immutable form.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import sympy as sp

__all__: list[str] = []


def _symbols(value: Iterable[Any], what: str, problems: list[str]) -> tuple[sp.Symbol, ...]:
    out = []
    for s in value:
        if isinstance(s, str):
            s = sp.Symbol(s, real=True)
        if not isinstance(s, sp.Symbol):
            problems.append(f"{what} must be SymPy symbols or names; got {s!r}")
            continue
        out.append(s)
    return tuple(out)


def _values(
    value: Mapping[Any, Any] | Sequence[tuple[Any, Any]] | None, what: str, problems: list[str]
) -> tuple[tuple[sp.Symbol, float], ...]:
    if value is None:
        return ()
    items = value.items() if isinstance(value, Mapping) else value
    out = []
    for key, v in items:
        if isinstance(key, str):
            key = sp.Symbol(key, real=True)
        try:
            num = float(v)
        except (TypeError, ValueError):
            problems.append(f"{what} {key} must have a numeric value; got {v!r}")
            continue
        if num != num or num in (float("inf"), float("-inf")):
            problems.append(f"{what} {key} must be finite; got {num}")
            continue
        out.append((key, num))
    return tuple(out)


def _domain(value: Any, problems: list[str]) -> tuple[tuple[str, sp.Expr], ...]:
    """The domain as ``((label, g), ...)``; a mapping ``{label: g}`` is accepted too."""
    items = value.items() if isinstance(value, Mapping) else value
    out = []
    try:
        pairs = [tuple(item) for item in items]
    except TypeError:
        problems.append(f"domain must be (label, expression) pairs; got {value!r}")
        return ()
    for pair in pairs:
        if len(pair) != 2 or not isinstance(pair[0], str) or not pair[0]:
            problems.append(f"domain entries must be (label, expression) pairs; got {pair!r}")
            continue
        (g,) = _exprs([pair[1]], f"domain {pair[0]!r}", problems) or (None,)
        if g is not None:
            out.append((pair[0], g))
    return tuple(out)


def _exprs(value: Any, what: str, problems: list[str]) -> tuple[sp.Expr, ...]:
    if isinstance(value, sp.MatrixBase):
        value = list(value)
    if isinstance(value, (sp.Expr, int, float)):
        value = [value]
    out = []
    for i, e in enumerate(value):
        try:
            out.append(sp.sympify(e, strict=True))  # programmatic values only, never file text
        except (sp.SympifyError, TypeError):
            problems.append(f"{what}[{i}] is not a SymPy expression: {e!r}")
    return tuple(out)
