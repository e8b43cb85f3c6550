"""Input-state feedback linearizability: Theorem 2.3.4 and its multi-input form.

Single input: ``x' = f + g u`` is feedback linearizable near x0 iff

1. ``{g, ad_f g, ..., ad_f^(n-1) g}`` has rank n, and
2. ``{g, ad_f g, ..., ad_f^(n-2) g}`` is involutive.

Several inputs (Jakubczyk-Respondek, Hunt-Su-Meyer; the multi-input form the
thesis uses in §3.7): with ``D_i = span{ad_f^k g_j : 0 <= k <= i, 1 <= j <= m}``,
``D_(n-1)`` has rank n and every ``D_i`` (i <= n-2) has constant rank near x0
and is involutive. Once some ``D_k`` has rank n, all later ``D_i`` are the whole
space (trivially involutive), so brackets are built only up to that k.

The answer is reported with where it fails (the zero set of
``det [g, ..., ad_f^(n-1) g]``, or for several inputs of the determinant of n
independent columns of the first full-rank ``D_k``) and whether it depends on
the parameters.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mpmath
import sympy as sp

from ._distribution import Involutivity, involutivity
from ._lie import lie_bracket
from ._numeric import NumericMatrix, _rank, generic_rank, random_points, rank_at
from ._singular import SingularSet, singular_set

__all__ = ["DistributionCheck", "Linearizability", "feedback_linearizability"]

# Determinants of matrices larger than this (in operations) are not formed
# symbolically; the rank test at random points and at the operating point
# still decides linearizability.
_MAX_DET_OPS = 4000


@dataclass(frozen=True, kw_only=True)
class DistributionCheck:
    """One distribution ``G_i = span{ad_f^k g_j : k <= i, all j}`` of the theorem.

    Attributes
    ----------
    index
        ``i``.
    labels
        Labels of the spanning fields (``g1``, ``ad_f(g2)``, ...).
    rank, rank_at_true_parameters, rank_at_operating_point
        Generic rank (parameters varied), generic rank with the true parameter
        values, and rank at the operating point (None if not finite there).
    involutivity
        The bracket test (2.3.12); None where it is not needed (``G_i`` of
        rank n, or ``i = n - 1``) or was not run (after an earlier failure).
    """

    index: int
    labels: tuple[str, ...]
    rank: int
    rank_at_true_parameters: int
    rank_at_operating_point: int | None
    involutivity: Involutivity | None

    @property
    def constant_rank_near_operating_point(self) -> bool | None:
        """Rank at x0 equal to the generic rank (true parameters): rank constant near x0.

        Minors non-zero at x0 stay non-zero nearby, and the rank cannot exceed
        the generic rank, so equality is exactly constant rank near x0.
        """
        if self.rank_at_operating_point is None:
            return None
        return self.rank_at_operating_point == self.rank_at_true_parameters


@dataclass(frozen=True, kw_only=True)
class Linearizability:
    """Outcome of Theorem 2.3.4 (one input) or its multi-input form.

    Attributes
    ----------
    linearizable
        True / False, or None when undecided (e.g. rank full generically but
        not at the operating point).
    fields
        The vector fields ``ad_f^k g_j`` built, with their labels.
    rank, rank_at_true_parameters, rank_at_operating_point
        Generic rank of the last distribution built (parameters varied),
        generic rank with parameters at their true values, and rank at the
        operating point with true parameters (None if not finite there).
    distributions
        The checks of ``G_0, G_1, ...`` up to the first of rank n.
    involutivity
        The involutivity test of the first failing ``G_i``, else of the last
        ``G_i`` tested (None when no ``G_i`` needed one).
    failing_distribution
        Index ``i`` of the first ``G_i`` that is not involutive (None if none).
    singular_set
        Where the spanning determinant vanishes (None if not formed).
    depends_on_parameters
        Whether the answer or the singular set depends on the parameters.
    violated_conditions
        Parameter conditions of the singular set that the true parameter
        values violate (``"a != 0 (a = 0)"``).
    reason
        One line explaining a False/None verdict ('' when True).
    """

    linearizable: bool | None
    fields: tuple[tuple[str, sp.ImmutableMatrix], ...]
    rank: int
    rank_at_true_parameters: int
    rank_at_operating_point: int | None
    distributions: tuple[DistributionCheck, ...]
    involutivity: Involutivity | None
    failing_distribution: int | None
    singular_set: SingularSet | None
    depends_on_parameters: bool
    violated_conditions: tuple[str, ...]
    reason: str

    @property
    def matrix(self) -> sp.ImmutableMatrix:
        """``[g, ad_f g, ..., ]`` as columns (thesis (6.3.31) for Ex 6.3.1)."""
        return sp.ImmutableMatrix.hstack(*(v for _, v in self.fields))

    def singular_set_text(self) -> str:
        """The singular set as text (``"cos(x2) = 0"``), '' when none was formed."""
        if self.singular_set is None:
            return ""
        return self.singular_set.describe()


def _label(j: int, k: int, m: int) -> str:
    g = "g" if m == 1 else f"g{j + 1}"
    return g if k == 0 else (f"ad_f({g})" if k == 1 else f"ad_f^{k}({g})")


def _span(labels: Sequence[str]) -> str:
    return "span{" + ", ".join(labels) + "}"


def feedback_linearizability(
    f: sp.MatrixBase,
    g: sp.MatrixBase,
    x: Sequence[sp.Symbol],
    *,
    parameters: Mapping[sp.Symbol, float],
    constants: Mapping[sp.Symbol, float],
    operating_point: Sequence[float],
) -> Linearizability:
    """Decide input-state linearizability of ``x' = f(x) + g(x) u`` (Theorem 2.3.4).

    With ``G_i = span{ad_f^k g_j : 0 <= k <= i, 1 <= j <= m}`` the plant is
    linearizable near x0 iff ``G_(n-1)`` has rank n at x0 and every ``G_i``,
    ``i <= n - 2``, has constant rank near x0 and is involutive (for one input
    this is Theorem 2.3.4). ``G_i`` are built until one has rank n; every
    bracket pair is tested once, in the first ``G_i`` that holds both fields
    (a bracket inside ``G_(i-1)`` lies inside ``G_i``).

    Parameters
    ----------
    f, g
        Drift (n x 1) and input matrix (n x m), possibly depending on the
        parameters and constants.
    x
        State coordinates.
    parameters
        Unknown parameters with true values: ranks are computed generically
        in (x, p) and again with p at the true values.
    constants
        Known constants with values (always substituted).
    operating_point
        The nominal state x0 for the at-a-point ranks.

    Returns
    -------
    Linearizability

    Examples
    --------
    Two inputs, ``g1 = (1, 0, 0)``, ``g2 = (0, 1, x1)``: ``[g1, g2] = (0, 0, 1)``
    leaves ``G_0 = span{g1, g2}``.

    >>> import sympy as sp
    >>> x1, x2, x3 = x = sp.symbols("x1 x2 x3", real=True)
    >>> f = sp.Matrix([0, 0, x2])
    >>> g = sp.Matrix([[1, 0], [0, 1], [0, x1]])
    >>> lin = feedback_linearizability(f, g, x, parameters={}, constants={},
    ...                                operating_point=(0, 0, 0))
    >>> lin.linearizable, lin.failing_distribution, lin.involutivity.failing_pair
    (False, 0, ('g1', 'g2'))
    """
    n, m = len(x), g.shape[1]
    x = tuple(x)
    p = tuple(parameters)
    consts = dict(constants)
    generic_vars = [*x, *p]
    fixed_true = {**consts, **parameters}
    point = dict(zip(x, operating_point, strict=True))

    fields: list[tuple[str, sp.ImmutableMatrix]] = []
    checks: list[DistributionCheck] = []
    failing: int | None = None
    layer = [sp.ImmutableMatrix(g[:, j]) for j in range(m)]
    rank = 0
    full_at = None
    for k in range(n):
        known = len(fields)
        for j, v in enumerate(layer):
            fields.append((_label(j, k, m), v))
        labels = tuple(lab for lab, _ in fields)
        vecs = [v for _, v in fields]
        span = sp.ImmutableMatrix.hstack(*vecs)
        rank = generic_rank(span, generic_vars, fixed=consts)
        if rank == n:
            full_at = k
            break
        inv = None
        if k <= n - 2 and failing is None:
            inv = involutivity(vecs, x, generic_vars, labels=labels, fixed=consts, known=known)
            if not inv.involutive:
                failing = k
        checks.append(
            DistributionCheck(
                index=k,
                labels=labels,
                rank=rank,
                rank_at_true_parameters=generic_rank(span, x, fixed=fixed_true),
                rank_at_operating_point=rank_at(span, {**fixed_true, **point}),
                involutivity=inv,
            )
        )
        if k < n - 1:
            layer = [lie_bracket(f, v, x) for v in layer]
    vecs = [v for _, v in fields]
    big = sp.ImmutableMatrix.hstack(*vecs)
    rank_true = generic_rank(big, x, fixed=fixed_true)
    rank_op = rank_at(big, {**fixed_true, **point})
    if full_at is not None:
        checks.append(
            DistributionCheck(
                index=full_at,
                labels=tuple(lab for lab, _ in fields),
                rank=rank,
                rank_at_true_parameters=rank_true,
                rank_at_operating_point=rank_op,
                involutivity=None,
            )
        )
    tested = [c for c in checks if c.involutivity is not None]
    inv = checks[failing].involutivity if failing is not None else None
    if inv is None and tested:
        inv = tested[-1].involutivity

    def result(
        verdict: bool | None,
        reason: str,
        sing: SingularSet | None = None,
        depends: bool = False,
        violated: Sequence[str] = (),
    ) -> Linearizability:
        return Linearizability(
            linearizable=verdict,
            fields=tuple(fields),
            rank=rank,
            rank_at_true_parameters=rank_true,
            rank_at_operating_point=rank_op,
            distributions=tuple(checks),
            involutivity=inv,
            failing_distribution=failing,
            singular_set=sing,
            depends_on_parameters=depends,
            violated_conditions=tuple(violated),
            reason=reason,
        )

    not_involutive = ""
    if failing is not None and inv is not None and inv.failing_pair is not None:
        a, b = inv.failing_pair
        not_involutive = (
            f"G_{failing} = {_span(checks[failing].labels)} is not involutive: "
            f"[{a}, {b}] is not in its span"
        )
    if full_at is None:
        reason = f"rank of {{g, ..., ad_f^{n - 1} g}} is {rank} < n = {n} (condition 1 fails)"
        return result(False, "; ".join(r for r in (not_involutive, reason) if r))
    basis = _independent_columns(vecs, generic_vars, consts, n)
    sing = None
    square = sp.ImmutableMatrix.hstack(*(vecs[i] for i in basis))
    if sum(sp.count_ops(e) for e in square) <= _MAX_DET_OPS:
        det = square.det(method="berkowitz")
        sing = singular_set(det, x, constants=consts)
    violated = sing.violated_conditions(fixed_true) if sing is not None else []
    depends = (
        rank_true != rank
        or (sing is not None and sing.depends_on_parameters)
        or any(c.rank_at_true_parameters != c.rank for c in checks)
    )
    drop = next((c for c in checks[:-1] if c.constant_rank_near_operating_point is False), None)
    true_drop = next((c for c in checks if c.rank_at_true_parameters < c.rank), None)
    verdict: bool | None
    if not_involutive:
        verdict, reason = False, not_involutive
    elif true_drop is not None:
        # the generic answer does not hold at the true values: decide there exactly
        exact = feedback_linearizability(
            f, g, x, parameters={}, constants=fixed_true, operating_point=operating_point
        )
        verdict = exact.linearizable
        reason = (
            f"at the true parameter values G_{true_drop.index} has rank "
            f"{true_drop.rank_at_true_parameters}, not {true_drop.rank}"
            + (f" (they violate {', '.join(violated)})" if violated else "")
            + (f": {exact.reason}" if exact.reason else ": linearizable there")
        )
    elif rank_op is not None and rank_op < n:
        verdict, reason = (
            None,
            (
                f"rank is {n} generically but {rank_op} at the operating point; "
                "linearizable only away from it"
            ),
        )
    elif rank_op is None:
        verdict, reason = None, "the fields ad_f^k g are not finite at the operating point"
    elif drop is not None:
        verdict, reason = (
            None,
            (
                f"G_{drop.index} = {_span(drop.labels)} has rank {drop.rank_at_true_parameters} "
                f"nearby but {drop.rank_at_operating_point} at the operating point (not of "
                "constant rank there); linearizable only away from it"
            ),
        )
    else:
        verdict, reason = True, ""
    return result(verdict, reason, sing, depends, violated)


def _independent_columns(
    vecs: Sequence[sp.MatrixBase],
    variables: Sequence[sp.Symbol],
    fixed: Mapping[sp.Symbol, float],
    n: int,
) -> list[int]:
    """Greedy choice of n generically independent columns (one random point)."""
    nm = NumericMatrix(sp.ImmutableMatrix.hstack(*vecs), [*variables, *fixed])
    pt = random_points(variables, 1, seed=7)[0]
    pt.update(fixed)
    values = nm(pt)
    chosen: list[int] = []
    for j in range(values.cols):
        cols = [*chosen, j]
        sub = mpmath.matrix([[values[i, c] for c in cols] for i in range(values.rows)])
        if _rank(sub) == len(cols):
            chosen.append(j)
        if len(chosen) == n:
            break
    return chosen
