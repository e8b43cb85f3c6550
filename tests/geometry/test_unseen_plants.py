"""Plants the toolkit has never seen: non-involutive, r < n, MIMO; values by hand."""

from __future__ import annotations

import json
import textwrap

import sympy as sp

from _tolerances import EIG_ATOL
from adaptrack import analyze, parse_model
from adaptrack.cli import main


def _model(text: str):
    return parse_model(textwrap.dedent(text), filename="unseen.toml")


NOT_INVOLUTIVE = """
    name = "not_involutive"
    states = ["x1", "x2", "x3"]
    inputs = ["u"]
    [dynamics]
    x1 = "u"
    x2 = "x1"
    x3 = "x2**2 + x2*u"
    [outputs]
    y = "x1"
"""


def test_not_involutive_reports_failing_bracket():
    """f = (0, x1, x2^2), g = (1, 0, x2). By hand: ad_f g = (0, -1, x1),
    [g, ad_f g] = (0, 0, 2), not in span{(1, 0, x2), (0, -1, x1)};
    ad_f^2 g = (0, 0, 2 x2), det[g, ad_f g, ad_f^2 g] = -2 x2."""
    a = analyze(_model(NOT_INVOLUTIVE))
    lin = a.linearizability
    assert a.feedback_linearizable is False
    assert lin.involutivity.failing_pair == ("g", "ad_f(g)")
    assert lin.involutivity.bracket == sp.Matrix([0, 0, 2])
    x1 = a.model.states[0]
    assert sp.expand(lin.matrix[:, 1] - sp.Matrix([0, -1, x1])) == sp.zeros(3, 1)
    assert lin.singular_set_text() == "x2 = 0"
    assert "not involutive" in lin.reason
    d = a.to_dict()
    # G_0 = span{g} is involutive (one field); G_1 = span{g, ad_f g} is the first to fail
    assert d["failing_bracket"] == {
        "pair": ["g", "ad_f(g)"],
        "bracket": ["0", "0", "2"],
        "distribution": 1,
    }
    assert d["failing_distribution"] == 1


UNSTABLE_ZD = """
    name = "unstable_zd"
    states = ["x1", "x2", "x3"]
    inputs = ["u"]
    [parameters]
    p = 2.0
    [dynamics]
    x1 = "x2"
    x2 = "p*x1*x3 + u"
    x3 = "x3 + x1"
    [outputs]
    y = "x1"
"""


def test_r_less_than_n_unstable_zero_dynamics():
    # z1 = (x1, x2) = 0 leaves x3' = x3: eigenvalue +1, not minimum phase.
    a = analyze(_model(UNSTABLE_ZD))
    assert a.relative_degree.degrees == (2,)
    (x3,) = a.normal_form.zero_dynamics_states
    assert a.normal_form.zero_dynamics == (x3,)
    assert abs(a.normal_form.eigenvalues[0] - 1) < EIG_ATOL
    assert a.minimum_phase is False


def test_critical_zero_dynamics_decided_exactly():
    """z1 = 0 leaves x3' = -x3^3: the linearization (eigenvalue 0) does not decide,
    the exact one-dimensional zero dynamics do: V = x3^2 gives V' = -2 x3^4 < 0, so
    they are asymptotically (Definition 5.2.3: minimum phase) but not exponentially stable."""
    text = UNSTABLE_ZD.replace('x3 = "x3 + x1"', 'x3 = "-x3**3 + x1"')
    a = analyze(_model(text))
    assert abs(a.normal_form.eigenvalues[0]) < EIG_ATOL
    assert a.minimum_phase is True
    assert a.normal_form.exponentially_stable is False
    assert "imaginary axis" in a.normal_form.reason
    assert "not exponentially" in a.normal_form.reason


MIMO = """
    name = "mimo"
    states = ["x1", "x2", "x3", "x4"]
    inputs = ["u1", "u2"]
    [parameters]
    p = 0.5
    q = -1.0
    [dynamics]
    x1 = "x2 + p*x1**2"
    x2 = "u1 + x1*u2"
    x3 = "q*sin(x1) + x1*u1 + u2"
    x4 = "-x4 + x1*x3"
    [outputs]
    y1 = "x1"
    y2 = "x3"
"""


def test_mimo_vector_relative_degree_and_zero_dynamics(tmp_path, capsys):
    """By hand: L_g h1 = 0, L_g L_f h1 = (1, x1) -> r1 = 2; L_g h2 = (x1, 1) -> r2 = 1.
    S = [[1, x1], [x1, 1]], det S = 1 - x1^2 (singular on x1 = +-1).
    z1 = (x1, x2 + p x1^2, x3) = 0 forces x1 = x2 = x3 = 0: zero dynamics x4' = -x4."""
    a = analyze(_model(MIMO))
    x1, _, _, x4 = a.model.states
    assert a.relative_degree.degrees == (2, 1)
    assert a.relative_degree.decoupling_matrix == sp.Matrix([[1, x1], [x1, 1]])
    facs = {str(f) for f in a.relative_degree.singular_set.state_factors}
    assert facs == {"x1 - 1", "x1 + 1"}
    nf = a.normal_form
    assert nf.zero_dynamics_states == (x4,)
    assert sp.expand(nf.zero_dynamics[0] + x4) == 0
    assert abs(nf.eigenvalues[0] + 1) < EIG_ATOL
    assert a.minimum_phase is True
    # the same through the CLI and a file on disk
    path = tmp_path / "mimo.toml"
    path.write_text(textwrap.dedent(MIMO))
    assert main(["analyze", str(path), "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["relative_degree"] == [2, 1]
    assert d["zero_dynamics"] == ["x4' = -x4"]
    assert d["decoupling_singular_set"] in ("x1 - 1 = 0 or x1 + 1 = 0", "x1 + 1 = 0 or x1 - 1 = 0")


def test_rank_drop_at_operating_point_is_undetermined():
    # x1' = x2^2 ... condition 1 rank: g = (0, 1), ad_f g = (-2 x2, 0): det = 2 x2,
    # full rank generically, rank 1 at the origin -> verdict None with the reason.
    a = analyze(
        _model("""
        name = "drop"
        states = ["x1", "x2"]
        inputs = ["u"]
        [dynamics]
        x1 = "x2**2"
        x2 = "u"
        [outputs]
        y = "x1"
    """)
    )
    lin = a.linearizability
    assert lin.rank == 2 and lin.rank_at_operating_point == 1
    assert a.feedback_linearizable is None
    assert lin.singular_set_text() == "x2 = 0"
