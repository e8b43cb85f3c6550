"""Exact FL (3.3.3) gives e' = A1 e; fixed estimates give e' = A1 e + Y_x ptilde.

Chain rule along the true plant at random points, and the printed controllers
of Ex 3.8.1 (3.8.7) and Ex 6.3.1 (6.3.41)-(6.3.43) with their errata corrected.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from adaptrack import analyze, load_model
from adaptrack.synthesis import (
    Reference,
    companion_gains,
    exact,
    mrac,
    nonadaptive,
    sinusoid,
)
from adaptrack.synthesis._reference_model import block_companion
from synthesis._support import Loop, close, reference_point

SEED = 7


@pytest.fixture(scope="module")
def arm():
    plant = load_model("flexible_arm_2link")
    return plant, analyze(plant)


def _check_exact(design, ref, draw, points=5):
    loop = Loop(design)
    rng = np.random.default_rng(SEED)
    for _ in range(points):
        r, rdot = reference_point(ref, rng.uniform(0, 5), design.reference_orders)
        out = loop.evaluate(draw(rng), [], r, rdot)
        A1e = design.A1 @ out["e"]
        assert close(out["edot"], A1e, scale=np.abs(design.A1).max() * np.abs(out["e"]).max())


def test_exact_ex_3_8_1():
    d = exact(load_model("ex3_8_1"), gains=[-100, -50])
    assert d.controller_states == () and d.lyapunov is None and not d.adaptive
    assert d.parameters[0] not in d.control.free_symbols  # p = 1 written as a number
    _check_exact(d, sinusoid(0.25, 2), lambda g: [g.uniform(-1, 1), g.uniform(-1.2, 1.2)])


def test_exact_ex_6_3_1():
    d = exact(load_model("ex6_3_1"), poles=[-10] * 4)
    assert d.A1[-1].tolist() == [-10000, -4000, -600, -40]
    _check_exact(d, sinusoid(1, 8), lambda g: g.uniform(-1, 1, 4))


def test_exact_flexible_arm_blockwise(arm):
    plant, analysis = arm
    d = exact(plant, poles=[[-2, -3, -4, -5], [-3, -3.5, -4, -6]], analysis=analysis)
    assert d.reference_orders == (4, 4)
    assert [str(s) for s in d.reference_symbols[:5]] == ["yd1", "yd1_1", "yd1_2", "yd1_3", "yd1_4"]
    assert [str(s) for s in d.gain_symbols[4:6]] == ["k2_1", "k2_2"]
    expected = block_companion(
        [companion_gains(poles=[-2, -3, -4, -5]), companion_gains(poles=[-3, -3.5, -4, -6])]
    )
    assert np.array_equal(d.A1, expected)
    assert d.A1[:4, 4:].tolist() == [[0] * 4] * 4  # decoupled blocks
    ref = Reference.stack([sinusoid(0.5, 1), sinusoid(0.3, 2, 0.4)])
    _check_exact(d, ref, lambda g: g.uniform(-0.8, 0.8, 8), points=3)


def test_nonadaptive_ex_6_3_1_error_is_driven_by_ptilde():
    plant = load_model("ex6_3_1")
    d = nonadaptive(plant, phat=[12, 2], poles=[-10] * 4)
    assert [str(s) for s in d.gain_symbols][-2:] == ["p1_hat", "p2_hat"]
    assert d.gain_values[-2:] == (12.0, 2.0)
    loop = Loop(d)
    rng = np.random.default_rng(SEED + 1)
    ref = sinusoid(1, 8)
    for _ in range(5):
        x = rng.uniform(-1, 1, 4)
        r, rdot = reference_point(ref, rng.uniform(0, 3), (4,))
        out = loop.evaluate(x, [], r, rdot)
        p1, p2, k = 12.0, 2.0, 100.0
        c = p1 * np.cos(x[0]) + k * p2
        Yx = np.array(  # (6.3.46)
            [
                [0, 0],
                [-np.sin(x[0]), -k * (x[0] - x[2])],
                [0, 0],
                [np.sin(x[0]) * c, k * (x[0] - x[2]) * c],
            ]
        )
        ptilde = np.array([9.8, 1.0]) - np.array([p1, p2])
        rhs = d.A1 @ out["e"] + Yx @ ptilde
        assert close(out["edot"], rhs, scale=np.abs(d.A1 @ out["e"]).max() + np.abs(rhs).max())


def test_ex_3_8_1_printed_controller_corrected():
    # (3.8.7) with docs/errata.md L7: u = x1^2 + (ydd + k1 e1 + k2 e2) / (phat cos x2)
    plant = load_model("ex3_8_1")
    d = mrac(plant, gains=[-100, -50], Gamma=0.1, P0=1.0, phat0=[2.0])
    x1, x2 = plant.states
    ph = d.controller_states[0]
    yd, yd1, yd2 = d.reference_symbols
    k1, k2 = d.gain_symbols[:2]
    e1, e2 = x1 - yd, ph * sp.sin(x2) - yd1
    printed = x1**2 + (yd2 + k1 * e1 + k2 * e2) / (ph * sp.cos(x2))
    assert sp.simplify(d.control[0] - printed) == 0
    assert d.error == sp.ImmutableMatrix([e1, e2])
    assert d.guard == ph * sp.cos(x2)
    # (3.8.10): phat' = Gamma^{-1} [sin x2, 0] P1^{-1} e, P1 the controller state (3.4.3)
    P1 = sp.Matrix(2, 2, lambda i, j: d.controller_states[1 + 2 * min(i, j) + max(i, j)])
    law = d.gain_symbols[3] * (sp.Matrix([[sp.sin(x2), 0]]) * P1.inv() * sp.Matrix([e1, e2]))[0]
    assert sp.simplify(d.controller_rhs[0] - law) == 0


def test_ex_6_3_1_control_matches_6_3_42_corrected():
    # u = J (v - alpha_hat) / (k p2hat) with alpha_hat of (6.3.42) (docs/errata.md L19)
    plant = load_model("ex6_3_1")
    d = nonadaptive(plant, phat=[12, 2], poles=[-10] * 4)
    x1, x2, x3, x4 = plant.states
    p1, p2 = d.gain_symbols[4:]
    k, J = 100, 1
    alpha = p1 * sp.sin(x1) * (x2**2 + p1 * sp.cos(x1) + k * p2) + k * p2 * (x1 - x3) * (
        k * p2 + sp.Rational(k, J) + p1 * sp.cos(x1)
    )
    yhat = [
        x1,
        x2,
        -p1 * sp.sin(x1) - p2 * k * (x1 - x3),
        -p1 * x2 * sp.cos(x1) - p2 * k * (x2 - x4),
    ]
    r = d.reference_symbols
    e = [yh - r[i] for i, yh in enumerate(yhat)]  # (6.3.40), (6.3.21)
    assert all(sp.expand(a - b) == 0 for a, b in zip(d.error, e, strict=True))
    v = r[4] + sum(kk * ei for kk, ei in zip(d.gain_symbols[:4], e, strict=True))
    u = J * (v - alpha) / (k * p2)
    assert sp.expand(sp.expand_trig(d.control[0] - u)) == 0
    assert sp.expand(d.guard - k * p2 / J) == 0


def test_exact_input_output_linearization_below_full_degree():
    # Ex 5.6.1: relative degree 2 < n = 3; the law still gives e' = A1 e (2 x 2)
    d = exact(load_model("ex5_6_1"), poles=[-6, -6])
    assert d.reference_orders == (2,) and d.A1.shape == (2, 2)
    assert "minimum phase" in d.description
    _check_exact(d, sinusoid(0.5, 1), lambda g: g.uniform(-1, 1, 3))
