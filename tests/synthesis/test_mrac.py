"""Algorithm I: the error model (3.3.20)/(3.4.5) and V' of Theorem 3.4.1, pointwise.

Every check differentiates the Design's own expressions along the closed loop
with the TRUE plant (chain rule: de/dx F(x, u, p) + de/dc c' + de/dr r') and
compares with the thesis formulas, whose regressors Y_x, Y_p are typed here by
hand (with the corrections of docs/errata.md), not taken from the analysis.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from _tolerances import LYAPUNOV_RTOL
from adaptrack import analyze, load_model
from adaptrack.model import Plant
from adaptrack.synthesis import companion_matrix, mrac, sinusoid
from synthesis._support import Loop, close, random_spd, reference_point

SEED = 20240611
POINTS = 6


# ----------------------------------------------------------- hand regressors
def ex381_regressors(x, phat, u):
    # (3.8.8): Y_x = [sin x2, 0]^T, Y_p = [0, -sin x2]^T
    s = np.sin(x[1])
    return np.array([[s], [0.0]]), np.array([[0.0], [-s]])


def ex631_regressors(x, phat, u, k=100.0):
    # (6.3.46); (6.3.47) with the sign of (3.3.14) (docs/errata.md L19)
    x1, x2, x3, x4 = x
    p1, p2 = phat
    c = p1 * np.cos(x1) + k * p2
    Yx = np.array(
        [
            [0, 0],
            [-np.sin(x1), -k * (x1 - x3)],
            [0, 0],
            [np.sin(x1) * c, k * (x1 - x3) * c],
        ]
    )
    Yp = np.array([[0, 0], [0, 0], [np.sin(x1), k * (x1 - x3)], [x2 * np.cos(x1), k * (x2 - x4)]])
    return Yx, Yp


def mimo_plant() -> Plant:
    """Two inputs, two outputs, relative degrees (2, 2), p in f and in g, a known constant."""
    x1, x2, x3, x4, u1, u2, p1, p2, c = sp.symbols("x1 x2 x3 x4 u1 u2 p1 p2 c", real=True)
    return Plant(
        name="mimo_test",
        states=(x1, x2, x3, x4),
        inputs=(u1, u2),
        rhs=(
            x2 + p1 * x1**2,
            sp.sin(x3) + (2 + sp.cos(x1)) * u1 + c * u2,
            x4,
            p2 * x2 * x3 + sp.Rational(3, 10) * u1 + p2 * u2,
        ),
        outputs=(x1, x3),
        parameters={p1: 0.7, p2: 1.5},
        constants={c: 0.5},
    )


def mimo_regressors(x, phat, u):
    # yhat = (x1, x2 + p1 x1^2, x3, x4); psi = [[x1^2, 0], 0, 0, [0, x2 x3]];
    # psi0_2 u2 = [0, 0, 0, [0, u2]]
    x1, x2, x3, _ = x
    Yx = np.array([[x1**2, 0], [2 * phat[0] * x1**3, 0], [0, 0], [0, x2 * x3 + u[1]]])
    Yp = np.array([[0, 0], [-(x1**2), 0], [0, 0], [0, 0]])
    return Yx, Yp


# ------------------------------------------------------------------- cases
def _case(name):
    if name == "ex3_8_1":
        plant = load_model("ex3_8_1")
        opts = dict(gains=[-100, -50], Gamma=0.1, P0=1.0, a0=0.7)
        ref, regs = sinusoid(0.25, 2), ex381_regressors

        def draw(rng):
            return (
                np.array([rng.uniform(-1, 1), rng.uniform(-1.2, 1.2)]),
                np.array([rng.uniform(0.5, 3)]),
            )

    elif name == "ex6_3_1":
        plant = load_model("ex6_3_1")
        opts = dict(poles=[-10] * 4, Gamma=[[0.5, 0.1], [0.1, 2.0]], P0=1.0, a0=1.3)
        ref, regs = sinusoid(1, 8), ex631_regressors

        def draw(rng):
            return rng.uniform(-1, 1, 4), np.array([rng.uniform(8, 13), rng.uniform(0.5, 2.5)])

    else:
        plant = mimo_plant()
        opts = dict(
            poles=[[-2, -3], [-1 + 1j, -1 - 1j]], Gamma=[[2.0, 0.3], [0.3, 0.5]], P0=2.0, a0=0.4
        )
        from adaptrack.synthesis import Reference

        ref, regs = Reference.stack([sinusoid(0.5, 1), sinusoid(0.3, 2, 0.4)]), mimo_regressors

        def draw(rng):
            return rng.uniform(-1, 1, 4), np.array([rng.uniform(0.3, 1.2), rng.uniform(1, 2)])

    return plant, opts, ref, regs, draw


CASES = ["ex3_8_1", "ex6_3_1", "mimo"]


@pytest.fixture(scope="module", params=CASES)
def case(request):
    plant, opts, ref, regs, draw = _case(request.param)
    analysis = analyze(plant)
    return plant, opts, ref, regs, draw, analysis


def _points(design, ref, draw, rng):
    n = design.plant.n_states
    N = sum(design.reference_orders)
    for _ in range(POINTS):
        x, phat = draw(rng)
        Pinv = random_spd(rng, N)
        t = rng.uniform(0, 5)
        r, rdot = reference_point(ref, t, design.reference_orders)
        assert n == N
        # the controller state holds P1 = Pinv^{-1} (3.4.3)
        yield x, phat, Pinv, np.concatenate([phat, np.linalg.inv(Pinv).ravel()]), r, rdot


@pytest.mark.parametrize("variant", ["theorem_3_4_1", "theorem_3_6_1"])
def test_error_model_identity(case, variant):
    plant, opts, ref, regs, draw, analysis = case
    design = mrac(plant, variant=variant, analysis=analysis, **opts)
    loop = Loop(design)
    q = plant.n_parameters
    A1 = design.A1
    k = np.array(design.gain_values[: A1.shape[0]])
    if len(design.reference_orders) == 1:  # A1 is the companion matrix of the gains
        assert np.array_equal(A1, companion_matrix(k))
    Gi = np.linalg.inv(np.array(opts["Gamma"], dtype=float).reshape(q, q))
    rng = np.random.default_rng(SEED)
    for x, phat, Pinv, c, r, rdot in _points(design, ref, draw, rng):
        out = loop.evaluate(x, c, r, rdot)
        e, u = out["e"], out["u"]
        Yx, Yp = regs(x, phat, u)
        ptilde = np.array(plant.true_values) - phat
        phat_dot = out["cdot"][:q]
        assert close(
            phat_dot, Gi @ Yx.T @ Pinv @ e, scale=np.abs(Gi @ Yx.T).sum() * np.abs(Pinv @ e).max()
        )
        terms = [A1 @ e, Yx @ ptilde, Yp @ (-phat_dot)]
        scale = max(np.abs(v).max() for v in terms)
        assert close(out["edot"], sum(terms), scale=scale), ("(3.3.20)", x, phat, Pinv)
        D = Yp @ Gi @ Yx.T
        assert close(out["edot"], (A1 - D @ Pinv) @ e + Yx @ ptilde, scale=scale), "(3.4.5)"


@pytest.mark.parametrize("variant", ["theorem_3_4_1", "theorem_3_6_1"])
def test_lyapunov_decreases_as_derived(case, variant):
    plant, opts, ref, regs, draw, analysis = case
    design = mrac(plant, variant=variant, analysis=analysis, **opts)
    loop = Loop(design)
    q, a0 = plant.n_parameters, opts["a0"]
    A1 = design.A1
    N = A1.shape[0]
    Gamma = np.array(opts["Gamma"], dtype=float).reshape(q, q)
    Gi = np.linalg.inv(Gamma)
    rng = np.random.default_rng(SEED + 1)
    for x, phat, Pinv, c, r, rdot in _points(design, ref, draw, rng):
        out = loop.evaluate(x, c, r, rdot)
        e, u = out["e"], out["u"]
        Yx, Yp = regs(x, phat, u)
        ptilde = np.array(plant.true_values) - phat
        D = Yp @ Gi @ Yx.T
        w = Pinv @ e
        if variant == "theorem_3_4_1":
            Q1 = (a0 + 1) * np.eye(N) + D @ D.T
            M = a0 * np.eye(N) + (np.eye(N) + D) @ (np.eye(N) + D).T
        else:  # Q1 = s I, s = a0 + ||D + D^T||_F (the choice documented in _mrac)
            s = a0 + np.linalg.norm(D + D.T, "fro")
            Q1 = s * np.eye(N)
            M = s * np.eye(N) + D + D.T
        # the P1 state equation (3.4.3), typed in here
        P1 = np.linalg.inv(Pinv)
        P1dot = P1 @ A1.T + A1 @ P1 + Q1
        assert close(out["cdot"][q:].reshape(N, N), P1dot, scale=np.abs(P1dot).max() + 1)
        assert close(out["V"], e @ Pinv @ e + ptilde @ Gamma @ ptilde, scale=abs(out["V"]))
        Vdot = -w @ M @ w
        scale = (
            np.abs(w).max() ** 2 * (np.abs(M).sum() + np.abs(A1).sum())
            + np.abs(w @ Yx).max() * np.abs(Gamma @ ptilde).max()
        )
        assert close(out["Vdot"], Vdot, scale=scale, rtol=LYAPUNOV_RTOL)
        assert out["Vdot"] <= LYAPUNOV_RTOL * max(scale, 1.0)
        assert Vdot <= 0


def matched_plant() -> Plant:
    """yhat = (x1, x2) does not depend on p: Y_p = 0 (Corollaries 3.4.1, 3.4.2)."""
    x1, x2, u, p1, p2 = sp.symbols("x1 x2 u p1 p2", real=True)
    return Plant(
        name="matched",
        states=(x1, x2),
        inputs=(u,),
        rhs=(x2, p1 * sp.sin(x1) + p2 * x2 + (sp.Rational(3, 2) + sp.cos(x1) / 2) * u),
        outputs=(x1,),
        parameters={p1: -2.0, p2: 0.5},
    )


def test_corollaries_on_a_plant_with_Yp_zero():
    plant = matched_plant()
    rng = np.random.default_rng(SEED + 2)
    ref = sinusoid(0.4, 1.5)
    Gamma = np.array([[1.5, 0.2], [0.2, 0.8]])
    Gi = np.linalg.inv(Gamma)
    c341 = mrac(plant, poles=[-2, -5], Gamma=Gamma, P0=1, a0=0.5, variant="corollary_3_4_1")
    Q = np.array([[2.0, 0.5], [0.5, 1.0]])
    c342 = mrac(plant, poles=[-2, -5], Gamma=Gamma, Q=Q, variant="corollary_3_4_2")
    assert [str(s) for s in c342.controller_states] == ["p1_hat", "p2_hat"]
    assert [str(s) for s in c342.gain_symbols][-3:] == ["P_1_1", "P_1_2", "P_2_2"]
    p11, p12, p22 = c342.gain_values[-3:]
    P = np.array([[p11, p12], [p12, p22]])
    assert np.allclose(P @ c342.A1 + c342.A1.T @ P, -Q, atol=1e-12)  # (3.4.26)
    l341, l342 = Loop(c341), Loop(c342)
    for _ in range(POINTS):
        x, phat = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        Pinv = random_spd(rng, 2)
        r, rdot = reference_point(ref, rng.uniform(0, 4), (2,))
        o1 = l341.evaluate(x, np.concatenate([phat, np.linalg.inv(Pinv).ravel()]), r, rdot)
        e = o1["e"]
        Yx = np.array([[0, 0], [np.sin(x[0]), x[1]]])
        ptilde = np.array(plant.true_values) - phat
        scale = np.abs(Pinv @ e).max() ** 2 * 10 + np.abs(Yx).max() * np.abs(ptilde).max() * 10
        assert close(o1["edot"], c341.A1 @ e + Yx @ ptilde, scale=scale)  # (3.4.19)
        assert close(o1["Vdot"], -(0.5 + 1) * (Pinv @ e) @ (Pinv @ e), scale=scale)  # (3.4.24)
        o2 = l342.evaluate(x, phat, r, rdot)
        assert close(o2["cdot"], Gi @ Yx.T @ P @ e, scale=scale)  # (3.4.25), sign corrected
        assert close(o2["Vdot"], -e @ Q @ e, scale=scale)


def test_regulation_is_tracking_of_zero():
    # (3.4.17)-(3.4.18): with y_d = 0 the error is yhat itself
    from adaptrack.synthesis import constant

    plant = load_model("ex3_8_1")
    design = mrac(plant, gains=[-100, -50], Gamma=0.1, P0=1.0)
    Zero = {s: 0 for s in design.reference_symbols}
    ph = design.controller_states[0]
    x1, x2 = plant.states
    assert design.error.xreplace(Zero) == sp.ImmutableMatrix([x1, ph * sp.sin(x2)])
    loop = Loop(design)
    r, rdot = reference_point(constant(0), 1.0, design.reference_orders)
    out = loop.evaluate([0.2, 0.3], [1.5, 1, 0, 0, 1], r, rdot)
    assert np.allclose(out["e"], [0.2, 1.5 * np.sin(0.3)], rtol=1e-14)
