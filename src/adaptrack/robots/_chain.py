"""Kinematic chain data: joints, links and their standard inertial parameters.

Conventions (the same as URDF and Pinocchio):

* Joint i connects the frame of link i-1 (the base for i = 1) to the frame of
  link i. At q_i = 0 the child frame sits at ``origin_xyz`` in the parent frame,
  rotated by ``origin_rotation`` (from URDF's roll about x, then pitch about y,
  then yaw about z, all about the fixed parent axes:
  ``R = Rz(yaw) Ry(pitch) Rx(roll)``). A
  revolute joint then rotates the child frame by q_i about ``axis`` (a unit
  vector in the child frame); a prismatic joint translates it by q_i along
  ``axis``.
* Link i has a mass m, a centre of mass c (in the link frame) and an inertia
  tensor I_c about c (axes of the link frame).
* The 10 standard inertial parameters of link i, in this order, are
  ``(m, mx, my, mz, ixx, ixy, ixz, iyy, iyz, izz)`` with ``(mx, my, mz) = m c``
  the first moments and ``ixx ... izz`` the inertia tensor about the link-frame
  *origin*, ``I_o = I_c + m (|c|^2 E - c c^T)`` (parallel axes). The torques are
  linear in them, which is what makes the regressor of (6.2.2) exist.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import sympy as sp

from .._errors import ModelError

__all__ = [
    "PARAMETER_NAMES",
    "Joint",
    "Link",
    "merge",
    "rotation_rpy",
    "snap",
    "standard_parameters",
]

#: Names of the 10 standard inertial parameters of one link, in their order.
PARAMETER_NAMES = ("m", "mx", "my", "mz", "ixx", "ixy", "ixz", "iyy", "iyz", "izz")
_KINDS = ("revolute", "prismatic")
# Rotations built from floats (rpy angles from a file) give 6e-17 where an exact
# 0 is meant; snapping keeps structural zeros (and so sparsity) in the generated code.
_SNAP = 1e-12
_IDENTITY = sp.ImmutableMatrix(sp.eye(3))  # immutable, so safe as a dataclass default


def _number(value: Any, what: str, problems: list[str]) -> sp.Expr:
    try:
        num = sp.sympify(value, strict=True)
    except (sp.SympifyError, TypeError):
        problems.append(f"{what} must be a number; got {value!r}")
        return sp.S.Zero
    if not (isinstance(num, sp.Expr) and num.is_number and num.is_real is not False):
        problems.append(f"{what} must be a real number; got {value!r}")
        return sp.S.Zero
    if not sp.Abs(num).evalf() < 1e300:
        problems.append(f"{what} must be finite; got {value!r}")
        return sp.S.Zero
    return num


def _vector(value: Any, what: str, problems: list[str]) -> tuple[sp.Expr, ...]:
    try:
        items = list(value)
    except TypeError:
        problems.append(f"{what} must be 3 numbers; got {value!r}")
        return (sp.S.Zero,) * 3
    if len(items) != 3:
        problems.append(f"{what} must be 3 numbers; got {len(items)}")
        return (sp.S.Zero,) * 3
    return tuple(_number(v, f"{what}[{i}]", problems) for i, v in enumerate(items))


def snap(value: sp.Expr) -> sp.Expr:
    """A float within 1e-12 of 0, 1 or -1 becomes that integer; others are unchanged."""
    if isinstance(value, sp.Float):
        for target in (0, 1, -1):
            if abs(float(value) - target) < _SNAP:
                return sp.Integer(target)
    return value


def rotation_rpy(rpy: Sequence[sp.Expr]) -> sp.ImmutableMatrix:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` (URDF's fixed-axis roll-pitch-yaw), entries snapped.

    Parameters
    ----------
    rpy
        Roll, pitch and yaw (radians), numbers or exact SymPy numbers.

    Examples
    --------
    >>> rotation_rpy((0, 0, 0))
    Matrix([
    [1, 0, 0],
    [0, 1, 0],
    [0, 0, 1]])
    """
    r, p, y = (sp.sympify(v) for v in rpy)
    rx = sp.Matrix([[1, 0, 0], [0, sp.cos(r), -sp.sin(r)], [0, sp.sin(r), sp.cos(r)]])
    ry = sp.Matrix([[sp.cos(p), 0, sp.sin(p)], [0, 1, 0], [-sp.sin(p), 0, sp.cos(p)]])
    rz = sp.Matrix([[sp.cos(y), -sp.sin(y), 0], [sp.sin(y), sp.cos(y), 0], [0, 0, 1]])
    return sp.ImmutableMatrix((rz * ry * rx).applyfunc(snap))


