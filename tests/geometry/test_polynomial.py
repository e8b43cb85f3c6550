"""Lie derivatives in a polynomial ring equal the tree derivatives (against swell)."""

from __future__ import annotations

import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import adaptrack
from adaptrack.geometry import dual_product, lie_derivatives
from adaptrack.geometry._polynomial import is_large, jacobian, polynomial_dual_product
from geometry._chain import chain

x1, x2, x3 = X = sp.symbols("x1 x2 x3", real=True)
p = sp.Symbol("p", real=True)
_ATOMS = (x1, x2, x3, p, sp.sin(x1), sp.cos(x2), sp.exp(x3), sp.tanh(x1), sp.Rational(1, 3))


def _tree_dual_product(h, f):
    return sp.Add(*[sp.diff(h, xi) * fi for xi, fi in zip(X, f, strict=True) if fi != 0])


@st.composite
def _polynomials(draw):
    terms = draw(st.lists(st.lists(st.sampled_from(_ATOMS), min_size=1, max_size=3), max_size=5))
    coeffs = draw(st.lists(st.integers(-3, 3), min_size=len(terms), max_size=len(terms)))
    return sp.Add(*[c * sp.Mul(*t) for c, t in zip(coeffs, terms, strict=True)])


@settings(max_examples=40, deadline=None)
@given(h=_polynomials(), f=st.tuples(_polynomials(), _polynomials(), _polynomials()))
def test_ring_dual_product_equals_the_tree_derivative(h, f):
    ring = polynomial_dual_product(h, f, X)
    assert ring is not None
    assert sp.expand(ring - _tree_dual_product(h, f)) == 0


def test_denominators_in_the_states_keep_the_tree_path():
    assert polynomial_dual_product(x1 / (1 + x2**2), (x2, x1, 0), X) is None
    assert polynomial_dual_product(x1 * p / 2, (x2, 1 / (1 + x1**2), 0), X) is None
    # sqrt(x2)'s derivatives x2**(-k/2) never close into a finite set of generators
    assert polynomial_dual_product(sp.sqrt(x2), (0, 1, 0), X) is None
    # a parameter in a denominator is a coefficient of the ring, not a denominator
    assert sp.expand(polynomial_dual_product(x1 / p, (x2, 0, 0), X) - x2 / p) == 0


def test_is_large_counts_nodes_up_to_its_limit():
    assert not is_large(x1 + x2)
    assert is_large(sp.Add(*[sp.Symbol(f"y{i}") * x1 for i in range(200)]))


def test_long_chain_lie_derivatives_equal_the_tree_ones():
    # n = 7: the tree of L_f^6 h is large enough for the ring path, small enough to check
    plant = chain(7)
    x = plant.states
    f = plant.f
    fast = lie_derivatives(x[0], f, x, 6)
    slow = [x[0]]
    for _ in range(6):
        slow.append(_tree_dual_product7(slow[-1], f, x))
    assert is_large(slow[-1])
    assert all(sp.expand(a - b) == 0 for a, b in zip(fast, slow, strict=True))
    J = jacobian(fast, x)
    assert all(sp.expand(J[i, j] - sp.diff(slow[i], x[j])) == 0 for i in range(7) for j in range(7))


def _tree_dual_product7(h, f, x):
    return sp.Add(*[sp.diff(h, xi) * fi for xi, fi in zip(x, f, strict=True) if fi != 0])


def test_long_chain_analysis_answers():
    # strict-feedback chain of length 9: relative degree n, linearizable, no zero dynamics,
    # L_g L_f^(n-1) h = 1 (every link has unit gain)
    plant = chain(9)
    a = adaptrack.analyze(plant)
    assert a.relative_degree.degrees == (9,)
    assert a.relative_degree.decoupling_matrix == sp.Matrix([[1]])
    assert a.normal_form.z2 == () and a.normal_form.map_rank == 9
    assert dual_product(a.relative_degree.lie[0][1], sp.Matrix([0] * 8 + [1]), plant.states) == 0


@settings(max_examples=60, deadline=None)
@given(h=_polynomials(), f=st.tuples(_polynomials(), _polynomials(), _polynomials()))
def test_expressions_built_from_ring_elements_are_sympys_canonical_forms(h, f):
    # canonical_expr builds Add/Mul without flattening: it must give exactly the
    # expression as_expr (which flattens) gives, argument order included
    from adaptrack.geometry._polynomial import _ELEMENTS, _Ring, canonical_expr

    ring = _Ring(f, X, h)
    p = ring.dual_product(ring.element(h))
    for q in (p, ring.element(h), p * p):
        built = canonical_expr(q, ring.meaning)
        expected = q.as_expr(*ring.meaning)
        assert built == expected
        assert built.args == expected.args
        assert sp.srepr(built) == sp.srepr(expected)
    _ELEMENTS.clear()


def test_canonical_expr_flattens_generators_that_combine():
    from adaptrack.geometry._polynomial import _Ring, canonical_expr

    ring = _Ring(
        (sp.exp(x1), sp.Integer(0), sp.Integer(0)), X, sp.exp(x1) * x2 + sp.Float(0.5) * x3
    )
    a = ring.gen[ring.to_dummy[sp.exp(x1)]]
    X1, X2, X3 = (ring.gen[v] for v in X)
    q = a**2 * X2 + 3 * a + X3 / 2 + X1 * X2
    built = canonical_expr(q, ring.meaning)
    assert built == q.as_expr(*ring.meaning)
    assert built.has(sp.exp(2 * x1))
