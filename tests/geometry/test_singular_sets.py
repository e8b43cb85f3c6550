"""Singular sets with no real points are reported empty; parameter factors stay.

Each decoupling determinant is derived by hand in the test's comment and its
positivity checked numerically on a grid (a second method)."""

from __future__ import annotations

import textwrap

import numpy as np
import sympy as sp

from adaptrack import analyze, parse_model
from adaptrack.geometry import singular_set


def _model(text: str):
    return parse_model(textwrap.dedent(text), filename="singular_sets.toml")


# q' = D(q2) u with the inertia matrix of a rigid two-link arm (point masses,
# unit lengths): D = [[m1 + 2 m2 + 2 m2 c2, m2 + m2 c2], [m2 + m2 c2, m2]].
# det D = (m1 + 2 m2 + 2 m2 c2) m2 - m2^2 (1 + c2)^2 = m2 (m1 + m2 - m2 c2^2)
#       = m2 (m1 + m2 sin^2 q2) > 0 for positive masses.
ARM = """
    name = "rigid_arm_inertia"
    states = ["q1", "q2"]
    inputs = ["u1", "u2"]
    [{table}]
    m1 = 1.0
    m2 = 0.5
    [dynamics]
    q1 = "(m1 + 2*m2 + 2*m2*cos(q2))*u1 + (m2 + m2*cos(q2))*u2"
    q2 = "(m2 + m2*cos(q2))*u1 + m2*u2"
    [outputs]
    y1 = "q1"
    y2 = "q2"
"""


def test_rigid_arm_determinant_with_known_masses_has_no_real_zeros():
    q2 = np.linspace(-np.pi, np.pi, 2001)
    det = 0.5 * (1.0 + 0.5 - 0.5 * np.cos(q2) ** 2)
    assert det.min() > 0.49  # = m2 m1 at q2 = 0: positive on the whole circle
    a = analyze(_model(ARM.format(table="constants")))
    rd = a.relative_degree
    assert rd.degrees == (1, 1)
    assert rd.singular_set.empty and rd.singular_set.describe() == ""
    assert rd.strong is True
    assert a.to_dict()["decoupling_singular_set"] == ""
    assert a.linearizability.singular_set.empty


def test_rigid_arm_with_unknown_masses_keeps_parameter_dependent_factors():
    a = analyze(_model(ARM.format(table="parameters")))
    sing = a.relative_degree.singular_set
    m1, m2 = a.model.parameter_symbols
    q2 = a.model.states[1]
    assert [str(f) for f in sing.parameter_factors] == ["m2"]
    (fac,) = sing.state_factors
    assert sp.simplify(fac - (m1 + m2 * sp.sin(q2) ** 2)) == 0
    assert sing.depends_on_parameters
    assert a.to_dict()["decoupling_parameter_conditions"] == ["m2 != 0"]


# L_g L_f h = (sin^2 x2 + cos^2 x2) (2 + cos x1): identically 2 + cos x1 >= 1.
PYTHAGORAS = """
    name = "pythagoras"
    states = ["x1", "x2"]
    inputs = ["u"]
    [dynamics]
    x1 = "x2"
    x2 = "(sin(x2)**2 + cos(x2)**2)*(2 + cos(x1))*u"
    [outputs]
    y = "x1"
"""


def test_pythagorean_factor_is_dropped():
    a = analyze(_model(PYTHAGORAS))
    assert a.relative_degree.singular_set.empty
    assert a.relative_degree.strong is True
    assert a.linearizability.singular_set_text() == ""


def test_factors_that_can_vanish_are_kept():
    x1, x2, k = sp.symbols("x1 x2 k", real=True)
    # 1 + sin(x1) = 0 at x1 = -pi/2; cos(x2) = 0 at pi/2; k is a parameter condition
    s = singular_set(k * (1 + sp.sin(x1)) * sp.cos(x2), (x1, x2))
    assert set(s.state_factors) == {1 + sp.sin(x1), sp.cos(x2)}
    assert s.parameter_conditions() == ["k != 0"]
    # known constants: k = 3 is no condition; 3 - 2 cos^2 >= 1 is never zero
    s = singular_set(k * (k - 2 * sp.cos(x2) ** 2) * x1, (x1, x2), constants={k: 3.0})
    assert s.state_factors == (x1,) and s.parameter_factors == ()
    assert s.contains({x1: 0.0, x2: 1.0}) is True
    assert s.contains({x1: 0.5, x2: 1.0}) is False
