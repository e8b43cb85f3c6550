"""Model files: TOML in, :class:`Plant` out, nothing executed.

The format is documented in ``docs/model-files.md``. Expressions are parsed by
:func:`~adaptrack.model._expr.parse_expression` (an AST whitelist, never
``eval``/``sympify``). Every problem in a file is collected and reported in one
:class:`~adaptrack.ModelFileError` whose lines name the file and the field.
"""

from __future__ import annotations

import keyword
import math
import re
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import sympy as sp

from .._errors import ExpressionError, ModelError, ModelFileError
from .._sources import loads_toml, read_toml_source
from ._expr import RESERVED, parse_expression
from ._plant import FastSubsystem, Plant

__all__ = ["bundled_names", "load_model", "parse_model"]

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_TOP_KEYS = {
    "name",
    "title",
    "description",
    "source",
    "states",
    "inputs",
    "parameters",
    "constants",
    "dynamics",
    "outputs",
    "operating_point",
    "normal_form",
    "fast",
    "domain",
}
_FAST_KEYS = {"states", "mu", "dynamics"}
_VALUE_KEYS = {"value", "description"}


def bundled_names() -> list[str]:
    """Names of the plants shipped with adaptrack (loadable by :func:`load_model`).

    Returns
    -------
    list of str
        The names, sorted.

    Examples
    --------
    >>> bundled_names()[:3]
    ['ex3_2_1', 'ex3_8_1', 'ex4_3_1']
    """
    root = resources.files(__package__).joinpath("plants")
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def load_model(source: str | Path) -> Plant:
    """Load a plant from a TOML file path or the name of a bundled plant.

    Parameters
    ----------
    source : str or Path
        A path to a ``.toml`` model file, or a bundled name such as ``"ex3_8_1"``
        (see :func:`bundled_names`). A bare bundled name means the bundled plant
        even when a local file of that name exists (a warning says so); write a
        path such as ``./ex3_8_1`` for the local one.

    Returns
    -------
    Plant
        The validated plant.

    Raises
    ------
    ModelFileError
        If the file is missing, unreadable, not TOML, or describes an invalid
        model. The message names the file and each offending field.

    Examples
    --------
    >>> plant = load_model("ex3_8_1")
    >>> plant.states
    (x1, x2)
    """
    text, filename, _ = read_toml_source(
        source,
        kind="model file or bundled plant",
        bundled=bundled_names(),
        bundled_text=lambda name: (
            resources.files(__package__)
            .joinpath("plants", f"{name}.toml")
            .read_text(encoding="utf-8")
        ),
        error=ModelFileError,
    )
    return parse_model(text, filename=filename)


def parse_model(text: str, *, filename: str = "<string>") -> Plant:
    """Build a :class:`Plant` from the text of a TOML model file.

    Parameters
    ----------
    text : str
        The TOML text (format: ``docs/model-files.md``; a leading UTF-8 byte-order
        mark is accepted).
    filename : str
        Name of the file in error messages.

    Returns
    -------
    Plant
        The validated plant.

    Raises
    ------
    ModelFileError
        With one line per problem, each prefixed by ``filename``.

    Examples
    --------
    >>> text = '''
    ... name = "ball"
    ... states = ["x1", "x2"]
    ... inputs = ["u"]
    ... [dynamics]
    ... x1 = "x2"
    ... x2 = "1 - u/x1**2"
    ... [outputs]
    ... y = "x1"
    ... [operating_point]
    ... x1 = 1.0
    ... [domain]
    ... x1 = "> 0"
    ... '''
    >>> parse_model(text).domain
    (('x1 > 0', x1),)
    >>> parse_model(text.replace('"> 0"', '"> 2"'), filename="ball.toml")
    Traceback (most recent call last):
    ...
    adaptrack._errors.ModelFileError: ball.toml: operating point (x1 = 1, x2 = 0) is outside ...
    """
    data = loads_toml(text, error=lambda problems: ModelFileError(problems, model=filename))
    problems: list[str] = []
    try:
        plant = _build(data, problems)
    except ModelError as exc:
        problems.extend(exc.problems)
        plant = None
    if problems or plant is None:
        raise ModelFileError(problems or ["invalid model"], model=filename)
    return plant


