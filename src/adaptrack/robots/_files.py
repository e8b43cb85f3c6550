"""Robot files: TOML in, :class:`Manipulator` out, nothing executed.

The format is documented in ``docs/robots.md``. Numbers may be written as
expressions over the file's ``[constants]`` (and ``pi``); they are parsed by the
same AST whitelist as plant files (:func:`adaptrack.model._expr.parse_expression`,
never ``eval``/``sympify``) and kept exact (``0.25`` is 1/4). Every problem in
a file is collected and reported in one :class:`~adaptrack.ModelFileError`.

Two ways to place the joints:

* ``convention = "origin"`` (default, as in URDF): each joint has ``xyz``,
  ``rpy`` (its frame in the previous link's frame at q = 0) and ``axis``; a
  planar arm is ``xyz = [l_prev, 0, 0]``, ``axis = [0, 0, 1]``.
* ``convention = "dh"``: each joint has ``dh = {a, alpha, d, theta}``, the
  standard Denavit-Hartenberg row ``T = Rz(theta + q) Tz(d) Tx(a) Rx(alpha)``
  (revolute) or ``Rz(theta) Tz(d + q) Tx(a) Rx(alpha)`` (prismatic), and its
  link's centre of mass and inertia are given in DH frame i (the frame after
  the row). Internally joint i rotates about z of frame i-1 and the fixed part
  of row i becomes the origin of joint i+1.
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
from ..model._expr import RESERVED, parse_expression
from ._chain import Joint, Link, rotation_rpy, snap
from ._manipulator import DEFAULT_GRAVITY, Manipulator

__all__ = ["bundled_robots", "load_robot", "parse_robot"]

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_TOP = {"name", "title", "description", "source", "gravity", "convention", "constants", "joints"}
_JOINT = {"name", "type", "xyz", "rpy", "axis", "dh", "link"}
_DH = {"a", "alpha", "d", "theta"}
_LINK = {"name", "mass", "com", "inertia"}
_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def bundled_robots() -> list[str]:
    """Names of the robots shipped with adaptrack (loadable by :func:`load_robot`)."""
    root = resources.files(__package__).joinpath("data")
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def load_robot(source: str | Path) -> Manipulator:
    """Load a manipulator from a TOML robot file or the name of a bundled robot.

    Parameters
    ----------
    source
        A path to a ``.toml`` robot file or a bundled name (see
        :func:`bundled_robots`), e.g. ``"arm2_ex6_4_1"``, the two-link arm of
        Example 6.4.1 ((6.4.46)-(6.4.52)).

    Raises
    ------
    ModelFileError
        If the file is missing or invalid; the message names the file and
        each offending field.

    Examples
    --------
    >>> robot = load_robot("arm2_ex6_4_1")
    >>> robot.mass_matrix()
    Matrix([
    [6*cos(q2) + 67/10, 3*cos(q2) + 17/5],
    [ 3*cos(q2) + 17/5,             17/5]])
    """
    text, filename, _ = read_toml_source(
        source,
        kind="robot file or bundled robot",
        bundled=bundled_robots(),
        bundled_text=lambda name: (
            resources.files(__package__).joinpath("data", f"{name}.toml").read_text("utf-8")
        ),
        error=ModelFileError,
    )
    return parse_robot(text, filename=filename)


def parse_robot(text: str, *, filename: str = "<string>") -> Manipulator:
    """Build a :class:`Manipulator` from the text of a TOML robot file.

    Parameters
    ----------
    text
        The file's text.
    filename
        Used as the prefix of error messages.

    Raises
    ------
    ModelFileError
        With one line per problem, prefixed by ``filename``.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"not valid TOML: {exc}", model=filename) from None
    problems: list[str] = []
    try:
        robot = _build(data, problems)
    except ModelError as exc:
        problems.extend(exc.problems)
        robot = None
    if problems or robot is None:
        raise ModelFileError(problems or ["invalid robot"], model=filename)
    return robot


