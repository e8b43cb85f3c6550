"""Relative degree: strong (Definition 5.2.1) and vector (5.4.3)-(5.4.4).

SISO: r is the smallest k with ``L_g L_f^(k-1) h`` not identically zero;
the relative degree is *strong* when that function vanishes nowhere (5.2.3).
Square MIMO: ``r_i`` is the smallest k with the row
``(L_g1 L_f^(k-1) h_i, ..., L_gm L_f^(k-1) h_i)`` not identically zero, and the
decoupling matrix ``S(x)[i, j] = L_gj L_f^(r_i - 1) h_i`` must be nonsingular.

The Lie derivatives ``L_f^k h_i`` (k = 0..r_i) are kept: the normal form and
the linearizing transformation reuse them instead of differentiating again.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import sympy as sp

from ._lie import dual_product
from ._numeric import generic_rank, is_generically_zero, rank_at
from ._singular import SingularSet, singular_set

__all__ = ["RelativeDegree", "relative_degree"]

_MAX_DET_OPS = 4000


@dataclass(frozen=True, kw_only=True)
class RelativeDegree:
    """Relative degree of each output and the decoupling matrix.

    Attributes
    ----------
    degrees
        ``(r_1, ..., r_m)``; None for an output with no finite relative degree.
    lie
        ``lie[i] = (h_i, L_f h_i, ..., L_f^(r_i) h_i)`` (the last one is alpha_i).
    decoupling_matrix
        ``S(x)`` (m x m); for SISO the 1 x 1 matrix ``L_g L_f^(r-1) h`` (beta).
    defined
        True when every r_i is finite and S is generically nonsingular (in x
        and the parameters).
    singular_set
        Zero set of ``det S`` (None if too large to form).
    reason
        Why the relative degree is not defined ('' otherwise).
    defined_at_operating_point
        True when S is nonsingular at the operating point with the true
        parameter values, False when it is singular (or not finite) there,
        None when no operating point was given or ``defined`` is False.
    operating_point_reason
        Why it is not defined at the operating point: the point lies on the
        singular set, or the true parameter values violate a parameter
        condition ('' otherwise).
    violated_conditions
        Parameter conditions of the singular set that the true values violate.
    """

    degrees: tuple[int | None, ...]
    lie: tuple[tuple[sp.Expr, ...], ...]
    decoupling_matrix: sp.ImmutableMatrix | None
    defined: bool
    singular_set: SingularSet | None
    reason: str
    defined_at_operating_point: bool | None = None
    operating_point_reason: str = ""
    violated_conditions: tuple[str, ...] = ()

    @property
    def strong(self) -> bool | None:
        """Definition 5.2.1: ``det S`` (or ``L_g L_f^(r-1) h``) non-zero for all x.

        False also when the true parameter values violate a parameter
        condition (the condition then fails for every x).
        """
        if not self.defined or self.violated_conditions:
            return False
        if self.singular_set is None:
            return None
        return self.singular_set.empty

    @property
    def total(self) -> int | None:
        """``r_1 + ... + r_m`` (None when not defined)."""
        if not self.defined:
            return None
        return sum(r for r in self.degrees if r is not None)


def relative_degree(
    f: sp.MatrixBase,
    g: sp.MatrixBase,
    h: Sequence[sp.Expr],
    x: Sequence[sp.Symbol],
    *,
    parameters: Sequence[sp.Symbol],
    constants: Mapping[sp.Symbol, float],
    true_values: Mapping[sp.Symbol, float] | None = None,
    operating_point: Sequence[float] | None = None,
) -> RelativeDegree:
    """Compute the (vector) relative degree of ``x' = f + g u, y = h(x)``.

    Non-vanishing is decided generically in (x, p) at random points
    (Definition 5.2.1, (5.4.3)-(5.4.4)); then, when an operating point is
    given, ``S`` is evaluated there with the true parameter values.

    Parameters
    ----------
    f, g
        Drift (n x 1) and input matrix (n x m).
    h
        The outputs ``h_i(x)``.
    x
        State coordinates.
    parameters
        Unknown parameters (varied in the generic tests).
    constants
        Known constants with values.
    true_values
        True values of the parameters, for the test at the operating point.
    operating_point
        The nominal state x0; None skips the test at a point.

    Returns
    -------
    RelativeDegree

    Examples
    --------
    ``x1' = x2 + x1 u, x2' = u, y = x1``: ``L_g h = x1`` vanishes at the origin.

    >>> import sympy as sp
    >>> x1, x2 = x = sp.symbols("x1 x2", real=True)
    >>> rd = relative_degree(sp.Matrix([x2, 0]), sp.Matrix([x1, 1]), [x1], x,
    ...                      parameters=(), constants={}, operating_point=(0, 0))
    >>> rd.degrees, rd.defined, rd.defined_at_operating_point, rd.singular_set.describe()
    ((1,), True, False, 'x1 = 0')
    """
    n, m = len(x), g.shape[1]
    variables = [*x, *parameters]
    gcols = [sp.ImmutableMatrix(g[:, j]) for j in range(m)]
    degrees: list[int | None] = []
    lie: list[tuple[sp.Expr, ...]] = []
    rows: list[list[sp.Expr]] = []
    for hi in h:
        chain = [sp.sympify(hi)]
        r = None
        for k in range(1, n + 1):
            row = [dual_product(chain[-1], gj, x) for gj in gcols]
            if not all(is_generically_zero(e, variables, fixed=constants) for e in row):
                r = k
                chain.append(dual_product(chain[-1], f, x))  # L_f^r h = alpha
                rows.append(row)
                break
            if k < n:
                chain.append(dual_product(chain[-1], f, x))
        degrees.append(r)
        lie.append(tuple(chain))
        if r is None:
            rows.append([sp.Integer(0)] * m)
    if any(r is None for r in degrees):
        bad = [i + 1 for i, r in enumerate(degrees) if r is None]
        return RelativeDegree(
            degrees=tuple(degrees),
            lie=tuple(lie),
            decoupling_matrix=None,
            defined=False,
            singular_set=None,
            reason=f"output(s) {bad}: L_g L_f^k h = 0 for all k < n (no finite relative degree)",
        )
    S = sp.ImmutableMatrix(rows)
    if len(h) != m:
        return RelativeDegree(
            degrees=tuple(degrees),
            lie=tuple(lie),
            decoupling_matrix=S,
            defined=False,
            singular_set=None,
            reason=f"{len(h)} outputs and {m} inputs: not square",
        )
    if generic_rank(S, variables, fixed=constants) < m:
        return RelativeDegree(
            degrees=tuple(degrees),
            lie=tuple(lie),
            decoupling_matrix=S,
            defined=False,
            singular_set=None,
            reason="decoupling matrix S(x) is singular everywhere",
        )
    total = sum(r for r in degrees if r is not None)
    if total > n:  # cannot happen for a true relative degree; guards bugs
        raise AssertionError(f"relative degrees {degrees} exceed n = {n}")
    sing = None
    if sum(sp.count_ops(e) for e in S) <= _MAX_DET_OPS:
        det = S[0, 0] if m == 1 else S.det(method="berkowitz")
        sing = singular_set(det, x, constants=constants)
    at_point, why, violated = _at_operating_point(
        S, x, sing, constants, true_values or {}, operating_point
    )
    return RelativeDegree(
        degrees=tuple(degrees),
        lie=tuple(lie),
        decoupling_matrix=S,
        defined=True,
        singular_set=sing,
        reason="",
        defined_at_operating_point=at_point,
        operating_point_reason=why,
        violated_conditions=violated,
    )


def _at_operating_point(
    S: sp.ImmutableMatrix,
    x: Sequence[sp.Symbol],
    sing: SingularSet | None,
    constants: Mapping[sp.Symbol, float],
    true_values: Mapping[sp.Symbol, float],
    operating_point: Sequence[float] | None,
) -> tuple[bool | None, str, tuple[str, ...]]:
    """Is S nonsingular at x0 with the true parameters? If not, why."""
    if operating_point is None:
        return None, "", ()
    m = S.shape[0]
    fixed = {**constants, **true_values}
    point = dict(zip(x, operating_point, strict=True))
    name = "L_g L_f^(r-1) h" if m == 1 else "det S(x)"
    violated = tuple(sing.violated_conditions(fixed)) if sing is not None else ()
    if generic_rank(S, x, fixed=fixed) < m:
        return (
            False,
            (
                f"{name} vanishes identically at the true parameter values"
                + (f", which violate {', '.join(violated)}" if violated else "")
                + ": the relative degree of the plant with its true parameters differs "
                "from the generic one"
            ),
            violated,
        )
    r0 = rank_at(S, {**fixed, **point})
    if r0 is None:
        return False, f"{name} is not finite at the operating point", violated
    if r0 < m:
        where = sing.describe() if sing is not None and sing.factored else ""
        return (
            False,
            f"{name} vanishes at the operating point"
            + (f", which lies on the singular set {where}" if where else ""),
            violated,
        )
    return True, "", violated
