"""Decentralized stabilization (thesis §8.2, Theorem 8.2.1 as corrected in docs/errata.md).

For each subsystem, from its own data only::

    (A_i + alpha I)^T P_i + P_i (A_i + alpha I) - P_i B_i B_i^T P_i + w I = -P_i'   (8.2.8)
    k_i = -1/2 rho_i B_i^T P_i                                                     (8.2.11)
    rho_i >= 1 + sum_j ||xi_ij C_j||^2                                              (8.2.12)

with ``w >= N``. Then ``V = sum_i x_i^T P_i x_i`` satisfies ``V' <= -2 alpha V`` and every
solution ``||x(t)|| <= sqrt(delta / theta) ||x(0)|| e^{-alpha t}`` with
``theta = min_i theta_i``, ``delta = max_i delta_i`` of (8.2.9) (the corrected (8.2.18)).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp

from .._errors import ModelError
from ._bounds import InterconnectionBounds, interconnection_bounds
from ._checks import Check, check_controllability, matched_interconnections
from ._riccati import RiccatiSolution, solve_algebraic_many, solve_differential
from ._system import InterconnectedSystem

__all__ = ["DecentralizedDesign", "LocalGain", "design_decentralized"]


@dataclass(frozen=True, kw_only=True)
class LocalGain:
    """The local controller ``u_i = k_i x_i`` of one subsystem and its Riccati certificate.

    Attributes
    ----------
    name
        The subsystem.
    A, B, C
        Its matrices (at ``t = 0`` when time-varying).
    K, P
        The gain (8.2.11) and the Riccati solution (8.2.8) (at ``t = 0`` when time-varying).
    rho
        The scalar of (8.2.12).
    theta, delta
        The bounds (8.2.9) of ``P_i(t)``.
    residual
        Relative residual of the algebraic Riccati equation (``None`` when time-varying).
    riccati
        ``P_i(t)`` of a time-varying subsystem (``None`` when constant).
    """

    name: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    K: np.ndarray
    P: np.ndarray
    rho: float
    theta: float
    delta: float
    residual: float | None
    riccati: RiccatiSolution | None

    def P_at(self, t: float) -> np.ndarray:
        """``P_i(t)``.

        Parameters
        ----------
        t
            Time.
        """
        return self.P if self.riccati is None else self.riccati(t)

    def P_dot(self, t: float) -> np.ndarray:
        """``P_i'(t)`` (zero for a constant subsystem).

        Parameters
        ----------
        t
            Time.
        """
        return np.zeros_like(self.P) if self.riccati is None else self.riccati.derivative(t)


@dataclass(frozen=True, kw_only=True)
class DecentralizedDesign:
    """Local gains for every subsystem and the certificate of Theorem 8.2.1.

    Attributes
    ----------
    system
        The interconnected system.
    alpha
        The prescribed degree of stability.
    w
        The Riccati weight (``w >= N``).
    local
        One :class:`LocalGain` per subsystem.
    h
        The matched interconnections ``h_i`` of (8.2.7).
    bounds
        The coefficients of (8.2.10) and how each was found.
    zeta
        ``zeta[i, j] = sup_t ||xi_ij C_j(t)||``, the coefficients used in (8.2.12).
    theta, delta
        ``min_i theta_i`` and ``max_i delta_i``.
    bound_constant
        ``sqrt(delta / theta)``: ``||x(t)|| <= bound_constant ||x(0)|| e^{-alpha t}``.
    horizon
        End of the certified interval for a time-varying system (``inf`` when constant).
    checks
        Matching, controllability and bound verdicts.
    """

    system: InterconnectedSystem
    alpha: float
    w: float
    local: tuple[LocalGain, ...]
    h: tuple[sp.ImmutableMatrix, ...]
    bounds: InterconnectionBounds
    zeta: np.ndarray
    theta: float
    delta: float
    bound_constant: float
    horizon: float
    checks: tuple[Check, ...]

    def envelope(self, t: np.ndarray, x0_norm: float) -> np.ndarray:
        """The certified bound ``sqrt(delta / theta) ||x(0)|| e^{-alpha t}`` (corrected (8.2.18)).

        Parameters
        ----------
        t
            Times.
        x0_norm
            ``||x(0)||``.
        """
        return self.bound_constant * x0_norm * np.exp(-self.alpha * np.asarray(t, dtype=float))

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready summary (the keys of ``adaptrack decentralized --format json``)."""
        return {
            "system": self.system.name,
            "alpha": self.alpha,
            "w": self.w,
            "subsystems": [
                {
                    "name": g.name,
                    "A": g.A.tolist(),
                    "B": g.B.tolist(),
                    "C": g.C.tolist(),
                    "K": g.K.tolist(),
                    "P": g.P.tolist(),
                    "rho": g.rho,
                    "theta": g.theta,
                    "delta": g.delta,
                    "riccati_residual": g.residual,
                }
                for g in self.local
            ],
            "matching": [
                {"subsystem": c.subsystem, "verdict": c.verdict, "h": [str(e) for e in h]}
                for c, h in zip(
                    (c for c in self.checks if c.name == "matching"), self.h, strict=True
                )
            ],
            "xi": self.bounds.xi.tolist(),
            "xi_method": [list(m) for m in self.bounds.method],
            "xi_in_states": self.bounds.in_states.tolist(),
            "region": self.bounds.region,
            "zeta": self.zeta.tolist(),
            "theta": self.theta,
            "delta": self.delta,
            "bound_constant": self.bound_constant,
            "bound": f"||x(t)|| <= {self.bound_constant:.6g} ||x(0)|| exp(-{self.alpha:g} t)",
            "horizon": None if np.isinf(self.horizon) else self.horizon,
            "checks": [
                {"name": c.name, "subsystem": c.subsystem, "verdict": c.verdict, "reason": c.reason}
                for c in self.checks
            ],
        }


