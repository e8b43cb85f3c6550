"""Interconnected-system files: TOML in, :class:`InterconnectedSystem` out, nothing executed.

The format is documented in ``docs/decentralized.md``. Each ``[[subsystem]]`` block is either
inline (``states``, ``inputs``, ``dynamics``, ``outputs``) or a reference to a plant file
(``plant = "name or path"``, read by :func:`adaptrack.model.load_model`, with its parameters at
their true values and an optional ``prefix`` for its names). Interconnections (``coupling``)
are expressions in any subsystem's states or outputs and ``t``. Every expression goes through
:func:`adaptrack.model._expr.parse_expression` (an AST whitelist, never ``eval``/``sympify``).
Every problem is collected and reported in one :class:`~adaptrack.ModelFileError`.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import sympy as sp

from .._errors import ExpressionError, ModelError, ModelFileError
from .._sources import read_toml_source
from ..model import load_model
from ..model._expr import RESERVED, parse_expression
from ._system import InterconnectedSystem, Subsystem

__all__ = ["bundled_systems", "load_system", "parse_system"]

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_TOP_KEYS = {"name", "title", "description", "source", "time", "constants", "subsystem", "bounds"}
_INLINE_KEYS = {"name", "states", "inputs", "dynamics", "outputs", "coupling", "description"}
_PLANT_KEYS = {"name", "plant", "prefix", "coupling", "description"}
_BOUND_KEYS = {"xi", "region"}


def bundled_systems() -> list[str]:
    """Names of the interconnected systems shipped with adaptrack (see :func:`load_system`)."""
    root = resources.files(__package__).joinpath("systems")
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def load_system(source: str | Path) -> InterconnectedSystem:
    """Load an interconnected system from a TOML file path or a bundled name.

    Parameters
    ----------
    source
        A path to a ``.toml`` file, or a bundled name (see :func:`bundled_systems`).

    Raises
    ------
    ModelFileError
        If the file is missing, unreadable, not TOML, or describes an invalid system; the
        message names the file and each offending field.

    Examples
    --------
    >>> system = load_system("pair_sine")
    >>> [s.name for s in system.subsystems]
    ['S1', 'S2']
    """
    text, filename, path = read_toml_source(
        source,
        kind="interconnected-system file or bundled system",
        bundled=bundled_systems(),
        bundled_text=lambda name: (
            resources.files(__package__)
            .joinpath("systems", f"{name}.toml")
            .read_text(encoding="utf-8")
        ),
        error=ModelFileError,
    )
    return parse_system(text, filename=filename, base=path.parent if path else None)


def parse_system(
    text: str, *, filename: str = "<string>", base: Path | None = None
) -> InterconnectedSystem:
    """Build an :class:`InterconnectedSystem` from the text of a TOML file.

    Parameters
    ----------
    text
        The TOML text.
    filename
        Name used in error messages.
    base
        Folder against which relative ``plant`` paths are resolved (default: the current one).

    Raises
    ------
    ModelFileError
        With one line per problem, each prefixed by ``filename``.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"not valid TOML: {exc}", model=filename) from None
    problems: list[str] = []
    try:
        system = _build(data, problems, base)
    except ModelError as exc:
        problems.extend(exc.problems)
        system = None
    if problems or system is None:
        raise ModelFileError(problems or ["invalid system"], model=filename)
    return system


def _unknown(table: Mapping[str, Any], allowed: set[str], where: str, problems: list[str]) -> None:
    for key in table:
        if key not in allowed:
            problems.append(f"{where}unknown key '{key}' (allowed: {', '.join(sorted(allowed))})")


def _build(
    data: Mapping[str, Any], problems: list[str], base: Path | None
) -> InterconnectedSystem | None:
    _unknown(data, _TOP_KEYS, "", problems)
    name = data.get("name")
    if not isinstance(name, str) or not _IDENT.match(name):
        problems.append(f"name: must be an identifier; got {name!r}")
        name = "system"
    time_name = data.get("time", "t")
    if not isinstance(time_name, str) or not _IDENT.match(time_name) or time_name in RESERVED:
        problems.append(f"time: must be an identifier; got {time_name!r}")
        time_name = "t"
    time = sp.Symbol(time_name, real=True)
    constants: dict[str, sp.Expr] = {}
    table = data.get("constants", {})
    if not isinstance(table, dict):
        problems.append("constants: must be a table of name = number")
        table = {}
    for k, v in table.items():
        if not _IDENT.match(k) or k in RESERVED or k == time_name:
            problems.append(f"constants.{k}: not a usable name")
        elif isinstance(v, bool) or not isinstance(v, int | float) or v != v or abs(v) == 1e999:
            problems.append(f"constants.{k}: must be a finite number; got {v!r}")
        else:
            constants[k] = sp.nsimplify(v, rational=True) if isinstance(v, float) else sp.S(v)
    blocks = data.get("subsystem")
    if not isinstance(blocks, list) or not blocks or not all(isinstance(b, dict) for b in blocks):
        problems.append("subsystem: one or more [[subsystem]] blocks are required")
        return None
    parts = [_block(b, k, constants, time, problems, base) for k, b in enumerate(blocks)]
    if problems:
        return None
    # every subsystem's states and outputs are known now: the interconnections can be parsed
    names: dict[str, sp.Expr] = {time_name: time, **constants}
    for _, states, _, _, _, outs, _ in parts:
        names |= {str(x): x for x in states} | {y: sp.Symbol(y, real=True) for y in outs}
    subsystems = []
    for sname, states, inputs, dyn, outputs, outs, coupling in parts:
        where = f"subsystem.{sname}.coupling"
        if not isinstance(coupling, dict):
            problems.append(f"{where}: must be a table of state = expression")
            continue
        order = [str(x) for x in states]
        for key in coupling:
            if key not in order:
                problems.append(f"{where}.{key}: not a state of {sname} (states: {order})")
        exprs = [
            _parse(coupling[x], names, f"{where}.{x}", problems) if x in coupling else sp.S(0)
            for x in order
        ]
        if None in exprs:
            continue
        subsystems.append(
            Subsystem(
                name=sname,
                states=states,
                inputs=inputs,
                dynamics=dyn,
                outputs=outputs,
                output_names=outs,
                coupling=tuple(exprs),
            )
        )
    bounds = data.get("bounds", {})
    if not isinstance(bounds, dict):
        problems.append("bounds: must be a table")
        bounds = {}
    _unknown(bounds, _BOUND_KEYS, "bounds: ", problems)
    if problems:
        return None
    return InterconnectedSystem(
        name=name,
        subsystems=tuple(subsystems),
        time=time,
        xi=bounds.get("xi"),
        region=bounds.get("region", 1.0),
        title=str(data.get("title", "")),
        description=str(data.get("description", "")),
    )


