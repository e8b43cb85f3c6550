"""The analysis of the bundled thesis plants against the thesis, derived by hand."""

from __future__ import annotations

import pytest
import sympy as sp

from _tolerances import EIG_ATOL
from adaptrack import analyze, load_model


def _eq(a, b) -> bool:
    return sp.simplify(sp.expand(sp.sympify(a) - sp.sympify(b))) == 0


def _sym(plant, name):
    table = {
        str(s): s
        for s in (*plant.states, *plant.inputs, *plant.parameter_symbols, *plant.constant_symbols)
    }
    return table[name]


@pytest.fixture(scope="module")
def ex631():
    plant = load_model("ex6_3_1")
    return plant, analyze(plant)


def test_ex_6_3_1_brackets_against_6_3_31(ex631):
    """(6.3.31), re-derived: g = (0,0,0,1/J) constant, so ad_f^k g = -(df/dx) ad_f^(k-1) g.

    With [f, g] = (dg/dx) f - (df/dx) g (2.3.6) and p2 = 1/I:
      ad_f g   = (0, 0, -1/J, 0)
      ad_f^2 g = (0, k p2/J, 0, -k/J^2)
      ad_f^3 g = (-k p2/J, 0, k/J^2, 0)
    The thesis prints ad_f g and ad_f^3 g with the opposite sign (the other
    bracket convention); the column order g, ad_f g, ad_f^2 g, ad_f^3 g and the
    rank agree. See docs/errata.md.
    """
    plant, a = ex631
    k, J, p2 = (_sym(plant, n) for n in ("k", "J", "p2"))
    expected = sp.Matrix(
        [
            [0, 0, 0, -k * p2 / J],
            [0, 0, k * p2 / J, 0],
            [0, -1 / J, 0, k / J**2],
            [1 / J, 0, -k / J**2, 0],
        ]
    )
    got = a.linearizability.matrix
    assert got.shape == (4, 4)
    assert all(_eq(e, 0) for e in got - expected)
    assert a.linearizability.rank == 4
    assert a.feedback_linearizable is True
    # det = k^2 p2^2 / J^4 (by hand): the condition is k p2 != 0. k = 100 and J = 1
    # are known constants, substituted, so only the unknown p2 is left as a condition.
    assert _eq(got.det(), k**2 * p2**2 / J**4)
    assert {str(c) for c in a.linearizability.singular_set.parameter_factors} == {"p2"}
    assert a.linearizability.singular_set.empty


def test_ex_6_3_1_relative_degree_and_yhat_6_3_40(ex631):
    plant, a = ex631
    x1, x2, x3, x4 = plant.states
    k = _sym(plant, "k")
    assert a.relative_degree.degrees == (4,)
    tr = a.transformation
    p1h, p2h = tr.estimates
    expected = [
        x1,
        x2,
        -p1h * sp.sin(x1) - p2h * k * (x1 - x3),
        -p1h * x2 * sp.cos(x1) - p2h * k * (x2 - x4),
    ]  # (6.3.40)
    assert all(_eq(g, e) for g, e in zip(tr.yhat, expected, strict=True))
    J = _sym(plant, "J")
    assert _eq(tr.beta_hat[0, 0], k * p2h / J)  # 1/beta of (6.3.43)
    assert a.minimum_phase is True
    assert a.zero_dynamics == ()


def test_ex_6_3_1_regressors_6_3_46_6_3_47(ex631):
    plant, a = ex631
    x1, x2, x3, x4 = plant.states
    k = _sym(plant, "k")
    tr = a.transformation
    p1h, p2h = tr.estimates
    Y_x = sp.Matrix(
        [
            [0, 0],
            [-sp.sin(x1), -k * (x1 - x3)],
            [0, 0],
            [
                sp.sin(x1) * (p1h * sp.cos(x1) + k * p2h),
                k * (x1 - x3) * (p1h * sp.cos(x1) + k * p2h),
            ],
        ]
    )
    # (6.3.47) prints +d yhat/d phat; Y_p = -d yhat/d phat (3.3.14), docs/errata.md E4.
    Y_p = -sp.Matrix(
        [[0, 0], [0, 0], [-sp.sin(x1), -k * (x1 - x3)], [-x2 * sp.cos(x1), -k * (x2 - x4)]]
    )
    assert all(_eq(e, 0) for e in tr.Y_x - Y_x)
    assert all(_eq(e, 0) for e in tr.Y_p - Y_p)