# ---------------------------------------------------------------------- helpers
def _build(data: Mapping[str, Any], problems: list[str]) -> Plant | None:
    for key in data:
        if key not in _TOP_KEYS:
            problems.append(f"unknown key '{key}' (allowed: {', '.join(sorted(_TOP_KEYS))})")
    name = data.get("name")
    if not isinstance(name, str) or not _IDENT.match(name):
        problems.append(f"name: must be an identifier; got {name!r}")
        name = "model"
    for key in ("title", "description", "source"):
        if key in data and not isinstance(data[key], str):
            problems.append(f"{key}: must be a string")

    states = _name_list(data, "states", problems, required=True)
    inputs = _name_list(data, "inputs", problems, required=True)
    params = _value_table(data, "parameters", problems)
    consts = _value_table(data, "constants", problems)
    fast_data = data.get("fast")
    fast_states: list[str] = []
    if fast_data is not None:
        if not isinstance(fast_data, dict):
            problems.append("fast: must be a table")
            fast_data = None
        else:
            for key in fast_data:
                if key not in _FAST_KEYS:
                    problems.append(f"fast: unknown key '{key}' (allowed: dynamics, mu, states)")
            fast_states = _name_list(fast_data, "states", problems, required=True, prefix="fast.")

    declared: dict[str, sp.Symbol] = {}
    for group in (states, inputs, list(params), list(consts), fast_states):
        for n in group:
            if n in declared:
                problems.append(f"name '{n}' is declared twice")
            elif n in RESERVED:
                what = (
                    "a Python keyword"
                    if keyword.iskeyword(n)
                    else "a function or constant of the expression language"
                )
                problems.append(f"name '{n}' is reserved ({what}); rename it")
            declared[n] = sp.Symbol(n, real=True)

    values = dict(consts)
    dynamics = _expr_table(data, "dynamics", states, declared, problems, values=values)
    out_table = data.get("outputs")
    outputs: list[sp.Expr] = []
    out_names: list[str] = []
    if not isinstance(out_table, dict) or not out_table:
        problems.append("outputs: a table with at least one output is required")
    else:
        for yname, text in out_table.items():
            if not _IDENT.match(yname):
                problems.append(f"outputs.{yname}: not an identifier")
            elif yname in declared:
                problems.append(f"outputs.{yname}: name already declared")
            e = _parse(text, declared, f"outputs.{yname}", problems, values=values)
            if e is not None:
                outputs.append(e)
                out_names.append(yname)

    op = _operating_point(data, states, problems)
    known = {k: v for k, v in declared.items() if k in states or k in consts}
    domain = _domain(data, states, known, values, problems)
    z2 = None
    nf = data.get("normal_form")
    if nf is not None:
        if not isinstance(nf, dict) or set(nf) - {"coordinates"}:
            problems.append("normal_form: must be a table with only the key 'coordinates'")
        else:
            coords = nf.get("coordinates", [])
            if not isinstance(coords, list):
                problems.append("normal_form.coordinates: must be a list of expressions")
            else:
                z2 = [
                    _parse(t, declared, f"normal_form.coordinates[{i}]", problems, values=values)
                    for i, t in enumerate(coords)
                ]

    fast = None
    if fast_data is not None:
        mu: Any = fast_data.get("mu")
        if (
            isinstance(mu, bool)
            or not isinstance(mu, (int, float))
            or not math.isfinite(mu)
            or not mu > 0
        ):
            problems.append(f"fast.mu: must be a positive finite number; got {mu!r}")
        fdyn = _expr_table(
            fast_data, "dynamics", fast_states, declared, problems, prefix="fast.", values=values
        )
        if not problems:
            fast = FastSubsystem(
                states=tuple(declared[z] for z in fast_states), rhs=tuple(fdyn), mu=float(mu)
            )
    if problems:
        return None
    return Plant(
        name=name,
        states=tuple(declared[s] for s in states),
        inputs=tuple(declared[s] for s in inputs),
        rhs=tuple(dynamics),
        outputs=tuple(outputs),
        output_names=tuple(out_names),
        parameters=tuple((declared[k], v) for k, v in params.items()),
        constants=tuple((declared[k], v) for k, v in consts.items()),
        fast=fast,
        operating_point=op,
        complementary_coordinates=tuple(z2) if z2 is not None else None,
        domain=domain,
        title=data.get("title", ""),
        description=data.get("description", ""),
    )


def _name_list(
    data: Mapping[str, Any], key: str, problems: list[str], *, required: bool, prefix: str = ""
) -> list[str]:
    value = data.get(key)
    if value is None:
        if required:
            problems.append(f"{prefix}{key}: required list of names is missing")
        return []
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        problems.append(f"{prefix}{key}: must be a list of names")
        return []
    good = []
    for v in value:
        if _IDENT.match(v):
            good.append(v)
        else:
            problems.append(f"{prefix}{key}: '{v}' is not an identifier")
    if required and not good:
        problems.append(f"{prefix}{key}: at least one name is required")
    return good


