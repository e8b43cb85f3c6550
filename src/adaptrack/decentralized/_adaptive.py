"""Decentralized adaptive control of interconnected pure-feedback subsystems (thesis §8.4).

Subsystems (8.4.1) ``x_i' = f_i(x_i, p_i) + g_i(x_i, p_i) u_i + H_i(x)``. Each local
controller is Algorithm I (:func:`adaptrack.synthesis.mrac`) on its own plant ``S_i^0``
(8.4.2), with the decentralized robust term (8.4.7) acting on the error coordinates
(docs/errata.md D8)::

    v_i = y_di^(n) + k_i^T e_i + kbar_i^T e_i,   kbar_i = -1/2 rho_i b^T P_i               (8.4.7)
    (A1_i + alpha I)^T P_i + P_i (A1_i + alpha I) - P_i b b^T P_i + w I = 0,  w >= N     (8.2.8)
    rho_i = 1 + sum_j xi_ij^2                                                     (8.4.14), D4

so the error model (8.4.8) is ``e_i' = (A1_i + b kbar_i^T) e_i + Y_xi ptilde_i + Y_pi ptilde_i'
+ b R_i``, with ``Lambda_i = (d yhat_i / d x_i) H_i = b R_i`` (Assumption 8.4.3), and
Algorithm I's laws (8.4.11)-(8.4.13) use ``A1_i + b kbar_i^T`` (that is Algorithm I with the
gains ``k_i + kbar_i``). Along every run each subsystem's
``V_i = e_i^T P1_i^{-1} e_i + ptilde_i^T Gamma_i ptilde_i`` is checked: its derivative without
the interconnection is Algorithm I's ``-e^T P1^{-1} (a0 I + (I + D)(I + D)^T) P1^{-1} e <= 0``,
and the interconnection adds ``dV_i/dx_i H_i`` (recorded). The closed loop of all subsystems
is one generated function (SymPy ``lambdify`` with common subexpressions) integrated by
SciPy's DOP853.
"""

from __future__ import annotations

import time as _time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from .._errors import ModelError
from ._riccati import solve_algebraic

__all__ = [
    "AdaptiveRun",
    "DecentralizedAdaptiveDesign",
    "bundled_subsystem_plants",
    "design_decentralized_adaptive",
    "load_subsystem_plant",
    "simulate_decentralized_adaptive",
]

_SLACK = 1e-8  # local V_i' <= 0: relative rounding slack (V_i' is evaluated, not integrated)


@dataclass(frozen=True, kw_only=True)
class DecentralizedAdaptiveDesign:
    """Algorithm I per subsystem plus the robust term (8.4.7), and the matching check.

    Attributes
    ----------
    plants
        The subsystems' plants ``S_i^0`` (8.4.2), with their unknown parameters.
    coupling
        ``H_i(x)``, one column per subsystem, in the stacked states of all plants.
    designs
        Algorithm I's :class:`~adaptrack.synthesis.Design` per subsystem, built with the
        gains ``k_i + kbar_i``.
    gains, robust_gains
        ``k_i`` (the tracking gains) and ``kbar_i`` of (8.4.7) (zeros when not robust).
    riccati
        ``P_i`` of (8.2.8) on ``(A1_i, b)`` (None when not robust).
    rho
        ``rho_i = 1 + sum_j xi_ij^2``.
    alpha, w, xi
        The prescribed rate, the Riccati weight (``w = N``) and the bounds (8.4.14).
    matched
        Assumption 8.4.3 per subsystem: ``(d yhat_i / d x_i) H_i`` vanishes in its first
        ``n_i - 1`` entries identically in ``x`` and ``phat_i``.
    """

    plants: tuple[Any, ...]
    coupling: tuple[sp.ImmutableMatrix, ...]
    designs: tuple[Any, ...]
    gains: tuple[np.ndarray, ...]
    robust_gains: tuple[np.ndarray, ...]
    riccati: tuple[np.ndarray | None, ...]
    rho: tuple[float, ...]
    alpha: float
    w: float
    xi: np.ndarray
    matched: tuple[bool, ...]


