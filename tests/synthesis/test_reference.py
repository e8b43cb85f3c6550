"""Desired-output references: derivatives against hand-differentiated closed forms."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptrack.synthesis import (
    TIME,
    OptionsError,
    Reference,
    callable_reference,
    constant,
    expression,
    polynomial,
    quintic,
    sinusoid,
    sum_of_sinusoids,
)

t = TIME
# closed forms evaluated with numpy against lambdified SymPy: ulp-level agreement
NUM_RTOL = 1e-12


def _zero(expr) -> bool:
    return sp.expand(expr) == 0


def test_sinusoid_derivatives_exact():
    A, w, ph, off = sp.Rational(1, 4), 2, sp.Rational(1, 3), 5
    d = sinusoid(A, w, ph, off).derivatives(4)
    hand = [
        off + A * sp.sin(w * t + ph),
        A * w * sp.cos(w * t + ph),
        -A * w**2 * sp.sin(w * t + ph),
        -A * w**3 * sp.cos(w * t + ph),
        A * w**4 * sp.sin(w * t + ph),
    ]
    assert all(_zero(a - b) for a, b in zip(d, hand, strict=True))


def test_sum_of_sinusoids_and_polynomial():
    d = sum_of_sinusoids([(1, 2), (3, 5, 1)], offset=1).derivatives(2)
    assert _zero(d[2] - (-4 * sp.sin(2 * t) - 75 * sp.sin(5 * t + 1)))
    d = polynomial([1, 2, 0, 4]).derivatives(4)
    assert [sp.expand(e) for e in d] == [1 + 2 * t + 4 * t**3, 2 + 12 * t**2, 24 * t, 24, 0]


def test_quintic_boundary_conditions_and_shape():
    t0, t1, y0, y1 = sp.Integer(1), sp.Integer(3), sp.Rational(1, 2), sp.Integer(2)
    d = quintic(t0, t1, y0, y1).derivatives(3)
    assert d[0].subs(t, t0) == y0 and d[0].subs(t, t1) == y1
    for k in (1, 2):  # rest to rest: zero velocity and acceleration at both ends
        assert d[k].subs(t, t0) == 0 and d[k].subs(t, t1) == 0
        assert d[k].subs(t, 0) == 0 and d[k].subs(t, 5) == 0  # constant outside
    assert d[0].subs(t, 0) == y0 and d[0].subs(t, 7) == y1
    # inside: y0 + (y1 - y0)(10 s^3 - 15 s^4 + 6 s^5), s = (t - t0)/(t1 - t0)
    for tv in (sp.Rational(3, 2), 2, sp.Rational(11, 4)):
        s = (tv - t0) / (t1 - t0)
        assert d[0].subs(t, tv) == y0 + (y1 - y0) * (10 * s**3 - 15 * s**4 + 6 * s**5)
        assert d[1].subs(t, tv) == (y1 - y0) * (30 * s**2 - 60 * s**3 + 30 * s**4) / (t1 - t0)
    assert d[0].subs(t, 2) == y0 + (y1 - y0) / 2  # symmetric midpoint
    # the jerk steps at the ends: 60 (y1 - y0) / T^3 just inside t0
    assert d[3].subs(t, t0) == 60 * (y1 - y0) / (t1 - t0) ** 3
    assert d[3].subs(t, t0 - sp.Rational(1, 10)) == 0


def test_quintic_numeric_matches_the_known_polynomial():
    ref = quintic(0, 1, 0, 1)
    ts = np.linspace(-0.5, 1.5, 41)
    vals = ref.evaluate(ts, 1)
    s = np.clip(ts, 0, 1)
    assert vals.shape == (41, 2)
    assert np.allclose(vals[:, 0], 10 * s**3 - 15 * s**4 + 6 * s**5, rtol=NUM_RTOL, atol=1e-15)
    assert np.allclose(vals[:, 1], 30 * s**2 - 60 * s**3 + 30 * s**4, rtol=NUM_RTOL, atol=1e-15)


def test_vector_and_evaluate_stack_per_output():
    ref = Reference.stack([sinusoid(1, 8), constant(3)])
    assert ref.n_outputs == 2 and ref.symbolic
    vec = ref.vector((2, 1))
    assert list(vec) == [sp.sin(8 * t), 8 * sp.cos(8 * t), -64 * sp.sin(8 * t), 3, 0]
    tv = 0.3
    expected = [np.sin(8 * tv), 8 * np.cos(8 * tv), -64 * np.sin(8 * tv), 3.0, 0.0]
    assert np.allclose(ref.evaluate(tv, (2, 1)), expected, rtol=NUM_RTOL, atol=0)
    assert ref.evaluate([0.1, 0.2, 0.3], (2, 1)).shape == (3, 5)
    with pytest.raises(OptionsError, match="pass output="):
        ref.derivatives(1)


def test_expression_validation():
    assert expression(sp.exp(-t) * sp.cos(t)).derivatives(1)[1] == sp.diff(sp.exp(-t) * sp.cos(t))
    with pytest.raises(OptionsError, match=r"may depend only on the time symbol TIME.*\['a'\]"):
        expression(sp.Symbol("a") * t)
    with pytest.raises(OptionsError, match="not a string"):
        expression("sin(t)")
    with pytest.raises(OptionsError, match="quintic needs t0 < t1"):
        quintic(1, 1, 0, 1)
    with pytest.raises(OptionsError, match="amplitude must be a number"):
        sinusoid("x", 1)


def test_callable_reference():
    def func(tv):
        return np.array([[np.sin(tv), np.cos(tv), -np.sin(tv)]])

    ref = callable_reference(func, 2)
    assert not ref.symbolic and ref.n_outputs == 1 and ref.order == 2
    assert np.allclose(ref.evaluate(0.5, 1), [np.sin(0.5), np.cos(0.5)], rtol=NUM_RTOL)
    assert ref.evaluate(np.array([0.1, 0.2]), 2).shape == (2, 3)
    with pytest.raises(OptionsError, match="supplies derivatives up to order 2; 3 requested"):
        ref.evaluate(0.0, 3)
    with pytest.raises(OptionsError, match="no symbolic derivatives"):
        ref.derivatives(1)
    with pytest.raises(OptionsError, match=r"must return shape \(n_outputs, 4\)"):
        callable_reference(func, 3)
    # mixed stack: the symbolic part is compiled, orders limited by the callable
    mixed = Reference.stack([ref, sinusoid(2, 1)])
    assert not mixed.symbolic and mixed.order == 2
    assert np.allclose(
        mixed.evaluate(0.5, (1, 2)),
        [np.sin(0.5), np.cos(0.5), 2 * np.sin(0.5), 2 * np.cos(0.5), -2 * np.sin(0.5)],
        rtol=NUM_RTOL,
    )


def test_regulation_is_constant_zero():
    ref = constant(0)
    assert ref.vector(3) == sp.ImmutableMatrix([0, 0, 0, 0])
    assert np.array_equal(ref.evaluate(np.array([0.0, 1.0]), 1), np.zeros((2, 2)))


# ---------------------------------------------------------------- polynomial: the fast path
_COEFFICIENT = st.one_of(
    st.integers(-3, 3),
    st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False),
    st.fractions(max_denominator=9).map(lambda f: sp.Rational(f.numerator, f.denominator)),
)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(coeffs=st.lists(_COEFFICIENT, min_size=1, max_size=7))
def test_polynomial_derivatives_are_sympys(coeffs):
    # the coefficient-vector derivative builds the very expression SymPy's term-by-term
    # sum and diff build (structurally: srepr), so every later step sees the same tree
    expr = sum(sp.sympify(c, strict=True) * t**i for i, c in enumerate(coeffs))
    ref = polynomial(coeffs)
    assert sp.srepr(ref.expressions[0]) == sp.srepr(expr)
    for d in ref.derivatives(len(coeffs) + 1)[1:]:
        expr = sp.diff(expr, t)
        assert sp.srepr(d) == sp.srepr(expr)


def test_polynomial_of_a_thousand_coefficients():
    # 1,000 coefficients: y_d(0.5) and its first derivative against numpy's polynomial
    # evaluation of the same floats (Horner's rule: a different summation order, so
    # agreement to a few ulp of the largest term, ~1e-12 relative here)
    rng = np.random.default_rng(16)
    c = rng.uniform(-1, 1, 1000) / np.arange(1, 1001)
    ref = polynomial(c.tolist())
    y0, y1 = ref.derivatives(1)
    assert len(y0.args) == 1000 and len(y1.args) == 999
    y = ref.evaluate(0.5, 1)
    want = [
        np.polynomial.polynomial.polyval(0.5, np.polynomial.polynomial.polyder(c, m))
        for m in (0, 1)
    ]
    np.testing.assert_allclose(y, want, rtol=NUM_RTOL, atol=NUM_RTOL)


def test_sum_of_sinusoids_is_the_sum_of_its_terms():
    comps = [(0.5, 1.0), (0.25, 3.0, 0.2), (2, 5)]
    expr = 1 + sum(
        sp.sympify(c[0]) * sp.sin(sp.sympify(c[1]) * t + (c[2] if len(c) > 2 else 0)) for c in comps
    )
    assert sp.srepr(sum_of_sinusoids(comps, offset=1).expressions[0]) == sp.srepr(sp.sympify(expr))