@dataclass(frozen=True, kw_only=True)
class Joint:
    """One actuated joint of a serial chain.

    Parameters
    ----------
    name
        Joint name (from the URDF or the robot file).
    kind
        ``"revolute"`` or ``"prismatic"``.
    origin_xyz
        Position of the child frame in the parent frame at q = 0 (metres).
    origin_rotation
        Rotation matrix of the child frame in the parent frame at q = 0
        (:func:`rotation_rpy` builds it from URDF roll, pitch, yaw).
    axis
        Joint axis in the child frame; normalised on construction.

    Raises
    ------
    ModelError
        On an unknown kind, a non-numeric entry, a rotation that is not
        orthonormal or a zero axis.
    """

    name: str
    kind: str
    origin_xyz: tuple[sp.Expr, ...] = (0, 0, 0)
    origin_rotation: sp.ImmutableMatrix = _IDENTITY
    axis: tuple[sp.Expr, ...] = (0, 0, 1)

    def __post_init__(self) -> None:
        problems: list[str] = []
        what = f"joint {self.name!r}"
        if self.kind not in _KINDS:
            problems.append(f"{what}: kind must be one of {', '.join(_KINDS)}; got {self.kind!r}")
        xyz = _vector(self.origin_xyz, f"{what} origin xyz", problems)
        axis = _vector(self.axis, f"{what} axis", problems)
        try:
            rot = sp.ImmutableMatrix(self.origin_rotation)
        except (TypeError, ValueError):
            rot = sp.ImmutableMatrix(sp.zeros(3, 3))
        if rot.shape != (3, 3):
            problems.append(f"{what}: origin rotation must be 3 x 3; got shape {rot.shape}")
        else:
            entries = [_number(v, f"{what} origin rotation", problems) for v in rot]
            rot = sp.ImmutableMatrix(3, 3, [snap(v) for v in entries])
            if not problems:
                err = float((rot.T * rot - sp.eye(3)).norm().evalf())
                if err > 1e-9 or float(rot.det().evalf()) < 0:
                    problems.append(f"{what}: origin rotation must be a rotation matrix")
        norm = sp.sqrt(sum(a**2 for a in axis))
        if not problems and not norm.evalf() > 1e-12:
            problems.append(f"{what}: axis must be a non-zero vector; got {list(self.axis)}")
        if problems:
            raise ModelError(problems)
        if norm != 1:
            axis = tuple(snap(sp.sympify(a / norm)) for a in axis)
        object.__setattr__(self, "origin_xyz", xyz)
        object.__setattr__(self, "origin_rotation", rot)
        object.__setattr__(self, "axis", axis)


@dataclass(frozen=True, kw_only=True)
class Link:
    """The rigid body moved by one joint (fixed children already merged in).

    Parameters
    ----------
    name
        Link name.
    mass
        Mass m >= 0 (kg).
    com
        Centre of mass c in the link frame (m).
    inertia
        ``(ixx, ixy, ixz, iyy, iyz, izz)`` of the inertia tensor about the centre
        of mass, in the axes of the link frame (kg m^2).

    Raises
    ------
    ModelError
        On a negative mass or a non-numeric entry.
    """

    name: str
    mass: sp.Expr = sp.S.Zero
    com: tuple[sp.Expr, ...] = (0, 0, 0)
    inertia: tuple[sp.Expr, ...] = (0, 0, 0, 0, 0, 0)

    def __post_init__(self) -> None:
        problems: list[str] = []
        what = f"link {self.name!r}"
        mass = _number(self.mass, f"{what} mass", problems)
        com = _vector(self.com, f"{what} com", problems)
        inertia: tuple[sp.Expr, ...] = (sp.S.Zero,) * 6
        try:
            items = list(self.inertia)
        except TypeError:
            items = []
        if len(items) != 6:
            problems.append(f"{what}: inertia must be 6 numbers (ixx ixy ixz iyy iyz izz)")
        else:
            inertia = tuple(
                _number(v, f"{what} inertia[{i}]", problems) for i, v in enumerate(items)
            )
        if not problems and mass.evalf() < 0:
            problems.append(f"{what}: mass must be >= 0; got {mass}")
        if problems:
            raise ModelError(problems)
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "com", com)
        object.__setattr__(self, "inertia", inertia)

    def inertia_matrix(self) -> sp.ImmutableMatrix:
        """The inertia tensor about the centre of mass as a 3 x 3 matrix."""
        xx, xy, xz, yy, yz, zz = self.inertia
        return sp.ImmutableMatrix([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def standard_parameters(link: Link) -> tuple[sp.Expr, ...]:
    """The 10 standard parameters ``(m, m c, I_o)`` of a link, in :data:`PARAMETER_NAMES` order."""
    m = link.mass
    c = sp.Matrix(link.com)
    i_o = sp.Matrix(link.inertia_matrix()) + m * ((c.T * c)[0, 0] * sp.eye(3) - c * c.T)
    return (
        m,
        m * c[0],
        m * c[1],
        m * c[2],
        i_o[0, 0],
        i_o[0, 1],
        i_o[0, 2],
        i_o[1, 1],
        i_o[1, 2],
        i_o[2, 2],
    )


def merge(parent: Link, child: Link, rotation: sp.Matrix, offset: sp.Matrix) -> Link:
    """The body made of ``parent`` and a ``child`` welded to it (a fixed joint).

    ``rotation`` and ``offset`` place the child frame in the parent frame. The
    merged mass, centre of mass and inertia about the new centre follow from the
    parallel-axis theorem.
    """
    m1, m2 = parent.mass, child.mass
    c1 = sp.Matrix(parent.com)
    c2 = offset + rotation * sp.Matrix(child.com)
    i2 = rotation * sp.Matrix(child.inertia_matrix()) * rotation.T
    m = m1 + m2
    if m == 0:
        return Link(name=parent.name)
    c = (m1 * c1 + m2 * c2) / m

    def shift(mass: sp.Expr, d: sp.Matrix) -> sp.Matrix:
        return mass * ((d.T * d)[0, 0] * sp.eye(3) - d * d.T)

    i = sp.Matrix(parent.inertia_matrix()) + shift(m1, c1 - c) + i2 + shift(m2, c2 - c)
    return Link(
        name=parent.name,
        mass=m,
        com=tuple(snap(v) for v in c),
        inertia=tuple(snap(i[a, b]) for a, b in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))),
    )
