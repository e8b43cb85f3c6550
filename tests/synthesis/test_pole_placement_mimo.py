"""Algorithm II with two inputs (thesis §4.2.3, (4.2.30)-(4.2.36); errata M1, M2).

Test plant ``tests/synthesis/plants/pp_mimo21.toml`` (n = 3, m = 2, q = 2, vector
relative degree (2, 1), built so that Assumption 4.2.2 holds; its description derives
why). Independent numbers: the transformation, S_hat, alpha_hat, Y_x and Y_p are typed
here by hand from the plant's equations; P2 comes from SciPy's Lyapunov solver; the
closed loop is integrated a second time with plain SciPy (``solve_ivp``), written here
from the formulas of the module docstring of ``_pole_placement``, not from the Design.

Tolerances (why each value):

- symbolic identities compare exactly (``sympy.cancel`` of the difference is 0);
- ``RUN_ATOL``: the two integrations use rtol 1e-10 (adaptrack's Dormand-Prince) and
  rtol 1e-11 (SciPy's DOP853) on a loop whose error decays with rate >= 1, so their
  global errors are ~1e-9 over 4 s; 1e-6 is ~1000x that and far below any modelling
  mistake (a wrong sign or a missing cross term changes e1 by ~1e-2 over the run).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.linalg import solve_continuous_lyapunov

from adaptrack import analyze, load_model
from adaptrack.analysis import lyapunov_check
from adaptrack.model import Plant
from adaptrack.sim import SimOptions, simulate
from adaptrack.synthesis import Reference, SynthesisError, pole_placement, sinusoid

PLANT_FILE = Path(__file__).parent / "plants" / "pp_mimo21.toml"
GAINS = [[-2.0, -3.0], [-4.0]]  # A2 = blockdiag([[0, 1], [-2, -3]], [-4]): poles -1, -2, -4
GAMMA = [[2.0, 0.3], [0.3, 0.5]]
# off-diagonal blocks in Q2 make P2 couple the outputs, so the cross-block gains
# (D P2)[l_1, block 2] are non-zero (with Q2 = I, P2 is block diagonal here)
Q2 = [[2.0, 0.1, 0.3], [0.1, 1.0, 0.2], [0.3, 0.2, 3.0]]
PHAT0 = [0.0, 0.0]
X0 = [0.2, 0.0, -0.1]
T_FINAL = 4.0
RUN_ATOL = 1e-6
# y_d1 = 0.5 sin t, y_d2 = 0.3 sin(2 t + 0.4)
A1_, W1, A2_, W2, PH2 = 0.5, 1.0, 0.3, 2.0, 0.4


@pytest.fixture(scope="module")
def plant() -> Plant:
    return load_model(PLANT_FILE)


@pytest.fixture(scope="module")
def design(plant):
    return pole_placement(
        plant, gains=GAINS, Gamma=GAMMA, Q2=Q2, phat0=PHAT0, analysis=analyze(plant)
    )


def p2_of(A2, Q):
    # P2 A2 + A2^T P2 = -Q2  <=>  A2^T P2 + P2 A2 = -Q2 (SciPy: a X + X a^H = q)
    return solve_continuous_lyapunov(A2.T, -Q)


# ------------------------------------------------------------------ by hand
def hand_symbols(design):
    """The plant's pieces typed by hand, in the Design's symbols."""
    x1, x2, x3 = design.states
    p1h, p2h = design.controller_states
    c, s, b2 = 1 + x1**2, sp.sin(x1), 2 + sp.cos(x1)
    yhat2 = c * (x2 + x3) + p1h * s + p2h * x1  # L_fhat h1
    dy2 = sp.Matrix([[sp.diff(yhat2, v) for v in (x1, x2, x3)]])
    fhat = sp.Matrix([yhat2, -x2 + c * x3 + p1h * s + p2h * x1, s - x3])
    g = sp.Matrix([[0, 0], [1, 0], [0, b2]])
    psi = sp.Matrix([[s, x1], [s, x1], [0, 0]])
    dyhat = sp.Matrix.vstack(sp.Matrix([[1, 0, 0]]), dy2, sp.Matrix([[0, 0, 1]]))
    return {
        "yhat": sp.Matrix([x1, yhat2, x3]),
        "alpha": sp.Matrix([(dy2 * fhat)[0], s - x3]),
        "S": sp.Matrix([[(dy2 * g[:, 0])[0], (dy2 * g[:, 1])[0]], [0, b2]]),
        "Y_x": dyhat * psi,
        "Y_p": sp.Matrix([[0, 0], [-s, -x1], [0, 0]]),
    }


def test_plant_satisfies_assumption_4_2_2(plant):
    a = analyze(plant)
    assert tuple(a.relative_degree.degrees) == (2, 1)
    assert a.extended_matching.holds, a.extended_matching.reason
    assert all(Gk.is_zero_matrix for Gk in plant.G)  # g free of p: psi0 = 0


def test_analysis_agrees_with_hand_derivation(design):
    # guards the inputs of the identity below: the analysis layer's Y_x, Y_p, S_hat
    # equal the hand-typed ones exactly
    h = hand_symbols(design)
    a = analyze(load_model(PLANT_FILE))
    tr = a.transformation
    for got, want in (
        (tr.yhat, h["yhat"]),
        (tr.Y_x, h["Y_x"]),
        (tr.Y_p, h["Y_p"]),
        (tr.beta_hat, h["S"]),
        (tr.alpha_hat, h["alpha"]),
    ):
        assert sp.expand(sp.Matrix(got) - want) == sp.zeros(*want.shape)
    assert sp.cancel(design.guard - h["S"].det()) == 0


def test_closed_loop_matrix_is_A2_identically(design):
    # A + B K(x)^T - D P2 == A2 (4.2.34) as an identity in x, phat, the gains k, Gamma^{-1}
    # and P2 (all symbols). K is read back from the control law: v = S_hat u + alpha_hat,
    # K[i, j] = -dv_i/dYd_j (e_j = yhat_j - Yd_j; K is free of the reference).
    h = hand_symbols(design)
    sym = {str(s): s for s in (*design.gain_symbols, *design.reference_symbols)}
    u = sp.Matrix(design.control)
    Yd = [sym["yd1"], sym["yd1_1"], sym["yd2"]]
    top = sp.Matrix([sym["yd1_2"], sym["yd2_1"]])
    K = sp.Matrix(2, 3, lambda i, j: -sp.cancel((h["S"] * u.diff(Yd[j]))[i]))
    e = h["yhat"] - sp.Matrix(Yd)
    assert sp.expand(sp.Matrix(design.error) - e) == sp.zeros(3, 1)
    # v is exactly y_d^(r) + K e: no other term
    v = h["S"] * u + h["alpha"]
    assert sp.cancel(v - top - K * e) == sp.zeros(2, 1)
    Gi = sp.Matrix(2, 2, lambda i, j: sym[f"Gammainv_{i + 1}_{j + 1}"])
    P2 = sp.Matrix(3, 3, lambda i, j: sym[f"P2_{min(i, j) + 1}_{max(i, j) + 1}"])
    D = h["Y_p"] * Gi * h["Y_x"].T
    A = sp.Matrix([[0, 1, 0], [0, 0, 0], [0, 0, 0]])
    B = sp.Matrix([[0, 0], [1, 0], [0, 1]])
    A2 = sp.Matrix([[0, 1, 0], [sym["k1_1"], sym["k1_2"], 0], [0, 0, sym["k2_1"]]])
    assert sp.cancel(A + B * K - D * P2 - A2) == sp.zeros(3, 3)
    # the cross-block gain is really there (D P2 couples output 2's error into v_1)
    assert sp.cancel(K[0, 2]) != 0
    # only the rows l_i = 2, 3 of D may be non-zero (M2); here only row 2 (y2 = x3 has r = 1)
    assert D.row(0) == sp.zeros(1, 3) and D.row(2) == sp.zeros(1, 3)


def test_numeric_layout(design):
    A2 = np.array([[0.0, 1.0, 0.0], [-2.0, -3.0, 0.0], [0.0, 0.0, -4.0]])
    assert np.array_equal(design.A1, A2)
    P2 = p2_of(A2, np.array(Q2))
    vals = dict(zip(map(str, design.gain_symbols), design.gain_values, strict=True))
    for i in range(3):
        for j in range(i, 3):
            assert vals[f"P2_{i + 1}_{j + 1}"] == pytest.approx(P2[i, j], rel=1e-10, abs=1e-12)
    assert abs(P2[0, 2]) > 1e-3  # the coupling the cross-gain test relies on
    Gi = np.linalg.inv(np.array(GAMMA))
    assert vals["Gammainv_1_2"] == pytest.approx(Gi[0, 1], rel=1e-12)
    assert [str(s) for s in design.reference_symbols] == ["yd1", "yd1_1", "yd1_2", "yd2", "yd2_1"]
    assert design.options["gains"] == GAINS


def test_refuses_mimo_plant_violating_extended_matching():
    # two double integrators, p in the first chain: r = (2, 2); Assumption 4.2.2 needs
    # psi in span{g1, ad_f g1} ∩ span{g2, ad_f g2} = {0} (erratum M1), so it fails
    x1, x2, x3, x4, u1, u2, p = sp.symbols("x1 x2 x3 x4 u1 u2 p", real=True)
    two = Plant(
        name="two",
        states=(x1, x2, x3, x4),
        inputs=(u1, u2),
        rhs=(x2, p * sp.sin(x1) + u1, x4, x1 + u2),
        outputs=(x1, x3),
        parameters={p: 1.0},
    )
    with pytest.raises(
        SynthesisError,
        match=r"multi-input extended matching conditions "
        r"\(Assumption 4\.2\.2.*not in span\{g2, ad_f g2\}",
    ):
        pole_placement(two, gains=[[-1, -2], [-1, -2]], Gamma=1.0)


def test_refuses_y_p_outside_the_block_last_rows():
    # r = (3, 1): yhat^1_2 = x2 + phat sin x1 depends on phat, so row 2 of D = Y_p Gamma^-1
    # Y_x^T is non-zero and B K^T (rows 3, 4 only) cannot cancel D P2 there. (4.2.31)
    # already fails for this plant; the analysis is given with the gate forced open to
    # reach the row check that backs it up.
    from dataclasses import replace

    from adaptrack.geometry import StructureCheck

    x1, x2, x3, x4, u1, u2, p = sp.symbols("x1 x2 x3 x4 u1 u2 p", real=True)
    rd31 = Plant(
        name="rd31",
        states=(x1, x2, x3, x4),
        inputs=(u1, u2),
        rhs=(x2 + p * sp.sin(x1), x3, u1, -x4 + u2),
        outputs=(x1, x4),
        parameters={p: 1.0},
    )
    a = analyze(rd31)
    assert tuple(a.relative_degree.degrees) == (3, 1) and not a.extended_matching.holds
    forced = replace(a, extended_matching=StructureCheck(holds=True))
    with pytest.raises(
        SynthesisError,
        match=r"Y_p\[2, 1\] = -sin\(x1\) of rd31 is not zero.*only in the last row of each "
        r"output's block \(rows \[3, 4\]",
    ):
        pole_placement(rd31, gains=[[-1, -3, -3], [-1]], Gamma=1.0, analysis=forced)


def test_refuses_psi0_for_two_inputs():
    x1, x2, x3, u1, u2, p = sp.symbols("x1 x2 x3 u1 u2 p", real=True)
    gp = Plant(
        name="gp2",
        states=(x1, x2, x3),
        inputs=(u1, u2),
        rhs=(x2 + x3, -x2 + x3 + (1 + p) * u1, -x3 + u2),
        outputs=(x1, x3),
        parameters={p: 1.0},
    )
    # Assumption 4.2.2 holds (psi = 0, dg1/dp = e2 in span{g1}), but Y_x contains u1
    with pytest.raises(SynthesisError, match=r"depends on the input \(u1.*implicit in u"):
        pole_placement(gp, gains=[[-1, -2], [-1]], Gamma=1.0)


# --------------------------------------------------------- independent run
def _reference(t):
    yd1 = A1_ * np.array([np.sin(W1 * t), W1 * np.cos(W1 * t), -(W1**2) * np.sin(W1 * t)])
    a = W2 * t + PH2
    yd2 = A2_ * np.array([np.sin(a), W2 * np.cos(a)])
    return yd1, yd2


def scipy_closed_loop(p_true):
    """The loop of (4.2.34) with plain NumPy/SciPy: plant, u = S_hat^{-1}(v - alpha_hat),
    v_i = y_d,i^(r_i) + K_i(x)^T e, K_i = A2[l_i] + (D P2)[l_i], phat' = Gi Y_x^T P2 e."""
    A2 = np.array([[0.0, 1.0, 0.0], [-2.0, -3.0, 0.0], [0.0, 0.0, -4.0]])
    Gamma = np.array(GAMMA)
    Gi = np.linalg.inv(Gamma)
    P2 = p2_of(A2, np.array(Q2))

    def pieces(t, z):
        x1, x2, x3, ph1, ph2 = z
        c, s, b2 = 1 + x1**2, np.sin(x1), 2 + np.cos(x1)
        yd1, yd2 = _reference(t)
        yhat2 = c * (x2 + x3) + ph1 * s + ph2 * x1
        dy2 = np.array([2 * x1 * (x2 + x3) + ph1 * np.cos(x1) + ph2, c, c])
        fhat = np.array([yhat2, -x2 + c * x3 + ph1 * s + ph2 * x1, s - x3])
        alpha = np.array([dy2 @ fhat, s - x3])
        S = np.array([[c, c * b2], [0.0, b2]])
        psi = np.array([[s, x1], [s, x1], [0.0, 0.0]])
        Yx = np.vstack([psi[0], dy2 @ psi, [0.0, 0.0]])
        Yp = np.array([[0.0, 0.0], [-s, -x1], [0.0, 0.0]])
        D = Yp @ Gi @ Yx.T
        K = A2[[1, 2]] + (D @ P2)[[1, 2]]
        e = np.array([x1 - yd1[0], yhat2 - yd1[1], x3 - yd2[0]])
        v = np.array([yd1[2], yd2[1]]) + K @ e
        u = np.linalg.solve(S, v - alpha)
        return e, u, Yx

    def rhs(t, z):
        x1, x2, x3 = z[:3]
        e, u, Yx = pieces(t, z)
        c, s = 1 + x1**2, np.sin(x1)
        p1, p2 = p_true
        f = np.array(
            [
                c * (x2 + x3) + p1 * s + p2 * x1,
                -x2 + c * x3 + p1 * s + p2 * x1 + u[0],
                s - x3 + (2 + np.cos(x1)) * u[1],
            ]
        )
        return np.concatenate([f, Gi @ Yx.T @ P2 @ e])

    def V(t, z):
        e, _, _ = pieces(t, z)
        pt = np.asarray(p_true) - z[3:]
        return e @ P2 @ e + pt @ Gamma @ pt

    return rhs, pieces, V