def design_decentralized_adaptive(
    plants: Sequence[Any],
    coupling: Sequence[Sequence[sp.Expr]],
    *,
    gains: Sequence[Sequence[float]],
    Gamma: float,
    a0: float,
    phat0: Sequence[Sequence[float]],
    alpha: float,
    xi: Sequence[Sequence[float]],
    robust: bool = True,
    P0: float = 1.0,
) -> DecentralizedAdaptiveDesign:
    """Local Algorithm I designs with the decentralized robust term (8.4.7) (Theorem 8.4.1).

    Parameters
    ----------
    plants
        One single-input, single-output plant per subsystem (8.4.2), of relative degree n_i,
        with distinct state names.
    coupling
        ``H_i(x)``, one expression per state of plant i, in the states of all plants.
    gains
        ``(k_1, ..., k_n)`` of each subsystem's tracking law (:func:`companion_gains`).
    Gamma, a0, P0
        Algorithm I's adaptation gain, ``a0`` and ``P1(0) = P0 I`` (the same for all).
    phat0
        Initial estimates per subsystem.
    alpha
        The prescribed degree of stability of (8.2.8).
    xi
        The bounds ``|R_i| <= sum_j xi_ij ||x_j||`` of (8.4.14), an N x N table.
    robust
        Add the robust term (8.4.7); False gives Algorithm I alone on each subsystem.

    Raises
    ------
    ModelError
        Plants that share names, a coupling of the wrong size or in unknown names, or a
        plant Algorithm I refuses.
    """
    from ..synthesis import mrac

    n_sub = len(plants)
    problems = []
    names = [str(x) for p in plants for x in (*p.states, *p.inputs)]
    if len(set(names)) != len(names):
        problems.append(f"the plants' state and input names must be distinct; got {names}")
    xi_ = np.asarray(xi, dtype=float)
    if xi_.shape != (n_sub, n_sub) or np.any(xi_ < 0):
        problems.append(f"xi must be a {n_sub} x {n_sub} table of numbers >= 0; got {xi!r}")
    if len(coupling) != n_sub or any(
        len(h) != p.n_states for h, p in zip(coupling, plants, strict=False)
    ):
        problems.append("coupling: give one expression per state of every plant")
    if len(gains) != n_sub or len(phat0) != n_sub:
        problems.append(f"gains and phat0: give one row per subsystem ({n_sub})")
    states = tuple(x for p in plants for x in p.states)
    H = tuple(sp.ImmutableMatrix([sp.sympify(e) for e in h]) for h in coupling)
    extra = {str(v) for h in H for v in h.free_symbols} - {str(x) for x in states}
    if extra:
        problems.append(f"coupling uses {sorted(extra)}, which are not states of the plants")
    if not 0 < alpha < np.inf:
        problems.append(f"alpha must be a positive finite number; got {alpha!r}")
    if problems:
        raise ModelError(problems)
    w = float(n_sub)  # docs/errata.md D1
    rho = 1.0 + np.sum(xi_**2, axis=1)
    designs, base, robust_k, P_all, matched = [], [], [], [], []
    for i, plant in enumerate(plants):
        k = np.asarray(gains[i], dtype=float)
        n = plant.n_states
        A1 = np.diag(np.ones(n - 1), 1)
        A1[-1, :] = k
        b = np.zeros((n, 1))
        b[-1, 0] = 1.0
        if robust:
            P = solve_algebraic(A1, b, alpha=float(alpha), w=w)
            kbar = -0.5 * rho[i] * (b.T @ P).ravel()
        else:
            P, kbar = None, np.zeros(n)
        d = mrac(plant, gains=list(k + kbar), Gamma=Gamma, P0=P0, a0=a0, phat0=list(phat0[i]))
        # Assumption 8.4.3: (d yhat / d x) H_i has only a last entry
        yhat = sp.ImmutableMatrix([e + sp.S.Zero for e in d.error]).xreplace(
            {s: 0 for s in d.reference_symbols}
        )
        Lam = yhat.jacobian(plant.states) * H[i]
        matched.append(all(sp.simplify(e) == 0 for e in Lam[:-1]))
        designs.append(d)
        base.append(k)
        robust_k.append(kbar)
        P_all.append(P)
    return DecentralizedAdaptiveDesign(
        plants=tuple(plants),
        coupling=H,
        designs=tuple(designs),
        gains=tuple(base),
        robust_gains=tuple(robust_k),
        riccati=tuple(P_all),
        rho=tuple(float(v) for v in rho),
        alpha=float(alpha),
        w=w,
        xi=xi_,
        matched=tuple(matched),
    )


