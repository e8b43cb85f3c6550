"""Interconnection bounds (8.2.10) and the forms of Theorems 8.2.2-8.2.3 against closed forms."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from _tolerances import ESTIMATE_RTOL
from adaptrack import ModelError
from adaptrack.decentralized import (
    design_decentralized,
    estimate_gain,
    growth_checks,
    interconnection_bounds,
    load_system,
    matched_interconnections,
)
from decentralized._systems import oscillator_pair, t

y, y1, y2 = sp.symbols("y y1 y2", real=True)


@pytest.mark.parametrize("r", [0.5, 1.0, 2.0])
def test_cubic_growth_bound_is_its_closed_form(r):
    # |y + y^3/3| / |y| = 1 + y^2/3, largest at |y| = r
    value, exact = estimate_gain(sp.Matrix([y + y**3 / 3]), (y,), region=r)
    assert not exact and value == pytest.approx(1 + r * r / 3, rel=ESTIMATE_RTOL)


def test_ratio_suprema_at_zero_and_inside():
    # |0.7 sin y| / |y| -> 0.7 at y -> 0;  |y sin y| / |y| = |sin y| -> 1 at y = pi/2 (r = 2)
    assert estimate_gain(sp.Matrix([0.7 * sp.sin(y)]), (y,), region=2.0)[0] == pytest.approx(
        0.7, rel=ESTIMATE_RTOL
    )
    assert estimate_gain(sp.Matrix([y * sp.sin(y)]), (y,), region=2.0)[0] == pytest.approx(
        1.0, rel=ESTIMATE_RTOL
    )
    # two variables: |y1 cos y2| / ||y|| <= 1, reached on y2 = 0
    v = estimate_gain(sp.Matrix([y1 * sp.cos(y2)]), (y1, y2), region=1.0)[0]
    assert v == pytest.approx(1.0, rel=ESTIMATE_RTOL)


def test_linear_bounds_are_exact_and_time_varying_ones_estimated():
    value, exact = estimate_gain(sp.Matrix([3 * y1 + 4 * y2]), (y1, y2), region=1.0)
    assert exact and value == pytest.approx(5.0, rel=1e-14)
    value, exact = estimate_gain(
        sp.Matrix([(1 + sp.sin(t) / 2) * y]), (y,), region=1.0, time=t, horizon=10.0
    )
    assert not exact and value == pytest.approx(1.5, rel=ESTIMATE_RTOL)


def test_lipschitz_constant_of_a_sine():
    # d/dy (0.3 sin y) = 0.3 cos y: largest at y = 0
    value, _ = estimate_gain(sp.Matrix([0.3 * sp.sin(y)]), (y,), region=2.0, jacobian=True)
    assert value == pytest.approx(0.3, rel=ESTIMATE_RTOL)


def test_bundled_pair_bounds_and_their_rho():
    system = load_system("pair_sine")
    h, _ = matched_interconnections(system)
    b = interconnection_bounds(system, h)
    # |sin y| <= |y| and |y / (1 + y^2)| <= |y|, both tight at y -> 0
    assert b.xi == pytest.approx(np.array([[0, 0.5], [0.4, 0]]), rel=ESTIMATE_RTOL, abs=0)
    assert b.method == (("none", "estimate"), ("estimate", "none"))
    d = design_decentralized(system, alpha=1.0)
    assert [g.rho for g in d.local] == pytest.approx([1.25, 1.16], rel=ESTIMATE_RTOL)


def test_mixed_interconnection_uses_linear_growth():
    system = load_system("triple_tv")
    h, _ = matched_interconnections(system)
    b = interconnection_bounds(system, h)
    # h3 = 0.3 y2 cos(y3): ||h3|| <= 0.3 ||(y2, y3)||, reached on y3 = 0
    assert b.method[2][1] == b.method[2][2] == "linear growth estimate"
    assert b.xi[2, 1] == pytest.approx(0.3, rel=ESTIMATE_RTOL)
    assert b.xi[1, 0] == pytest.approx(0.2, rel=1e-14) and b.method[1][0] == "exact"


def test_given_bounds_scale_with_the_output_matrix():
    # y_j = 2 q_j: rho_i = 1 + (xi_ij ||C_j||)^2 with ||C_j|| = 2
    q1, v1, q2, v2, u1, u2 = sp.symbols("q1 v1 q2 v2 u1 u2", real=True)
    from adaptrack.decentralized import InterconnectedSystem, Subsystem

    subs = [
        Subsystem(
            name=f"S{k}",
            states=(q, v),
            inputs=(u,),
            dynamics=(v, u),
            outputs=(2 * q,),
            output_names=(f"y{k}",),
            coupling=(0, sp.sin(sp.Symbol(f"y{3 - k}"))),
        )
        for k, (q, v, u) in ((1, (q1, v1, u1)), (2, (q2, v2, u2)))
    ]
    system = InterconnectedSystem(name="scaled", subsystems=subs, xi=((0, 0.3), (0.1, 0)))
    d = design_decentralized(system, alpha=1.0)
    assert d.bounds.method == (("none", "given"), ("given", "none"))
    assert [g.rho for g in d.local] == pytest.approx([1 + 0.36, 1 + 0.04], rel=1e-14)


def test_unbounded_offset_and_growth_forms():
    with pytest.raises(ModelError, match="does not vanish at y = 0"):
        design_decentralized(oscillator_pair("offset"), alpha=1.0)
    system = oscillator_pair("cube", region=0.5)
    h, _ = matched_interconnections(system)
    checks = {(c.subsystem, c.name): c for c in growth_checks(system, h)}
    # ||0.5 y^3|| / |y| <= 0.5 r^2 = 0.125; Lipschitz 1.5 y^2 -> 0.375 at r = 0.5
    assert "L = 0.125" in checks[("S1", "linear growth")].reason
    assert "L = 0.375" in checks[("S1", "lipschitz")].reason
    assert checks[("S1", "lipschitz")].verdict == "estimate"


@settings(max_examples=15, deadline=None)
@given(c=st.floats(0.05, 3.0), k=st.floats(0.2, 3.0))
def test_scaled_sine_bound_is_c_times_k(c, k):
    # |c sin(k y)| / |y| <= c k, the supremum being the limit at y -> 0
    value, exact = estimate_gain(sp.Matrix([c * sp.sin(k * y)]), (y,), region=1.0, seed=3)
    assert not exact and value == pytest.approx(c * k, rel=ESTIMATE_RTOL)


def test_given_bounds_must_cover_the_structure():
    system = load_system("pair_sine")
    wrong = type(system)(name="w", subsystems=system.subsystems, xi=((0, 0.5), (0, 0)))
    with pytest.raises(ModelError, match=r"S2: bounds: h_i depends on \['S1'\]"):
        design_decentralized(wrong, alpha=1.0)