class _Values:
    """Evaluates numbers and expressions over the file's constants, exactly."""

    def __init__(self, constants: Mapping[str, sp.Expr]) -> None:
        self.symbols = {k: sp.Symbol(k, real=True) for k in constants}
        self.values = {self.symbols[k]: v for k, v in constants.items()}

    def number(self, value: Any, where: str, problems: list[str]) -> sp.Expr:
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            problems.append(f"{where}: must be a number or an expression; got {value!r}")
            return sp.S.Zero
        text = value if isinstance(value, str) else repr(value)
        try:
            expr = parse_expression(text, self.symbols, field=where)
        except ExpressionError as exc:
            problems.append(str(exc))
            return sp.S.Zero
        num = expr.xreplace(self.values)
        if not (num.is_number and num.is_real):
            problems.append(f"{where}: must evaluate to a real number; got {num}")
            return sp.S.Zero
        return num

    def vector(self, value: Any, where: str, problems: list[str]) -> tuple[sp.Expr, ...]:
        if not isinstance(value, list) or len(value) != 3:
            problems.append(f"{where}: must be a list of 3 numbers; got {value!r}")
            return (sp.S.Zero,) * 3
        return tuple(self.number(v, f"{where}[{i}]", problems) for i, v in enumerate(value))


def _unknown(table: Mapping[str, Any], allowed: set[str], where: str, problems: list[str]) -> None:
    for key in table:
        if key not in allowed:
            problems.append(f"{where}unknown key '{key}' (allowed: {', '.join(sorted(allowed))})")


def _constants(data: Mapping[str, Any], problems: list[str]) -> dict[str, sp.Expr]:
    table = data.get("constants", {})
    if not isinstance(table, dict):
        problems.append("constants: must be a table of name = value")
        return {}
    out: dict[str, sp.Expr] = {}
    for name, v in table.items():
        where = f"constants.{name}"
        if not _IDENT.match(name) or name in RESERVED:
            problems.append(f"{where}: not a usable name (an identifier, not a function or pi)")
            continue
        if isinstance(v, dict):
            _unknown(v, {"value", "description"}, f"{where}: ", problems)
            v = v.get("value")
        # a constant may use the constants declared before it
        out[name] = _Values(out).number(v, where, problems)
    return out


def _link(table: Any, where: str, values: _Values, problems: list[str]) -> dict[str, Any]:
    if not isinstance(table, dict):
        problems.append(f"{where}: a [joints.link] table is required")
        return {"name": "link", "mass": 0, "com": (0, 0, 0), "inertia": (0,) * 6}
    _unknown(table, _LINK, f"{where}: ", problems)
    name = table.get("name", where)
    inertia_table = table.get("inertia", {})
    if not isinstance(inertia_table, dict):
        problems.append(f"{where}.inertia: must be a table with keys {', '.join(_INERTIA)}")
        inertia_table = {}
    _unknown(inertia_table, set(_INERTIA), f"{where}.inertia: ", problems)
    return {
        "name": str(name),
        "mass": values.number(table.get("mass", 0), f"{where}.mass", problems),
        "com": values.vector(table.get("com", [0, 0, 0]), f"{where}.com", problems),
        "inertia": tuple(
            values.number(inertia_table.get(k, 0), f"{where}.inertia.{k}", problems)
            for k in _INERTIA
        ),
    }


def _dh_tail(row: Mapping[str, sp.Expr]) -> tuple[sp.Matrix, sp.Matrix]:
    """Rotation and offset of ``Rz(theta) Tz(d) Tx(a) Rx(alpha)``."""
    th, d, a, al = row["theta"], row["d"], row["a"], row["alpha"]
    rz = sp.Matrix([[sp.cos(th), -sp.sin(th), 0], [sp.sin(th), sp.cos(th), 0], [0, 0, 1]])
    rx = sp.Matrix([[1, 0, 0], [0, sp.cos(al), -sp.sin(al)], [0, sp.sin(al), sp.cos(al)]])
    return (rz * rx).applyfunc(snap), sp.Matrix([a * sp.cos(th), a * sp.sin(th), d])