def test_run_lyapunov_and_scipy_agree(plant, design):
    t_eval = np.linspace(0.0, T_FINAL, 81)
    ref = Reference.stack([sinusoid(A1_, W1), sinusoid(A2_, W2, PH2)])
    tr = simulate(
        design,
        reference=ref,
        t_final=T_FINAL,
        t_eval=t_eval,
        x0=X0,
        options=SimOptions(rtol=1e-10, atol=1e-12),
        backend="numpy",
    )
    assert tr.ok, tr.reason
    check = lyapunov_check(tr)
    assert check.ok, check
    rhs, pieces, V = scipy_closed_loop(plant.true_values)
    sol = solve_ivp(
        rhs, (0.0, T_FINAL), [*X0, *PHAT0], method="DOP853", t_eval=t_eval, rtol=1e-11, atol=1e-12
    )
    assert sol.success
    e_ref = np.array([pieces(t, z)[0] for t, z in zip(sol.t, sol.y.T, strict=True)])
    V_ref = np.array([V(t, z) for t, z in zip(sol.t, sol.y.T, strict=True)])
    assert np.max(np.abs(tr.e1 - e_ref[:, 0])) <= RUN_ATOL
    assert np.max(np.abs(tr.e - e_ref)) <= RUN_ATOL
    assert np.max(np.abs(tr.phat - sol.y[3:].T)) <= RUN_ATOL
    assert np.max(np.abs(tr.V - V_ref)) <= RUN_ATOL * max(1.0, V_ref.max())
    # the independent V is non-increasing too (V' = -e^T Q2 e), to solver noise
    assert np.all(np.diff(V_ref) <= 1e-9 * V_ref.max())
    # the loop is doing something: the estimates move and the error shrinks
    assert np.max(np.abs(tr.phat[-1])) > 1e-2
    assert np.max(np.abs(tr.e[-10:])) < 0.2 * np.max(np.abs(tr.e))