def _matrix_at(m: sp.ImmutableMatrix, time: sp.Symbol):
    if time not in m.free_symbols:
        value = np.array(m.tolist(), dtype=float).reshape(m.shape)
        return lambda t: value
    f = sp.lambdify(time, m, modules="numpy")
    return lambda t: np.asarray(f(t), dtype=float).reshape(m.shape)


def _sup_norm(m: sp.ImmutableMatrix, time: sp.Symbol, horizon: float) -> float:
    at = _matrix_at(m, time)
    grid = np.linspace(0.0, horizon, 501) if time in m.free_symbols else [0.0]
    return max(float(np.linalg.norm(at(t), 2)) for t in grid)


def design_decentralized(
    system: InterconnectedSystem,
    *,
    alpha: float,
    w: float | None = None,
    horizon: float = 10.0,
    extension: float = 10.0,
    seed: int = 0,
) -> DecentralizedDesign:
    """Local gains with the prescribed degree of stability ``alpha`` (Theorem 8.2.1).

    Parameters
    ----------
    system
        An interconnected system of linear subsystems (8.2.1).
    alpha
        The prescribed degree of stability (> 0).
    w
        Riccati weight of (8.2.8); default and minimum ``N`` (docs/errata.md: the double sum
        of (8.2.16) closes only for ``w >= N``).
    horizon
        Certified interval ``[0, horizon]`` of a time-varying system, and the time range of
        bound estimates with time-varying interconnections.
    extension
        How far past ``horizon`` the backward Riccati integration of a time-varying subsystem
        starts.
    seed
        Seed of the random samples of the bound estimates.

    Returns
    -------
    DecentralizedDesign

    Raises
    ------
    ModelError
        Bad ``alpha`` or ``w``, a nonlinear subsystem, or a failed assumption (matching,
        controllability, an interconnection without a bound of the form (8.2.10)).

    Examples
    --------
    >>> from adaptrack.decentralized import load_system
    >>> d = design_decentralized(load_system("pair_sine"), alpha=1.0)
    >>> d.w, [round(g.rho, 3) for g in d.local]
    (2.0, [1.25, 1.16])
    """
    n = system.n_subsystems
    problems = []
    if isinstance(alpha, bool) or not isinstance(alpha, int | float) or not 0 < alpha < np.inf:
        problems.append(f"alpha must be a positive finite number; got {alpha!r}")
    w = float(n) if w is None else w
    if isinstance(w, bool) or not isinstance(w, int | float) or not n <= w < np.inf:
        problems.append(f"w must be a finite number >= N = {n} (docs/errata.md); got {w!r}")
    if not isinstance(horizon, int | float) or not 0 < horizon < np.inf:
        problems.append(f"horizon must be a positive finite number; got {horizon!r}")
    nonlinear = [s.name for s in system.subsystems if not s.is_linear]
    if nonlinear:
        problems.append(
            f"subsystems {nonlinear} are not of the linear form (8.2.1) (f_i = A_i(t) x_i, "
            "g_i = B_i(t), y_i = C_i(t) x_i); the design of §8.2 needs it"
        )
    if problems:
        raise ModelError(problems, model=system.name)
    h, checks = matched_interconnections(system)
    checks += check_controllability(system, horizon=horizon)
    failed = [f"{c.subsystem}: {c.name}: {c.reason}" for c in checks if not c.ok]
    if failed:
        raise ModelError(failed, model=system.name)
    bounds = interconnection_bounds(system, h, horizon=horizon, seed=seed)
    checks += bounds.checks
    failed = [f"{c.subsystem}: {c.name}: {c.reason}" for c in bounds.checks if not c.ok]
    if failed:
        raise ModelError(failed, model=system.name)
    time = system.time
    c_norm = np.array([_sup_norm(s.C, time, horizon) for s in system.subsystems])
    zeta = bounds.xi * np.where(bounds.in_states, 1.0, c_norm[None, :])
    rho = 1.0 + np.sum(zeta**2, axis=1)

    # the constant subsystems: one batched algebraic solve per block size; the others: one
    # backward differential Riccati integration each
    fa, fb, fc = (
        [_matrix_at(m, time) for m in mats]
        for mats in zip(*((s.A, s.g, s.C) for s in system.subsystems), strict=True)
    )
    A0 = [f(0.0) for f in fa]
    B0 = [f(0.0) for f in fb]
    varying = [time in (s.A.free_symbols | s.g.free_symbols) for s in system.subsystems]
    solved: dict[int, tuple[np.ndarray, float | None, RiccatiSolution | None]] = {}
    groups: dict[tuple[int, ...], list[int]] = {}
    for k in range(n):
        if varying[k]:
            tv_solution = solve_differential(
                fa[k],
                fb[k],
                alpha=float(alpha),
                w=float(w),
                horizon=float(horizon),
                extension=float(extension),
            )
            solved[k] = (tv_solution(0.0), None, tv_solution)
        else:
            groups.setdefault(A0[k].shape + B0[k].shape, []).append(k)
    for members in groups.values():
        P, res = solve_algebraic_many(
            np.stack([A0[k] for k in members]),
            np.stack([B0[k] for k in members]),
            alpha=float(alpha),
            w=float(w),
        )
        for k, Pk, rk in zip(members, P, res, strict=True):
            solved[k] = (Pk, float(rk), None)
    gains = []
    for k, s in enumerate(system.subsystems):
        P, residual, riccati = solved[k]
        if riccati is None:
            eig = np.linalg.eigvalsh(P)
            theta, delta = float(eig[0]), float(eig[-1])
        else:
            theta, delta = riccati.theta, riccati.delta
        gains.append(
            LocalGain(
                name=s.name,
                A=A0[k],
                B=B0[k],
                C=fc[k](0.0),
                K=-0.5 * rho[k] * B0[k].T @ P,
                P=P,
                rho=float(rho[k]),
                theta=theta,
                delta=delta,
                residual=residual,
                riccati=riccati,
            )
        )
    theta = min(g.theta for g in gains)
    delta = max(g.delta for g in gains)
    tv = any(g.riccati is not None for g in gains)
    return DecentralizedDesign(
        system=system,
        alpha=float(alpha),
        w=float(w),
        local=tuple(gains),
        h=tuple(hi for hi in h if hi is not None),
        bounds=bounds,
        zeta=zeta,
        theta=theta,
        delta=delta,
        bound_constant=float(np.sqrt(delta / theta)),
        horizon=float(horizon) if tv else np.inf,
        checks=tuple(checks),
    )
