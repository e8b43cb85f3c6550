"""Decentralized adaptive control (thesis §8.4): Algorithm I per subsystem plus the robust
term (8.4.7), checked against the single-plant simulator, SciPy's Riccati solver and a
finite-difference derivative of each subsystem's Lyapunov function."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.linalg import solve_continuous_are

from _tolerances import ODE_RTOL, RICCATI_RTOL
from adaptrack import ModelError
from adaptrack.decentralized import (
    bundled_subsystem_plants,
    design_decentralized_adaptive,
    load_subsystem_plant,
    simulate_decentralized_adaptive,
)
from adaptrack.sim import SimOptions, simulate
from adaptrack.synthesis import TIME, expression

x1, x2, x3, x4 = sp.symbols("x1 x2 x3 x4", real=True)
COUPLED = [(0, sp.Rational(2, 5) * sp.sin(x3)), (0, sp.Rational(3, 10) * x1 * sp.cos(x2))]
OPTIONS = {
    "gains": [[-4.0, -4.0], [-4.0, -4.0]],
    "Gamma": 1.0,
    "a0": 1.0,
    "phat0": [[0.0], [0.0]],
    "alpha": 1.0,
    "xi": [[0.0, 0.4], [0.3, 0.0]],
}


@pytest.fixture(scope="module")
def plants():
    assert bundled_subsystem_plants() == ["pf_a", "pf_b"]
    return [load_subsystem_plant("pf_a"), load_subsystem_plant("pf_b")]


def test_robust_gain_is_the_riccati_gain(plants):
    d = design_decentralized_adaptive(plants, COUPLED, **OPTIONS)
    A1 = np.array([[0.0, 1.0], [-4.0, -4.0]])
    b = np.array([[0.0], [1.0]])
    # (8.2.8) with P' = 0: the LQR equation of (A1 + alpha I, b) with Q = w I, R = 1
    P = solve_continuous_are(A1 + np.eye(2), b, 2.0 * np.eye(2), np.eye(1))
    for i, rho in enumerate((1 + 0.4**2, 1 + 0.3**2)):
        assert d.rho[i] == pytest.approx(rho)
        assert d.robust_gains[i] == pytest.approx(-0.5 * rho * (b.T @ P).ravel(), rel=RICCATI_RTOL)
        # Algorithm I was built with the gains k + kbar (8.4.7)
        assert d.designs[i].gain_values[:2] == pytest.approx(
            (np.array([-4.0, -4.0]) + d.robust_gains[i]).tolist()
        )
    assert d.matched == (True, True)


def test_unmatched_interconnection_is_detected(plants):
    # a coupling in x1' enters yhat_1 = x1 directly: Lambda_1 is not b R_1 (Assumption 8.4.3)
    d = design_decentralized_adaptive(plants, [(sp.sin(x3) / 5, 0), (0, 0)], **OPTIONS)
    assert d.matched == (False, True)


def test_without_coupling_each_subsystem_is_the_single_plant_run(plants):
    # a second code path: adaptrack.simulate of each Algorithm I design on its own plant
    d = design_decentralized_adaptive(plants, [(0, 0), (0, 0)], **OPTIONS)
    refs = [sp.sin(TIME) / 2, sp.Integer(0)]
    x0 = [0.5, 0.0, -0.4, 0.2]
    run = simulate_decentralized_adaptive(d, refs, x0, t_end=3.0, samples=31)
    for i, (design, ref) in enumerate(zip(d.designs, refs, strict=True)):
        traj = simulate(
            design,
            reference=expression(ref),
            t_final=3.0,
            t_eval=run.t,
            x0=x0[2 * i : 2 * i + 2],
            options=SimOptions(rtol=1e-10, atol=1e-12),
            backend="numpy",
        )
        assert run.x[:, 2 * i : 2 * i + 2] == pytest.approx(traj.x, rel=ODE_RTOL, abs=1e-8)
    assert run.local_lyapunov_ok
    assert np.all(run.V_dot_coupling == 0)


def test_lyapunov_derivative_against_finite_differences(plants):
    d = design_decentralized_adaptive(plants, COUPLED, **OPTIONS)
    run = simulate_decentralized_adaptive(d, [0, 0], [0.5, 0.0, -0.4, 0.2], t_end=4.0, samples=4001)
    slope = np.gradient(run.V, run.t, axis=0)[10:-10]
    total = (run.V_dot_local + run.V_dot_coupling)[10:-10]
    assert total == pytest.approx(slope, rel=1e-3, abs=1e-6)
    assert run.local_lyapunov_ok and run.status == "ok"
    # (8.4.14) with xi exact for these interconnections: the ratio never exceeds 1
    assert np.max(run.coupling_ratio[1:]) <= 1 + 1e-12


def test_bad_input_is_one_line(plants):
    with pytest.raises(ModelError, match="distinct") as info:
        design_decentralized_adaptive([plants[0], plants[0]], COUPLED, **OPTIONS)
    assert "\n" not in str(info.value)
    with pytest.raises(ModelError, match="not states of the plants"):
        design_decentralized_adaptive(plants, [(0, sp.Symbol("z")), (0, 0)], **OPTIONS)
    d = design_decentralized_adaptive(plants, COUPLED, **OPTIONS)
    with pytest.raises(ModelError, match="x0 must have 4 entries"):
        simulate_decentralized_adaptive(d, [0, 0], [0.0], t_end=1.0)
