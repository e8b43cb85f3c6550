"""``derivative`` gives the very expressions ``sp.diff`` gives (the same trees)."""

from __future__ import annotations

import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptrack.geometry import _derivative
from adaptrack.geometry._derivative import derivative, gradient_entries
from adaptrack.model import load_model

x1, x2, x3 = X = sp.symbols("x1 x2 x3", real=True)
p = sp.Symbol("p", real=True)
_ATOMS = (
    x1, x2, x3, p, sp.sin(x1), sp.cos(x1 + x2), sp.sin(2 * x2), sp.exp(x3), sp.sqrt(x2),
    sp.Float(0.25), sp.Float(9.8), sp.Rational(1, 3),
)  # fmt: skip


def _same(a: sp.Expr, b: sp.Expr) -> bool:
    return a == b and sp.srepr(a) == sp.srepr(b)


@st.composite
def _rationals(draw):
    """Sums of products of atoms, some divided by another such sum or raised to a power."""

    def poly():
        terms = draw(
            st.lists(st.lists(st.sampled_from(_ATOMS), min_size=1, max_size=3), max_size=4)
        )
        coeffs = draw(st.lists(st.integers(-3, 3), min_size=len(terms), max_size=len(terms)))
        return sp.Add(*[c * sp.Mul(*t) for c, t in zip(coeffs, terms, strict=True)])

    num, den = poly(), poly()
    power = draw(st.sampled_from([1, 2, -1, -2, sp.Rational(1, 2)]))
    return num / (1 + den**2) + poly() ** power


@settings(max_examples=60, deadline=None)
@given(e=_rationals(), s=st.sampled_from([x1, x2, x3, p]))
def test_the_same_tree_as_sympy(e, s):
    _derivative._KNOWN.clear()
    assert _same(derivative(e, s), sp.diff(e, s))


def test_the_flexible_arm():
    # rational in cos(q2), sin(q2), float coefficients: the case it is written for
    plant = load_model("flexible_arm_2link")
    x, f = plant.states, plant.f
    lf = sp.Add(*[sp.diff(f[2], xi) * fi for xi, fi in zip(x, f, strict=True) if fi != 0])
    for e in (f[2], f[3], lf):
        _derivative._KNOWN.clear()
        got = gradient_entries(e, x)
        assert all(_same(a, sp.diff(e, xi)) for a, xi in zip(got, x, strict=True))


def test_unusual_trees_go_through_sympy():
    u = sp.Function("u")(x1)
    for e in (
        x1 * u,
        x1 * sp.Derivative(u, x1),
        x1 * sp.oo + x2,
        sp.Symbol("w", infinite=True) * x1,
    ):
        assert _same(derivative(e, x1), sp.diff(e, x1))
    assert derivative(x2**2, x1) == 0


def test_remembered_results_are_the_results():
    e = sp.sin(x1) * x2 / (1 + x1**2)
    first = derivative(e, x1)
    assert derivative(e, x1) is first
    assert _same(first, sp.diff(e, x1))
