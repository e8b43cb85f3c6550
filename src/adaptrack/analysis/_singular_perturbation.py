r"""Theorem 7.3.1's bound on mu (7.3.19), with its constants sampled on a region.

For Algorithm I on the full-order plant (7.2.9) / (7.3.3)
(``x' = f + g u + F1 eta``, ``mu eta' = F2 eta - mu theta'``,
``theta = -F2^{-1} (f2 + G2 u)`` (7.3.1)-(7.3.2)), the Lyapunov function (7.3.10)
``V = c1 e^T P1^{-1} e + c1 ptilde^T Gamma ptilde + c2 eta^T P_f eta`` with
``P_f F2 + F2^T P_f = -I`` (7.3.11) gives, with ``X = |P1^{-1} e|``, ``Y = |eta|``,

    V' <= -c1 beta X^2 - c2 (1/mu - |P_f'| - 2 |P_f| m2) Y^2
          + X Y (2 c1 |de/dx F1| + 2 c2 |P_f| m1)                       (7.3.15)

(``docs/errata.md`` C6: the sign of the m2 term), where
``|theta'| <= m1 X + m2 Y`` (7.3.14) and ``beta = lambda_min(a0 I + (I + D)(I + D)^T) >= a0``
(7.3.13). With ``2 |P_f| m1 <= c1``, ``|P_f'| + 2 |P_f| m2 <= c3`` (7.3.16),
``2 |de/dx F1| <= c2`` (7.3.17) and ``beta >= 1``, the quadratic form (7.3.18) is
negative definite for ``mu < 1 / (c1 c2 + c3)`` (7.3.19).

The constants are suprema over a region ``B_x x B_p`` (a box ``|x_i - x*_i| <= r_x``,
estimates ``|phat - p| <= r_p``) and over P1(t) along its solution of (3.4.3) from
P1(0). They are *sampled* (a grid on the box, including its corners, times a few
estimates and times), not bounded rigorously: the samples give lower estimates of
the suprema, so the mu printed is an upper estimate of the theorem's bound. The
smallest admissible constants are taken (``c1 = 2 |P_f| m1``, ``c2 = 2 sup |de/dx F1|``,
``c3 = |P_f'| + 2 |P_f| m2``), which give the largest bound.

Scope: a SISO Algorithm I design (:func:`~adaptrack.synthesis.mrac`) whose
error ``e`` does not depend on phat (``Y_p = 0``, so ``D = 0``, ``beta = a0`` and
P1 does not depend on x) and a fast subsystem with constant ``F2 = dF2/dz``
(so ``P_f`` is constant and ``P_f' = 0``); anything else is refused.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.integrate
import scipy.linalg
import sympy as sp

from .._errors import AnalysisError

if TYPE_CHECKING:
    from ..model import Plant
    from ..synthesis import Design

__all__ = ["SingularPerturbationBound", "singular_perturbation_bound"]


@dataclass(frozen=True, kw_only=True)
class SingularPerturbationBound:
    """The constants of Theorem 7.3.1 on a region and the bound (7.3.19).

    Attributes
    ----------
    mu_bound : float
        ``1 / (c1 c2 + c3)`` (7.3.19).
    c1, c2, c3 : float
        The smallest constants satisfying (7.3.16)-(7.3.17).
    m1, m2 : float
        The sampled constants of (7.3.14).
    P_f_norm : float
        ``|P_f|``, ``P_f F2 + F2^T P_f = -I`` (7.3.11).
    beta : float
        ``lambda_min(a0 I + (I + D)(I + D)^T) = a0`` (D = 0); the theorem needs >= 1.
    x_radius, p_radius : float
        The region: ``|x_i - x*_i| <= x_radius``, ``|phat_k - p_k| <= p_radius``.
    n_samples : int
        Points (x, phat, P1) at which the suprema were sampled.
    """

    mu_bound: float
    c1: float
    c2: float
    c3: float
    m1: float
    m2: float
    P_f_norm: float
    beta: float
    x_radius: float
    p_radius: float
    n_samples: int


def _refuse(why: str) -> AnalysisError:
    return AnalysisError(f"Theorem 7.3.1 bound: {why}")


def singular_perturbation_bound(
    plant: Plant,
    design: Design,
    *,
    x_radius: float,
    p_radius: float,
    points: int = 21,
) -> SingularPerturbationBound:
    """Sample the constants (7.3.14)-(7.3.17) on a region and return the bound (7.3.19).

    Parameters
    ----------
    plant
        The full-order plant (with ``plant.fast``).
    design
        An Algorithm I design (``mrac``) built on ``plant.reduce()``, SISO, with
        ``Y_p = 0``; its P1(0), a0, Gamma and gains are used.
    x_radius
        Half-width of the state box about the operating point.
    p_radius
        Half-width of the estimate interval about the true values.
    points
        Grid points per state axis (odd keeps the centre; the corners are included).

    Returns
    -------
    SingularPerturbationBound
        The constants and ``mu_bound``.

    Raises
    ------
    AnalysisError
        Outside the scope of the module docstring, or a non-positive radius.

    Examples
    --------
    >>> from adaptrack import load_model
    >>> from adaptrack.synthesis import mrac
    >>> plant = load_model("ex7_3_1")
    >>> design = mrac(plant, gains=[-20, -10], Gamma=10, P0=10)
    >>> b = singular_perturbation_bound(plant, design, x_radius=0.1, p_radius=0.5, points=5)
    >>> round(b.c2, 6)  # 2 sup (1 + exp(x1)) on |x1| <= 0.1
    4.210342
    """
    if not (x_radius > 0 and p_radius > 0 and isinstance(points, int) and points >= 2):
        raise _refuse(
            f"x_radius and p_radius must be positive and points an integer >= 2; got "
            f"{x_radius!r}, {p_radius!r}, {points!r}"
        )
    if plant.fast is None:
        raise _refuse(f"plant {plant.name!r} has no fast subsystem")
    if design.method != "mrac" or not plant.is_siso:
        raise _refuse(f"needs a SISO mrac design; got {design.method!r} on {plant.name!r}")
    if design.plant != plant.reduce():
        raise _refuse("the design was not built on plant.reduce()")
    x, z, (u_sym,) = plant.states, plant.fast.states, plant.inputs
    start, stop = design.estimate_slice
    phat = design.controller_states[start:stop]
    P1 = design.controller_states[stop:]
    n = len(x)
    numeric = {**dict(plant.parameters), **plant.constant_values}
    fixed = dict(zip(design.gain_symbols, design.gain_values, strict=True))
    fixed.update({r: 0.0 for r in design.reference_symbols})  # regulation to y = 0
    e = sp.Matrix(design.error).subs(fixed)
    if any(not sp.diff(ei, s).equals(0) for ei in e for s in phat):
        raise _refuse("the error depends on phat (Y_p != 0): D and P1 then depend on x")
    u = sp.Matrix(design.control).subs(fixed)[0]
    F2z = sp.Matrix(plant.fast.rhs).jacobian(sp.Matrix(z)).subs(numeric)
    if F2z.free_symbols:
        raise _refuse(f"dF2/dz = {F2z.tolist()} is not constant (P_f' would not vanish)")
    F2z_num = np.array(F2z, dtype=float)
    P_f = scipy.linalg.solve_continuous_lyapunov(F2z_num.T, -np.eye(len(z)))
    P_f_norm = float(np.linalg.norm(P_f, 2))
    slow = sp.Matrix(plant.rhs).subs(numeric)
    F1 = slow.jacobian(sp.Matrix(z))
    zero_z = {zi: 0 for zi in z}
    theta = -F2z.inv() * sp.Matrix(plant.fast.rhs).subs(numeric).subs(zero_z).subs(u_sym, u)
    field = slow.subs(dict(zip(z, theta, strict=True))).subs(u_sym, u)  # f + g u (7.3.3)
    phat_dot = sp.Matrix(design.controller_rhs[start:stop]).subs(fixed)
    theta_dot_slow = (
        theta.jacobian(sp.Matrix(x)) * field + theta.jacobian(sp.Matrix(phat)) * phat_dot
    )
    args = (*x, *phat, *P1)
    f_theta = sp.lambdify(args, theta_dot_slow, "numpy")
    f_m2 = sp.lambdify(args, theta.jacobian(sp.Matrix(x)) * F1, "numpy")
    f_c2 = sp.lambdify(args, e.jacobian(sp.Matrix(x)) * F1, "numpy")
    f_e = sp.lambdify(args, e, "numpy")
    # P1(t) from (3.4.3): its rows do not depend on x when D = 0
    rows = sp.Matrix(design.controller_rhs[stop:]).subs(fixed)
    if rows.free_symbols & set(x):
        raise _refuse("the P1 equation depends on x")
    f_P1 = sp.lambdify([P1], rows, "numpy")
    init = np.array(design.controller_init[stop:], dtype=float)
    slowest = float(np.min(np.abs(np.linalg.eigvals(np.asarray(design.A1, dtype=float)).real)))
    t_end = 20.0 / slowest  # e^{-2 slowest t}: P1 is at its steady state to ~1e-17
    sol = scipy.integrate.solve_ivp(
        lambda t, y: np.asarray(f_P1(y), dtype=float).ravel(),
        (0.0, t_end),
        init,
        rtol=1e-10,
        atol=1e-12,
        dense_output=True,
    )
    P1_samples = [sol.sol(t) for t in np.concatenate(([0.0], np.geomspace(1e-3, 1, 8) * t_end))]
    axes = [np.linspace(c - x_radius, c + x_radius, points) for c in plant.operating_point]
    p_true = np.array(plant.true_values)
    p_grid = [p_true + d for d in np.linspace(-p_radius, p_radius, 5)]
    m1 = m2 = c2_half = 0.0
    count = 0
    for xs in itertools.product(*axes):
        for ph in p_grid:
            for p1 in P1_samples:
                a = (*xs, *ph, *p1)
                P = p1.reshape(n, n)
                w = np.linalg.solve(0.5 * (P + P.T), np.asarray(f_e(*a), dtype=float).ravel())
                td = float(np.linalg.norm(np.asarray(f_theta(*a), dtype=float)))
                if np.linalg.norm(w) > 1e-12:  # at e = 0, theta' = 0 too (the ratio's limit)
                    m1 = max(m1, td / float(np.linalg.norm(w)))
                m2 = max(m2, float(np.linalg.norm(np.asarray(f_m2(*a), dtype=float), 2)))
                c2_half = max(c2_half, float(np.linalg.norm(np.asarray(f_c2(*a), dtype=float), 2)))
                count += 1
    beta = float(design.options.get("a0", 1.0))
    c1, c2, c3 = 2 * P_f_norm * m1, 2 * c2_half, 2 * P_f_norm * m2
    return SingularPerturbationBound(
        mu_bound=1.0 / (c1 * c2 + c3),
        c1=c1,
        c2=c2,
        c3=c3,
        m1=m1,
        m2=m2,
        P_f_norm=P_f_norm,
        beta=beta,
        x_radius=float(x_radius),
        p_radius=float(p_radius),
        n_samples=count,
    )
