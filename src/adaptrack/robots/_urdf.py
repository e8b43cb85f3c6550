"""URDF files in, :class:`Manipulator` out.

Parsing is done by ``urdf_parser_py`` (the ROS reference parser, pure Python on
lxml): it reads only the XML, so meshes, visual and collision elements are
never loaded and missing mesh files are harmless; it is small (lxml and PyYAML)
where the alternatives pull in a mesh library. What is used from the file:
joint types, parents and children, ``<origin xyz rpy>``, ``<axis>`` (default
``1 0 0`` as the URDF specification says) and each link's ``<inertial>``
(mass, origin, the full inertia tensor with its off-diagonal entries).

The chain: the root link is the fixed base (its own inertia never moves).
Revolute, continuous and prismatic joints are the joints of the model; fixed
joints weld their child to the parent body (masses, centres of mass and
inertias combined exactly, as Pinocchio does). A tree with several branches
that hold movable joints needs ``tip``: the joints on the way from the root to
that link are the model's joints, every other movable joint is locked at
q = 0 and its links welded on. Floating and planar joints, mimic joints and
links with two parents (closed chains) are refused.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import sympy as sp

from .._errors import ModelFileError
from .._sources import MAX_FILE_BYTES
from ._chain import Joint, Link, merge, rotation_rpy, snap
from ._manipulator import DEFAULT_GRAVITY, Manipulator

__all__ = ["from_urdf"]

_MOVABLE = {"revolute": "revolute", "continuous": "revolute", "prismatic": "prismatic"}


def _parse(text: str, where: str) -> Any:
    from urdf_parser_py import urdf as urdf_mod
    from urdf_parser_py.xml_reflection import core

    quiet: Callable[[str], None] = lambda message: None  # noqa: E731 - unknown tags are expected
    previous = core.on_error
    core.on_error = quiet  # gazebo, transmission, ... tags are not errors for us
    try:
        return urdf_mod.URDF.from_xml_string(text.encode("utf-8"))
    except Exception as exc:  # lxml, assertion or value errors of the parser
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ModelFileError(f"not a valid URDF file: {msg}", model=where) from None
    finally:
        core.on_error = previous


def _pose(origin: Any) -> tuple[sp.Matrix, sp.Matrix]:
    if origin is None:
        return sp.eye(3), sp.zeros(3, 1)
    xyz = [sp.Float(v) for v in (origin.xyz or (0, 0, 0))]
    rpy = [sp.Float(v) for v in (origin.rpy or (0, 0, 0))]
    return sp.Matrix(rotation_rpy(rpy)), sp.Matrix([snap(v) for v in xyz])


def _inertial(link: Any) -> Link:
    """The link's inertial element as a :class:`Link` in the link frame."""
    inertial = link.inertial
    if inertial is None:
        return Link(name=link.name)
    rot, com = _pose(inertial.origin)
    i = inertial.inertia
    tensor = (
        sp.Matrix([[i.ixx, i.ixy, i.ixz], [i.ixy, i.iyy, i.iyz], [i.ixz, i.iyz, i.izz]]).applyfunc(
            sp.Float
        )
        if i is not None
        else sp.zeros(3, 3)
    )
    tensor = rot * tensor * rot.T
    return Link(
        name=link.name,
        mass=sp.Float(inertial.mass or 0.0),
        com=tuple(com),
        inertia=tuple(
            snap(tensor[a, b]) for a, b in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
        ),
    )


