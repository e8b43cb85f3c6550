"""Distributions of vector fields: rank and involutivity (thesis (2.3.12)).

A distribution is given by spanning column vectors ``X_1, ..., X_m``. It is
involutive when every bracket ``[X_i, X_j]`` lies in the span, i.e. when
``rank [X_1 .. X_m, [X_i, X_j]] = rank [X_1 .. X_m]`` (generic ranks, decided
at random points, see ``_numeric``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import sympy as sp

from ._lie import lie_bracket
from ._numeric import generic_rank, rank_at

__all__ = ["Involutivity", "distribution_rank", "involutivity"]


def _stack(vectors: Sequence[sp.MatrixBase]) -> sp.ImmutableMatrix:
    return sp.ImmutableMatrix.hstack(*vectors)


def distribution_rank(
    vectors: Sequence[sp.MatrixBase],
    variables: Sequence[sp.Symbol],
    *,
    point: Mapping[sp.Symbol, float] | None = None,
    fixed: Mapping[sp.Symbol, float] | None = None,
) -> int | None:
    """Rank of ``span{vectors}``: generic over ``variables``, or at ``point``.

    Parameters
    ----------
    vectors
        Spanning fields (n x 1 each).
    variables
        Symbols varied in the generic-rank test.
    point
        Values of the varied symbols for a rank at one point (None: generic rank).
    fixed
        Values of symbols that are not varied (constants, or parameters at
        chosen values).

    Returns
    -------
    int or None
        The rank; at a point, None means not finite there.

    Examples
    --------
    >>> import sympy as sp
    >>> x1, x2 = sp.symbols("x1 x2", real=True)
    >>> v = [sp.Matrix([1, x1]), sp.Matrix([x2, 1])]
    >>> distribution_rank(v, (x1, x2)), distribution_rank(v, (x1, x2), point={x1: 1, x2: 1})
    (2, 1)
    """
    m = _stack(vectors)
    if point is not None:
        return rank_at(m, {**(fixed or {}), **point})
    return generic_rank(m, variables, fixed=fixed)


@dataclass(frozen=True, kw_only=True)
class Involutivity:
    """Result of an involutivity test (2.3.12).

    Attributes
    ----------
    involutive
        True when every bracket of the spanning fields lies in their span.
    failing_pair
        When not involutive, the labels of the first two fields whose bracket
        leaves the distribution.
    bracket
        That bracket.
    """

    involutive: bool
    failing_pair: tuple[str, str] | None = None
    bracket: sp.ImmutableMatrix | None = None


def involutivity(
    vectors: Sequence[sp.MatrixBase],
    x: Sequence[sp.Symbol],
    variables: Sequence[sp.Symbol],
    *,
    labels: Sequence[str] | None = None,
    fixed: Mapping[sp.Symbol, float] | None = None,
    known: int = 0,
) -> Involutivity:
    """Test (2.3.12): is ``{X_1, ..., X_m}`` involutive?

    Parameters
    ----------
    vectors
        Spanning fields ``X_i`` (n x 1 each).
    x
        The state coordinates (brackets differentiate in these).
    variables
        Symbols varied in the generic-rank test (states and, for a
        parameter-independent answer, parameters).
    labels
        Names used in the report (default ``X1, X2, ...``).
    fixed
        Values of symbols that are not varied (constants).
    known
        The first ``known`` fields span an involutive distribution already
        tested; brackets among them are not recomputed (they lie in that
        smaller span, hence in this one).

    Returns
    -------
    Involutivity

    Examples
    --------
    >>> import sympy as sp
    >>> x1, x2, x3 = x = sp.symbols("x1 x2 x3", real=True)
    >>> involutivity([sp.Matrix([1, 0, 0]), sp.Matrix([0, 1, x1])], x, x).failing_pair
    ('X1', 'X2')
    """
    labels = list(labels or [f"X{i + 1}" for i in range(len(vectors))])
    base = generic_rank(_stack(vectors), variables, fixed=fixed)
    for j in range(max(known, 1), len(vectors)):
        for i in range(j):
            br = lie_bracket(vectors[i], vectors[j], x)
            if all(e == 0 for e in br):
                continue
            if generic_rank(_stack([*vectors, br]), variables, fixed=fixed) > base:
                return Involutivity(
                    involutive=False, failing_pair=(labels[i], labels[j]), bracket=br
                )
    return Involutivity(involutive=True)
