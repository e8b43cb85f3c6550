"""Relative degree not defined at the operating point, and true parameter values
that violate a reported condition: complete answers, no crash (answers by hand)."""

from __future__ import annotations

import json
import textwrap

from adaptrack import analyze, parse_model
from adaptrack.cli import main


def _model(text: str):
    return parse_model(textwrap.dedent(text), filename="singular_point.toml")


def _cli_json(tmp_path, text: str) -> dict:
    path = tmp_path / "m.toml"
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    out = tmp_path / "m.json"
    assert main(["analyze", str(path), "--format", "json", "--out", str(out)]) == 0
    return json.loads(out.read_text(encoding="utf-8"))


# L_g h = x1 vanishes at the origin (the operating point); elsewhere r = 1,
# z2 = x2 (L_g x2 = 0) and on z1 = x1 = 0 the zero dynamics are x2' = -x2.
SISO = """
    name = "siso_singular_at_x0"
    states = ["x1", "x2"]
    inputs = ["u"]
    [dynamics]
    x1 = "x2 + x1*u"
    x2 = "-x2 + x1"
    [outputs]
    y = "x1"
"""


def test_siso_decoupling_vanishes_at_operating_point(tmp_path):
    a = analyze(_model(SISO))
    rd, nf = a.relative_degree, a.normal_form
    x2 = a.model.states[1]
    assert rd.degrees == (1,) and rd.defined is True
    assert rd.defined_at_operating_point is False
    assert rd.singular_set.describe() == "x1 = 0"
    assert "lies on the singular set x1 = 0" in rd.operating_point_reason
    # zero dynamics given where they are defined, no eigenvalues at x0
    assert nf.zero_dynamics_states == (x2,) and nf.zero_dynamics == (-x2,)
    assert nf.eigenvalues == ()
    assert a.minimum_phase is None
    assert "not defined at the operating point" in nf.reason

    d = _cli_json(tmp_path, SISO)
    assert d["relative_degree_defined"] is False
    assert d["relative_degree_defined_generically"] is True
    assert d["decoupling_singular_set"] == "x1 = 0"
    assert d["decoupling_singular_at_operating_point"] is True
    assert d["zero_dynamics"] == ["x2' = -x2"]
    assert d["zero_dynamics_eigenvalues"] == []
    assert d["minimum_phase"] is None
    assert "not defined at the operating point" in d["minimum_phase_reason"]


# S = [[x1, 0], [0, 1]] (L_g1 x1 = x1, L_g2 x2 = 1): det S = x1 vanishes at x0 = 0.
MIMO = """
    name = "mimo_singular_at_x0"
    states = ["x1", "x2", "x3"]
    inputs = ["u1", "u2"]
    [dynamics]
    x1 = "x1*u1"
    x2 = "u2"
    x3 = "-x3 + x1"
    [outputs]
    y1 = "x1"
    y2 = "x2"
"""


def test_mimo_decoupling_matrix_singular_at_operating_point(tmp_path):
    a = analyze(_model(MIMO))
    rd = a.relative_degree
    assert rd.degrees == (1, 1)
    assert rd.defined_at_operating_point is False
    assert rd.singular_set.describe() == "x1 = 0"
    d = _cli_json(tmp_path, MIMO)
    assert d["relative_degree_defined"] is False
    assert d["decoupling_singular_at_operating_point"] is True
    assert d["zero_dynamics"] == ["x3' = -x3"]
    assert d["minimum_phase"] is None


# x2' = a u with true a = 0: generically r = 2 with L_g L_f h = a, det[g, ad_f g]
# = a^2; with a = 0 the input does not enter at all.
VIOLATED = """
    name = "violated_condition"
    states = ["x1", "x2"]
    inputs = ["u"]
    [parameters]
    a = 0.0
    [dynamics]
    x1 = "x2"
    x2 = "a*u"
    [outputs]
    y = "x1"
"""


def test_true_parameters_violating_a_condition_are_named(tmp_path):
    a = analyze(_model(VIOLATED))
    lin, rd = a.linearizability, a.relative_degree
    assert [str(c) for c in lin.singular_set.parameter_factors] == ["a"]
    assert lin.violated_conditions == ("a != 0 (a = 0)",)
    assert a.feedback_linearizable is False
    assert "a != 0 (a = 0)" in lin.reason and "operating point" not in lin.reason
    assert rd.defined is True and rd.defined_at_operating_point is False
    assert "true parameter values" in rd.operating_point_reason
    assert "a != 0 (a = 0)" in rd.operating_point_reason
    assert "singular set" not in rd.operating_point_reason
    d = _cli_json(tmp_path, VIOLATED)
    assert d["feedback_linearizable"] is False
    assert d["linearizability_violated_conditions"] == ["a != 0 (a = 0)"]
    assert d["decoupling_violated_conditions"] == ["a != 0 (a = 0)"]
    assert d["relative_degree_defined"] is False
    assert d["minimum_phase"] is None


def test_same_plant_with_a_nonzero_is_fine():
    a = analyze(_model(VIOLATED.replace("a = 0.0", "a = 2.0")))
    assert a.feedback_linearizable is True
    assert a.linearizability.violated_conditions == ()
    assert a.relative_degree.defined_at_operating_point is True
    assert a.minimum_phase is True
