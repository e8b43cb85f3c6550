"""``generic_rank`` (random points, 50 digits) against SymPy's exact rank.

Matrices are products ``A B`` of random polynomial matrices of inner size k, so
their rank is at most k and usually k: both the full-rank and the rank-deficient
cases are drawn. The exact rank is the size of the largest minor that is not
the zero polynomial (sin, cos rewritten rationally in tan(x1/2)).
"""

from __future__ import annotations

from itertools import combinations

import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptrack.geometry import generic_rank, is_generically_zero

x1, x2, p = X = sp.symbols("x1 x2 p", real=True)
_MONOMIALS = (sp.Integer(1), x1, x2, p, x1 * x2, x1**2, p * x2, sp.sin(x1), sp.cos(x1))


@st.composite
def _entry(draw):
    coeffs = draw(st.lists(st.integers(-3, 3), min_size=3, max_size=3))
    terms = draw(st.lists(st.sampled_from(_MONOMIALS), min_size=3, max_size=3))
    return sp.Add(*[c * t for c, t in zip(coeffs, terms, strict=True)])


@st.composite
def _products(draw):
    rows, cols, inner = (draw(st.integers(1, 3)) for _ in range(3))
    a = sp.Matrix(rows, inner, [draw(_entry()) for _ in range(rows * inner)])
    b = sp.Matrix(inner, cols, [draw(_entry()) for _ in range(inner * cols)])
    return (a * b).applyfunc(sp.expand)


def _polynomial(e: sp.Expr) -> sp.Expr:
    # sin and cos are algebraically dependent: with t = tan(x1/2), sin = 2t/(1+t^2) and
    # cos = (1-t^2)/(1+t^2), so an entry of degree <= 2 in them times (1 + t^2)^2 is a
    # polynomial; scaling every entry by that non-zero factor keeps each minor's vanishing
    t = sp.Symbol("t", real=True)
    poly = sp.Poly(sp.expand(e), sp.sin(x1), sp.cos(x1))
    assert poly.total_degree() <= 2
    return sp.expand(
        sum(
            coeff * (2 * t) ** i * (1 - t**2) ** j * (1 + t**2) ** (2 - i - j)
            for (i, j), coeff in poly.terms()
        )
    )


def _exact_rank(m: sp.Matrix) -> int:
    """The largest k with a k x k minor that is not the zero polynomial (exact)."""
    poly = m.applyfunc(_polynomial)
    for k in range(min(poly.shape), 0, -1):
        for rows in combinations(range(poly.rows), k):
            for cols in combinations(range(poly.cols), k):
                if sp.expand(poly.extract(list(rows), list(cols)).det(method="berkowitz")) != 0:
                    return k
    return 0


@settings(max_examples=15, deadline=None)
@given(m=_products())
def test_generic_rank_equals_the_exact_rank(m):
    assert generic_rank(m, X) == _exact_rank(m)


@settings(max_examples=25, deadline=None)
@given(e=_entry(), f=_entry())
def test_generically_zero_exactly_when_the_difference_cancels(e, f):
    # an expanded form of e*f minus e*f vanishes; e*f - e vanishes only when the exact
    # test says so (f = 1, or e = 0)
    assert is_generically_zero(sp.expand(e * f) - e * f, X)
    d = sp.expand(e * f - e)
    assert is_generically_zero(d, X) == (sp.expand(_polynomial(d)) == 0)


def test_rank_deficient_trigonometric_matrix():
    # rows proportional only through sin^2 + cos^2 = 1: rank 1, not 2
    m = sp.Matrix([[sp.sin(x1), sp.cos(x1)], [1 - sp.cos(x1) ** 2, sp.sin(x1) * sp.cos(x1)]])
    assert generic_rank(m, X) == 1
    assert generic_rank(m.col_join(sp.Matrix([[x2, 1]])), X) == 2
