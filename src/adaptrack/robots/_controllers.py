"""Rigid-robot controllers of section 6.2: computed torque, Craig et al., Slotine-Li.

Each is a :class:`RobotController` (the law's constants, checked once) made by a
factory, and registered in the synthesis method registry (``computed_torque``,
``craig``, ``slotine_li``) so scenario files name them like any method. The
closed loop is :func:`adaptrack.robots.simulate_robot`. Notation: ``e = q - q_d``,
``theta`` the base parameters (:attr:`Manipulator.base_parameters`), ``Y`` the
regressor over them, ``theta_tilde = theta_hat - theta``.

* computed torque (6.2.4): ``u = Y(q, q', v) theta_hat = Mhat v + Chat q' + ghat``,
  ``v = q_d'' - K1 e' - K2 e``, theta_hat fixed (the true theta by default);
* Craig et al. (6.2.6)-(6.2.10): the same u with theta_hat adapted by
  ``theta_hat' = -Gamma^-1 phi^T B^T P (e, e')``, ``phi = Mhat^-1 Y(q, q', q'')``
  (the measured acceleration), ``A1^T P + P A1 = -Q``,
  ``V = (e, e')^T P (e, e') + theta_tilde^T Gamma theta_tilde``, ``V' = -(e, e')^T Q (e, e')``;
  with ``bounds`` a box projection keeps ``Mhat`` positive definite;
* Slotine-Li: ``s = e' + Lambda e``, ``qr' = q_d' - Lambda e``,
  ``u = Y(q, q', qr', qr'') theta_hat - K_D s``, ``theta_hat' = -Gamma Y^T s``,
  ``V = 1/2 s^T M s + 1/2 theta_tilde^T Gamma^-1 theta_tilde``, ``V' = -s^T K_D s``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..synthesis._options import OptionsError, spd_matrix
from ._manipulator import Manipulator

__all__ = ["CONTROLLER_KINDS", "RobotController", "computed_torque", "craig", "slotine_li"]

#: the laws, as their registry names
CONTROLLER_KINDS = ("computed_torque", "craig", "slotine_li")
#: joint positions sampled when a box of estimates is checked for Mhat > 0
_PD_SAMPLES = 256


@dataclass(frozen=True, kw_only=True)
class RobotController:
    """One rigid-robot law with its constants (made by the factories of this module).

    Parameters
    ----------
    kind
        One of :data:`CONTROLLER_KINDS`.
    robot
        The manipulator the law is written for.
    gains
        The law's matrices by name: ``K1``, ``K2`` (computed torque, Craig), ``P``,
        ``Q`` (Craig), ``Lambda``, ``K_D`` (Slotine-Li), ``Gamma`` (adaptive laws).
    theta
        The estimates: fixed (computed torque) or their initial value (adaptive).
    bounds
        ``(lo, hi)`` of Craig's box projection, or None.
    """

    kind: str
    robot: Manipulator
    gains: dict[str, np.ndarray]
    theta: np.ndarray
    bounds: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def adaptive(self) -> bool:
        """True for the laws that adapt theta_hat."""
        return self.kind != "computed_torque"

    @property
    def description(self) -> str:
        """One line on the law (for reports)."""
        return {
            "computed_torque": "computed torque (6.2.4) with fixed estimates",
            "craig": "adaptive inverse dynamics of Craig et al. (6.2.6)-(6.2.10)"
            + (", box projection keeping Mhat > 0" if self.bounds is not None else ""),
            "slotine_li": "Slotine-Li passivity-based adaptive law",
        }[self.kind]


def _vector(value: Any, size: int, name: str, problems: list[str]) -> np.ndarray | None:
    try:
        arr = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        problems.append(f"{name} must be {size} numbers; got {value!r}")
        return None
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        problems.append(
            f"{name} must be {size} finite numbers (one per base parameter); got {value!r}"
        )
        return None
    return arr


def _estimates(robot: Manipulator, value: Any, name: str, problems: list[str]) -> np.ndarray | None:
    if value is None:
        return np.array(robot.base_parameters.values, dtype=float)
    return _vector(value, len(robot.base_parameters.names), name, problems)


def _check_robot(robot: Any, method: str) -> None:
    if not isinstance(robot, Manipulator):
        raise OptionsError(
            f"{method} is a robot law: give it a Manipulator (load_robot, from_urdf), "
            f"got {type(robot).__name__}",
            method=method,
        )


def _error_matrices(K1: np.ndarray, K2: np.ndarray, problems: list[str]) -> np.ndarray | None:
    """``A1 = [[0, I], [-K2, -K1]]`` of (6.2.8), refused unless Hurwitz."""
    n = K1.shape[0]
    A1 = np.block([[np.zeros((n, n)), np.eye(n)], [-K2, -K1]])
    eig = np.linalg.eigvals(A1)
    if np.max(eig.real) >= 0:
        problems.append(
            f"K1, K2 must make A1 = [[0, I], [-K2, -K1]] Hurwitz; its eigenvalues have real "
            f"parts up to {np.max(eig.real):.6g}"
        )
        return None
    return A1


def computed_torque(
    robot: Manipulator, *, K1: Any, K2: Any, theta: Sequence[float] | None = None
) -> RobotController:
    """Computed torque (6.2.4): ``u = Mhat (q_d'' - K1 e' - K2 e) + Chat q' + ghat``.

    Parameters
    ----------
    robot
        The manipulator.
    K1, K2
        Velocity and position gains (a number means that multiple of I; symmetric
        positive definite n x n matrices otherwise), the k1, k2 of (6.2.6).
    theta
        The fixed estimates of the base parameters (default: their true values,
        the exact law).

    Returns
    -------
    RobotController

    Raises
    ------
    OptionsError
        With every problem of the options.

    Examples
    --------
    >>> from adaptrack.robots import load_robot
    >>> c = computed_torque(load_robot("arm2_ex6_4_1"), K1=20, K2=100)
    >>> c.adaptive, c.gains["K1"].tolist()
    (False, [[20.0, 0.0], [0.0, 20.0]])
    """
    _check_robot(robot, "computed_torque")
    problems: list[str] = []
    k1 = spd_matrix("K1", K1, robot.n, problems)
    k2 = spd_matrix("K2", K2, robot.n, problems)
    th = _estimates(robot, theta, "theta", problems)
    if k1 is not None and k2 is not None:
        _error_matrices(k1, k2, problems)
    if problems:
        raise OptionsError(problems, method="computed_torque")
    assert k1 is not None and k2 is not None and th is not None
    return RobotController(
        kind="computed_torque", robot=robot, gains={"K1": k1, "K2": k2}, theta=th
    )


def _mass_eigenvalue_min(robot: Manipulator, vertices: np.ndarray, seed: int) -> float:
    """Smallest eigenvalue of ``M(q; theta)`` over the box vertices and sampled q."""
    dyn = robot.compile()
    n = robot.n
    rng = np.random.default_rng(seed)
    zero = np.zeros(n)
    best = np.inf
    for q in rng.uniform(-np.pi, np.pi, (_PD_SAMPLES, n)):
        base = dyn.regressor(q, zero, zero)
        cols = [dyn.regressor(q, zero, np.eye(n)[j]) - base for j in range(n)]
        for th in vertices:
            mass = np.column_stack([c @ th for c in cols])
            best = min(best, float(np.linalg.eigvalsh((mass + mass.T) / 2)[0]))
    return best


def craig(
    robot: Manipulator,
    *,
    K1: Any,
    K2: Any,
    Gamma: Any,
    theta0: Sequence[float] | None = None,
    Q: Any = 1.0,
    bounds: Any = None,
) -> RobotController:
    """Adaptive inverse dynamics of Craig et al. (6.2.6)-(6.2.10).

    ``u = Mhat (q_d'' - K1 e' - K2 e) + Chat q' + ghat`` (6.2.6) gives the error
    model ``e'' + K1 e' + K2 e = Mhat^-1 Y(q, q', q'') theta_tilde = phi theta_tilde``
    (6.2.7)-(6.2.8); the law (6.2.9) ``theta_hat' = -Gamma^-1 phi^T B^T P (e, e')``
    with ``A1^T P + P A1 = -Q`` (6.2.10) gives ``V = (e, e')^T P (e, e') +
    theta_tilde^T Gamma theta_tilde`` with ``V' = -(e, e')^T Q (e, e')``. It needs the
    joint acceleration q'' (measured: the simulated plant's) and Mhat invertible.

    Projection. With ``bounds`` every estimate is kept in the box ``lo <= theta_hat
    <= hi``: a component at a face stops moving outwards. For a diagonal Gamma and a
    true theta inside the box this only removes terms of V' that are <= 0, so
    ``V' <= -(e, e')^T Q (e, e')`` still holds. The box must keep Mhat positive
    definite: M(q; theta) is linear in theta, so its smallest eigenvalue is concave
    in theta and its minimum over the box is at a vertex; the factory evaluates it
    at every vertex for 256 seeded random q and refuses a box where it is not
    positive (a sampled check in q: for the planar 2-link arm M depends on q2 only).

    Parameters
    ----------
    robot
        The manipulator.
    K1, K2
        Velocity and position gains (k1, k2 of (6.2.6)): numbers (times I) or SPD matrices.
    Gamma
        The adaptation metric of (6.2.9) (the law uses Gamma^-1): SPD, diagonal with bounds.
    theta0
        Initial estimates of the base parameters (default: the true values).
    Q
        Right-hand side of (6.2.10), 2n x 2n SPD (default I).
    bounds
        ``[[lo_1, hi_1], ...]``, one pair per base parameter, or None (no projection).

    Returns
    -------
    RobotController

    Raises
    ------
    OptionsError
        With every problem of the options (a box that lets Mhat lose definiteness,
        theta0 outside the box, a non-diagonal Gamma with bounds).

    Examples
    --------
    >>> from adaptrack.robots import load_robot
    >>> c = craig(load_robot("arm2_ex6_4_1"), K1=20, K2=100, Gamma=1.0)
    >>> c.gains["P"].shape, c.adaptive
    ((4, 4), True)
    """
    from ..synthesis._reference_model import lyapunov_solution

    _check_robot(robot, "craig")
    problems: list[str] = []
    n, r = robot.n, len(robot.base_parameters.names)
    k1 = spd_matrix("K1", K1, n, problems)
    k2 = spd_matrix("K2", K2, n, problems)
    gamma = spd_matrix("Gamma", Gamma, r, problems)
    q = spd_matrix("Q", Q, 2 * n, problems)
    th = _estimates(robot, theta0, "theta0", problems)
    A1 = _error_matrices(k1, k2, problems) if k1 is not None and k2 is not None else None
    box = None
    if bounds is not None:
        box = _box(robot, bounds, problems)
        if gamma is not None and np.max(np.abs(gamma - np.diag(np.diag(gamma)))) > 0:
            problems.append(
                "Gamma must be diagonal with bounds (the box projection acts per parameter)"
            )
        if box is not None and th is not None and np.any((th < box[0]) | (th > box[1])):
            problems.append(f"theta0 {th.tolist()} must lie inside the bounds")
    if problems:
        raise OptionsError(problems, method="craig")
    assert k1 is not None and k2 is not None and gamma is not None and q is not None
    assert th is not None and A1 is not None
    P = lyapunov_solution(A1, q)
    gains = {"K1": k1, "K2": k2, "Gamma": gamma, "Q": q, "P": P}
    return RobotController(kind="craig", robot=robot, gains=gains, theta=th, bounds=box)


def _box(
    robot: Manipulator, bounds: Any, problems: list[str]
) -> tuple[np.ndarray, np.ndarray] | None:
    r = len(robot.base_parameters.names)
    try:
        arr = np.array(bounds, dtype=float)
    except (TypeError, ValueError):
        arr = np.empty(0)
    if arr.shape != (r, 2) or not np.all(np.isfinite(arr)) or np.any(arr[:, 0] >= arr[:, 1]):
        problems.append(
            f"bounds must be {r} pairs [lo, hi] with lo < hi (one per base parameter "
            f"{', '.join(robot.base_parameters.names)}); got {bounds!r}"
        )
        return None
    lo, hi = arr[:, 0].copy(), arr[:, 1].copy()
    vertices = np.array(list(itertools.product(*arr)))
    lam = _mass_eigenvalue_min(robot, vertices, seed=20260601)
    if lam <= 0:
        problems.append(
            f"bounds must keep Mhat positive definite; at a vertex of the box the smallest "
            f"eigenvalue of Mhat(q) is {lam:.6g}: narrow the box"
        )
        return None
    return lo, hi


def slotine_li(
    robot: Manipulator,
    *,
    Lambda: Any,
    K_D: Any,
    Gamma: Any,
    theta0: Sequence[float] | None = None,
) -> RobotController:
    """Slotine-Li's passivity-based adaptive law, over the base parameters.

    ``s = e' + Lambda e``, ``qr' = q_d' - Lambda e``, ``qr'' = q_d'' - Lambda e'``,
    ``u = Y(q, q', qr', qr'') theta_hat - K_D s`` with ``Y theta = M qr'' + C(q, q')
    qr' + g`` (Christoffel C), ``theta_hat' = -Gamma Y^T s``. Then ``M s' + C s +
    K_D s = Y theta_tilde`` and, as ``M' - 2C`` is skew, ``V = 1/2 s^T M s + 1/2
    theta_tilde^T Gamma^-1 theta_tilde`` has ``V' = -s^T K_D s``.

    Parameters
    ----------
    robot
        The manipulator.
    Lambda, K_D
        The sliding-surface and damping gains: numbers (times I) or SPD n x n matrices.
    Gamma
        The adaptation gain (SPD r x r; V uses Gamma^-1).
    theta0
        Initial estimates of the base parameters (default: the true values).

    Returns
    -------
    RobotController

    Raises
    ------
    OptionsError
        With every problem of the options.

    Examples
    --------
    >>> from adaptrack.robots import load_robot
    >>> c = slotine_li(load_robot("arm2_ex6_4_1"), Lambda=5, K_D=20, Gamma=1, theta0=[0] * 6)
    >>> c.theta.tolist(), c.gains["Gamma"].shape
    ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0], (6, 6))
    """
    _check_robot(robot, "slotine_li")
    problems: list[str] = []
    n, r = robot.n, len(robot.base_parameters.names)
    lam = spd_matrix("Lambda", Lambda, n, problems)
    kd = spd_matrix("K_D", K_D, n, problems)
    gamma = spd_matrix("Gamma", Gamma, r, problems)
    th = _estimates(robot, theta0, "theta0", problems)
    if problems:
        raise OptionsError(problems, method="slotine_li")
    assert lam is not None and kd is not None and gamma is not None and th is not None
    gains = {"Lambda": lam, "K_D": kd, "Gamma": gamma}
    return RobotController(kind="slotine_li", robot=robot, gains=gains, theta=th)


def _factory(law: Any) -> Any:
    """The registry's ``factory(robot, analysis=None, **options)`` around a robot law."""

    def factory(robot: Any, analysis: Any = None, **options: Any) -> Any:
        return law(robot, **options)

    return factory


def _register() -> None:
    """The three laws in the synthesis method registry (scenario files name them)."""
    from ..synthesis import Method, MethodOption, register_method

    def gain(name: str, why: str) -> MethodOption:
        return MethodOption(name=name, kind="matrix", required=why)

    register_method(
        Method(
            name="computed_torque",
            factory=_factory(computed_torque),
            options=(
                gain("K1", "the velocity gain of (6.2.4)"),
                gain("K2", "the position gain of (6.2.4)"),
                MethodOption(name="theta", kind="estimate"),
            ),
            adaptive=False,
            estimate="theta",
            summary="computed torque (6.2.4) with fixed estimates",
        )
    )
    register_method(
        Method(
            name="craig",
            factory=_factory(craig),
            options=(
                gain("K1", "k1 of (6.2.6)"),
                gain("K2", "k2 of (6.2.6)"),
                gain("Gamma", "the law (6.2.9) uses Gamma^-1"),
                MethodOption(name="Q", kind="matrix"),
                MethodOption(name="theta0", kind="estimate"),
                MethodOption(name="bounds", kind="value"),
            ),
            adaptive=True,
            estimate="theta0",
            metric="inverse",
            summary="adaptive inverse dynamics of Craig et al. (6.2.6)-(6.2.10)",
        )
    )
    register_method(
        Method(
            name="slotine_li",
            factory=_factory(slotine_li),
            options=(
                gain("Lambda", "the sliding surface s = e' + Lambda e"),
                gain("K_D", "the damping term -K_D s"),
                gain("Gamma", "the law theta_hat' = -Gamma Y^T s"),
                MethodOption(name="theta0", kind="estimate"),
            ),
            adaptive=True,
            estimate="theta0",
            metric="direct",
            summary="Slotine-Li passivity-based adaptive law",
        )
    )


_register()