@dataclass(frozen=True, kw_only=True)
class AdaptiveRun:
    """One run of the decentralized adaptive closed loop and its checks.

    Attributes
    ----------
    t, x, phat
        Output times, the stacked plant states and the estimates (per subsystem, stacked).
    e1
        Tracking errors ``y_i - y_di`` (columns: subsystems).
    V, V_dot_local, V_dot_coupling
        Per subsystem (columns): ``V_i``, its derivative without the interconnection and the
        interconnection's part ``dV_i/dx_i H_i``.
    coupling_ratio
        ``|R_i| / sum_j xi_ij ||x_j||`` per subsystem (columns), (8.4.14).
    status, reason
        ``"ok"``, ``"diverged"`` or ``"failed"`` and why.
    local_lyapunov_ok
        ``V_i' - dV_i/dx_i H_i <= 0`` (relative slack) for every subsystem at every time.
    seconds
        Wall time of the compilation and integration.
    """

    t: np.ndarray
    x: np.ndarray
    phat: np.ndarray
    e1: np.ndarray
    V: np.ndarray
    V_dot_local: np.ndarray
    V_dot_coupling: np.ndarray
    coupling_ratio: np.ndarray
    status: str
    reason: str
    local_lyapunov_ok: bool
    seconds: float


def simulate_decentralized_adaptive(
    design: DecentralizedAdaptiveDesign,
    references: Sequence[Any],
    x0: Sequence[float] | np.ndarray,
    *,
    t_end: float,
    samples: int = 1001,
    rtol: float = 1e-9,
    atol: float = 1e-11,
) -> AdaptiveRun:
    """Simulate the interconnected closed loop (8.4.1) with every local adaptive controller.

    Parameters
    ----------
    design
        From :func:`design_decentralized_adaptive`.
    references
        ``y_di(t)`` per subsystem, SymPy expressions in :data:`adaptrack.synthesis.TIME`.
    x0
        The stacked initial plant state.
    t_end
        End time.
    samples
        Number of output times.
    rtol, atol
        Tolerances of DOP853.

    Returns
    -------
    AdaptiveRun
        A diverging run is a result with its status and reason.
    """
    from ..synthesis import TIME

    start = _time.perf_counter()
    x0_ = np.asarray(x0, dtype=float)
    n_x = sum(p.n_states for p in design.plants)
    if x0_.shape != (n_x,) or len(references) != len(design.plants):
        raise ModelError(
            f"x0 must have {n_x} entries and references {len(design.plants)}; got "
            f"{x0_.shape[0] if x0_.ndim else 0} and {len(references)}"
        )
    states = [x for p in design.plants for x in p.states]
    ctrl, ctrl0, rhs_x, rhs_c, V, Vloc, Vcpl, e1, R, phat_idx = (
        [],
        [],
        [],
        [],
        [],
        [],
        [],
        [],
        [],
        [],
    )
    for i, (plant, d, H) in enumerate(
        zip(design.plants, design.designs, design.coupling, strict=True)
    ):
        n = plant.n_states
        ref = [sp.sympify(references[i])]
        for _ in range(n):
            ref.append(sp.diff(ref[-1], TIME))
        c = [sp.Symbol(f"s{i}_{s}", real=True) for s in d.controller_states]
        sub: dict[sp.Basic, Any] = dict(zip(d.controller_states, c, strict=True))
        sub.update(zip(d.reference_symbols, ref, strict=True))
        sub.update(zip(d.gain_symbols, (sp.Float(v) for v in d.gain_values), strict=True))
        sub.update(
            zip(plant.parameter_symbols, (sp.Float(v) for v in plant.true_values), strict=True)
        )
        sub.update({s: sp.Float(v) for s, v in plant.constants})
        u = d.control.xreplace(sub)
        sub_u = dict(zip(plant.inputs, u, strict=True))
        f_local = sp.ImmutableMatrix(plant.rhs).xreplace(sub).xreplace(sub_u)
        c_dot = d.controller_rhs.xreplace(sub).xreplace(sub_u)
        Vi = d.lyapunov.xreplace(sub)
        grad_x = [Vi.diff(x) for x in plant.states]
        dV_local = sum(g * fx for g, fx in zip(grad_x, f_local, strict=True))
        dV_local += sum(Vi.diff(ci) * cd for ci, cd in zip(c, c_dot, strict=True))
        dV_local += Vi.diff(TIME)
        ctrl += c
        ctrl0 += list(d.controller_init)
        rhs_x += list(f_local + H)
        rhs_c += list(c_dot)
        V.append(Vi)
        Vloc.append(dV_local)
        Vcpl.append(sum(g * h for g, h in zip(grad_x, H, strict=True)))
        e1.append(plant.outputs[0] - ref[0])
        R.append(H[-1])
        a, b = d.estimate_slice
        phat_idx += [len(ctrl) - len(c) + k for k in range(a, b)]
    X = [*states, *ctrl]
    field = sp.lambdify([TIME, X], [*rhs_x, *rhs_c], modules="numpy", cse=True)
    outputs = sp.lambdify([TIME, X], [*V, *Vloc, *Vcpl, *e1, *R], modules="numpy", cse=True)

    def f(t: float, z: np.ndarray) -> np.ndarray:
        return np.asarray(field(t, z), dtype=float)

    limit = 1e6

    def escape(t: float, z: np.ndarray) -> float:
        return limit - float(np.max(np.abs(z)))

    escape.terminal = True  # type: ignore[attr-defined]
    z0 = np.concatenate([x0_, np.asarray(ctrl0, dtype=float)])
    t_eval = np.linspace(0.0, t_end, samples)
    sol = solve_ivp(
        f, (0.0, t_end), z0, method="DOP853", t_eval=t_eval, rtol=rtol, atol=atol, events=escape
    )
    if sol.status == 1:
        status, reason = "diverged", f"|state| reached {limit:g} at t = {sol.t_events[0][0]:.4g}"
    elif sol.status < 0:
        status, reason = "failed", f"integrator: {sol.message}"
    else:
        status, reason = "ok", "reached t_end"
    T, Z = sol.t, sol.y.T
    m, N = len(T), len(design.plants)
    out = np.array(
        [np.asarray(outputs(tk, zk), dtype=float).ravel() for tk, zk in zip(T, Z, strict=True)]
    )
    out = out.reshape(m, 5, N)
    Vv, Vl, Vc, E1, Rv = (out[:, k, :] for k in range(5))
    off = np.cumsum([0, *(p.n_states for p in design.plants)])
    norms = np.column_stack([np.linalg.norm(Z[:, off[j] : off[j + 1]], axis=1) for j in range(N)])
    bound = norms @ design.xi.T
    ratio = np.where(
        bound > 0, np.abs(Rv) / np.where(bound > 0, bound, 1.0), np.where(Rv == 0, 0.0, np.inf)
    )
    scale = np.maximum(np.abs(Vv), 1e-300)
    return AdaptiveRun(
        t=T,
        x=Z[:, :n_x],
        phat=Z[:, [n_x + k for k in phat_idx]],
        e1=E1,
        V=Vv,
        V_dot_local=Vl,
        V_dot_coupling=Vc,
        coupling_ratio=ratio,
        status=status,
        reason=reason,
        local_lyapunov_ok=bool(np.all(Vl <= _SLACK * scale)),
        seconds=_time.perf_counter() - start,
    )


def bundled_subsystem_plants() -> list[str]:
    """Names of the subsystem plants shipped for the decentralized adaptive examples."""
    from importlib import resources

    root = resources.files(__package__).joinpath("systems", "plants")
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def load_subsystem_plant(source: str) -> Any:
    """A subsystem plant: a bundled name (:func:`bundled_subsystem_plants`) or a model file.

    Parameters
    ----------
    source
        A bundled name such as ``"pf_a"``, or anything :func:`adaptrack.load_model` reads.

    Examples
    --------
    >>> load_subsystem_plant("pf_a").states
    (x1, x2)
    """
    from importlib import resources

    from ..model import load_model

    if source in bundled_subsystem_plants():
        root = resources.files(__package__).joinpath("systems", "plants", f"{source}.toml")
        with resources.as_file(root) as path:
            return load_model(path)
    return load_model(source)
