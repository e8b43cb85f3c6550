"""The flexible-joint manipulator (6.3.1)-(6.3.4) as a :class:`~adaptrack.Plant`.

Spong's model (6.3.1): each joint is an elastic coupling of stiffness K between
the link angle q1 and the motor angle q2,

    M(q1) q1'' + C(q1, q1') q1' + g(q1) + K (q1 - q2) = 0
    Jm q2'' - K (q1 - q2) = u

(H = C q1' + g in the thesis's notation), with the state (6.3.2)
``x = (q1, q1', q2, q2')`` and the output ``y = q1`` (link angles): the form
(6.3.3)-(6.3.4) that Algorithm I and the analysis of :func:`adaptrack.analyze`
take. K and Jm are diagonal (K = K0 I in the thesis).

M, C q1' and g come from the base-parameter regressor, so every base parameter
is a symbol (a known constant unless named in ``unknown``). The link
acceleration is ``M^-1 (...)``, written with the adjugate of M; that is why
the plant is built for small n (at most 4 joints): beyond that the symbolic
inverse is too large for the symbolic analysis anyway.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import sympy as sp

from .._errors import ModelError

if TYPE_CHECKING:
    from ..model import Plant
    from ._manipulator import Manipulator

__all__ = [
    "MAX_FLEXIBLE_JOINTS",
    "diagonal",
    "flexible_joint_plant",
    "rigid_terms",
    "solve",
    "split_unknown",
]

MAX_FLEXIBLE_JOINTS = 4


def rigid_terms(
    robot: Manipulator, q: Sequence[sp.Symbol], dq: Sequence[sp.Symbol]
) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """``(M(q), C(q, dq) dq, g(q))`` in the base parameter symbols, from the regressor."""
    n = robot.n
    theta = sp.Matrix(robot.base_parameters.symbols)
    y = robot.regressor()  # Y(q, qd, qdd) over the base parameters
    rename = dict(zip(robot.q, q, strict=True))

    def at(qd: Sequence[sp.Expr], qdd: Sequence[sp.Expr]) -> sp.Matrix:
        subs = {**dict(zip(robot.qd, qd, strict=True)), **dict(zip(robot.qdd, qdd, strict=True))}
        return sp.Matrix(y.xreplace(subs).xreplace(rename)) * theta

    zero = [sp.S.Zero] * n
    g = at(zero, zero)
    cqd = at(dq, zero) - g
    cols = [at(zero, [sp.S.One if k == j else sp.S.Zero for k in range(n)]) - g for j in range(n)]
    mass = sp.Matrix.hstack(*cols).applyfunc(lambda e: sp.trigsimp(sp.expand(e)))
    return mass, cqd, g


def solve(mass: sp.Matrix, rhs: sp.Matrix) -> list[sp.Expr]:
    """``mass^-1 rhs`` with the adjugate (a common denominator det(mass))."""
    if mass.rows == 1:
        return [rhs[0] / mass[0, 0]]
    det = sp.trigsimp(sp.expand(mass.det()))
    return [sp.expand(e) / det for e in mass.adjugate() * rhs]


def split_unknown(
    constants: list[tuple[sp.Symbol, float]], unknown: Sequence[str], where: str
) -> tuple[list[tuple[sp.Symbol, float]], list[tuple[sp.Symbol, float]]]:
    """``(parameters, constants)``: the constants named in ``unknown`` become parameters."""
    known = {str(s) for s, _ in constants}
    missing = [x for x in unknown if x not in known]
    if missing:
        raise ModelError(
            f"unknown names {', '.join(missing)} are not constants of the plant "
            f"(constants: {', '.join(sorted(known))})",
            model=where,
        )
    parameters = [(s, v) for s, v in constants if str(s) in unknown]
    return parameters, [(s, v) for s, v in constants if str(s) not in unknown]


def diagonal(
    value: float | Sequence[float], n: int, stem: str, problems: list[str]
) -> tuple[list[sp.Symbol], list[tuple[sp.Symbol, float]]]:
    """One constant ``stem`` for a scalar, ``stem1 .. stemn`` for a sequence."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        values = [float(value)]
    else:
        try:
            values = [float(v) for v in value]  # type: ignore[union-attr]
        except (TypeError, ValueError):
            problems.append(f"{stem} must be a positive number or {n} of them; got {value!r}")
            return [], []
        if len(values) != n:
            problems.append(f"{stem} must have {n} entries (one per joint); got {len(values)}")
            return [], []
    if not all(v > 0 for v in values):
        problems.append(f"{stem} must be positive; got {values}")
    if len(values) == 1:
        s = sp.Symbol(stem, real=True)
        return [s] * n, [(s, values[0])]
    syms = [sp.Symbol(f"{stem}{i + 1}", real=True) for i in range(n)]
    return syms, list(zip(syms, values, strict=True))


