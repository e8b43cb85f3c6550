"""Algorithm III (input-output, Ch. 5): error model, Lyapunov derivative, refusals, a run.

Independent numbers: the regressors of Ex 5.6.1 are written by hand from (5.6.10)-(5.6.12)
(zhat1 = (x1, x2 + phat Psi), Psi = x1 (10 + sin x1)), the chain rule runs on the Design's
expressions with the TRUE plant (synthesis._support.Loop), and V' is compared with its
closed form -E^T Pinv (a0 I + (I + D)(I + D)^T) Pinv E, Pinv = P1^{-1} (the state is P1,
as in Algorithm I).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from _tolerances import LYAPUNOV_RTOL
from adaptrack import analyze, load_model
from adaptrack.model import Plant
from adaptrack.synthesis import OptionsError, SynthesisError, constant, input_output, sinusoid
from synthesis._support import Loop, close, random_spd, reference_point

SEED = 5061
POINTS = 6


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
def analysis(plant):
    return analyze(plant)


OPTS = {
    "standard": dict(poles=[-6, -6], Gamma=0.1, P0=10.0, a0=0.7, phat0=[0.5]),
    "zdf": dict(
        gains=[-52, -14], zero_dynamics_feedback=[-8], Gamma=0.1, P0=10.0, a0=0.7, phat0=[0.5]
    ),
}


def _points(design, rng):
    N = design.A1.shape[0]
    ref = sinusoid(0.3, 1.5)
    for _ in range(POINTS):
        x = rng.uniform(-1, 1, 3)
        phat = np.array([rng.uniform(0.2, 2)])
        P1 = random_spd(rng, N)
        z2d = rng.uniform(-0.5, 0.5, design.n_controller_states - 1 - N * N)
        r, rdot = reference_point(ref, rng.uniform(0, 5), design.reference_orders)
        yield x, phat, np.linalg.inv(P1), np.concatenate([phat, P1.ravel(), z2d]), z2d, r, rdot


def _hand(design, x, phat, z2d, r):
    """E, Z_x, Z_p and Ac written by hand (zero rows for the z2 part)."""
    zhat1 = np.array([x[0], x[1] + phat[0] * x[0] * (10 + np.sin(x[0]))])
    e = zhat1 - r[:2]
    Yx, Yp = ex561_regressors(x, phat)
    k = design.options["gains"][0]
    if design.options["zero_dynamics_feedback"] is None:
        return e, Yx, Yp, np.array([[0.0, 1.0], k])
    kz = design.options["zero_dynamics_feedback"]
    E = np.concatenate([e, x[2:] - z2d])
    Ac = np.array([[0.0, 1.0, 0.0], [k[0], k[1], kz[0]], [1.0, 0.0, -4.0]])  # (5.6.14)
    return E, np.vstack([Yx, [[0.0]]]), np.vstack([Yp, [[0.0]]]), Ac


@pytest.mark.parametrize("which", ["standard", "zdf"])
def test_error_model_identity(plant, analysis, which):
    design = input_output(plant, analysis=analysis, **OPTS[which])
    loop = Loop(design)
    Gi = 1 / OPTS[which]["Gamma"]
    rng = np.random.default_rng(SEED)
    for x, phat, Pinv, c, z2d, r, rdot in _points(design, rng):
        out = loop.evaluate(x, c, r, rdot)
        E, Yx, Yp, Ac = _hand(design, x, phat, z2d, r)
        assert np.allclose(out["e"], E, rtol=1e-12, atol=1e-12)
        assert np.allclose(design.A1, Ac)
        ptilde = np.array(plant.true_values) - phat
        phat_dot = out["cdot"][:1]
        assert close(phat_dot, Gi * Yx.T @ Pinv @ E, scale=np.abs(Gi * Yx.T @ Pinv @ E).max())
        terms = [Ac @ E, Yx @ ptilde, Yp @ (-phat_dot)]
        scale = max(np.abs(v).max() for v in terms)
        assert close(out["edot"], sum(terms), scale=scale), (which, x, phat)
        D = Yp * Gi @ Yx.T
        assert close(out["edot"], (Ac - D @ Pinv) @ E + Yx @ ptilde, scale=scale)


@pytest.mark.parametrize("which", ["standard", "zdf"])
def test_lyapunov_decreases_as_derived(plant, analysis, which):
    design = input_output(plant, analysis=analysis, **OPTS[which])
    loop = Loop(design)
    Gamma, a0 = OPTS[which]["Gamma"], OPTS[which]["a0"]
    Gi = 1 / Gamma
    rng = np.random.default_rng(SEED + 1)
    for x, phat, Pinv, c, z2d, r, rdot in _points(design, rng):
        out = loop.evaluate(x, c, r, rdot)
        E, Yx, Yp, Ac = _hand(design, x, phat, z2d, r)
        N = len(E)
        ptilde = np.array(plant.true_values) - phat
        D = Yp * Gi @ Yx.T
        P1 = np.linalg.inv(Pinv)
        P1dot = P1 @ Ac.T + Ac @ P1 + (a0 + 1) * np.eye(N) + D @ D.T  # (5.3.12d)-(5.3.12e)
        assert close(out["cdot"][1 : 1 + N * N].reshape(N, N), P1dot, scale=np.abs(P1dot).max() + 1)
        if N == 3:  # reference filter z2d' = A21 Y_d + A22 z2d
            assert close(out["cdot"][-1], r[0] - 4 * z2d[0], scale=1)
        assert close(out["V"], E @ Pinv @ E + Gamma * ptilde @ ptilde, scale=abs(out["V"]))
        w = Pinv @ E
        M = a0 * np.eye(N) + (np.eye(N) + D) @ (np.eye(N) + D).T
        Vdot = -w @ M @ w
        scale = np.abs(w).max() ** 2 * (np.abs(M).sum() + np.abs(Ac).sum()) + np.abs(
            w @ Yx
        ).max() * abs(Gamma * ptilde[0])
        assert close(out["Vdot"], Vdot, scale=scale, rtol=LYAPUNOV_RTOL)
        assert Vdot <= 0


def test_refuses_full_relative_degree():
    with pytest.raises(SynthesisError, match="use mrac"):
        input_output(load_model("ex3_8_1"), gains=[-100, -50], Gamma=0.1, P0=1.0)


def test_refuses_non_minimum_phase():
    x1, x2, x3, u, p = sp.symbols("x1 x2 x3 u p", real=True)
    nmp = Plant(
        name="nmp",
        states=(x1, x2, x3),
        inputs=(u,),
        rhs=(x2, u + p * x1, x3 + x1),
        outputs=(x1,),
        parameters={p: 1.0},
    )
    with pytest.raises(SynthesisError, match=r"not exponentially stable.*eigenvalues: 1"):
        input_output(nmp, poles=[-2, -2], Gamma=1.0, P0=1.0)


def test_refuses_nonlinear_zero_dynamics_with_feedback():
    x1, x2, x3, u, p = sp.symbols("x1 x2 x3 u p", real=True)
    plant = Plant(
        name="nonlinear_z2",
        states=(x1, x2, x3),
        inputs=(u,),
        rhs=(x2 + p * x1, u, -x3 - x3**3 + x1**2),
        outputs=(x1,),
        parameters={p: 1.0},
    )
    input_output(plant, poles=[-2, -2], Gamma=1.0, P0=1.0)  # Algorithm A itself is fine
    with pytest.raises(SynthesisError, match="z2' = A21 zhat1 \\+ A22 z2"):
        input_output(plant, poles=[-2, -2], Gamma=1.0, P0=1.0, zero_dynamics_feedback=[1.0])


def test_option_errors(plant):
    with pytest.raises(OptionsError, match="Gamma"):
        input_output(plant, poles=[-6, -6], P0=1.0)
    with pytest.raises(OptionsError, match="P0"):
        input_output(plant, poles=[-6, -6], Gamma=1.0, P0=np.eye(3))  # r = 2 needs 2 x 2
    with pytest.raises(OptionsError, match="zero_dynamics_feedback"):
        input_output(plant, poles=[-6, -6], Gamma=1.0, P0=1.0, zero_dynamics_feedback=[1, 2])
    # (s+6)^2 gains: det(sI - Ac) = s^3 + 16 s^2 + 84 s + 144 - kz, unstable for kz > 144
    with pytest.raises(OptionsError, match="Hurwitz"):
        input_output(plant, poles=[-6, -6], Gamma=1.0, P0=1.0, zero_dynamics_feedback=[200.0])
    with pytest.raises(OptionsError, match="variant"):
        input_output(plant, poles=[-6, -6], Gamma=1.0, P0=1.0, variant="x")


@pytest.mark.parametrize("which", ["standard", "zdf"])
def test_ex561_regulation_run(plant, analysis, which):
    from adaptrack.analysis import lyapunov_check
    from adaptrack.sim import simulate

    opts = dict(OPTS[which], Gamma=10.0, a0=1.0)
    design = input_output(plant, analysis=analysis, **opts)
    traj = simulate(
        design, reference=constant(0.0), t_final=3.0, x0=[1.0, 0.0, 0.0], backend="numpy"
    )
    assert lyapunov_check(traj).ok
    x = np.asarray(traj.x)
    assert np.all(np.isfinite(x))
    if which == "zdf":  # the thesis's controller (5.6.11): V bounds E = (e, x3)
        assert np.abs(x[:, 2]).max() < 10.0  # the zero-dynamics state stays bounded
    else:
        # Algorithm A alone on Ex 5.6.1 (Gamma = 10, P1(0) = 10 I): V does not rise, but
        # Pinv collapses (Q1 grows with D D^T), phat freezes near 0.65 and x grows; the
        # scenario ex5_6_1 reports this as "does not hold". Pin the observed behaviour.
        assert np.abs(x[:, 0]).max() > 100.0
