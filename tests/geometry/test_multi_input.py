"""The multi-input linearizability theorem: every G_i, not only the last one.

``G_i = span{ad_f^k g_j : k <= i, all j}``; the plant is linearizable near x0
iff every ``G_i`` (i <= n - 2) is involutive and of constant rank near x0 and
``G_(n-1)`` has rank n. Answers by hand in the docstrings; the reported
bracket is also checked against a central-difference bracket at a point.
"""

from __future__ import annotations

import json
import textwrap

import numpy as np
import sympy as sp

from adaptrack import analyze, parse_model
from adaptrack.cli import main

# central differences with step 1e-6 on smooth fields of unit scale: truncation
# ~1e-12, rounding ~1e-10 (eps / h); 1e-7 is far above both and far below 1
FD_ATOL = 1e-7


def _model(text: str):
    return parse_model(textwrap.dedent(text), filename="multi_input.toml")


# G_0 = span{g1, g2} with g1 = e2, g2 = e5 + x2 e1 is not involutive: [g1, g2] = e1.
# But e1 = -ad_f g1 lies in G_1, so testing G_1 alone (the distribution just
# before full rank) misses it.
G0_FAILS = """
    name = "g0_not_involutive"
    states = ["x1", "x2", "x3", "x4", "x5"]
    inputs = ["u1", "u2"]
    [dynamics]
    x1 = "x2 + x2*u2"
    x2 = "u1"
    x3 = "x4"
    x4 = "x5"
    x5 = "u2"
    [outputs]
    y1 = "x1"
    y2 = "x3"
"""


def test_first_distribution_not_involutive_is_reported():
    """By hand: f = (x2, 0, x4, x5, 0), g1 = e2, g2 = (x2, 0, 0, 0, 1).

    [g1, g2] = (dg2/dx) g1 - (dg1/dx) g2 = d g2 / d x2 = e1, and
    rank[g1, g2, e1] = 3 > 2: G_0 is not involutive. ad_f g1 = -e1, ad_f g2 = -e4
    (dg2/dx f = f2 e1 = 0), so G_1 = span{e1, e2, e4, e5 + x2 e1} = span{e1, e2, e4, e5}
    is constant and involutive; ad_f^2 g2 = e3 makes G_2 = R^5. Not linearizable."""
    a = analyze(_model(G0_FAILS))
    lin = a.linearizability
    assert a.feedback_linearizable is False
    assert lin.failing_distribution == 0
    assert lin.involutivity.failing_pair == ("g1", "g2")
    assert lin.involutivity.bracket == sp.Matrix([1, 0, 0, 0, 0])
    assert "G_0 = span{g1, g2} is not involutive" in lin.reason
    assert [c.rank for c in lin.distributions] == [2, 4, 5]

    # the same bracket by central differences at a generic point
    x = np.array([0.3, -0.7, 1.1, 0.4, -0.2])

    def g1(_x):
        return np.array([0.0, 1.0, 0.0, 0.0, 0.0])

    def g2(x):
        return np.array([x[1], 0.0, 0.0, 0.0, 1.0])

    h = 1e-6
    bracket = (g2(x + h * g1(x)) - g2(x - h * g1(x))) / (2 * h) - (
        g1(x + h * g2(x)) - g1(x - h * g2(x))
    ) / (2 * h)
    assert np.allclose(bracket, [float(e) for e in lin.involutivity.bracket], atol=FD_ATOL)

    d = a.to_dict()
    assert d["failing_distribution"] == 0
    assert d["failing_bracket"]["distribution"] == 0
    assert [c["involutive"] for c in d["linearizability_distributions"]] == [False, None, None]


# The same chain without the x2 u2 term, plus nonlinear drift: linearizable.
PASSES = """
    name = "two_input_linearizable"
    states = ["x1", "x2", "x3", "x4", "x5"]
    inputs = ["u1", "u2"]
    [dynamics]
    x1 = "x2"
    x2 = "u1"
    x3 = "x4 + x1**2"
    x4 = "x5"
    x5 = "u2 + sin(x3)"
    [outputs]
    y1 = "x1"
    y2 = "x3"
"""


def test_two_input_linearizable_checks_every_distribution(tmp_path):
    """By hand: g1 = e2, g2 = e5; ad_f g1 = -(col 2 of df/dx) = -e1, ad_f g2 = -e4,
    so G_0 = span{e2, e5} and G_1 = span{e1, e2, e4, e5} are constant and
    involutive; ad_f^2 g2 = col 4 of df/dx = e3 gives G_2 = R^5 (rank 5 everywhere).
    Second route: y = (x1, x3) has vector relative degree (2, 3), 2 + 3 = n,
    decoupling matrix [[1, 0], [2 x1, 1]] (det 1), so the plant is linearizable."""
    a = analyze(_model(PASSES))
    lin = a.linearizability
    assert a.feedback_linearizable is True
    assert lin.failing_distribution is None
    assert [c.rank for c in lin.distributions] == [2, 4, 5]
    assert [c.rank_at_operating_point for c in lin.distributions] == [2, 4, 5]
    assert [c.involutivity.involutive if c.involutivity else None for c in lin.distributions] == [
        True,
        True,
        None,
    ]
    assert a.relative_degree.degrees == (2, 3)
    x1 = a.model.states[0]
    assert sp.expand(a.relative_degree.decoupling_matrix - sp.Matrix([[1, 0], [2 * x1, 1]])) == (
        sp.zeros(2, 2)
    )

    path = tmp_path / "m.toml"
    path.write_text(textwrap.dedent(PASSES), encoding="utf-8")
    out = tmp_path / "m.json"
    assert main(["analyze", str(path), "--format", "json", "--out", str(out)]) == 0
    d = json.loads(out.read_text(encoding="utf-8"))
    assert d["feedback_linearizable"] is True
    assert [c["rank"] for c in d["linearizability_distributions"]] == [2, 4, 5]
