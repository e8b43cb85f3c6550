"""Algorithm III, MIMO Algorithm A (sections 5.4-5.5, (5.5.4)-(5.5.8)) on a 2 x 2 test plant.

Plant ``plants_io/mimo_io.toml`` (n = 4, vector relative degree (2, 1), z2 = x4):

    x1' = x2 + p1 x1^2,  x2' = x4 + u1 + x3 u2,  x3' = p2 sin x3 + x1 u1 + u2,
    x4' = -3 x4 + x1 x3,  y = (x1, x3).

Independent numbers, written by hand here: zhat1 = (x1, x2 + ph1 x1^2, x3) (5.5.2),
alpha_hat = (x4 + 2 ph1 x1 (x2 + ph1 x1^2), ph2 sin x3), S = [[1, x3], [x1, 1]] (5.4.4),
Z_x = [[x1^2, 0], [2 ph1 x1^3, 0], [0, sin x3]], Z_p = [[0, 0], [-x1^2, 0], [0, 0]];
a plain-SciPy closed loop built from them; the escape time of x4' = x4^3 - x4 in closed
form; det S = 1 - x1 x3 against the simulator's guard.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from _tolerances import LYAPUNOV_RTOL
from adaptrack import analyze, load_model
from adaptrack.analysis import lyapunov_check
from adaptrack.cli import main
from adaptrack.model import Plant
from adaptrack.sim import SimOptions, Status, simulate
from adaptrack.synthesis import (
    OptionsError,
    Reference,
    SynthesisError,
    constant,
    input_output,
    sinusoid,
)
from synthesis._support import Loop, close, random_spd, reference_point

PLANT_FILE = Path(__file__).parent / "plants_io" / "mimo_io.toml"
SEED = 5508
POINTS = 6
GAMMA = np.array([[2.0, 0.2], [0.2, 1.0]])
GI = np.linalg.inv(GAMMA)
A0 = 0.5
GAINS = [[-6.0, -5.0], [-2.0]]  # (s + 2)(s + 3) and s + 2
A1 = np.array([[0.0, 1.0, 0.0], [-6.0, -5.0, 0.0], [0.0, 0.0, -2.0]])
OPTS = dict(gains=GAINS, Gamma=GAMMA.tolist(), P0=2.0, a0=A0, phat0=[0.3, -0.5])
AMP = ((0.5, 1.0), (0.3, 1.5))  # y_d1 = 0.5 sin t, y_d2 = 0.3 sin 1.5 t


@pytest.fixture(scope="module")
def plant():
    return load_model(PLANT_FILE)


@pytest.fixture(scope="module")
def design(plant):
    return input_output(plant, analysis=analyze(plant), **OPTS)


def hand(x, phat):
    """zhat1, alpha_hat, S, Z_x, Z_p of the module docstring."""
    x1, x2, x3, x4 = x
    ph1, ph2 = phat
    zhat = np.array([x1, x2 + ph1 * x1**2, x3])
    alpha = np.array([x4 + 2 * ph1 * x1 * (x2 + ph1 * x1**2), ph2 * np.sin(x3)])
    S = np.array([[1.0, x3], [x1, 1.0]])
    Zx = np.array([[x1**2, 0.0], [2 * ph1 * x1**3, 0.0], [0.0, np.sin(x3)]])
    Zp = np.array([[0.0, 0.0], [-(x1**2), 0.0], [0.0, 0.0]])
    return zhat, alpha, S, Zx, Zp


def test_layout_and_zero_dynamics_report(design):
    assert np.array_equal(design.A1, A1)
    assert [str(s) for s in design.controller_states][:2] == ["p1_hat", "p2_hat"]
    assert design.n_controller_states == 2 + 9
    assert [str(s) for s in design.reference_symbols] == ["yd1", "yd1_1", "yd1_2", "yd2", "yd2_1"]
    x1, x3 = sp.symbols("x1 x3", real=True)
    assert sp.expand(design.guard - (1 - x1 * x3)) == 0  # det S_hat (5.4.4)
    zd = design.options["zero_dynamics"]
    assert zd["z2"] == ["x4"] and zd["states"] == ["x4"] and zd["dynamics"] == ["-3*x4"]
    assert zd["eigenvalues"] == [[-3.0, 0.0]]
    assert "zero-dynamics states z2 = (x4)" in design.description
    assert "MIMO section 5.5" in design.description


def test_error_model_and_lyapunov_pointwise(plant, design):
    # chain rule through the Design with the TRUE plant: e' = A1 e + Z_x ptilde + Z_p ptilde'
    # (5.5.5); phat' = Gamma^{-1} Z_x^T Pinv e, Pinv = P1^{-1}; the state P1 obeys (5.5.8d),
    # Q_m = (a0 + 1) I + D D^T; V' = -w^T (a0 I + (I + D)(I + D)^T) w, w = Pinv e
    loop = Loop(design)
    ref = Reference.stack([sinusoid(*AMP[0]), sinusoid(*AMP[1])])
    rng = np.random.default_rng(SEED)
    for _ in range(POINTS):
        x = rng.uniform(-0.8, 0.8, 4)
        phat = rng.uniform(-2, 2, 2)
        P1 = random_spd(rng, 3)
        Pinv = np.linalg.inv(P1)
        r, rdot = reference_point(ref, rng.uniform(0, 5), design.reference_orders)
        out = loop.evaluate(x, np.concatenate([phat, P1.ravel()]), r, rdot)
        zhat, alpha, S, Zx, Zp = hand(x, phat)
        e = zhat - r[[0, 1, 3]]
        assert np.allclose(out["e"], e, rtol=1e-12, atol=1e-12)
        v = np.array([r[2] + GAINS[0][0] * e[0] + GAINS[0][1] * e[1], r[4] + GAINS[1][0] * e[2]])
        u = np.linalg.solve(S, v - alpha)  # (5.5.4)
        assert close(out["u"], u, scale=np.abs(u).max())
        phat_dot = GI @ Zx.T @ Pinv @ e
        assert close(out["cdot"][:2], phat_dot, scale=np.abs(phat_dot).max())
        D = Zp @ GI @ Zx.T
        P1dot = P1 @ A1.T + A1 @ P1 + (A0 + 1) * np.eye(3) + D @ D.T
        assert close(out["cdot"][2:].reshape(3, 3), P1dot, scale=np.abs(P1dot).max())
        ptilde = np.array(plant.true_values) - phat
        terms = [A1 @ e, Zx @ ptilde, -Zp @ phat_dot]
        scale = max(np.abs(t).max() for t in terms)
        assert close(out["edot"], sum(terms), scale=scale), (x, phat)
        assert close(out["V"], e @ Pinv @ e + ptilde @ GAMMA @ ptilde, scale=abs(out["V"]))
        w = Pinv @ e
        M = A0 * np.eye(3) + (np.eye(3) + D) @ (np.eye(3) + D).T
        Vdot = -w @ M @ w
        vscale = (
            np.abs(w).max() ** 2 * (np.abs(M).sum() + np.abs(A1).sum())
            + np.abs(w @ Zx).max() * np.abs(GAMMA @ ptilde).max()
        )
        assert close(out["Vdot"], Vdot, scale=vscale, rtol=LYAPUNOV_RTOL)
        assert Vdot <= 0


def _ref_values(t):
    (a1, w1), (a2, w2) = AMP
    yd1 = a1 * np.array([np.sin(w1 * t), w1 * np.cos(w1 * t), -(w1**2) * np.sin(w1 * t)])
    yd2 = a2 * np.array([np.sin(w2 * t), w2 * np.cos(w2 * t)])
    return yd1, yd2


def _constant_ref(t):
    return np.array([1.5, 0.0, 0.0]), np.array([1.5, 0.0])


def _scipy_loop(t, X, ref=_ref_values, p=(1.0, -1.0)):
    """The closed loop of (5.5.4), (5.5.8) written from the hand expressions."""
    x, phat, Pinv = X[:4], X[4:6], X[6:].reshape(3, 3)
    zhat, alpha, S, Zx, Zp = hand(x, phat)
    yd1, yd2 = ref(t)
    e = zhat - np.array([yd1[0], yd1[1], yd2[0]])
    v = np.array([yd1[2] + GAINS[0][0] * e[0] + GAINS[0][1] * e[1], yd2[1] + GAINS[1][0] * e[2]])
    u1, u2 = np.linalg.solve(S, v - alpha)
    x1, x2, x3, x4 = x
    dx = [x2 + p[0] * x1**2, x4 + u1 + x3 * u2, p[1] * np.sin(x3) + x1 * u1 + u2, -3 * x4 + x1 * x3]
    D = Zp @ GI @ Zx.T
    phat_dot = GI @ Zx.T @ Pinv @ e
    Pinv_dot = -(A1.T @ Pinv + Pinv @ A1 + (A0 + 1) * Pinv @ Pinv + Pinv @ D @ D.T @ Pinv)
    return np.concatenate([dx, phat_dot, Pinv_dot.ravel()])


def test_run_matches_scipy_and_lyapunov(design):
    t = np.linspace(0, 4, 401)
    x0 = [0.2, -0.1, 0.1, 0.5]
    ref = Reference.stack([sinusoid(*AMP[0]), sinusoid(*AMP[1])])
    tr = simulate(
        design,
        reference=ref,
        t_final=4.0,
        t_eval=t,
        x0=x0,
        options=SimOptions(rtol=1e-10, atol=1e-12),
        backend="numpy",
    )
    assert tr.ok, tr.reason
    X0 = np.concatenate([x0, [0.3, -0.5], (0.5 * np.eye(3)).ravel()])
    sol = solve_ivp(_scipy_loop, (0, 4), X0, t_eval=t, rtol=1e-11, atol=1e-12, method="DOP853")
    # tolerance: both at rtol <= 1e-10 on states of size <= ~5: they agree to ~1e-8;
    # 1e-5 still catches a wrong term of the law or of the regressors
    np.testing.assert_allclose(tr.x, sol.y[:4].T, rtol=1e-5, atol=1e-5)
    # the SciPy loop integrates the earlier formulation, Pinv = P1^{-1} with
    # Pinv' = -(A1^T Pinv + Pinv A1 + Pinv Q1 Pinv); the Design's state is P1 itself.
    # The two are the same solution: phat agrees, and P1 = inv(Pinv) along the run
    # (P1 entries are O(1): the same 1e-5 bound as x).
    np.testing.assert_allclose(tr.c[:, :2], sol.y[4:6].T, rtol=1e-5, atol=1e-5)
    P1_old = np.linalg.inv(sol.y[6:].T.reshape(-1, 3, 3))
    np.testing.assert_allclose(tr.c[:, 2:].reshape(-1, 3, 3), P1_old, rtol=1e-5, atol=1e-5)
    assert np.allclose(tr.guard, 1 - tr.x[:, 0] * tr.x[:, 2], atol=1e-12)
    chk = lyapunov_check(tr)
    assert chk.ok, chk


def test_singular_decoupling_matrix_stops_the_run(design):
    # constant y_d = (1.5, 1.5) from x = 0 drives x1 x3 from 0 towards 2.25: det S_hat =
    # 1 - x1 x3 reaches 0 on the way, and the run stops with SINGULAR. The crossing time is
    # found independently by the SciPy loop with a terminal event det S = 0.
    ref = Reference.stack([constant(1.5), constant(1.5)])
    t = np.linspace(0, 5, 2001)
    tr = simulate(
        design, reference=ref, t_final=5.0, t_eval=t, x0=[0.0, 0.0, 0.0, 0.0], backend="numpy"
    )
    assert tr.status == Status.SINGULAR, (tr.status, tr.reason)
    assert "guard" in tr.reason and "t = " in tr.reason
    det = 1 - tr.x[:, 0] * tr.x[:, 2]
    assert np.allclose(tr.guard, det, atol=1e-12)

    def singular(t, X, ref):
        return 1 - X[0] * X[2]

    singular.terminal = True
    X0 = np.concatenate([np.zeros(4), [0.3, -0.5], (0.5 * np.eye(3)).ravel()])
    sol = solve_ivp(
        _scipy_loop,
        (0, 5),
        X0,
        args=(_constant_ref,),
        events=singular,
        rtol=1e-10,
        atol=1e-12,
        method="DOP853",
    )
    (t_sing,) = sol.t_events[0]
    # the simulator checks the guard once per accepted step: it stops at the end of the step
    # in which det S_hat crossed 0 (or fell below guard_min), so t_stop is at or just after
    # the crossing; 0.1 s bounds one step of this loop near the singular set
    assert t_sing - 1e-6 <= tr.t_stop < t_sing + 0.1, (t_sing, tr.t_stop)


def _plant_with(zero_rhs: str) -> Plant:
    x1, x2, x3, x4, u1, u2, p1, p2 = sp.symbols("x1 x2 x3 x4 u1 u2 p1 p2", real=True)
    rhs4 = {"escape": -x4 + x4**3 + x1 * x3, "unstable": x4 + x1 * x3}[zero_rhs]
    return Plant(
        name=f"mimo_{zero_rhs}",
        states=(x1, x2, x3, x4),
        inputs=(u1, u2),
        rhs=(x2 + p1 * x1**2, x4 + u1 + x3 * u2, p2 * sp.sin(x3) + x1 * u1 + u2, rhs4),
        outputs=(x1, x3),
        parameters={p1: 1.0, p2: -1.0},
    )


def test_refuses_unstable_zero_dynamics():
    with pytest.raises(SynthesisError, match=r"not exponentially stable.*eigenvalues: 1"):
        input_output(_plant_with("unstable"), **OPTS)


def test_diverging_zero_dynamics_stop_on_the_state_bound():
    # x4' = -x4 + x4^3 + x1 x3: the linearized zero dynamics (eigenvalue -1) are stable, so
    # the design is accepted, but from x4(0) = 1.2 > 1 with e(0) = 0, phat = p the output
    # stays 0 and z2 = x4 follows x4' = x4^3 - x4, which escapes in finite time:
    # x4(t)^2 = 1 / (1 - (1 - 1/x0^2) e^(2t)), so |x4| = B at t = ln((1 - 1/B^2) / (1 - 1/x0^2))/2
    plant = _plant_with("escape")
    d = input_output(plant, **{**OPTS, "phat0": [1.0, -1.0]})
    assert "zero-dynamics states z2 = (x4)" in d.description
    bound, x40 = 1e3, 1.2
    tr = simulate(
        d,
        reference=Reference.stack([constant(0.0), constant(0.0)]),
        t_final=2.0,
        x0=[0.0, 0.0, 0.0, x40],
        options=SimOptions(state_bound=bound, rtol=1e-10, atol=1e-12),
        backend="numpy",
    )
    assert tr.status == Status.STATE_BOUND
    assert f"exceeded bound {bound:g}" in tr.reason
    t_escape = 0.5 * np.log((1 - 1 / bound**2) / (1 - 1 / x40**2))
    # the bound is checked once per accepted step: stop within a step past the crossing,
    # and |x4| grows like (t_inf - t)^(-1/2) there, so 1e-3 s covers it
    assert t_escape - 1e-9 <= tr.t_stop < t_escape + 1e-3
    assert np.abs(tr.x[:, :3]).max() < 1e-8  # the linearized part stayed at 0
    assert np.argmax(np.abs(tr.x[-1])) == 3  # it is the zero-dynamics state that diverged
    # and the reason says so
    assert "largest: x4" in tr.reason and "the zero dynamics diverged" in tr.reason, tr.reason


def test_mimo_refusals(plant):
    with pytest.raises(SynthesisError, match="variant 'B' is implemented for SISO"):
        input_output(plant, variant="B", gains=GAINS, Gamma=1.0)
    with pytest.raises(SynthesisError, match="zero_dynamics_feedback is implemented for SISO"):
        input_output(plant, **OPTS, zero_dynamics_feedback=[-1.0])
    with pytest.raises(OptionsError, match="P0"):
        input_output(plant, **{**OPTS, "P0": np.eye(4)})


SCENARIO = """
name = "mimo_io_run"
title = "MIMO Algorithm III on the test plant"
plant = "plants/mimo_io.toml"
[[reference]]
kind = "sinusoid"
amplitude = 0.5
frequency = 1.0
[[reference]]
kind = "sinusoid"
amplitude = 0.3
frequency = 1.5
[simulation]
t_final = 4.0
n_points = 201
rtol = 1e-9
atol = 1e-11
backend = "numpy"
x0 = [0.2, -0.1, 0.1, 0.5]
[[design]]
label = "adaptive"
method = "input_output"
gains = [[-6.0, -5.0], [-2.0]]
Gamma = [[2.0, 0.2], [0.2, 1.0]]
P0 = 2.0
a0 = 0.5
phat0 = [0.3, -0.5]
[[claim]]
id = "bounded"
text = "the MIMO adaptive loop keeps x bounded"
check = { kind = "bounded", runs = "adaptive", signal = "x", below = 10.0 }
[[claim]]
id = "lyapunov"
text = "V does not increase"
check = { kind = "lyapunov_ok", runs = "all-adaptive" }
"""


def test_cli_run_mimo_scenario(tmp_path: Path, capsys):
    (tmp_path / "plants").mkdir()
    (tmp_path / "plants" / "mimo_io.toml").write_text(PLANT_FILE.read_text())
    (tmp_path / "s.toml").write_text(SCENARIO)
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o")]) == 0
    folder = tmp_path / "o" / "mimo_io_run"
    (run,) = json.loads((folder / "metrics.json").read_text())["runs"]
    assert run["status"] == "OK" and run["lyapunov_ok"] is True
    # the same run through the API and SciPy (test above): final phat from the SciPy loop
    t = np.linspace(0, 4, 201)
    X0 = np.concatenate([[0.2, -0.1, 0.1, 0.5], [0.3, -0.5], (0.5 * np.eye(3)).ravel()])
    sol = solve_ivp(_scipy_loop, (0, 4), X0, t_eval=t, rtol=1e-11, atol=1e-12, method="DOP853")
    np.testing.assert_allclose(run["final_phat"], sol.y[4:6, -1], rtol=1e-5, atol=1e-6)
    claims = {c["claim"]: c["verdict"] for c in json.loads((folder / "claims.json").read_text())}
    assert claims == {"bounded": "holds", "lyapunov": "holds"}