def from_urdf(
    path: str | Path,
    *,
    tip: str | None = None,
    gravity: tuple[float, float, float] = DEFAULT_GRAVITY,
    name: str | None = None,
) -> Manipulator:
    """Build a :class:`Manipulator` from a URDF file (fixed base, serial chain).

    Parameters
    ----------
    path
        The ``.urdf`` file.
    tip
        The last link of the chain to model, needed only when the tree has
        several branches with movable joints; the other movable joints are
        locked at q = 0.
    gravity
        Gravity vector in the base (root link) frame, default ``(0, 0, -9.81)``.
    name
        Name of the model (default: the robot's name in the file).

    Raises
    ------
    ModelFileError
        One line naming the file: unreadable or invalid XML, a floating or
        planar joint, a mimic joint, a closed chain, several branches without
        ``tip``, an unknown ``tip``, no movable joint.
    """
    where = str(path)
    p = Path(path)
    if not p.is_file():
        raise ModelFileError(f"{p}: no such file", model=None)
    if p.stat().st_size > 20 * MAX_FILE_BYTES:
        raise ModelFileError("file too large", model=where)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"cannot read: {exc}", model=where) from None
    robot = _parse(text, where)
    links = {link.name: link for link in robot.links}
    children: dict[str, list[Any]] = {}
    parent_of: dict[str, Any] = {}
    for j in robot.joints:
        if j.type in ("floating", "planar"):
            raise ModelFileError(
                f"joint '{j.name}' is {j.type}: floating bases are not supported "
                "(fix the base with a fixed joint to the world)",
                model=where,
            )
        if j.type not in _MOVABLE and j.type != "fixed":
            raise ModelFileError(f"joint '{j.name}' has unknown type {j.type!r}", model=where)
        if j.mimic is not None and j.type in _MOVABLE:
            raise ModelFileError(f"joint '{j.name}' is a mimic joint (not supported)", model=where)
        if j.child in parent_of:
            raise ModelFileError(
                f"link '{j.child}' has two parent joints ('{parent_of[j.child].name}', "
                f"'{j.name}'): closed chains are not supported",
                model=where,
            )
        if j.parent not in links or j.child not in links:
            raise ModelFileError(f"joint '{j.name}' names an undefined link", model=where)
        parent_of[j.child] = j
        children.setdefault(j.parent, []).append(j)
    roots = [n for n in links if n not in parent_of]
    if len(roots) != 1:
        raise ModelFileError(
            f"expected one root link, found {len(roots)} ({', '.join(roots) or 'a cycle'})",
            model=where,
        )
    path_joints = _chain(roots[0], parent_of, links, tip, where)
    on_path = {j.name for j in path_joints}

    joints: list[Joint] = []
    bodies: list[Link] = []
    # depth-first: (URDF link, owner body index or -1 for the base, its pose in the owner)
    stack: list[tuple[str, int, sp.Matrix, sp.Matrix]] = [(roots[0], -1, sp.eye(3), sp.zeros(3, 1))]
    order: list[tuple[str, int, sp.Matrix, sp.Matrix]] = []
    while stack:
        lname, owner, rot, off = stack.pop()
        order.append((lname, owner, rot, off))
        for j in children.get(lname, []):
            jr, jo = _pose(j.origin)
            r_new, o_new = rot * jr, off + rot * jo
            if j.name in on_path:
                axis = tuple(sp.Float(v) for v in (j.axis if j.axis is not None else (1, 0, 0)))
                joints.append(
                    Joint(
                        name=j.name,
                        kind=_MOVABLE[j.type],
                        origin_xyz=tuple(snap(v) for v in o_new),
                        origin_rotation=sp.ImmutableMatrix(r_new.applyfunc(snap)),
                        axis=tuple(snap(v) for v in axis),
                    )
                )
                bodies.append(Link(name=j.child))
                stack.append((j.child, len(joints) - 1, sp.eye(3), sp.zeros(3, 1)))
            else:
                stack.append((j.child, owner, r_new, o_new))
    for lname, owner, rot, off in order:
        if owner >= 0:
            bodies[owner] = merge(bodies[owner], _inertial(links[lname]), rot, off)
    # each joint of the path is reached only below the one before it, so the
    # depth-first walk found them in chain order
    return Manipulator(
        name=name or robot.name or p.stem,
        joints=tuple(joints),
        links=tuple(bodies),
        gravity=gravity,
        title=f"{robot.name} (from {p.name})",
    )


def _chain(
    root: str,
    parent_of: dict[str, Any],
    links: dict[str, Any],
    tip: str | None,
    where: str,
) -> list[Any]:
    """The movable joints from the root to ``tip`` (or to the only branch that has any)."""
    if tip is not None:
        if tip not in links:
            raise ModelFileError(f"tip link '{tip}' is not in the file", model=where)
        if tip == root:
            return []
        path = _path_from_root(parent_of[tip], parent_of)
    else:
        movable = [j for j in parent_of.values() if j.type in _MOVABLE]
        # the ends of the chains: movable joints with no movable joint below them
        leaves = [
            j for j in movable if not any(j.name in _ancestors(k, parent_of) for k in movable)
        ]
        if len(leaves) > 1:
            tips = ", ".join(sorted(j.child for j in leaves))
            raise ModelFileError(
                f"the URDF tree has {len(leaves)} branches with movable joints (ending at {tips}); "
                "choose one chain with tip=LINK",
                model=where,
            )
        path = _path_from_root(leaves[0], parent_of) if leaves else []
    movable = [j for j in path if j.type in _MOVABLE]
    if not movable:
        raise ModelFileError("no revolute, continuous or prismatic joint to model", model=where)
    return movable


def _ancestors(joint: Any, parent_of: dict[str, Any]) -> set[str]:
    names = set()
    link = joint.parent
    while link in parent_of:
        names.add(parent_of[link].name)
        link = parent_of[link].parent
    return names


def _path_from_root(joint: Any, parent_of: dict[str, Any]) -> list[Any]:
    path = [joint]
    link = joint.parent
    while link in parent_of:
        path.append(parent_of[link])
        link = parent_of[link].parent
    return list(reversed(path))
