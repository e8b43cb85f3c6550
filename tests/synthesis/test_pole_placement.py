"""Algorithm II (adaptive pole placement, §4.2): gains, error model and V', pointwise.

Independent numbers: the regressors Y_x, Y_p are typed here by hand (docs/errata.md
L8-L12 corrected), P2 comes from SciPy's Lyapunov solver, and the gain
k(x) is read back from the Design's control law as ``-d(beta_hat u)/d yd_(j-1)``
(u = (yd^(n) + k(x)^T (yhat - Y_d) - alpha_hat) / beta_hat, k free of y_d when psi0 = 0).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.linalg import solve_continuous_lyapunov

from _tolerances import LYAPUNOV_RTOL
from adaptrack import analyze, load_model
from adaptrack.analysis import lyapunov_check
from adaptrack.model import Plant
from adaptrack.sim import simulate
from adaptrack.synthesis import (
    OptionsError,
    SynthesisError,
    companion_matrix,
    pole_placement,
    sinusoid,
)
from synthesis._support import Loop, close, reference_point

SEED = 20240612
POINTS = 6


def p2_of(A2, Q2):
    # P2 A2 + A2^T P2 = -Q2  <=>  A2^T P2 + P2 A2 = -Q2 (SciPy: a X + X a^H = q)
    return solve_continuous_lyapunov(A2.T, -Q2)


# ----------------------------------------------------------- hand regressors
def ex424_regressors(x, phat):
    # (4.2.39): Y_x = [sin x2, 0]^T; Y_p = -(d yhat/d phat) = [0, -sin x2]^T (erratum 8)
    s = np.sin(x[1])
    return np.array([[s], [0.0]]), np.array([[0.0], [-s]])


def third_order_plant() -> Plant:
    """n = 3, q = 2, extended matching: p only in the last two equations, g free of p."""
    x1, x2, x3, u, p1, p2 = sp.symbols("x1 x2 x3 u p1 p2", real=True)
    return Plant(
        name="em3",
        states=(x1, x2, x3),
        inputs=(u,),
        rhs=(x2, x3 + p1 * sp.sin(x1), p2 * x1 * x2 + (2 + sp.cos(x1)) * u),
        outputs=(x1,),
        parameters={p1: 0.8, p2: -1.3},
    )


def em3_regressors(x, phat):
    # yhat = (x1, x2, x3 + p1 sin x1); psi = [[0, 0], [sin x1, 0], [0, x1 x2]];
    # row 3 of Y_x = (d yhat_3/dx) psi = p1 cos x1 * psi_1 + psi_3 = (0, x1 x2) (psi_1 = 0)
    x1, x2, _ = x
    Yx = np.array([[0.0, 0.0], [np.sin(x1), 0.0], [0.0, x1 * x2]])
    Yp = np.array([[0.0, 0.0], [0.0, 0.0], [-np.sin(x1), 0.0]])
    return Yx, Yp


def _case(name):
    if name == "ex4_2_4":
        plant = load_model("ex3_8_1")
        opts = dict(gains=[-5.0, -20.0], Gamma=0.1, Q2=1.0)
        ref, regs = sinusoid(0.25, 2), ex424_regressors

        def draw(rng):
            return (
                np.array([rng.uniform(-1, 1), rng.uniform(-1.2, 1.2)]),
                np.array([rng.uniform(0.5, 3)]),
            )

    else:
        plant = third_order_plant()
        opts = dict(
            poles=[-1.0, -2.0, -3.0],
            Gamma=[[2.0, 0.3], [0.3, 0.5]],
            Q2=[[2, 0.1, 0], [0.1, 1, 0], [0, 0, 3]],
        )
        ref, regs = sinusoid(0.5, 1.5, 0.2), em3_regressors

        def draw(rng):
            return rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 2)

    return plant, opts, ref, regs, draw


@pytest.fixture(scope="module", params=["ex4_2_4", "em3"])
def case(request):
    plant, opts, ref, regs, draw = _case(request.param)
    design = pole_placement(plant, analysis=analyze(plant), **opts)
    return plant, opts, ref, regs, draw, design, Loop(design)


def _numbers(plant, opts, design):
    q, n = plant.n_parameters, plant.n_states
    Gamma = np.array(opts["Gamma"], dtype=float).reshape(q, q)
    Q2 = np.array(opts["Q2"], dtype=float)
    Q2 = Q2 * np.eye(n) if Q2.ndim == 0 else Q2
    A2 = design.A1
    return Gamma, np.linalg.inv(Gamma), Q2, A2, p2_of(A2, Q2)


def _gain_of_design(design, x, c):
    """k(x) read back from the control law (module docstring), numerically."""
    u = sp.Matrix(design.control)[0]
    bu = design.guard * u
    n = design.plant.n_states
    subs = dict(zip(design.states, x, strict=True))
    subs.update(zip(design.controller_states, c, strict=True))
    subs.update(zip(design.gain_symbols, design.gain_values, strict=True))
    yd = design.reference_symbols
    return np.array([float(-sp.diff(bu, yd[j]).subs(subs)) for j in range(n)])


def test_a2_and_p2(case):
    plant, opts, _, _, _, design, _ = case
    _, _, Q2, A2, P2 = _numbers(plant, opts, design)
    assert np.all(np.linalg.eigvals(A2).real < 0)
    assert np.allclose(P2 @ A2 + A2.T @ P2, -Q2, atol=1e-10)
    vals = dict(zip(map(str, design.gain_symbols), design.gain_values, strict=True))
    n = plant.n_states
    for i in range(n):
        for j in range(i, n):
            assert vals[f"P2_{i + 1}_{j + 1}"] == pytest.approx(P2[i, j], rel=1e-10, abs=1e-12)


def test_gain_makes_closed_loop_matrix_A2(case):
    # A + b k^T(x) - D P2 == A2 (4.2.11) = (4.2.7), D = Y_p Gamma^{-1} Y_x^T (4.2.9)
    plant, opts, _, regs, draw, design, _ = case
    _, Gi, _, A2, P2 = _numbers(plant, opts, design)
    n = plant.n_states
    A, b = np.eye(n, k=1), np.eye(n)[:, [-1]]
    rng = np.random.default_rng(SEED)
    for _ in range(POINTS):
        x, phat = draw(rng)
        k = _gain_of_design(design, x, phat)
        Yx, Yp = regs(x, phat)
        D = Yp @ Gi @ Yx.T
        assert np.abs(D[:-1]).max() == 0.0
        M = A + b @ k[None, :] - D @ P2
        assert close(M, A2, scale=np.abs(D @ P2).max() + np.abs(A2).max()), (x, phat)


def test_example_4_2_4_printed_gains():
    # (4.2.40)-(4.2.41), erratum 11: k1 = d2 - Gamma^{-1} P11 sin^2 x2,
    # k2 = d1 - Gamma^{-1} P12 sin^2 x2, A2 = [[0, 1], [d2, d1]], d1 = -20, d2 = -5
    d1, d2, Gamma = -20.0, -5.0, 0.1
    design = pole_placement(load_model("ex3_8_1"), gains=[d2, d1], Gamma=Gamma, phat0=[2.0])
    A2 = np.array([[0.0, 1.0], [d2, d1]])
    assert np.array_equal(design.A1, A2)
    P2 = p2_of(A2, np.eye(2))
    rng = np.random.default_rng(SEED + 3)
    for _ in range(POINTS):
        x = np.array([rng.uniform(-1, 1), rng.uniform(-1.2, 1.2)])
        phat = np.array([rng.uniform(0.5, 10)])
        s2 = np.sin(x[1]) ** 2
        expected = [d2 - P2[0, 0] * s2 / Gamma, d1 - P2[0, 1] * s2 / Gamma]
        assert np.allclose(_gain_of_design(design, x, phat), expected, rtol=1e-12, atol=1e-12)


def test_error_model_and_lyapunov(case):
    # chain rule on the Design's expressions with the TRUE plant:
    # e' = A2 e + Y_x ptilde (4.2.12); V = e^T P2 e + ptilde^T Gamma ptilde, V' = -e^T Q2 e
    plant, opts, ref, regs, draw, design, loop = case
    Gamma, Gi, Q2, A2, P2 = _numbers(plant, opts, design)
    rng = np.random.default_rng(SEED + 1)
    for _ in range(POINTS):
        x, phat = draw(rng)
        t = rng.uniform(0, 5)
        r, rdot = reference_point(ref, t, design.reference_orders)
        out = loop.evaluate(x, phat, r, rdot)
        e = out["e"]
        Yx, _ = regs(x, phat)
        ptilde = np.array(plant.true_values) - phat
        phat_dot = out["cdot"]
        assert close(
            phat_dot, Gi @ Yx.T @ P2 @ e, scale=np.abs(Gi @ Yx.T).sum() * np.abs(P2 @ e).max()
        )
        terms = [A2 @ e, Yx @ ptilde]
        scale = max(np.abs(v).max() for v in terms) + np.abs(out["edot"]).max()
        assert close(out["edot"], sum(terms), scale=scale), (x, phat)
        assert close(out["V"], e @ P2 @ e + ptilde @ Gamma @ ptilde, scale=abs(out["V"]))
        Vdot = -e @ Q2 @ e
        vscale = (
            np.abs(e).max() ** 2 * (np.abs(Q2).sum() + np.abs(P2 @ A2).sum())
            + np.abs(e @ P2 @ Yx).max() * np.abs(ptilde).max()
        )
        assert close(out["Vdot"], Vdot, scale=vscale, rtol=LYAPUNOV_RTOL)


def test_design_layout():
    d = pole_placement(load_model("ex3_8_1"), gains=[-5, -20], Gamma=0.1, phat0=[5.0])
    assert d.method == "pole_placement" and d.adaptive
    assert [str(s) for s in d.controller_states] == ["p_hat"]
    assert d.controller_init == (5.0,)
    assert [str(s) for s in d.gain_symbols] == [
        "k_1",
        "k_2",
        "Gammainv_1_1",
        "P2_1_1",
        "P2_1_2",
        "P2_2_2",
    ]
    assert (
        sp.simplify(d.guard - sp.Symbol("p_hat", real=True) * sp.cos(sp.Symbol("x2", real=True)))
        == 0
    )


def test_short_simulation_lyapunov_ok():
    plant = load_model("ex3_8_1")
    design = pole_placement(plant, gains=[-5.0, -20.0], Gamma=0.1, phat0=[2.0])
    tr = simulate(
        design,
        reference=sinusoid(0.25, 2.0),
        t_final=2.0,
        t_eval=np.linspace(0, 2, 201),
        x0=(0.0, 0.0),
        backend="numpy",
    )
    assert tr.ok
    assert lyapunov_check(tr).ok


def test_refuses_without_extended_matching():
    with pytest.raises(SynthesisError, match=r"extended matching.*not in span"):
        pole_placement(load_model("ex6_3_1"), poles=[-2] * 4, Gamma=1.0)


def test_refuses_psi0_and_several_inputs():
    x1, x2, u, p = sp.symbols("x1 x2 u p", real=True)
    g_of_p = Plant(
        name="gp",
        states=(x1, x2),
        inputs=(u,),
        rhs=(x2, p * x1**2 + (1 + p) * u),
        outputs=(x1,),
        parameters={p: 1.0},
    )
    with pytest.raises(SynthesisError, match="implicit in u"):
        pole_placement(g_of_p, gains=[-1, -2], Gamma=1.0)
    x3, x4, u2 = sp.symbols("x3 x4 u2", real=True)
    two = Plant(
        name="two",
        states=(x1, x2, x3, x4),
        inputs=(u, u2),
        rhs=(x2, p * x1 + u, x4, u2),
        outputs=(x1, x3),
        parameters={p: 1.0},
    )
    with pytest.raises(SynthesisError, match="multi-input"):
        pole_placement(two, poles=[[-1, -2], [-1, -2]], Gamma=1.0)


def test_options_errors():
    plant = load_model("ex3_8_1")
    with pytest.raises(OptionsError, match="Gamma"):
        pole_placement(plant, gains=[-5, -20])
    with pytest.raises(OptionsError, match="unknown option"):
        pole_placement(plant, gains=[-5, -20], Gamma=0.1, P0=1.0)
    with pytest.raises(OptionsError, match="Q2"):
        pole_placement(plant, gains=[-5, -20], Gamma=0.1, Q2=-1.0)


def test_companion_convention():
    d = pole_placement(load_model("ex3_8_1"), poles=[-1, -4], Gamma=0.1)
    assert np.allclose(d.A1, companion_matrix([-4, -5]))
