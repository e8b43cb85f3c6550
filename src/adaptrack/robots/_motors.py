"""A rigid manipulator driven by DC motors through rigid gears (8.3.1), as a Plant.

(8.3.1): the links ``M(q) q'' + C(q, q') q' + g(q) = tau`` and, per joint k,
the motor ``J_mk theta_k'' + (B_mk + K_b K_m / R) theta_k' = (K_m / R) V_k - r_k tau_k``
with the gear ``q_k = r_k theta_k`` (no flexibility). Eliminating the load
torque tau and theta = q / r:

    (M(q) + diag(J_m / r^2)) q'' + C q' + diag(alpha / r^2) q' + g = diag(beta / r) V
    alpha = B_m + K_b K_m / R,   beta = K_m / R

(the reflected motor inertia J_m / r^2 adds to the diagonal of M, cf. (8.3.2)).
State ``(q1..qn, dq1..dqn)``, inputs the armature voltages ``V1..Vn``, outputs
the joint positions.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import sympy as sp

from .._errors import ModelError
from ._flexible import MAX_FLEXIBLE_JOINTS, diagonal, rigid_terms, solve, split_unknown

if TYPE_CHECKING:
    from ..model import Plant
    from ._manipulator import Manipulator

__all__ = ["dc_motor_plant"]


def dc_motor_plant(
    robot: Manipulator,
    *,
    Jm: float | Sequence[float],
    Bm: float | Sequence[float],
    Kb: float | Sequence[float],
    Km: float | Sequence[float],
    R: float | Sequence[float],
    r: float | Sequence[float],
    unknown: Sequence[str] = (),
    name: str | None = None,
) -> Plant:
    """The manipulator with DC-motor actuators (8.3.1) as a :class:`~adaptrack.Plant`.

    Each motor constant is one positive number (the same for every joint) or
    one per joint; they become the plant constants ``jm, bm, kb, km, ra, r``
    (or ``jm1, jm2, ...``).

    Parameters
    ----------
    robot
        The rigid manipulator.
    Jm
        Rotor inertia J_m.
    Bm
        Viscous friction B_m of the motor shaft.
    Kb
        Back-EMF constant K_b.
    Km
        Torque constant K_m.
    R
        Armature resistance R (constant ``ra``).
    r
        Gear ratio r (``q = r theta``).
    unknown
        Constants to make unknown parameters (see :meth:`Manipulator.with_flexible_joints`).
    name
        Plant name (default ``<robot>_dc``).

    Raises
    ------
    ModelError
        For more than 4 joints, a non-positive constant, an unknown name in
        ``unknown``, or a plant not affine in the unknown parameters.

    Examples
    --------
    >>> from adaptrack.robots import load_robot
    >>> plant = load_robot("arm2_ex6_4_1").with_dc_motors(
    ...     Jm=0.01, Bm=0.001, Kb=0.05, Km=0.05, R=1.0, r=0.02)
    >>> plant.inputs
    (V1, V2)
    """
    from ..model import Plant

    n = robot.n
    problems: list[str] = []
    if n > MAX_FLEXIBLE_JOINTS:
        problems.append(
            f"actuated plants are built for at most {MAX_FLEXIBLE_JOINTS} joints; got {n}"
        )
    consts = {}
    for stem, value in (("jm", Jm), ("bm", Bm), ("kb", Kb), ("km", Km), ("ra", R), ("r", r)):
        consts[stem] = diagonal(value, n, stem, problems)
    if problems:
        raise ModelError(problems, model=name or robot.name)
    q = [sp.Symbol(f"q{i + 1}", real=True) for i in range(n)]
    dq = [sp.Symbol(f"dq{i + 1}", real=True) for i in range(n)]
    v = [sp.Symbol(f"V{i + 1}", real=True) for i in range(n)]
    mass, cqd, g = rigid_terms(robot, q, dq)
    jm, bm, kb, km, ra, gear = (consts[s][0] for s in ("jm", "bm", "kb", "km", "ra", "r"))
    for k in range(n):
        mass[k, k] += jm[k] / gear[k] ** 2
    rhs = sp.Matrix(
        [
            km[k] / (ra[k] * gear[k]) * v[k]
            - (bm[k] + kb[k] * km[k] / ra[k]) / gear[k] ** 2 * dq[k]
            - cqd[k]
            - g[k]
            for k in range(n)
        ]
    ).applyfunc(lambda e: sp.trigsimp(sp.expand(e)))
    base = robot.base_parameters
    constants = [*zip(base.symbols, base.values, strict=True)]
    for stem in ("jm", "bm", "kb", "km", "ra", "r"):
        constants += consts[stem][1]
    parameters, constants = split_unknown(constants, unknown, name or robot.name)
    return Plant(
        name=name or f"{robot.name}_dc",
        states=(*q, *dq),
        inputs=tuple(v),
        rhs=(*dq, *solve(mass, rhs)),
        outputs=tuple(q),
        parameters=tuple(parameters),
        constants=tuple(constants),
        title=f"{robot.title or robot.name} with DC-motor actuators (8.3.1)",
        description=(
            f"The manipulator {robot.name} driven by DC motors through rigid gears (8.3.1): "
            "(M + Jm/r^2) q'' + C q' + (Bm + Kb Km/R)/r^2 q' + g = Km/(R r) V."
        ),
    )
