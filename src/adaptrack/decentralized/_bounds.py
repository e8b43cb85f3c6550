"""Interconnection bounds ``||h_i|| <= sum_j xi_ij ||y_j||`` (8.2.10) and the forms of
Theorems 8.2.2-8.2.3: given by the user, exact for linear interconnections (Corollary 8.2.2),
or estimated on a stated ball by numerical maximisation (marked as an estimate).

Where ``h_i`` is written in an output ``y_j`` the bound is in ``||y_j||``; where it uses the
states of ``S_j`` directly, it is in ``||x_j||`` (``C_j`` replaced by the identity in (8.2.12),
which is what the proof of Theorem 8.2.1 uses: ``||xi_ij y_j|| <= ||xi_ij C_j|| ||x_j||``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp
from scipy.optimize import minimize

from ._checks import Check
from ._system import InterconnectedSystem

__all__ = ["InterconnectionBounds", "estimate_gain", "growth_checks", "interconnection_bounds"]

_SAMPLES = 2000
_POLISH = 5


@dataclass(frozen=True, kw_only=True)
class InterconnectionBounds:
    """The coefficients of (8.2.10) and how each was obtained.

    Attributes
    ----------
    xi
        N x N array, ``xi[i, j]`` bounds the part of ``h_i`` driven by ``S_j``.
    in_states
        N x N booleans: True where the bound is in ``||x_j||`` rather than ``||y_j||``.
    method
        N x N strings: ``"none"``, ``"given"``, ``"exact"``, ``"estimate"`` or
        ``"linear growth estimate"`` (non-separable ``h_i``, Theorem 8.2.2).
    region
        Radius of the ball on which estimates hold.
    seed
        Seed of the random samples of the estimates.
    checks
        One verdict per subsystem.
    """

    xi: np.ndarray
    in_states: np.ndarray
    method: tuple[tuple[str, ...], ...]
    region: float
    seed: int
    checks: tuple[Check, ...]


def estimate_gain(
    expr: sp.Matrix,
    variables: tuple[sp.Symbol, ...],
    *,
    region: float,
    time: sp.Symbol | None = None,
    horizon: float = 0.0,
    seed: int = 0,
    jacobian: bool = False,
) -> tuple[float, bool]:
    """``sup ||E(v, t)|| / ||v||`` over ``0 < ||v|| <= region`` (or ``sup ||dE/dv||``).

    Exact (the spectral norm of the constant coefficient) when ``E`` is linear in ``v`` and
    does not depend on ``t``; otherwise the maximum over seeded random samples of the ball
    (and of ``t`` in ``[0, horizon]``), polished by Nelder-Mead from the best samples. An
    estimate is a lower bound of the true supremum up to the optimiser's accuracy.

    Parameters
    ----------
    expr
        Column vector ``E(v, t)``.
    variables
        The variables ``v``.
    region
        Radius of the ball.
    time
        The time symbol, when ``E`` may depend on it.
    horizon
        Time interval ``[0, horizon]`` of the maximisation.
    seed
        Seed of the samples.
    jacobian
        Bound the Jacobian ``||dE/dv||`` (Lipschitz constant, (8.2.20)) instead of the ratio.

    Returns
    -------
    tuple
        ``(value, exact)``.

    Examples
    --------
    >>> y = sp.Symbol("y", real=True)
    >>> value, exact = estimate_gain(sp.Matrix([y + y**3 / 3]), (y,), region=2.0)
    >>> round(value, 6), exact   # closed form 1 + r**2 / 3 at r = 2
    (2.333333, False)
    """
    E = sp.Matrix(expr)
    v = list(variables)
    J = E.jacobian(v)
    tv = time is not None and time in E.free_symbols
    if not (J.free_symbols & set(v)) and not tv:
        M = np.array(J.tolist(), dtype=float)
        if not jacobian and any(e != 0 for e in E.subs({s: 0 for s in v})):
            return np.inf, True
        return float(np.linalg.norm(M, 2)) if M.size else 0.0, True
    tsym = time if time is not None else sp.Dummy("t")
    target = J if jacobian else E
    f = sp.lambdify([v, tsym], list(target), modules="numpy")
    d, rows, cols = len(v), target.rows, target.cols
    rng = np.random.default_rng(seed)

    def value(V: np.ndarray, T: np.ndarray) -> np.ndarray:
        out = f(list(V.T), T)
        vals = np.stack([np.broadcast_to(np.asarray(o, dtype=float), T.shape) for o in out], -1)
        if jacobian:
            return np.linalg.norm(vals.reshape(-1, rows, cols), 2, axis=(1, 2))
        return np.linalg.norm(vals, axis=1) / np.linalg.norm(V, axis=1)

    direction = rng.standard_normal((_SAMPLES, d))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    radius = region * rng.uniform(0, 1, _SAMPLES) ** (1 / d)
    # the ratio's supremum is often its limit at 0 or at the boundary: sample both on purpose
    radius[: _SAMPLES // 10] = region * 1e-6
    radius[_SAMPLES // 10 : _SAMPLES // 5] = region
    V = direction * radius[:, None]
    T = rng.uniform(0, horizon, _SAMPLES) if tv else np.zeros(_SAMPLES)
    vals = value(V, T)
    best = float(np.max(vals))

    def negative(z: np.ndarray) -> float:
        p, t = z[:d], (np.clip(z[d], 0, horizon) if tv else 0.0)
        norm = np.linalg.norm(p)
        if norm > region:
            p = p * (region / norm)
        if norm == 0 and not jacobian:  # the ratio is undefined at 0, the Jacobian is not
            return 0.0
        return -float(value(p[None, :], np.array([t]))[0])

    for k in np.argsort(vals)[-_POLISH:]:
        z0 = np.append(V[k], T[k]) if tv else V[k]
        res = minimize(negative, z0, method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-12})
        best = max(best, -float(res.fun))
    return best, False


def interconnection_bounds(
    system: InterconnectedSystem,
    h: tuple[sp.ImmutableMatrix | None, ...],
    *,
    horizon: float = 10.0,
    seed: int = 0,
) -> InterconnectionBounds:
    """The coefficients ``xi_ij`` of (8.2.10) for the matched interconnections ``h``.

    User-given ``system.xi`` wins. Otherwise ``h_i`` is split into additive terms; when each
    term involves one subsystem ``S_j`` (the form (8.2.21)-(8.2.22) of Corollary 8.2.1),
    ``xi_ij`` bounds the sum of the terms in ``S_j``; when a term mixes subsystems, the linear
    growth bound ``||h_i|| <= L_i ||y||`` of Theorem 8.2.2 gives ``xi_ij = L_i`` for every
    ``S_j`` involved (``||y|| <= sum_j ||y_j||``).

    Parameters
    ----------
    system
        The interconnected system (``system.region`` is the radius of the estimates).
    h
        The matched interconnections from :func:`matched_interconnections`.
    horizon
        Time interval of the maximisation for time-varying interconnections.
    seed
        Seed of the random samples.
    """
    n = system.n_subsystems
    in_states = np.zeros((n, n), dtype=bool)
    xi = np.zeros((n, n))
    method = [["none"] * n for _ in range(n)]
    checks = []
    outs = [[sp.Symbol(y, real=True) for y in s.output_names] for s in system.subsystems]
    names = [s.name for s in system.subsystems]
    states = [set(s.states) for s in system.subsystems]
    # which subsystem a state or output symbol belongs to (one pass, not N per h_i)
    owner = {v: j for j, s in enumerate(system.subsystems) for v in (*s.states, *outs[j])}
    for i, hi in enumerate(h):
        name = system.subsystems[i].name
        if hi is None:
            checks.append(
                Check(
                    name="bounds",
                    subsystem=name,
                    verdict="fails",
                    reason="no matched h_i (Assumption 8.2.1 fails)",
                )
            )
            continue
        # the variables of S_j in h_i: its outputs, or its states if h_i uses them directly
        hi = sp.Matrix(hi)
        used = hi.free_symbols
        variables: dict[int, tuple[sp.Symbol, ...]] = {}
        for j in sorted({owner[v] for v in used if v in owner}):
            if used & states[j]:
                sub = {y: system.output_map[y] for y in outs[j]}
                hi = hi.xreplace(sub)
                variables[j] = system.subsystems[j].states
                in_states[i, j] = True
            elif used & set(outs[j]):
                variables[j] = tuple(outs[j])
        if system.xi is not None:
            xi[i] = system.xi[i]
            method[i] = ["given" if x else "none" for x in system.xi[i]]
            # a given bound cannot be zero for a subsystem that h_i depends on
            missing = [names[j] for j in variables if system.xi[i][j] == 0]
            checks.append(
                Check(
                    name="bounds",
                    subsystem=name,
                    verdict="fails" if missing else "holds",
                    reason=f"h_i depends on {missing} but the given xi_ij are 0"
                    if missing
                    else f"given by the user (not verified): xi_i = {list(system.xi[i])}",
                )
            )
            continue
        var_owner = {v: j for j, vs in variables.items() for v in vs}
        parts: dict[int, list[list[sp.Expr]]] = {j: [[] for _ in range(hi.rows)] for j in variables}
        mixed, free = False, False
        for r in range(hi.rows):
            for term in sp.Add.make_args(hi[r]):
                js = {var_owner[v] for v in term.free_symbols if v in var_owner}
                if not js and term != 0:
                    free = True
                elif len(js) > 1:
                    mixed = True
                elif js:
                    parts[js.pop()][r].append(term)
        if free:
            checks.append(
                Check(
                    name="bounds",
                    subsystem=name,
                    verdict="fails",
                    reason=f"h_i = {list(hi)} has a term that does not vanish at y = 0: no bound "
                    "of the form (8.2.10); move the offset into the subsystem's equilibrium",
                )
            )
            continue
        if mixed:
            allv = tuple(v for j in sorted(variables) for v in variables[j])
            L, _ = estimate_gain(
                hi, allv, region=system.region, time=system.time, horizon=horizon, seed=seed
            )
            for j in variables:
                xi[i, j], method[i][j] = L, "linear growth estimate"
            checks.append(
                Check(
                    name="bounds",
                    subsystem=name,
                    verdict="estimate",
                    reason=f"h_i mixes subsystems {[names[j] for j in sorted(variables)]}: "
                    f"linear growth (8.2.19) "
                    f"L_i = {L:.4g} on the ball of radius {system.region:g}, used as xi_ij",
                )
            )
            continue
        notes = []
        exact_all = True
        for j, rows in parts.items():
            E = sp.Matrix([sp.Add(*terms) for terms in rows])
            value, exact = estimate_gain(
                E, variables[j], region=system.region, time=system.time, horizon=horizon, seed=seed
            )
            xi[i, j], method[i][j] = value, "exact" if exact else "estimate"
            exact_all &= exact
            notes.append(f"xi_{i + 1}{j + 1} = {value:.4g}")
        verdict = "holds" if exact_all else "estimate"
        where = "" if exact_all else f" (estimated on the ball of radius {system.region:g})"
        reason = ", ".join(notes) + where if notes else "no interconnection"
        checks.append(Check(name="bounds", subsystem=name, verdict=verdict, reason=reason))
    return InterconnectionBounds(
        xi=xi,
        in_states=in_states,
        method=tuple(tuple(m) for m in method),
        region=float(system.region),
        seed=seed,
        checks=tuple(checks),
    )


def growth_checks(
    system: InterconnectedSystem,
    h: tuple[sp.ImmutableMatrix | None, ...],
    *,
    horizon: float = 10.0,
    seed: int = 0,
) -> tuple[Check, ...]:
    """The linear-growth form (8.2.19) and the Lipschitz form (8.2.20) of every ``h_i``.

    ``L_i = sup ||h_i(y, t)|| / ||y||`` (Theorem 8.2.2) and ``L = sup ||dh_i/dy||`` with
    ``h_i(0, t) = 0`` (Theorem 8.2.3), over the ball of radius ``system.region`` in the stacked
    outputs (states where ``h_i`` uses them); exact for linear ``h_i``, estimated otherwise.

    Parameters
    ----------
    system
        The interconnected system.
    h
        The matched interconnections from :func:`matched_interconnections`.
    horizon
        Time interval of the maximisation for time-varying interconnections.
    seed
        Seed of the random samples.
    """
    checks = []
    outs = {sp.Symbol(y, real=True) for s in system.subsystems for y in s.output_names}
    for s, hi in zip(system.subsystems, h, strict=True):
        if hi is None:
            for name in ("linear growth", "lipschitz"):
                checks.append(
                    Check(
                        name=name,
                        subsystem=s.name,
                        verdict="not applicable",
                        reason="no matched h_i",
                    )
                )
            continue
        hi = sp.Matrix(hi)
        if hi.free_symbols & set(system.states):
            hi = hi.xreplace(system.output_map)
        v = tuple(sorted(hi.free_symbols & (outs | set(system.states)), key=str))
        if not v:
            ok = hi.is_zero_matrix
            for name in ("linear growth", "lipschitz"):
                checks.append(
                    Check(
                        name=name,
                        subsystem=s.name,
                        verdict="holds" if ok else "fails",
                        reason="h_i = 0" if ok else f"h_i = {list(hi)} does not vanish at y = 0",
                    )
                )
            continue
        at_zero = hi.subs({x: 0 for x in v})
        zero = all(sp.simplify(e) == 0 for e in at_zero)
        for name, jac in (("linear growth", False), ("lipschitz", True)):
            if not zero:
                checks.append(
                    Check(
                        name=name,
                        subsystem=s.name,
                        verdict="fails",
                        reason=f"h_i(0, t) = {list(at_zero)} != 0",
                    )
                )
                continue
            L, exact = estimate_gain(
                hi,
                v,
                region=system.region,
                time=system.time,
                horizon=horizon,
                seed=seed,
                jacobian=jac,
            )
            form = (
                "(8.2.20): ||h_i(y) - h_i(y')|| <= L ||y - y'||"
                if jac
                else ("(8.2.19): ||h_i|| <= L_i ||y||")
            )
            where = "" if exact else f" (estimate on the ball of radius {system.region:g})"
            checks.append(
                Check(
                    name=name,
                    subsystem=s.name,
                    verdict="holds" if exact else "estimate",
                    reason=f"{form} with L = {L:.4g}{where}",
                )
            )
    return tuple(checks)