def test_ex_3_8_1():
    plant = load_model("ex3_8_1")
    a = analyze(plant)
    x1, x2 = plant.states
    tr = a.transformation
    (ph,) = tr.estimates
    assert all(_eq(g, e) for g, e in zip(tr.yhat, [x1, ph * sp.sin(x2)], strict=True))  # (3.8.6)
    p = plant.parameter_symbols[0]
    assert _eq(a.relative_degree.decoupling_matrix[0, 0], p * sp.cos(x2))
    assert _eq(tr.beta_hat[0, 0], ph * sp.cos(x2))
    assert [str(f) for f in a.relative_degree.singular_set.state_factors] == ["cos(x2)"]
    assert a.relative_degree.strong is False
    assert a.linearizability.singular_set_text() == "cos(x2) = 0"
    # (3.8.8): Y_x = (sin x2, 0), Y_p = (0, -sin x2)
    assert all(_eq(e, 0) for e in tr.Y_x - sp.Matrix([[sp.sin(x2)], [0]]))
    assert all(_eq(e, 0) for e in tr.Y_p - sp.Matrix([[0], [-sp.sin(x2)]]))
    assert a.pure_feedback.holds and a.extended_matching.holds


def test_ex_5_6_1_zero_dynamics():
    """(5.6.1) with +x1 in x3' (docs/errata.md E5): z2 = x3, z1 = 0 forces x1 = x2 = 0,
    so z2' = x1 - 4 x3 = -4 x3 (with -x1 the zero dynamics are the same)."""
    plant = load_model("ex5_6_1")
    a = analyze(plant)
    x3 = plant.states[2]
    assert a.relative_degree.degrees == (2,)
    nf = a.normal_form
    assert nf.zero_dynamics_states == (x3,)
    assert _eq(nf.zero_dynamics[0], -4 * x3)
    assert len(nf.eigenvalues) == 1
    assert abs(nf.eigenvalues[0] - (-4)) < EIG_ATOL
    assert a.minimum_phase is True
    assert a.to_dict()["zero_dynamics"] == ["x3' = -4*x3"]


def test_ex_7_3_1_reduced_model():
    plant = load_model("ex7_3_1")
    assert plant.fast is not None
    red = plant.reduce()
    x1, x2 = red.states
    (u,) = red.inputs
    (p,) = red.parameter_symbols
    # (7.3.22): x2' = p (1.2 x1 + 10 x2 - x2^3) + u
    assert _eq(red.rhs[1], p * (sp.Rational(6, 5) * x1 + 10 * x2 - x2**3) + u)
    assert _eq(red.rhs[0], -x2)
    a = analyze(plant)
    assert a.model == red
    assert a.relative_degree.degrees == (2,)
    tr = a.transformation
    assert _eq(tr.yhat[0], sp.exp(x1) + x1 - 1)
    assert _eq(tr.yhat[1], -x2 * (1 + sp.exp(x1)))  # (7.3.23)
    assert _eq(tr.beta_hat[0, 0], -(1 + sp.exp(x1)))  # (7.3.26)
    (ph,) = tr.estimates
    alpha = x2**2 * sp.exp(x1) - ph * (sp.exp(x1) + 1) * (
        sp.Rational(6, 5) * x1 + 10 * x2 - x2**3
    )  # (7.3.25)
    assert _eq(tr.alpha_hat[0], alpha)
    assert a.relative_degree.strong is True


def test_flexible_arm_vector_relative_degree():
    plant = load_model("flexible_arm_2link")
    a = analyze(plant)
    assert a.relative_degree.degrees == (4, 4)
    assert a.feedback_linearizable is True
    assert a.linearizability.rank == 8
    assert a.minimum_phase is True
    # S = D^{-1} K J_m^{-1}: det S = k^2 / (jm^2 det D), by hand.
    c = {str(s): s for s in plant.constant_symbols}
    q12 = plant.states[1]
    d11 = c["alpha"] + 2 * c["epsilon"] * sp.cos(q12) + 2 * c["gamma"] * sp.sin(q12)
    d12 = c["beta"] + c["epsilon"] * sp.cos(q12) + c["gamma"] * sp.sin(q12)
    detD = d11 * c["beta"] - d12**2
    S = a.relative_degree.decoupling_matrix
    assert _eq(sp.cancel(S.det() - c["k"] ** 2 / (c["jm"] ** 2 * detD)), 0)
