"""Gain guidance against a hand computation on a scalar plant.

Plant x' = p x + u, y = x (p = 1), Algorithm II with the pole at -2 (k = -2), Q2 = 1, so
P2 = 1/4 (2 k P2 = -Q2) and tau = Y_x^T P2 e = x e / 4 (the law phat' = Gamma^-1 Y_x^T P2 e
(4.2.5) with Y_x = x). The nominal run keeps phat = phat0 = 3: with y_d = 1,

    e' = k e + (p - phat0) x = -2 e - 2 (e + 1) = -4 e - 2,   e(0) = x(0) - 1 = -1,

so e(t) = -1/2 - exp(-4 t) / 2 and x(t) = 1/2 - exp(-4 t) / 2; the RMS of tau over [0, T]
is an exact integral of exponentials, done here by SymPy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from adaptrack import Plant
from adaptrack.analysis import ADAPTATION_TIME_FACTOR, gain_guidance
from adaptrack.sim import SimOptions
from adaptrack.synthesis import augmented_error, constant, exact, pole_placement

x, u, p = sp.symbols("x u p", real=True)
PLANT = Plant(
    name="scalar", states=(x,), inputs=(u,), rhs=(p * x + u,), outputs=(x,), parameters={p: 1.0}
)
T = 3.0
# trapezoid rule on 30001 points (h = 1e-4) of tau^2, whose second derivative is at most
# ~16 |tau^2| here: relative error <= h^2 * 16 / 12 ~ 1e-8; the ODE is solved at
# rtol 1e-10. 1e-6 leaves two orders of magnitude.
RMS_RTOL = 1e-6
GRID = np.linspace(0.0, T, 30001)
TIGHT = SimOptions(rtol=1e-10, atol=1e-12)


def _rms_by_hand() -> float:
    t = sp.Symbol("t", nonnegative=True)
    e = -sp.Rational(1, 2) - sp.exp(-4 * t) / 2
    tau = (e + 1) * e / 4
    return math.sqrt(float(sp.integrate(sp.expand(tau**2), (t, 0, T)) / T))


def test_tau_rms_and_suggestion_match_the_hand_computation():
    design = pole_placement(PLANT, poles=[-2.0], Gamma=0.5, phat0=[3.0])
    g = gain_guidance(
        design, reference=constant(1.0), t_final=T, t_eval=GRID, x0=[0.0], options=TIGHT
    )
    rms = _rms_by_hand()
    np.testing.assert_allclose(g.tau_rms, [rms], rtol=RMS_RTOL)
    # W = Gamma^-1 = 2 (the inverse metric of Algorithm II)
    np.testing.assert_array_equal(g.adaptation_gain, [[2.0]])
    assert g.metric == "inverse" and g.estimate_names == ("p_hat",)
    # T_a = 10 slowest time constants of A1 = [-2]; Delta = |phat0| = 3
    assert g.adaptation_time == pytest.approx(ADAPTATION_TIME_FACTOR / 2.0, rel=1e-12)
    np.testing.assert_allclose(g.suggested, [[3.0 / (5.0 * rms)]], rtol=RMS_RTOL)
    np.testing.assert_allclose(g.suggested_Gamma, [[5.0 * rms / 3.0]], rtol=RMS_RTOL)
    assert g.nominal_status == "OK" and g.note == ""
    text = "\n".join(g.lines())
    assert "adaptation gain W" in text and "not a guarantee" in text


def test_rule_inputs_can_be_given():
    design = pole_placement(PLANT, poles=[-2.0], adaptation_gain=4.0, phat0=[3.0])
    g = gain_guidance(
        design,
        reference=constant(1.0),
        t_final=T,
        t_eval=GRID,
        x0=[0.0],
        options=TIGHT,
        uncertainty=0.5,
        adaptation_time=2.0,
    )
    np.testing.assert_array_equal(g.adaptation_gain, [[4.0]])
    np.testing.assert_allclose(g.suggested, [[0.5 / (2.0 * _rms_by_hand())]], rtol=RMS_RTOL)


def test_direct_metric_reads_gamma_itself():
    design = augmented_error(PLANT, poles=[-2.0], Gamma=0.3, phat0=[3.0])
    g = gain_guidance(design, reference=constant(1.0), t_final=1.0, x0=[0.0])
    np.testing.assert_allclose(g.adaptation_gain, [[0.3]])
    assert g.metric == "direct"
    assert g.suggested is not None
    np.testing.assert_array_equal(g.suggested_Gamma, g.suggested)


def test_no_excitation_means_no_suggestion():
    # phat0 = p and x(0) on the reference: e = 0 along the nominal run, tau = 0
    design = pole_placement(PLANT, poles=[-2.0], Gamma=0.5, phat0=[1.0])
    g = gain_guidance(design, reference=constant(1.0), t_final=1.0, x0=[1.0])
    assert g.suggested is None and "vanished" in g.note


def test_refusals():
    with pytest.raises(ValueError, match="no adaptive law"):
        gain_guidance(exact(PLANT, poles=[-2.0]), reference=constant(1.0), t_final=1.0)
    design = pole_placement(PLANT, poles=[-2.0], Gamma=0.5, phat0=[3.0])
    with pytest.raises(ValueError, match="adaptation_time must be > 0"):
        gain_guidance(design, reference=constant(1.0), t_final=1.0, adaptation_time=-1.0)