def flexible_joint_plant(
    robot: Manipulator,
    K: float | Sequence[float],
    Jm: float | Sequence[float],
    *,
    unknown: Sequence[str] = (),
    name: str | None = None,
) -> Plant:
    """The n-link flexible-joint robot (6.3.1) as a Plant (6.3.3)-(6.3.4).

    Parameters
    ----------
    robot
        The rigid manipulator (the links of (6.3.1)).
    K
        Joint stiffness: one number (K = K0 I, as in the thesis) or one per joint.
    Jm
        Motor inertia: one number or one per joint.
    unknown
        Names of constants to make unknown parameters of the plant (base
        parameter names of ``robot.base_parameters``, ``k`` / ``k1``..., ``jm``
        / ``jm1``...); the plant must stay affine in them (the base
        parameters enter through M^-1, so typically only those of g and C
        with M known do: Plant validation says which are not).
    name
        Plant name (default ``<robot>_flexible``).

    Returns
    -------
    Plant
        States ``q1..qn, dq1..dqn, qm1..qmn, dqm1..dqmn`` (link angles and
        rates, motor angles and rates, the order of (6.3.2)), inputs ``u1..un``
        (motor torques), outputs the link angles.

    Raises
    ------
    ModelError
        For more than 4 joints, a non-positive K or Jm, an unknown name in
        ``unknown``, or a plant not affine in the unknown parameters.

    Examples
    --------
    >>> from adaptrack.robots import load_robot
    >>> plant = load_robot("arm2_ex6_4_1").with_flexible_joints(100, 1)
    >>> plant.states
    (q1, q2, dq1, dq2, qm1, qm2, dqm1, dqm2)
    """
    from ..model import Plant

    n = robot.n
    problems: list[str] = []
    if n > MAX_FLEXIBLE_JOINTS:
        problems.append(
            f"flexible-joint plants are built symbolically for at most {MAX_FLEXIBLE_JOINTS} "
            f"joints; got {n}"
        )
    k_syms, k_consts = diagonal(K, n, "k", problems)
    j_syms, j_consts = diagonal(Jm, n, "jm", problems)
    if problems:
        raise ModelError(problems, model=name or robot.name)
    base = robot.base_parameters
    q = [sp.Symbol(f"q{i + 1}", real=True) for i in range(n)]
    dq = [sp.Symbol(f"dq{i + 1}", real=True) for i in range(n)]
    qm = [sp.Symbol(f"qm{i + 1}", real=True) for i in range(n)]
    dqm = [sp.Symbol(f"dqm{i + 1}", real=True) for i in range(n)]
    u = [sp.Symbol(f"u{i + 1}", real=True) for i in range(n)]
    mass, cqd, g = rigid_terms(robot, q, dq)
    spring = sp.Matrix([k_syms[i] * (q[i] - qm[i]) for i in range(n)])
    w = -(cqd + g + spring).applyfunc(lambda e: sp.trigsimp(sp.expand(e)))
    acc = solve(mass, w)
    motor = [(k_syms[i] * (q[i] - qm[i]) + u[i]) / j_syms[i] for i in range(n)]
    constants = [*zip(base.symbols, base.values, strict=True), *k_consts, *j_consts]
    parameters, constants = split_unknown(constants, unknown, name or robot.name)
    return Plant(
        name=name or f"{robot.name}_flexible",
        states=(*q, *dq, *qm, *dqm),
        inputs=tuple(u),
        rhs=(*dq, *acc, *dqm, *motor),
        outputs=tuple(q),
        parameters=tuple(parameters),
        constants=tuple(constants),
        title=f"{robot.title or robot.name} with flexible joints (6.3.1)",
        description=(
            "Flexible-joint model (6.3.1)-(6.3.4) of the manipulator "
            f"{robot.name}: link angles q, motor angles qm, K diagonal, Jm diagonal."
        ),
    )