def _build(data: Mapping[str, Any], problems: list[str]) -> Manipulator | None:
    _unknown(data, _TOP, "", problems)
    name = data.get("name")
    if not isinstance(name, str) or not _IDENT.match(name):
        problems.append(f"name: must be an identifier; got {name!r}")
        name = "robot"
    for key in ("title", "description", "source"):
        if key in data and not isinstance(data[key], str):
            problems.append(f"{key}: must be a string")
    convention = data.get("convention", "origin")
    if convention not in ("origin", "dh"):
        problems.append(f"convention: must be 'origin' or 'dh'; got {convention!r}")
    values = _Values(_constants(data, problems))
    gravity = (
        values.vector(data["gravity"], "gravity", problems)
        if "gravity" in data
        else DEFAULT_GRAVITY
    )
    rows = data.get("joints")
    if not isinstance(rows, list) or not rows or not all(isinstance(r, dict) for r in rows):
        problems.append("joints: at least one [[joints]] table is required")
        return None
    joints, links = [], []
    tail_rot, tail_off = sp.eye(3), sp.zeros(3, 1)
    for i, row in enumerate(rows):
        where = f"joints[{i}]"
        _unknown(row, _JOINT, f"{where}: ", problems)
        jname = row.get("name", f"joint{i + 1}")
        kind = row.get("type", "revolute")
        if kind not in ("revolute", "prismatic", "continuous"):
            problems.append(f"{where}.type: must be revolute or prismatic; got {kind!r}")
            kind = "revolute"
        kind = "revolute" if kind == "continuous" else kind
        link = _link(row.get("link"), f"{where}.link", values, problems)
        if convention == "dh":
            for key in ("xyz", "rpy", "axis"):
                if key in row:
                    problems.append(f"{where}.{key}: not used with convention = 'dh' (use dh)")
            dh = row.get("dh")
            if not isinstance(dh, dict):
                problems.append(f"{where}.dh: a table {{a, alpha, d, theta}} is required")
                dh = {}
            _unknown(dh, _DH, f"{where}.dh: ", problems)
            dh_row = {k: values.number(dh.get(k, 0), f"{where}.dh.{k}", problems) for k in _DH}
            joint = dict(origin_xyz=tuple(tail_off), origin_rotation=tail_rot, axis=(0, 0, 1))
            tail_rot, tail_off = _dh_tail(dh_row)
            # the link data are given in DH frame i; ours is that frame before the tail
            c = tail_off + tail_rot * sp.Matrix(link["com"])
            xx, xy, xz, yy, yz, zz = link["inertia"]
            inertia = tail_rot * sp.Matrix([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]) * tail_rot.T
            link["com"] = tuple(c)
            link["inertia"] = tuple(
                inertia[a, b] for a, b in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
            )
        else:
            if "dh" in row:
                problems.append(f"{where}.dh: needs convention = 'dh' at the top of the file")
            joint = dict(
                origin_xyz=values.vector(row.get("xyz", [0, 0, 0]), f"{where}.xyz", problems),
                origin_rotation=rotation_rpy(
                    values.vector(row.get("rpy", [0, 0, 0]), f"{where}.rpy", problems)
                ),
                axis=values.vector(row.get("axis", [0, 0, 1]), f"{where}.axis", problems),
            )
        if problems:
            continue
        try:
            joints.append(Joint(name=str(jname), kind=kind, **joint))
            links.append(Link(**link))
        except ModelError as exc:
            problems.extend(exc.problems)
    if problems:
        return None
    return Manipulator(
        name=name,
        joints=tuple(joints),
        links=tuple(links),
        gravity=gravity,
        title=data.get("title", ""),
        description=data.get("description", ""),
    )
