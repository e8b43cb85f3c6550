"""Matching (Assumption 8.2.1) and uniform complete controllability (Assumption 8.2.2)."""

from __future__ import annotations

import pytest
import sympy as sp

from adaptrack import ModelError
from adaptrack.decentralized import (
    InterconnectedSystem,
    Subsystem,
    check_controllability,
    design_decentralized,
    matched_interconnections,
)
from decentralized._systems import t

x1, x2, z, u, v, w2 = sp.symbols("x1 x2 z u v w2", real=True)
y2 = sp.Symbol("y2", real=True)


def _pair(dynamics, coupling, inputs=(u,)):
    s1 = Subsystem(
        name="S1",
        states=(x1, x2),
        inputs=inputs,
        dynamics=dynamics,
        outputs=(x1,),
        output_names=("y1",),
        coupling=coupling,
    )
    s2 = Subsystem(
        name="S2", states=(z,), inputs=(w2,), dynamics=(w2,), outputs=(z,), output_names=("y2",)
    )
    return InterconnectedSystem(name="p", subsystems=(s1, s2))


def test_matching_h_against_a_hand_derivation():
    # B = (1, 2), H = (sin y2, 2 sin y2) = B sin(y2): h = sin(y2)
    s = _pair((x2 + u, 2 * u), (sp.sin(y2), 2 * sp.sin(y2)))
    h, checks = matched_interconnections(s)
    assert sp.simplify(h[0][0] - sp.sin(y2)) == 0
    assert [c.verdict for c in checks] == ["holds", "holds"]


def test_matching_with_time_varying_b():
    b = 1 + sp.sin(t) / 2
    s = _pair((x2, b * u), (0, b * y2**3))
    h, checks = matched_interconnections(s)
    assert sp.simplify(h[0][0] - y2**3) == 0 and checks[0].verdict == "holds"


def test_matching_fails_off_the_range_of_b():
    s = _pair((x2, u), (sp.sin(y2), 0))
    h, checks = matched_interconnections(s)
    assert h[0] is None
    assert checks[0].verdict == "fails" and "rows x1" in checks[0].reason


def test_matching_with_two_inputs():
    s = _pair((u, v), (sp.sin(y2), y2), inputs=(u, v))
    h, _ = matched_interconnections(s)
    assert list(h[0]) == [sp.sin(y2), y2]


def test_controllability_of_a_controllable_and_an_uncontrollable_pair():
    ok = _pair((x2, u), (0, 0))
    bad = _pair((x1 + u, 2 * x2), (0, 0))  # A = diag(1, 2), B = (1, 0): x2 unreachable
    assert check_controllability(ok)[0].verdict == "holds"
    c = check_controllability(bad)[0]
    assert c.verdict == "fails" and "rank [B, AB, ...] = 1 < n = 2" in c.reason


def test_controllability_of_time_varying_pairs():
    ok = _pair((x2, -(1 + sp.sin(t) / 2) * x1 + u), (0, 0))
    c = check_controllability(ok, horizon=5.0)[0]
    assert c.verdict == "estimate" and "smallest eigenvalue" in c.reason
    bad = _pair(((1 + sp.sin(t) / 2) * u, 0), (0, 0))  # x2' = 0: never reached
    assert check_controllability(bad, horizon=5.0)[0].verdict == "fails"


def test_nonlinear_form_matching_and_design_refusal():
    # the form (8.4.1): g_1(x_1) = (0, 2 + cos x1), H_1 = g_1 sin(y2): h_1 = sin(y2)
    g = 2 + sp.cos(x1)
    s = _pair((x2, -sp.sin(x1) + g * u), (0, g * sp.sin(y2)))
    h, checks = matched_interconnections(s)
    assert sp.simplify(h[0][0] - sp.sin(y2)) == 0 and checks[0].verdict == "holds"
    assert check_controllability(s)[0].verdict == "not applicable"
    with pytest.raises(ModelError, match=r"\['S1'\] are not of the linear form \(8.2.1\)"):
        design_decentralized(s, alpha=1.0)


def test_design_refuses_an_uncontrollable_subsystem_with_its_reason():
    bad = _pair((x1 + u, 2 * x2), (0, 0))
    with pytest.raises(ModelError, match=r"S1: controllability: rank \[B, AB, \.\.\.\] = 1"):
        design_decentralized(bad, alpha=1.0)
