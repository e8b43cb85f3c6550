"""The bundled cases: linearized loops by hand, Ex 7.4.1 by an independent computation.

Tolerances: Jacobians of exact expressions evaluated in floats compare to 1e-12;
the roots and integrals of the independent computation below (brentq to 1e-14,
quad to 1e-11) agree with the module's to 1e-9 relative.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize
import sympy as sp

from adaptrack import AnalysisError, load_model
from adaptrack.analysis import combined_robustness, linearize_closed_loop, robustness_loop
from adaptrack.synthesis import augmented_error, mrac


def _independent_rho_ex741(mu: float) -> float:
    # Patel-Toda (7.4.6) for (7.4.7), a = 1, solved by SciPy directly
    A = np.array([[-1.0, 1.0], [0.0, -1.0 / mu]])
    P = scipy.linalg.solve_continuous_lyapunov(A.T, -2.0 * np.eye(2))
    return 1.0 / np.linalg.eigvalsh(P).max()


def test_ex741_against_an_independent_computation():
    loop = robustness_loop("ex7_4_1")
    r = combined_robustness(loop.A11, loop.A12, loop.A21, loop.A22)
    # rho0 = lim rho: the slow block alone, A0 = -1, P0 = 1
    assert _independent_rho_ex741(1e-9) == pytest.approx(1.0, rel=1e-8)
    assert r.rho0 == pytest.approx(1.0, rel=1e-12)
    mu_b = scipy.optimize.brentq(
        lambda mu: _independent_rho_ex741(mu) - 0.9, 1e-3, 1.0, xtol=1e-15, rtol=1e-14
    )
    assert r.mu_b == pytest.approx(mu_b, rel=1e-9)
    J_b, _ = scipy.integrate.quad(
        lambda mu: _independent_rho_ex741(mu) if mu > 0 else 1.0, 0.0, mu_b, epsabs=0, epsrel=1e-11
    )
    assert r.J_b == pytest.approx(J_b, rel=1e-9)
    # eigenvalues -1 and -1/mu: Hurwitz for every mu, so mu_c = inf, and
    # mu rho(mu) -> 1/2, so int rho diverges like (1/2) ln(mu): J_c = inf
    assert r.mu_c == math.inf
    assert 1e6 * _independent_rho_ex741(1e6) == pytest.approx(0.5, rel=1e-5)
    assert r.J_c == math.inf


def test_ex731_linearization_by_hand():
    # x1' = -x2, x2' = p (1.2 x1 + 10 x2 - x2^3) + z, mu z' = -z + u (7.3.21), with
    # (7.3.24)-(7.3.26) linearized at 0: yhat1 ~ 2 x1, yhat2 ~ -2 x2, alpha ~ -2 phat
    # (1.2 x1 + 10 x2), beta ~ -2, so u ~ -k1 x1 + k2 x2 - phat (1.2 x1 + 10 x2)
    k1, k2, phat = -20.0, -10.0, 1.0
    loop = robustness_loop("ex7_3_1")
    np.testing.assert_allclose(loop.A11, [[0.0, -1.0], [1.2, 10.0]], atol=1e-12)
    np.testing.assert_allclose(loop.A12, [[0.0], [1.0]], atol=1e-12)
    np.testing.assert_allclose(
        loop.A21, [[-k1 - 1.2 * phat, k2 - 10.0 * phat]], rtol=1e-12, atol=1e-12
    )
    np.testing.assert_allclose(loop.A22, [[-1.0]], atol=1e-12)
    assert loop.estimates == (1.0,)


def test_ex731_default_grid_has_mu_c_on_it_and_no_spike():
    # the default grid ends at 1.25 mu_c, so one point is mu_c to rounding; A(mu) is
    # marginal there and the computed Lyapunov solution indefinite: rho must be ~0,
    # not 1 / (a tiny positive eigenvalue) (regression)
    loop = robustness_loop("ex7_3_1")
    r = combined_robustness(loop.A11, loop.A12, loop.A21, loop.A22)
    assert np.min(np.abs(r.mu - r.mu_c)) < 1e-12 * r.mu_c
    near = r.mu >= 0.95 * r.mu_c
    assert np.all(r.rho[near] <= r.rho_at(0.95 * r.mu_c))
    assert np.all(r.stability_radius[near] <= r.stability_radius[r.mu < 0.95 * r.mu_c][-1])


@pytest.mark.parametrize("phat", [1.0, 1.5, 3.0])
def test_ex731_mu_c_by_routh_hurwitz(phat):
    # with u ~ a x1 + b x2, a = 20 - 1.2 phat, b = -10 - 10 phat, the full-order
    # characteristic polynomial times mu is
    # mu s^3 + (1 - 10 mu) s^2 + (-10 - b + 1.2 mu) s + (1.2 + a);
    # Routh-Hurwitz for a cubic: (1 - 10 mu)(-10 - b + 1.2 mu) > mu (1.2 + a), i.e.
    # -12 mu^2 - (10 (-10 - b) + 1.2 + 1.2 + a) mu + (-10 - b) > 0 (mu < 0.1)
    plant = load_model("ex7_3_1")
    design = mrac(plant, gains=[-20.0, -10.0], Gamma=10.0, P0=10.0)
    loop = linearize_closed_loop(plant, design, estimates=[phat])
    r = combined_robustness(loop.A11, loop.A12, loop.A21, loop.A22, n_grid=5)
    a, b = 20.0 - 1.2 * phat, -10.0 - 10.0 * phat
    c1 = -10.0 - b
    # 12 mu^2 + (10 c1 - 1.2 + 1.2 + a) mu - c1 < 0  ->  positive root
    q = (-(10.0 * c1 + a) + math.sqrt((10.0 * c1 + a) ** 2 + 48.0 * c1)) / 24.0
    assert r.mu_c == pytest.approx(q, rel=1e-10)


def test_ex742_linearization_by_hand():
    # omega' = i - p1 omega - p2 omega^3, mu i' = -omega - i + u; the law at the true
    # p with the reduced pole -4: u = (k1 + 1 + p1) omega + ... with k1 = -4
    loop = robustness_loop("ex7_4_2")
    blocks = [float(b[0, 0]) for b in (loop.A11, loop.A12, loop.A21, loop.A22)]
    assert blocks == pytest.approx([-1.0, 1.0, -1.0 + (-4.0 + 1.0 + 1.0), -1.0], abs=1e-12)
    r = combined_robustness(loop.A11, loop.A12, loop.A21, loop.A22, n_grid=5)
    # A0 = A11 - A12 A21 / A22 = -1 + (-3) = -4 (the reduced pole): rho0 = 4; the
    # full-order trace -1 - 1/mu < 0 and det 4/mu > 0 for every mu: mu_c = inf
    assert r.rho0 == pytest.approx(4.0, rel=1e-12)
    assert r.mu_c == math.inf


def test_open_loop_of_a_model_file(tmp_path):
    text = (
        'name = "lag"\nstates = ["x"]\ninputs = ["u"]\n[dynamics]\nx = "-2*x + z"\n'
        '[outputs]\ny = "x"\n[fast]\nstates = ["z"]\nmu = 0.1\n[fast.dynamics]\nz = "x - z + u"\n'
    )
    path = tmp_path / "lag.toml"
    path.write_text(text)
    loop = robustness_loop(path)
    assert [float(b[0, 0]) for b in (loop.A11, loop.A12, loop.A21, loop.A22)] == [
        -2.0,
        1.0,
        1.0,
        -1.0,
    ]
    assert loop.description.endswith("open loop, u = 0")


def test_refusals():
    plant = load_model("ex7_3_1")
    design = mrac(plant, gains=[-20.0, -10.0], Gamma=10.0, P0=10.0)
    with pytest.raises(AnalysisError, match="estimates must have 1 entries"):
        linearize_closed_loop(plant, design, estimates=[1.0, 2.0])
    with pytest.raises(AnalysisError, match="has no fast subsystem"):
        linearize_closed_loop(load_model("ex3_8_1"))
    with pytest.raises(AnalysisError, match=r"build the design on plant\.reduce"):
        linearize_closed_loop(
            plant, mrac(load_model("ex3_8_1"), gains=[-100, -50], Gamma=0.1, P0=1)
        )
    # Algorithm IV's law reads only phat (its filters feed the adaptation): accepted;
    # a law that also read a filter state would lose that feedback when frozen
    aug = augmented_error(plant, gains=[-20.0, -10.0], Gamma=1.0)
    assert linearize_closed_loop(plant, aug).A21 == pytest.approx(
        robustness_loop("ex7_3_1").A21, abs=1e-12
    )
    sigma = aug.controller_states[1]
    reads_filter = dataclasses.replace(aug, control=aug.control + sp.ImmutableMatrix([sigma]))
    with pytest.raises(AnalysisError, match=r"reads controller states \['Sigma_1_1'\]"):
        linearize_closed_loop(plant, reads_filter)
