"""Normal form and zero dynamics (thesis (5.2.4)-(5.2.8), Definitions 5.2.2, 5.4.10).

Coordinates ``z = (z1, z2)``: ``z1`` stacks ``h_i, L_f h_i, ..., L_f^(r_i-1) h_i``
(5.2.6); ``z2`` are n - sum(r_i) functions with ``(dz2) g = 0`` (5.2.5). They
are taken from the user when given, otherwise chosen among the state
coordinates ``x_j`` with ``L_g x_j = 0`` (rows of g that vanish identically),
greedily, keeping the full map's Jacobian generically nonsingular.

Zero dynamics: the dynamics on ``{z1 = 0}`` under the output-zeroing input
``u* = -S^{-1} (L_f^(r_i) h_i)_i``. Their linearization at the operating point
x0 is computed without inverting the map: ``{z1 = 0}`` is invariant under
``f* = f + g u*``, so the Jacobian ``J = d f*/dx (x0)`` maps the tangent space
``N = ker dz1(x0)`` into itself; the zero-dynamics eigenvalues are those of
``N^+ J N``. That is independent of how z2 is chosen.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from ._lie import dual_product
from ._numeric import generic_rank, is_generically_zero, rank_at
from ._polynomial import jacobian
from ._relative_degree import RelativeDegree
from ._stability import exact_verdict

__all__ = ["NormalForm", "normal_form"]

_SOLVE_MAX_OPS = 400
# eigenvalues with |Re| below this are treated as on the imaginary axis: the
# Jacobian is evaluated in double precision from exact expressions, so 1e-9 is
# far above its rounding and far below any stability margin worth reporting.
_EIG_TOL = 1e-9


@dataclass(frozen=True, kw_only=True)
class NormalForm:
    """Normal-form coordinates, zero dynamics and the minimum-phase verdict.

    Attributes
    ----------
    z1, z2
        Linearizing and complementary coordinates (expressions in x).
    z2_source
        ``"none"`` (r = n), ``"user"`` or ``"state coordinates"``.
    map_rank, map_rank_at_operating_point
        Generic rank of ``d(z1, z2)/dx`` and its rank at x0.
    zero_dynamics_states
        Symbols the zero dynamics are written in (the z2 state coordinates).
    zero_dynamics
        ``z2' = Psi(0, z2)`` as expressions in ``zero_dynamics_states`` (empty
        when r = n or when the map could not be inverted symbolically).
    eigenvalues
        Eigenvalues of the linearized zero dynamics at x0, true parameters.
    minimum_phase
        Definition 5.2.3: True when the zero dynamics are asymptotically stable
        (or there are none), False when they are not, None when undecided (the
        reason then names what could not be decided).
    reason
        Explanation for None/False or for missing pieces.
    exponentially_stable
        True when the linearized zero dynamics are Hurwitz (or there are no
        zero dynamics), False when they are not (an eigenvalue with
        non-negative real part), None when no linearization was available.
    zero_dynamics_reason
        Why ``zero_dynamics`` is empty although there are zero dynamics
        (sum r_i < n), '' otherwise.
    """

    z1: tuple[sp.Expr, ...]
    z2: tuple[sp.Expr, ...]
    z2_source: str
    map_rank: int
    map_rank_at_operating_point: int | None
    zero_dynamics_states: tuple[sp.Symbol, ...]
    zero_dynamics: tuple[sp.Expr, ...]
    eigenvalues: tuple[complex, ...]
    minimum_phase: bool | None
    reason: str
    exponentially_stable: bool | None = None
    zero_dynamics_reason: str = ""


def normal_form(
    f: sp.MatrixBase,
    g: sp.MatrixBase,
    x: Sequence[sp.Symbol],
    rd: RelativeDegree,
    *,
    parameters: Mapping[sp.Symbol, float],
    constants: Mapping[sp.Symbol, float],
    operating_point: Sequence[float],
    complementary: Sequence[sp.Expr] | None = None,
) -> NormalForm:
    """Build the normal form (5.2.4)-(5.2.8) of a plant whose relative degree ``rd`` is defined.

    Parameters
    ----------
    f, g
        Drift (n x 1) and input matrix (n x m).
    x
        State coordinates.
    rd
        The result of :func:`relative_degree` (its Lie derivatives are reused).
    parameters
        Unknown parameters with their true values.
    constants
        Known constants with values.
    operating_point
        The nominal state x0 (Definition 5.2.2 needs ``f(x0) = 0, h(x0) = 0``).
    complementary
        Complementary coordinates z2 with ``(dz2) g = 0`` (5.2.5); None to
        choose them among the state coordinates.

    Returns
    -------
    NormalForm

    Raises
    ------
    ValueError
        When ``rd`` is not defined.

    Examples
    --------
    Example 5.6.1's structure: ``x1' = x2, x2' = x1 x3 + u, x3' = x1 - 4 x3``.

    >>> import sympy as sp
    >>> from adaptrack.geometry import relative_degree
    >>> x1, x2, x3 = x = sp.symbols("x1 x2 x3", real=True)
    >>> f, g = sp.Matrix([x2, x1 * x3, x1 - 4 * x3]), sp.Matrix([0, 1, 0])
    >>> rd = relative_degree(f, g, [x1], x, parameters=(), constants={}, operating_point=(0, 0, 0))
    >>> nf = normal_form(f, g, x, rd, parameters={}, constants={}, operating_point=(0, 0, 0))
    >>> nf.zero_dynamics, nf.eigenvalues, nf.minimum_phase
    ((-4*x3,), ((-4+0j),), True)
    """
    x = tuple(x)
    n, m = len(x), g.shape[1]
    if not rd.defined:
        raise ValueError("normal form needs a defined relative degree")
    z1 = tuple(e for chain, r in zip(rd.lie, rd.degrees, strict=True) for e in chain[:r])
    R = len(z1)
    variables = [*x, *parameters]
    consts = dict(constants)
    true = {**consts, **parameters}
    point = dict(zip(x, operating_point, strict=True))
    notes: list[str] = []

    if R == n:
        full = jacobian(z1, x)
        undefined = rd.defined_at_operating_point is False
        return NormalForm(
            z1=z1,
            z2=(),
            z2_source="none",
            map_rank=generic_rank(full, variables, fixed=consts),
            map_rank_at_operating_point=rank_at(full, {**true, **point}),
            zero_dynamics_states=(),
            zero_dynamics=(),
            eigenvalues=(),
            minimum_phase=None if undefined else True,
            reason=(
                "relative degree equals n generically, but it is not defined at the "
                f"operating point ({rd.operating_point_reason}): minimum phase is undetermined"
                if undefined
                else "relative degree equals n: no zero dynamics"
            ),
            exponentially_stable=None if undefined else True,
        )

    gcols = [sp.ImmutableMatrix(g[:, j]) for j in range(m)]
    if complementary is not None:
        z2 = tuple(sp.sympify(e) for e in complementary)
        source = "user"
        if len(z2) != n - R:
            notes.append(f"{len(z2)} complementary coordinates given, {n - R} needed")
        for e in z2:
            if not all(
                is_generically_zero(dual_product(e, gj, x), variables, fixed=consts) for gj in gcols
            ):
                notes.append(f"L_g ({e}) != 0: not a valid complementary coordinate (5.2.5)")
    else:
        source = "state coordinates"
        z2 = _choose_state_coordinates(z1, x, g, variables, consts, n - R)
        if len(z2) < n - R:
            notes.append(
                f"only {len(z2)} of {n - R} complementary coordinates found among the "
                "states with L_g x_j = 0; give them in the model (normal_form.coordinates)"
            )
    full = jacobian([*z1, *z2], x)
    map_rank = generic_rank(full, variables, fixed=consts)
    map_rank_op = rank_at(full, {**true, **point})
    if map_rank < n:
        notes.append(f"the map (z1, z2) has rank {map_rank} < {n}: not a coordinate change")

    zd_notes: list[str] = []
    zd_states, zd = _zero_dynamics_expressions(z1, z2, x, f, point, true, zd_notes)
    notes.extend(zd_notes)
    zd_reason = "" if zd else ("; ".join(notes) or "zero dynamics not written symbolically")
    eig: tuple[complex, ...] = ()
    if rd.defined_at_operating_point is False:
        verdict = exp_stable = None
        notes.append(
            f"the relative degree is not defined at the operating point "
            f"({rd.operating_point_reason}): the output-zeroing input and the zero dynamics "
            "are not defined there, so minimum phase is undetermined"
            + ("; the zero dynamics given hold where S(x) is nonsingular" if zd else "")
        )
    else:
        eig, verdict, why = _linearized(z1, f, g, rd, x, point, true)
        # exponential stability is exactly a Hurwitz linearization (C^1 dynamics)
        exp_stable = verdict if verdict is not None else (False if eig else None)
        if verdict is None and eig:
            verdict, why = exact_verdict(zd_states, zd, point, true, why)
        if why:
            notes.append(why)
    return NormalForm(
        z1=z1,
        z2=z2,
        z2_source=source,
        map_rank=map_rank,
        map_rank_at_operating_point=map_rank_op,
        zero_dynamics_states=zd_states,
        zero_dynamics=zd,
        eigenvalues=eig,
        minimum_phase=verdict,
        reason="; ".join(notes),
        exponentially_stable=exp_stable,
        zero_dynamics_reason=zd_reason,
    )


def _choose_state_coordinates(z1, x, g, variables, consts, need):
    chosen: list[sp.Expr] = []
    base = generic_rank(jacobian(z1, x), variables, fixed=consts)
    for j, xj in enumerate(x):
        if len(chosen) == need:
            break
        if not all(
            is_generically_zero(g[j, k], variables, fixed=consts) for k in range(g.shape[1])
        ):
            continue
        trial = jacobian([*z1, *chosen, xj], x)
        r = generic_rank(trial, variables, fixed=consts)
        if r > base:
            chosen.append(xj)
            base = r
    return tuple(chosen)


def _zero_dynamics_expressions(z1, z2, x, f, point, true, notes):
    """``z2' = Psi(0, z2)`` when z2 are state coordinates and z1 = 0 solves for the rest."""
    if not z2 or not all(isinstance(e, sp.Symbol) and e in x for e in z2):
        if z2:
            notes.append("zero dynamics not written symbolically (z2 are not state coordinates)")
        return (), ()
    others = [xi for xi in x if xi not in z2]
    if len(others) != len(z1):
        notes.append(
            f"zero dynamics not written symbolically ({len(z2)} complementary coordinates "
            f"for {len(x) - len(z1)} zero-dynamics states)"
        )
        return (), ()
    if sum(sp.count_ops(e) for e in z1) > _SOLVE_MAX_OPS:
        notes.append("zero dynamics not written symbolically (z1 too large to solve)")
        return (), ()
    try:
        # check=False: SymPy's own solution check (checksol) took most of the time
        # (25 s on a two-equation trigonometric system); candidates are checked
        # below by substituting them back at random points instead
        sols = sp.solve(list(z1), others, dict=True, check=False)
    except (NotImplementedError, ValueError, TypeError):
        sols = []
    variables = [*z2, *(set().union(*(sp.sympify(e).free_symbols for e in z1)) - set(x))]
    sols = [
        sol
        for sol in sols
        if set(sol) == set(others)
        and all(is_generically_zero(sp.sympify(e).subs(sol), variables) for e in z1)
    ]
    if not sols:
        notes.append("z1(x) = 0 could not be solved for the other states")
        return (), ()
    sol = _closest(sols, z2, others, point, true)
    idx = {xi: i for i, xi in enumerate(x)}
    rhs = tuple(f[idx[zj]].subs(sol) for zj in z2)  # L_g z2 = 0, so u does not enter
    return tuple(z2), rhs


