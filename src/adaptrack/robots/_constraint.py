"""Holonomic constraints ``phi(q) = 0`` on a manipulator and the reduced coordinates of §6.4.

The constraint (6.4.2) is m equations in the joint positions q. Split q into m
*dependent* joints q_a and n - m free ones q_b. Where ``dphi/dq_a`` is
invertible, the implicit function theorem gives ``q_a = Omega(q_b)`` (6.4.3) and
the reduced coordinates (6.4.4)-(6.4.6)

    x = X(q) = (q_a - Omega(q_b), q_b),      q' = T_m x',
    T_m = [[I_m, W], [0, I_{n-m}]],           W = dOmega/dq_b = -(dphi/dq_a)^-1 dphi/dq_b,

so that the constraint is ``x_1 = 0`` (6.4.9). W is derived symbolically as a
function of q (valid on the constraint, where it equals dOmega/dq_b; for
Example 6.4.1 it is (6.4.56)), ``T_m'`` by the chain rule; Omega itself is
evaluated numerically by Newton's method on phi (it is rarely explicit).

Two ways to state a constraint:

- ``surface`` S(x, y, z) = 0 in Cartesian coordinates with ``point`` the
  end-effector position p(q): then ``phi(q) = S(p(q)) / |grad S(p(q))|``, so that
  the multiplier lambda of ``J^T lambda`` is the **normal contact force in newtons**:
  the force on the tool is ``lambda n``, ``n = grad S / |grad S|`` at the contact
  point. (The reduced coordinates use the raw S(p(q)), whose zero set is the same.)
- ``phi`` in the joint positions directly: lambda is the multiplier of phi as
  written (its unit is newton times the unit of phi's gradient in metres).

Every expression is read by the whitelisting parser of the model layer (never
``eval``); numeric functions are generated with ``sympy.lambdify(cse=True)``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from .._errors import ModelError

if TYPE_CHECKING:
    from ._manipulator import Manipulator

__all__ = ["Constraint", "holonomic_constraint"]

_CARTESIAN = ("x", "y", "z")
_NEWTON_STEPS = 8


def _lambdify(args: Sequence[Any], expr: sp.Matrix) -> Callable[..., np.ndarray]:
    fn = sp.lambdify(args, expr, modules="numpy", cse=True)
    shape = expr.shape

    def call(*a: Any) -> np.ndarray:
        return np.asarray(fn(*a), dtype=float).reshape(shape)

    return call


@dataclass(frozen=True, kw_only=True)
class Constraint:
    """m holonomic constraints ``phi(q) = 0`` (6.4.2) with their reduced coordinates.

    Made by :func:`holonomic_constraint`. Numeric methods take float vectors of
    the n joint positions (and velocities).

    Attributes
    ----------
    robot : Manipulator
    phi : sympy.Matrix
        The m constraint functions of ``q1..qn`` (normalised when built from a surface).
    phi_raw : sympy.Matrix
        The same zero set, unnormalised (what W and Omega are computed from).
    dependent : tuple of int
        Indices of the dependent joints q_a (the others are q_b).
    point : sympy.Matrix or None
        The end-effector position p(q) when the constraint came from a surface.
    normalized : bool
        True when lambda is a normal force in newtons (built from a surface).
    text : dict
        The expressions as given (for reports).
    """

    robot: Manipulator = field(repr=False)
    phi: sp.Matrix
    phi_raw: sp.Matrix
    dependent: tuple[int, ...]
    point: sp.Matrix | None = None
    normalized: bool = False
    text: Mapping[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        q = list(self.robot.q)
        n, m = len(q), self.phi.rows
        dq = list(self.robot.qd)
        free = [i for i in range(n) if i not in self.dependent]
        jac = self.phi.jacobian(q)
        jdot_qd = (jac * sp.Matrix(dq)).jacobian(q) * sp.Matrix(dq)
        raw = self.phi_raw.jacobian(q)
        ja = raw.extract(list(range(m)), list(self.dependent))
        jb = raw.extract(list(range(m)), free)
        w = -(ja.inv() if m > 1 else sp.Matrix([[1 / ja[0, 0]]])) * jb
        wdot = sp.Matrix(
            w.rows,
            w.cols,
            lambda i, j: sum(w[i, j].diff(s) * v for s, v in zip(q, dq, strict=True)),
        )
        # one generated function for every term at (q, q'): the CSE is shared and a
        # control loop pays one call per state (see :meth:`terms`)
        fns = {
            "all": sp.lambdify(
                [q, dq],
                [self.phi, jac, jdot_qd, w, wdot, self.phi_raw, ja],
                modules="numpy",
                cse=True,
            ),
            "phi_raw": _lambdify([q], self.phi_raw),
            "J_raw_a": _lambdify([q], ja),
        }
        if self.point is not None:
            fns["point"] = _lambdify([q], self.point)
            fns["point_jac"] = _lambdify([q], self.point.jacobian(q))
            pdot = self.point.jacobian(q) * sp.Matrix(dq)
            fns["point_dot"] = _lambdify([q, dq], pdot)
        object.__setattr__(self, "_fns", fns)
        object.__setattr__(self, "_last", [None, None])
        object.__setattr__(self, "_free", tuple(free))
        object.__setattr__(self, "W_expr", w)

    # ----------------------------------------------------------------- sizes
    @property
    def m(self) -> int:
        """Number of constraints."""
        return int(self.phi.rows)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.robot.n

    @property
    def free(self) -> tuple[int, ...]:
        """Indices of the free joints q_b (the reduced coordinates x_2 = q_b)."""
        return self._free  # type: ignore[attr-defined,no-any-return]

    def _f(self, name: str) -> Callable[..., np.ndarray]:
        return self._fns[name]  # type: ignore[attr-defined,no-any-return]

    # ----------------------------------------------------------------- numeric
    def terms(self, q: Any, qd: Any) -> dict[str, np.ndarray]:
        """Every term at (q, q'): ``phi``, ``J``, ``Jdot_qd``, ``T_m``, ``T_m_dot``.

        The last result is kept, so the simulator and the controller evaluating
        the same state pay once.

        Parameters
        ----------
        q, qd
            Joint positions and velocities (n numbers each).
        """
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        key = (q.tobytes(), qd.tobytes())
        last = self._last  # type: ignore[attr-defined]
        if last[0] == key:
            return last[1]  # type: ignore[no-any-return]
        m = self.m
        phi, jac, jdq, w, wdot, raw, ja = self._f("all")(q, qd)
        out = {
            "phi": np.asarray(phi, float).reshape(m),
            "J": np.asarray(jac, float).reshape(m, self.n),
            "Jdot_qd": np.asarray(jdq, float).reshape(m),
            "T_m": self._embed(np.asarray(w, float).reshape(m, -1), identity=True),
            "T_m_dot": self._embed(np.asarray(wdot, float).reshape(m, -1), identity=False),
            "W": np.asarray(w, float).reshape(m, -1),
            "phi_raw": np.asarray(raw, float).reshape(m),
            "J_raw_a": np.asarray(ja, float).reshape(m, m),
        }
        last[0], last[1] = key, out
        return out

    def residual(self, q: Any) -> np.ndarray:
        """``phi(q)`` (m numbers; metres from a surface).

        Parameters
        ----------
        q
            Joint positions (n numbers).
        """
        return self.terms(q, np.zeros(self.n))["phi"]

    def jacobian(self, q: Any) -> np.ndarray:
        """``J(q) = dphi/dq`` (m x n).

        Parameters
        ----------
        q
            Joint positions (n numbers).
        """
        return self.terms(q, np.zeros(self.n))["J"]

    def jdot_qd(self, q: Any, qd: Any) -> np.ndarray:
        """``J'(q, q') q'`` (m numbers), the velocity term of the acceleration constraint.

        Parameters
        ----------
        q, qd
            Joint positions and velocities (n numbers each).
        """
        return self.terms(q, qd)["Jdot_qd"]

    def t_m(self, q: Any) -> np.ndarray:
        """``T_m`` of (6.4.6) in the joint order (n x n): ``q' = T_m x'``.

        Parameters
        ----------
        q
            Joint positions (n numbers).
        """
        return self.terms(q, np.zeros(self.n))["T_m"]

    def t_m_dot(self, q: Any, qd: Any) -> np.ndarray:
        """``T_m'`` along the motion (n x n).

        Parameters
        ----------
        q, qd
            Joint positions and velocities (n numbers each).
        """
        return self.terms(q, qd)["T_m_dot"]

    def _embed(self, w: np.ndarray, *, identity: bool) -> np.ndarray:
        n, a, b = self.n, list(self.dependent), list(self.free)
        out = np.eye(n) if identity else np.zeros((n, n))
        out[np.ix_(a, b)] = w
        return out

    def omega(self, q: Any) -> np.ndarray:
        """``Omega(q_b)`` (6.4.3) by Newton's method on phi, started at q_a (m numbers).

        Parameters
        ----------
        q
            Joint positions (n numbers); q_a is the starting guess.
        """
        q = np.array(q, dtype=float)
        a = list(self.dependent)
        for _ in range(_NEWTON_STEPS):
            res = self._f("phi_raw")(q)[:, 0]
            jac = self._f("J_raw_a")(q)
            step = res / jac[0, 0] if self.m == 1 else np.linalg.solve(jac, res)
            q[a] -= step
            if np.max(np.abs(step)) < 1e-14:
                break
        return q[a]

    def reduced(self, q: Any, qd: Any) -> tuple[np.ndarray, np.ndarray]:
        """``(x, x')``: ``x = X(q)`` of (6.4.4) and ``x' = T_m^-1 q'``, in the joint order.

        Entry i of x belongs to joint i: ``x[a] = q_a - Omega(q_b)`` (zero on the
        constraint) at the dependent joints a, ``x[b] = q_b`` at the free ones,
        so that ``q' = T_m x'`` with :meth:`t_m`.

        Parameters
        ----------
        q, qd
            Joint positions and velocities (n numbers each).
        """
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        a, b = list(self.dependent), list(self.free)
        x, xd = q.copy(), qd.copy()
        x[a] = q[a] - self.omega(q)
        xd[a] = qd[a] - self.terms(q, qd)["W"] @ qd[b]
        return x, xd

    def joint_position(self, qb: Any, guess: Any) -> np.ndarray:
        """``Q(x)`` on the constraint (x_1 = 0): q with q_b given and q_a = Omega(q_b).

        Parameters
        ----------
        qb
            The free joint positions (n - m numbers).
        guess
            Joint positions whose q_a starts Newton's method (selects the branch).
        """
        q = np.array(guess, dtype=float)
        q[list(self.free)] = np.asarray(qb, float)
        q[list(self.dependent)] = self.omega(q)
        return q

    def end_effector(self, q: Any) -> np.ndarray:
        """The point p(q) of a surface constraint (3 numbers).

        Parameters
        ----------
        q
            Joint positions (n numbers).
        """
        if self.point is None:
            raise ModelError("this constraint was given in joint space; it has no point")
        return self._f("point")(np.asarray(q, float))[:, 0]

    def end_effector_velocity(self, q: Any, qd: Any) -> np.ndarray:
        """``p'(q, q')`` of a surface constraint (3 numbers).

        Parameters
        ----------
        q, qd
            Joint positions and velocities (n numbers each).
        """
        if self.point is None:
            raise ModelError("this constraint was given in joint space; it has no point")
        return self._f("point_dot")(np.asarray(q, float), np.asarray(qd, float))[:, 0]


def _parse(text: Any, names: Mapping[str, sp.Expr], field: str, problems: list[str]) -> sp.Expr:
    from ..model._expr import parse_expression

    if isinstance(text, (int, float)) and not isinstance(text, bool):
        return sp.nsimplify(text)
    if not isinstance(text, str):
        problems.append(f"{field}: must be an expression (text) or a number; got {text!r}")
        return sp.S.Zero
    try:
        return parse_expression(text, names, field=field)
    except ValueError as exc:
        problems.append(str(exc))
        return sp.S.Zero


def holonomic_constraint(
    robot: Manipulator,
    *,
    surface: str | Sequence[str] | None = None,
    point: Sequence[Any] | None = None,
    phi: str | Sequence[str] | None = None,
    constants: Mapping[str, float] | None = None,
    dependent: Sequence[str] | None = None,
) -> Constraint:
    """Build the constraint ``phi(q) = 0`` (6.4.2) from expressions.

    Parameters
    ----------
    robot
        The manipulator (its joint symbols are ``q1..qn``).
    surface
        S(x, y, z) = 0 in Cartesian coordinates (one text, or m of them), with
        ``point``; lambda is then the normal force in newtons along
        ``grad S / |grad S|``.
    point
        The end-effector position ``[x(q), y(q), z(q)]`` (2 or 3 expressions in
        ``q1..qn`` and the constants; a missing z is 0).
    phi
        Instead of ``surface``: the constraint in joint space (texts in ``q1..qn``).
    constants
        Named numbers usable in every expression (link lengths, ...).
    dependent
        Names of the m dependent joints q_a (default the first m joints).

    Returns
    -------
    Constraint

    Raises
    ------
    ModelError
        With every problem: a bad expression, a name that is not a joint,
        neither or both of ``surface`` and ``phi``, a ``point`` of the wrong size.

    Examples
    --------
    The tool of the 2-link arm on a circle of radius 0.8 about the base, the elbow
    angle q2 dependent:

    >>> from adaptrack.robots import load_robot
    >>> arm = load_robot("arm2_ex6_4_1")
    >>> c = holonomic_constraint(arm, surface="x**2 + y**2 - 0.64",
    ...     point=["l*cos(q1) + l*cos(q1 + q2)", "l*sin(q1) + l*sin(q1 + q2)"],
    ...     constants={"l": 0.5}, dependent=["q2"])
    >>> c.m, c.dependent
    (1, (1,))
    >>> q = c.joint_position([0.3], [0.3, 1.0])
    >>> bool(abs(c.residual(q)[0]) < 1e-12), round(float(q[1]), 6)
    (True, 1.287002)
    """
    problems: list[str] = []
    q = list(robot.q)
    names: dict[str, sp.Expr] = {str(s): s for s in q}
    for k, v in (constants or {}).items():
        if k in names or k in _CARTESIAN:
            problems.append(f"constants: {k!r} is a joint or coordinate name")
        names[k] = sp.nsimplify(v)
    if (surface is None) == (phi is None):
        raise ModelError("give exactly one of surface (with point) and phi", model=robot.name)
    pt: sp.Matrix | None = None
    if surface is not None:
        if point is None or not 2 <= len(point) <= 3:
            problems.append("point: give the end-effector position as 2 or 3 expressions")
            raise ModelError(problems, model=robot.name)
        pt = sp.Matrix([_parse(e, names, f"point[{i}]", problems) for i, e in enumerate(point)])
        if pt.rows == 2:
            pt = pt.col_join(sp.Matrix([0]))
        texts = [surface] if isinstance(surface, str) else list(surface)
        cart = {**names, **{c: sp.Symbol(c, real=True) for c in _CARTESIAN}}
        surfs = [_parse(s, cart, f"surface[{i}]", problems) for i, s in enumerate(texts)]
        sub = {sp.Symbol(c, real=True): pt[i] for i, c in enumerate(_CARTESIAN)}
        raw_list, norm_list = [], []
        for s in surfs:
            grad = [s.diff(sp.Symbol(c, real=True)).xreplace(sub) for c in _CARTESIAN]
            raw = s.xreplace(sub)
            raw_list.append(raw)
            norm_list.append(raw / sp.sqrt(sum(g**2 for g in grad)))
        raw_phi, norm_phi = sp.Matrix(raw_list), sp.Matrix(norm_list)
    else:
        texts = [phi] if isinstance(phi, str) else list(phi or [])
        raw_phi = sp.Matrix([_parse(s, names, f"phi[{i}]", problems) for i, s in enumerate(texts)])
        norm_phi = raw_phi
    m = raw_phi.rows
    if dependent is None:
        dep = tuple(range(m))
    else:
        joint_names = [str(s) for s in q]
        bad = [d for d in dependent if d not in joint_names]
        if bad:
            problems.append(f"dependent: {', '.join(bad)} not joints ({', '.join(joint_names)})")
        dep = tuple(joint_names.index(d) for d in dependent if d in joint_names)
        if not bad and len(dep) != m:
            problems.append(f"dependent: give {m} joint(s), one per constraint; got {len(dep)}")
    if m >= robot.n:
        problems.append(f"{m} constraints leave no free joint of the {robot.n}")
    extra = sorted({str(s) for s in raw_phi.free_symbols} - {str(s) for s in q}, key=str)
    if extra:
        problems.append(f"unknown names {', '.join(extra)} (declare them in constants)")
    if problems:
        raise ModelError(problems, model=robot.name)
    return Constraint(
        robot=robot,
        phi=norm_phi,
        phi_raw=raw_phi,
        dependent=dep,
        point=pt,
        normalized=surface is not None,
        text={"surface": surface, "point": list(point or []), "phi": phi},
    )
