"""Algorithm III, Algorithm B (Theorem 5.3.2, (5.3.20)-(5.3.23)) on Ex 5.6.1.

Independent numbers: the regressors of Ex 5.6.1 typed by hand from (5.6.10)-(5.6.12)
(zhat1 = (x1, x2 + phat Psi), Psi = x1 (10 + sin x1), so only zhat1_2 depends on phat:
the extended matching condition for the r = 2 error holds); P2 from SciPy's Lyapunov
solver; the closed-loop error matrix ``A + b k(x)^T - D P2`` checked to be A2 as a SymPy
identity (gains, Gamma^{-1} and P2 kept as symbols); a run checked against a plain-SciPy
implementation of the loop written here, and V non-increasing along it.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.linalg import solve_continuous_lyapunov

from _tolerances import LYAPUNOV_RTOL
from adaptrack import analyze, load_model
from adaptrack.analysis import lyapunov_check
from adaptrack.model import Plant
from adaptrack.sim import SimOptions, simulate
from adaptrack.synthesis import OptionsError, SynthesisError, input_output, sinusoid
from synthesis._support import Loop, close, reference_point

SEED = 53020
POINTS = 6
GAMMA, GAINS = 0.5, [-36.0, -12.0]
Q2 = [[2.0, 0.3], [0.3, 1.0]]


def p2_of(A2, Q):
    # P2 A2 + A2^T P2 = -Q2 (5.3.22 corrected, erratum Z1); SciPy solves a X + X a^H = q
    return solve_continuous_lyapunov(A2.T, -np.asarray(Q))


def ex561_regressors(x, phat):
    # (5.6.12): Z_x = [Psi, phihat Psi]^T, Z_p = -(d zhat1/d phat) = [0, -Psi]^T
    x1 = x[0]
    psi = x1 * (10 + np.sin(x1))
    phi = phat[0] * (10 + np.sin(x1) + x1 * np.cos(x1))
    return np.array([[psi], [phi * psi]]), np.array([[0.0], [-psi]])


@pytest.fixture(scope="module")
def plant():
    return load_model("ex5_6_1")


@pytest.fixture(scope="module")
def design(plant):
    return input_output(
        plant, analysis=analyze(plant), variant="B", gains=GAINS, Gamma=GAMMA, Q2=Q2, phat0=[0.5]
    )


def test_layout_and_p2(design):
    A2 = np.array([[0.0, 1.0], GAINS])
    assert np.array_equal(design.A1, A2)
    P2 = p2_of(A2, Q2)
    assert [str(s) for s in design.controller_states] == ["p_hat"]
    vals = dict(zip(map(str, design.gain_symbols), design.gain_values, strict=True))
    assert set(vals) == {"k_1", "k_2", "Gammainv_1_1", "P2_1_1", "P2_1_2", "P2_2_2"}
    for i, j in ((0, 0), (0, 1), (1, 1)):
        assert vals[f"P2_{i + 1}_{j + 1}"] == pytest.approx(P2[i, j], rel=1e-10)
    assert vals["Gammainv_1_1"] == pytest.approx(1 / GAMMA)
    assert design.options["variant"] == "B"
    assert design.options["zero_dynamics"]["states"] == ["x3"]
    assert "x3' = -4*x3" in design.description and "Theorem 5.3.2" in design.description


def test_closed_loop_error_matrix_is_A2_symbolically(design):
    # A + b k(x)^T - D P2 == A2 identically in x, phat, k, Gamma^{-1}, P2 (the step before
    # e' = A2 e + Z_x ptilde), with k(x) read off the Design's law as -d(beta_hat u)/d yd_(j-1)
    # (u = (yd_2 + k(x)^T (zhat1 - Y_d) - alpha_hat) / beta_hat, beta_hat = 1 here) and
    # D = Z_p Gamma^{-1} Z_x^T from the hand regressors, in SymPy.
    x1, ph = sp.symbols("x1 p_hat", real=True)
    S = {str(s): s for s in (*design.gain_symbols, *design.reference_symbols)}
    psi = x1 * (10 + sp.sin(x1))
    phi = ph * (10 + sp.sin(x1) + x1 * sp.cos(x1))
    Zx, Zp = sp.Matrix([psi, phi * psi]), sp.Matrix([0, -psi])
    D = Zp * S["Gammainv_1_1"] * Zx.T
    P2 = sp.Matrix([[S["P2_1_1"], S["P2_1_2"]], [S["P2_1_2"], S["P2_2_2"]]])
    bu = design.guard * design.control[0]
    k = [-sp.diff(bu, S[name]) for name in ("yd", "yd_1")]
    A2 = sp.Matrix([[0, 1], [S["k_1"], S["k_2"]]])
    M = sp.Matrix([[0, 1], [0, 0]]) + sp.Matrix([[0, 0], k]) - D * P2
    assert (M - A2).applyfunc(sp.expand) == sp.zeros(2, 2)
    assert sp.expand(design.guard - 1) == 0


def test_error_model_and_lyapunov(plant, design):
    # chain rule through the Design with the TRUE plant: e' = A2 e + Z_x ptilde,
    # phat' = Gamma^{-1} Z_x^T P2 e, V = e^T P2 e + ptilde^T Gamma ptilde, V' = -e^T Q2 e
    A2, Q = design.A1, np.array(Q2)
    P2 = p2_of(A2, Q)
    loop = Loop(design)
    ref = sinusoid(0.3, 1.5)
    rng = np.random.default_rng(SEED)
    for _ in range(POINTS):
        x = rng.uniform(-1, 1, 3)
        phat = np.array([rng.uniform(0.2, 2)])
        r, rdot = reference_point(ref, rng.uniform(0, 5), design.reference_orders)
        out = loop.evaluate(x, phat, r, rdot)
        e = np.array([x[0], x[1] + phat[0] * x[0] * (10 + np.sin(x[0]))]) - r[:2]
        assert np.allclose(out["e"], e, rtol=1e-12, atol=1e-12)
        Zx, _ = ex561_regressors(x, phat)
        ptilde = np.array(plant.true_values) - phat
        want = Zx.T @ P2 @ e / GAMMA
        assert close(out["cdot"], want, scale=np.abs(Zx).max() * np.abs(P2 @ e).max() / GAMMA)
        terms = [A2 @ e, Zx @ ptilde]
        scale = max(np.abs(v).max() for v in terms) + np.abs(out["edot"]).max()
        assert close(out["edot"], sum(terms), scale=scale), (x, phat)
        assert close(out["V"], e @ P2 @ e + GAMMA * ptilde @ ptilde, scale=abs(out["V"]))
        vscale = (
            np.abs(e).max() ** 2 * (np.abs(Q).sum() + np.abs(P2 @ A2).sum())
            + np.abs(e @ P2 @ Zx).max() * np.abs(ptilde).max()
        )
        assert close(out["Vdot"], -e @ Q @ e, scale=vscale, rtol=LYAPUNOV_RTOL)


def _scipy_loop(t, X, P2, p=1.0):
    """Ex 5.6.1 under Algorithm B, regulation y_d = 0, written from (5.3.20)-(5.3.23)."""
    x1, x2, x3, ph = X
    psi = x1 * (10 + np.sin(x1))
    dpsi = 10 + np.sin(x1) + x1 * np.cos(x1)
    zhat = np.array([x1, x2 + ph * psi])
    Zx = np.array([psi, ph * dpsi * psi])
    D_last = -psi * Zx / GAMMA  # row 2 of D = Z_p Gamma^{-1} Z_x^T
    k = np.array(GAINS) + D_last @ P2
    alpha = ph * dpsi * (x2 + ph * psi) + x1 * x3  # L_fhat^2 h
    u = k @ zhat - alpha  # beta_hat = 1
    phat_dot = Zx @ P2 @ zhat / GAMMA
    return [x2 + p * psi, x1 * x3 + u, x1 - 4 * x3, phat_dot]


def test_run_matches_scipy_and_lyapunov(design):
    P2 = p2_of(design.A1, Q2)
    t = np.linspace(0, 3, 301)
    tr = simulate(
        design,
        reference=sp.Matrix([0, 0, 0]),
        t_final=3.0,
        t_eval=t,
        x0=(1.0, 0.0, 0.0),
        options=SimOptions(rtol=1e-10, atol=1e-12),
        backend="numpy",
    )
    assert tr.ok, tr.reason
    ref = solve_ivp(
        _scipy_loop,
        (0, 3),
        [1.0, 0.0, 0.0, 0.5],
        t_eval=t,
        args=(P2,),
        rtol=1e-11,
        atol=1e-12,
        method="DOP853",
    )
    # tolerance: both solvers run at rtol <= 1e-10 on states up to |x2| ~ 30, so they agree
    # to ~1e-8; 1e-5 (relative to max(1, |x|)) still catches any wrong term of the law
    np.testing.assert_allclose(tr.x, ref.y[:3].T, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(tr.c[:, 0], ref.y[3], rtol=1e-5, atol=1e-5)
    chk = lyapunov_check(tr)
    assert chk.ok, chk
    assert abs(tr.x[-1, 0]) < 1e-2  # the loop regulates


def test_refuses_without_matching_for_r_dim_error():
    # r = 3, zhat1_2 = x2 + phat x1^2 depends on phat: Z_p[2, 1] = -x1^2 != 0
    x1, x2, x3, x4, u, p = sp.symbols("x1 x2 x3 x4 u p", real=True)
    nm = Plant(
        name="nm",
        states=(x1, x2, x3, x4),
        inputs=(u,),
        rhs=(x2 + p * x1**2, x3, u, -x4 + x1),
        outputs=(x1,),
        parameters={p: 1.0},
    )
    with pytest.raises(SynthesisError, match=r"extended matching.*Z_p\[2, 1\] = -x1\*\*2"):
        input_output(nm, variant="B", poles=[-1, -2, -3], Gamma=1.0)
    # Algorithm A accepts it
    assert input_output(nm, poles=[-1, -2, -3], Gamma=1.0, P0=1.0).A1.shape == (3, 3)


def test_refuses_implicit_law():
    x1, x2, x3, u, p = sp.symbols("x1 x2 x3 u p", real=True)
    gp = Plant(
        name="gp",
        states=(x1, x2, x3),
        inputs=(u,),
        rhs=(x2, p * x1**2 + (2 + p) * u, -x3 + x1),
        outputs=(x1,),
        parameters={p: 1.0},
    )
    with pytest.raises(SynthesisError, match="implicit in u"):
        input_output(gp, variant="B", poles=[-1, -2], Gamma=1.0)


def test_option_errors(plant):
    with pytest.raises(OptionsError, match=r"unknown variant 'C' \(allowed: 'A'"):
        input_output(plant, variant="C", poles=[-6, -6], Gamma=1.0, P0=1.0)
    with pytest.raises(OptionsError, match="'P0' is not used by variant 'B'"):
        input_output(plant, variant="B", poles=[-6, -6], Gamma=1.0, P0=1.0)
    with pytest.raises(OptionsError, match="'zero_dynamics_feedback' is not used"):
        input_output(plant, variant="B", poles=[-6, -6], Gamma=1.0, zero_dynamics_feedback=[-8])
    with pytest.raises(OptionsError, match="'Q2' is used only by variant 'B'"):
        input_output(plant, poles=[-6, -6], Gamma=1.0, P0=1.0, Q2=1.0)
    with pytest.raises(OptionsError, match="Q2"):
        input_output(plant, variant="B", poles=[-6, -6], Gamma=1.0, Q2=-1.0)
    with pytest.raises(OptionsError, match="Q2"):
        input_output(plant, variant="B", poles=[-6, -6], Gamma=1.0, Q2=np.eye(3))


SCENARIO = """
name = "ex561_b"
title = "Ex 5.6.1 under Algorithm B"
plant = "ex5_6_1"
[reference]
kind = "constant"
value = 0.0
[simulation]
t_final = 3.0
n_points = 301
rtol = 1e-10
atol = 1e-12
backend = "numpy"
x0 = [1.0, 0.0, 0.0]
[[design]]
label = "B"
method = "input_output"
variant = "B"
gains = [-36.0, -12.0]
Gamma = 0.5
Q2 = [[2.0, 0.3], [0.3, 1.0]]
phat0 = [0.5]
[[claim]]
id = "lyapunov"
text = "V does not increase"
check = { kind = "lyapunov_ok", runs = "all-adaptive" }
"""


def test_scenario_passes_variant_and_q2(tmp_path, design):
    # the [[design]] keys variant and Q2 reach input_output: same final phat as the API run
    import json

    from adaptrack.cli import main

    (tmp_path / "s.toml").write_text(SCENARIO)
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o")]) == 0
    (run,) = json.loads((tmp_path / "o" / "ex561_b" / "metrics.json").read_text())["runs"]
    assert run["status"] == "OK" and run["lyapunov_ok"] is True
    P2 = p2_of(design.A1, Q2)
    ref = solve_ivp(
        _scipy_loop,
        (0, 3),
        [1.0, 0.0, 0.0, 0.5],
        args=(P2,),
        rtol=1e-11,
        atol=1e-12,
        method="DOP853",
    )
    np.testing.assert_allclose(run["final_phat"], [ref.y[3, -1]], rtol=1e-5)
