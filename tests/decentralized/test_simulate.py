"""Closed-loop runs: against a matrix exponential, the certified bound, V' <= -2 alpha V, the
rates against alpha, divergence as a result, and connective stability."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from _tolerances import ODE_RTOL
from adaptrack import ModelError
from adaptrack.decentralized import (
    closed_loop,
    connective_stability,
    design_decentralized,
    load_system,
    simulate_decentralized,
)
from decentralized._systems import oscillator_pair, scalar_pair, single


def test_linear_run_against_the_matrix_exponential():
    a1, a2, c = 0.5, -0.2, 0.8
    d = design_decentralized(scalar_pair(a1, a2, c), alpha=1.0)
    M = np.array([[a1 + d.local[0].K[0, 0], c], [0.0, a2 + d.local[1].K[0, 0]]])
    x0 = np.array([1.0, -2.0])
    run = simulate_decentralized(d, x0, t_end=3.0, samples=7)
    for tk, xk in zip(run.t, run.x, strict=True):
        assert xk == pytest.approx(expm(M * tk) @ x0, rel=ODE_RTOL, abs=1e-12)


def test_fitted_rate_of_a_single_scalar_subsystem_is_its_eigenvalue():
    # x' = a x + u, N = 1, w = 1, rho = 1: k = -p/2, p = (a + alpha) + sqrt((a + alpha)^2 + 1)
    a, alpha = 0.3, 0.8
    d = design_decentralized(single(a, 1.0), alpha=alpha)
    p = (a + alpha) + np.sqrt((a + alpha) ** 2 + 1)
    run = simulate_decentralized(d, [2.0], t_end=4.0)
    assert run.fitted_rate == pytest.approx(p / 2 - a, rel=1e-6)
    assert run.lyapunov_rate == pytest.approx(p / 2 - a, rel=1e-6)
    assert run.fitted_rate >= alpha


@pytest.mark.parametrize("alpha", [0.5, 1.0, 2.0])
@pytest.mark.parametrize("name", ["pair_sine", "triple_tv"])
def test_certificate_holds_along_runs(name, alpha):
    system = load_system(name)
    d = design_decentralized(system, alpha=alpha)
    loop = closed_loop(d)
    rng = np.random.default_rng(7)
    for _ in range(3):
        # inside the ball of radius 2 on which the bounds were estimated: ||x|| stays below
        # bound_constant * ||x0||, so take ||x0|| <= 2 / bound_constant
        x0 = rng.standard_normal(loop.n)
        x0 *= 1.9 / d.bound_constant / np.linalg.norm(x0)
        run = simulate_decentralized(d, x0, t_end=6.0, loop=loop)
        assert run.status == "ok", run.reason
        assert run.lyapunov_ok, f"max (V' + 2 alpha V) / V = {run.lyapunov_margin}"
        assert run.envelope_ok
        assert np.all(run.norm <= run.envelope * (1 + 1e-9))
        assert run.lyapunov_rate >= alpha and run.fitted_rate >= alpha


def test_time_varying_runs_must_stay_on_the_certified_horizon():
    d = design_decentralized(load_system("triple_tv"), alpha=1.0, horizon=5.0)
    with pytest.raises(ModelError, match=r"t_end must be in \(0, 5\]"):
        simulate_decentralized(d, np.zeros(5) + 0.1, t_end=6.0)


def test_a_diverging_run_is_a_result():
    # h = 0.5 y^3 bounded by 0.5 r^2 on a small ball only; far outside it the loop escapes
    d = design_decentralized(oscillator_pair("cube", region=0.1), alpha=0.5)
    run = simulate_decentralized(d, [6.0, 0.0, -6.0, 0.0], t_end=10.0)
    assert run.status == "diverged" and "reached" in run.reason
    assert not run.lyapunov_ok


def test_connective_stability_enumerated_for_two_links():
    d = design_decentralized(load_system("pair_sine"), alpha=1.0)
    c = connective_stability(d, [0.3, 0.0, -0.3, 0.1], t_end=5.0)
    assert c.enumerated and c.seed is None and len(c.runs) == 4
    assert {tuple(r.gains) for r in c.runs} == {(1, 1), (1, 0), (0, 1), (0, 0)}
    assert c.all_lyapunov_ok and c.worst_lyapunov_rate >= 1.0
    # cutting both links leaves the local loops alone: their own rate, >= alpha
    cut = next(r for r in c.runs if not r.gains.any())
    assert cut.fitted_rate >= 1.0


def test_connective_stability_sampled_with_a_seed():
    d = design_decentralized(load_system("triple_tv"), alpha=1.0, horizon=4.0)
    x0 = [0.2, 0.0, -0.2, 0.1, 0.1]
    c = connective_stability(d, x0, t_end=4.0, enumerate_up_to=2, samples=3, seed=11)
    again = connective_stability(d, x0, t_end=4.0, enumerate_up_to=2, samples=3, seed=11)
    assert not c.enumerated and c.seed == 11 and len(c.runs) == 4
    assert np.all(c.runs[0].gains == 1)
    for r, s in zip(c.runs, again.runs, strict=True):
        assert np.array_equal(r.gains, s.gains)
        assert np.all((r.gains >= 0) & (r.gains <= 1))
    assert c.all_lyapunov_ok and c.worst_lyapunov_rate >= 1.0


def test_printed_bound_fails_where_the_corrected_one_holds():
    # docs/errata.md D3: N = 1, x' = u, alpha = 1, w = 1: p = 1 + sqrt(2), theta = delta = p,
    # closed loop x' = -(p/2) x: ||x(t)|| = ||x0|| e^{-1.207 t}. The printed (8.2.18),
    # (delta/theta) ||x0|| e^{-2 alpha t} = ||x0|| e^{-2t}, is exceeded for every t > 0; the
    # corrected sqrt(delta/theta) ||x0|| e^{-alpha t} = ||x0|| e^{-t} holds.
    d = design_decentralized(single(0.0, 1.0), alpha=1.0)
    run = simulate_decentralized(d, [1.0], t_end=3.0)
    later = run.t > 0
    printed = d.delta / d.theta * np.exp(-2 * d.alpha * run.t)
    assert np.all(run.norm[later] > printed[later])
    assert run.envelope_ok
    assert run.fitted_rate == pytest.approx((1 + np.sqrt(2)) / 2, rel=1e-6)