def _block(
    block: Mapping[str, Any],
    k: int,
    constants: Mapping[str, sp.Expr],
    time: sp.Symbol,
    problems: list[str],
    base: Path | None,
):
    """``(name, states, inputs, dynamics, outputs, output names, coupling table)`` of a block."""
    sname = block.get("name")
    if not isinstance(sname, str) or not _IDENT.match(sname):
        problems.append(f"subsystem[{k}].name: must be an identifier; got {sname!r}")
        sname = f"S{k + 1}"
    where = f"subsystem.{sname}"
    coupling = block.get("coupling", {})
    if "plant" in block:
        _unknown(block, _PLANT_KEYS, f"{where}: ", problems)
        return (sname, *_from_plant(block, where, problems, base), coupling)
    _unknown(block, _INLINE_KEYS, f"{where}: ", problems)
    states = _names(block, "states", where, problems)
    inputs = _names(block, "inputs", where, problems)
    declared: dict[str, sp.Expr] = {str(time): time, **constants}
    for n in (*states, *inputs):
        if n in declared or n in RESERVED:
            problems.append(f"{where}: name '{n}' is reserved or declared twice")
        declared[n] = sp.Symbol(n, real=True)
    dyn_table = block.get("dynamics")
    out_table = block.get("outputs")
    if not isinstance(dyn_table, dict) or not isinstance(out_table, dict) or not out_table:
        problems.append(f"{where}: 'dynamics' (state = expression) and 'outputs' tables needed")
        return sname, (), (), (), (), (), coupling
    for key in dyn_table:
        if key not in states:
            problems.append(f"{where}.dynamics.{key}: not a declared state (states: {states})")
    dyn = []
    for x in states:
        if x not in dyn_table:
            problems.append(f"{where}.dynamics: missing equation for state '{x}'")
        else:
            dyn.append(_parse(dyn_table[x], declared, f"{where}.dynamics.{x}", problems))
    outs = [_parse(e, declared, f"{where}.outputs.{y}", problems) for y, e in out_table.items()]
    for y in out_table:
        if not _IDENT.match(y) or y in declared:
            problems.append(f"{where}.outputs.{y}: not a new identifier")
    return (
        sname,
        tuple(declared[x] for x in states),
        tuple(declared[u] for u in inputs),
        tuple(dyn),
        tuple(outs),
        tuple(out_table),
        coupling,
    )


def _from_plant(block: Mapping[str, Any], where: str, problems: list[str], base: Path | None):
    ref, prefix = block.get("plant"), block.get("prefix", "")
    if not isinstance(ref, str) or not isinstance(prefix, str):
        problems.append(f"{where}: 'plant' and 'prefix' must be strings")
        return (), (), (), (), ()
    path = Path(ref)
    if path.suffix == ".toml" and not path.is_absolute() and base is not None:
        ref = str(base / path)
    try:
        plant = load_model(ref)
    except ModelError as exc:
        problems.append(f"{where}.plant: {exc}")
        return (), (), (), (), ()
    if plant.fast is not None:
        problems.append(f"{where}.plant: {plant.name} has a fast subsystem; use its reduced model")
    numbers = {s: sp.nsimplify(v, rational=True) for s, v in (*plant.parameters, *plant.constants)}
    rename = {x: sp.Symbol(prefix + str(x), real=True) for x in (*plant.states, *plant.inputs)}
    bad = [str(v) for v in rename.values() if not _IDENT.match(str(v)) or str(v) in RESERVED]
    if bad:
        problems.append(f"{where}.prefix: makes names that are not usable: {bad}")
    sub = {**numbers, **rename}
    return (
        tuple(rename[x] for x in plant.states),
        tuple(rename[u] for u in plant.inputs),
        tuple(e.xreplace(sub) for e in plant.rhs),
        tuple(e.xreplace(sub) for e in plant.outputs),
        tuple(prefix + y for y in plant.output_names),
    )


def _names(block: Mapping[str, Any], key: str, where: str, problems: list[str]) -> list[str]:
    value = block.get(key)
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        problems.append(f"{where}.{key}: a non-empty list of names is required")
        return []
    bad = [v for v in value if not _IDENT.match(v)]
    if bad:
        problems.append(f"{where}.{key}: {bad} are not identifiers")
    return [v for v in value if _IDENT.match(v)]


def _parse(
    text: Any, declared: Mapping[str, sp.Expr], where: str, problems: list[str]
) -> sp.Expr | None:
    if isinstance(text, int | float) and not isinstance(text, bool):
        text = repr(text)
    try:
        return parse_expression(text, declared, field=where)  # type: ignore[arg-type]
    except ExpressionError as exc:
        problems.append(str(exc))
        return None