# ------------------------------------------------------------ scenario / CLI
SCENARIO = """
name = "pp_mimo21"
title = "Algorithm II with two inputs on the test plant pp_mimo21"
plant = "{plant}"

[[reference]]
kind = "sinusoid"
amplitude = 0.5
frequency = 1.0

[[reference]]
kind = "sinusoid"
amplitude = 0.3
frequency = 2.0
phase = 0.4

[simulation]
t_final = 4.0
n_points = 81
rtol = 1e-10
atol = 1e-12
x0 = [0.2, 0.0, -0.1]
backend = "numpy"

[[design]]
label = "pp"
method = "pole_placement"
gains = [[-2.0, -3.0], [-4.0]]
Gamma = [[2.0, 0.3], [0.3, 0.5]]
Q2 = [[2.0, 0.1, 0.3], [0.1, 1.0, 0.2], [0.3, 0.2, 3.0]]
phat0 = [0.0, 0.0]

[[claim]]
id = "lyapunov-decreases"
text = "V = e^T P2 e + ptilde^T Gamma ptilde does not increase (Theorem 4.2.2)."
check = {{ kind = "lyapunov_ok", runs = "pp" }}
"""


def test_runs_from_a_scenario_file(tmp_path: Path, plant):
    import json

    from adaptrack.cli import main

    path = tmp_path / "pp_mimo21.toml"
    path.write_text(SCENARIO.format(plant=PLANT_FILE.as_posix()))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 0
    metrics = json.loads((tmp_path / "out" / "pp_mimo21" / "metrics.json").read_text())
    (run,) = metrics["runs"]
    assert run["status"] == "OK" and run["lyapunov_ok"] is True
    # same run as above: final estimates equal the independent SciPy run's
    rhs, _, _ = scipy_closed_loop(plant.true_values)
    sol = solve_ivp(rhs, (0.0, T_FINAL), [*X0, *PHAT0], method="DOP853", rtol=1e-11, atol=1e-12)
    assert np.allclose(run["final_phat"], sol.y[3:, -1], rtol=0, atol=RUN_ATOL)