def _closest(sols, z2, others, point, true):
    best, best_err = sols[0], float("inf")
    for s in sols:
        err = 0.0
        for xi in others:
            try:
                val = complex(sp.sympify(s.get(xi, xi)).subs({**true, **point}).evalf())
                err += abs(val - point[xi])
            except (TypeError, ValueError):
                err = float("inf")
        if err < best_err:
            best, best_err = s, err
    return best


def _values_at(exprs, values) -> np.ndarray | None:
    """Complex values of ``exprs`` at ``values``; None when one is not finite."""
    try:
        out = np.array([complex(sp.sympify(e).subs(values).evalf()) for e in exprs], dtype=complex)
    except (TypeError, ValueError, ZeroDivisionError, OverflowError):
        return None
    return out if np.all(np.isfinite(out)) else None


def _linearized(z1, f, g, rd, x, point, true):
    """Eigenvalues of ``d f*/dx (x0)`` on ``ker dz1(x0)`` and what they decide."""
    S = rd.decoupling_matrix
    m = S.shape[0]
    alpha = sp.ImmutableMatrix([chain[r] for chain, r in zip(rd.lie, rd.degrees, strict=True)])
    try:
        u_star = -(S.inv() if m > 1 else sp.ImmutableMatrix([[1 / S[0, 0]]])) * alpha
    except (ValueError, ZeroDivisionError):  # SymPy's zero test found det S = 0
        return (), None, "the output-zeroing input -S^-1 alpha could not be formed symbolically"
    f_star = sp.ImmutableMatrix(f) + sp.ImmutableMatrix(g) * u_star
    values = {**true, **point}
    z1_0 = _values_at(z1, values)
    f0 = _values_at(f_star, values)
    if z1_0 is None or f0 is None:
        return (), None, "zero dynamics not finite at the operating point"
    if np.any(np.abs(z1_0) > 1e-9) or np.any(np.abs(f0) > 1e-9):
        return (
            (),
            None,
            (
                "the operating point is not an equilibrium with y = 0 "
                "(Definition 5.2.2 needs f(x0) = 0, h(x0) = 0); verdict undetermined"
            ),
        )
    X = sp.ImmutableMatrix(list(x))
    J = _values_at(f_star.jacobian(X), values)
    dz1 = _values_at(jacobian(z1, x), values)
    if J is None or dz1 is None:
        return (), None, "zero dynamics Jacobian not finite at the operating point"
    n = len(x)
    J = J.real.reshape(n, n)
    dz1 = dz1.real.reshape(len(z1), n)
    _, s, vt = np.linalg.svd(dz1)
    rank = int(np.sum(s > 1e-12 * max(1.0, s.max(initial=0.0))))
    N = vt[rank:].T
    A = np.linalg.pinv(N) @ J @ N
    eig = tuple(complex(v) for v in sorted(np.linalg.eigvals(A), key=lambda c: (c.real, c.imag)))
    re = max(v.real for v in eig)
    if re < -_EIG_TOL:
        return eig, True, ""
    if re > _EIG_TOL:
        return eig, False, "zero dynamics unstable (an eigenvalue has positive real part)"
    return eig, None, "eigenvalue on the imaginary axis: the linearization does not decide"