def _value_table(data: Mapping[str, Any], key: str, problems: list[str]) -> dict[str, float]:
    table = data.get(key, {})
    if not isinstance(table, dict):
        problems.append(f"{key}: must be a table of name = value")
        return {}
    out = {}
    for name, v in table.items():
        where = f"{key}.{name}"
        if not _IDENT.match(name):
            problems.append(f"{where}: not an identifier")
            continue
        if isinstance(v, dict):
            for k in v:
                if k not in _VALUE_KEYS:
                    problems.append(f"{where}: unknown key '{k}' (allowed: description, value)")
            v = v.get("value")
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            problems.append(f"{where}: value must be a number; got {v!r}")
            continue
        if v != v or v in (float("inf"), float("-inf")):
            problems.append(f"{where}: value must be finite; got {v!r}")
            continue
        out[name] = float(v)
    return out


def _expr_table(
    data: Mapping[str, Any],
    key: str,
    order: list[str],
    declared: Mapping[str, sp.Symbol],
    problems: list[str],
    *,
    prefix: str = "",
    values: Mapping[str, float],
) -> list[sp.Expr]:
    table = data.get(key)
    if not isinstance(table, dict):
        problems.append(f"{prefix}{key}: a table with one expression per state is required")
        return []
    for name in table:
        if name not in order:
            problems.append(
                f"{prefix}{key}.{name}: '{name}' is not a declared state "
                f"(states: {', '.join(order)})"
            )
    exprs = []
    for name in order:
        if name not in table:
            problems.append(f"{prefix}{key}: missing equation for state '{name}'")
            continue
        e = _parse(table[name], declared, f"{prefix}{key}.{name}", problems, values=values)
        if e is not None:
            exprs.append(e)
    return exprs


def _parse(
    text: Any,
    declared: Mapping[str, sp.Symbol],
    where: str,
    problems: list[str],
    *,
    values: Mapping[str, float],
) -> sp.Expr | None:
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        text = repr(text)
    try:
        return parse_expression(text, declared, field=where, values=values)
    except ExpressionError as exc:
        problems.append(str(exc))
        return None


def _operating_point(
    data: Mapping[str, Any], states: list[str], problems: list[str]
) -> tuple[float, ...]:
    table = data.get("operating_point")
    if table is None:
        return ()
    if not isinstance(table, dict):
        problems.append("operating_point: must be a table of state = value")
        return ()
    for k in table:
        if k not in states:
            problems.append(f"operating_point.{k}: not a state")
    point = []
    for s in states:
        v = table.get(s, 0.0)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            problems.append(f"operating_point.{s}: must be a finite number; got {v!r}")
            v = 0.0
        point.append(float(v))
    return tuple(point)


_DOMAIN_OPS = (">", "<")


def _domain(
    data: Mapping[str, Any],
    states: list[str],
    names: Mapping[str, sp.Symbol],
    values: Mapping[str, float],
    problems: list[str],
) -> tuple[tuple[str, sp.Expr], ...]:
    """``[domain]``: per state, one inequality or a list, each ``"> a"``, ``"< b"`` or a full
    ``"lhs > rhs"`` in states and constants; each becomes ``(label, g)`` with ``g > 0``."""
    table = data.get("domain")
    if table is None:
        return ()
    if not isinstance(table, dict):
        problems.append("domain: must be a table of state = inequality (or list of them)")
        return ()
    out = []
    for state, entries in table.items():
        where = f"domain.{state}"
        if state not in states:
            problems.append(f"{where}: not a state (states: {', '.join(states)})")
            continue
        items = entries if isinstance(entries, list) else [entries]
        for i, text in enumerate(items):
            field = where if len(items) == 1 else f"{where}[{i}]"
            if not isinstance(text, str):
                problems.append(f'{field}: must be a string such as "> 0"; got {text!r}')
                continue
            entry = _inequality(text, state, names, values, field, problems)
            if entry is not None:
                out.append(entry)
    return tuple(out)


def _inequality(
    text: str,
    state: str,
    names: Mapping[str, sp.Symbol],
    values: Mapping[str, float],
    field: str,
    problems: list[str],
) -> tuple[str, sp.Expr] | None:
    ops = [i for i, ch in enumerate(text) if ch in "<>"]
    if len(ops) != 1 or text[ops[0] + 1 : ops[0] + 2] == "=":
        problems.append(
            f"{field}: expected one strict inequality with > or < (the domain is open), "
            f'such as "> 0" or "{state} < 2"; got {text!r}'
        )
        return None
    op = text[ops[0]]
    left, right = text[: ops[0]].strip(), text[ops[0] + 1 :].strip()
    left = left or state
    try:
        lhs = parse_expression(left, names, field=field, values=values)
        rhs = parse_expression(right, names, field=field, values=values)
    except ExpressionError as exc:
        problems.append(str(exc))
        return None
    return f"{left} {op} {right}", (lhs - rhs if op == ">" else rhs - lhs)
