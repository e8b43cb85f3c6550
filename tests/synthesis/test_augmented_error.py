"""Algorithm IV (augmented error, §4.3): xi = Sigma ptilde, the law, V' and refusals.

The regressors of Ex 3.8.1 are typed by hand ((3.8.8): Y_x = [sin x2, 0]^T,
Y_p = [0, -sin x2]^T), not taken from the analysis.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

from _tolerances import LYAPUNOV_RTOL
from adaptrack import analyze, load_model
from adaptrack.analysis import lyapunov_check
from adaptrack.model import Plant
from adaptrack.sim import SimOptions, simulate
from adaptrack.synthesis import (
    OptionsError,
    SynthesisError,
    augmented_error,
    augmented_error_initial_state,
    sinusoid,
)
from synthesis._support import Loop, close, reference_point

SEED = 4_3_2024
POINTS = 8
GAINS = [-100.0, -50.0]
REF = sinusoid(0.25, 2)
# tight solver tolerances: xi - Sigma ptilde is then a difference of integrated states
# whose error is ~1e-9 of their size (O(1)); 1e-6 leaves three digits of margin
OPTS = SimOptions(rtol=1e-10, atol=1e-12)


@pytest.fixture(scope="module")
def plant():
    return load_model("ex3_8_1")


@pytest.fixture(scope="module")
def design(plant):
    return augmented_error(plant, gains=GAINS, Gamma=1.0, phat0=[2.0], analysis=analyze(plant))


def _split(c, n=2, q=1):
    ph = c[..., :q]
    Sig = c[..., q : q + n * q].reshape(*c.shape[:-1], n, q)
    at = q + n * q
    w, eta, s = c[..., at : at + n], c[..., at + n : at + 2 * n], c[..., at + 2 * n :]
    return ph, Sig, w, eta, s


def _xi(e, c):
    ph, Sig, w, eta, s = _split(c)
    eps = np.einsum("...ij,...j->...i", Sig, ph) - w
    return e - s + eta - eps, eps, Sig, ph


def test_layout_and_values(design):
    names = [str(s) for s in design.controller_states]
    assert names == [
        "p_hat",
        "Sigma_1_1",
        "Sigma_2_1",
        "w_1",
        "w_2",
        "eta_1",
        "eta_2",
        "s_1",
        "s_2",
    ]
    assert design.controller_init == (2.0, *[0.0] * 8)
    assert design.method == "augmented_error" and design.estimate_slice == (0, 1)
    # P solves P A1 + A1^T P = -I for the chosen gains
    p11, p12, p22 = design.gain_values[-3:]
    P = np.array([[p11, p12], [p12, p22]])
    assert np.allclose(P @ design.A1 + design.A1.T @ P, -np.eye(2), atol=1e-12)
    assert design.guard == design.controller_states[0] * sp.cos(design.states[1])


def test_initial_state_helper(design):
    c0 = augmented_error_initial_state(design, [0.1, 0.2], REF, phat0=[3.0])
    # e(0) = (x1 - yd(0), phat sin x2 - yd'(0)) = (0.1, 3 sin 0.2 - 0.5)
    assert np.allclose(c0[-2:], [0.1, 3 * np.sin(0.2) - 0.5], rtol=1e-14)
    assert c0[0] == 3.0 and np.all(c0[1:-2] == 0)
    with pytest.raises(TypeError):
        augmented_error_initial_state(object(), [0, 0], REF)


def test_prediction_error_identity_along_run(design):
    # (4.3.18): with s(0) = e(0), xi = Sigma ptilde at every time (true p = 1)
    c0 = augmented_error_initial_state(design, [0.0, 0.0], REF)
    run = simulate(
        design, reference=REF, t_final=2.0, x0=[0.0, 0.0], c0=c0, options=OPTS, backend="numpy"
    )
    assert run.status.name == "OK"
    xi, _, Sig, ph = _xi(run.e, run.c)
    ptilde = 1.0 - ph
    assert np.abs(xi - Sig[..., 0] * ptilde).max() < 1e-6
    assert np.abs(xi).max() > 1e-2  # not trivially zero: the estimate adapts
    assert abs(ph[-1, 0] - 2.0) > 1e-2
    check = lyapunov_check(run)
    assert check.checked and check.ok, check
    # with m = 0, V = ptilde^2 / Gamma
    assert np.allclose(run.V, ptilde[:, 0] ** 2, atol=1e-8)


def test_default_init_gives_decaying_perturbation(design):
    # controller_init has s(0) = 0: xi - Sigma ptilde = e^{A1 t} e(0), and V still decreases
    run = simulate(design, reference=REF, t_final=2.0, x0=[0.0, 0.0], options=OPTS, backend="numpy")
    assert run.status.name == "OK"
    xi, _, Sig, ph = _xi(run.e, run.c)
    e0 = run.e[0]
    m = np.array([scipy.linalg.expm(design.A1 * t) @ e0 for t in run.t])
    assert np.abs(xi - Sig[..., 0] * (1.0 - ph) - m).max() < 1e-6
    check = lyapunov_check(run)
    assert check.checked and check.ok, check


def _points(design, rng):
    for _ in range(POINTS):
        x = np.array([rng.uniform(-1, 1), rng.uniform(-1.2, 1.2)])
        ph = np.array([rng.uniform(0.5, 3)])
        rest = rng.normal(size=8)
        c = np.concatenate([ph, rest])
        r, rdot = reference_point(REF, rng.uniform(0, 5), design.reference_orders)
        yield x, c, r, rdot


@pytest.mark.parametrize("Gamma", [1.0, 0.3])
def test_law_error_model_and_lyapunov_derivative(plant, Gamma):
    design = augmented_error(plant, gains=GAINS, Gamma=Gamma, phat0=[2.0])
    loop = Loop(design)
    A1 = design.A1
    rng = np.random.default_rng(SEED)
    for x, c, r, rdot in _points(design, rng):
        for zero_m in (False, True):
            out = loop.evaluate(x, c, r, rdot)
            e = out["e"]
            xi, _, Sig, ph = _xi(e, c)
            Sig = Sig[:, 0]
            ptilde = 1.0 - ph[0]
            if zero_m:  # choose s with m = xi - Sigma ptilde = 0 (the thesis's s(0) = e(0))
                c = c.copy()
                c[-2:] += xi - Sig * ptilde
                out = loop.evaluate(x, c, r, rdot)
                xi, _, _, _ = _xi(e, c)
                assert np.allclose(xi, Sig * ptilde, atol=1e-12)
            m = xi - Sig * ptilde
            M = np.linalg.inv(np.eye(2) + np.outer(Sig, Sig))
            phat_dot = out["cdot"][0]
            scale = 10 * (1 + np.abs(Sig).max()) ** 2 * (1 + np.abs(xi).max())
            # explicit normalized law, n x n form (the Design uses the q x q form)
            assert close(phat_dot, Gamma * Sig @ M @ xi, scale=scale)
            # filters
            u = out["u"][0]
            Yx = np.array([np.sin(x[1]), 0.0])
            Yp = np.array([0.0, -np.sin(x[1])])
            cd = out["cdot"]
            w, eta, s = c[3:5], c[5:7], c[7:9]
            big = 1e3 * (1 + np.abs(c).max())
            assert close(cd[1:3], A1 @ Sig + Yx, scale=big)
            assert close(cd[3:5], A1 @ w + Yx * ph[0], scale=big)
            assert close(cd[5:7], A1 @ eta + Yp * phat_dot, scale=big)
            assert close(cd[7:9], A1 @ s, scale=big)
            # error model with the true p = 1: e' = A1 e + Y_x ptilde - Y_p phat'
            assert close(
                out["edot"],
                A1 @ e + Yx * ptilde - Yp * phat_dot,
                scale=1e3 * (1 + np.abs(e).max() + abs(u)),
            )
            # V and V'
            p11, p12, p22 = design.gain_values[-3:]
            P = np.array([[p11, p12], [p12, p22]])
            assert close(out["V"], ptilde**2 / Gamma + 2 * m @ P @ m, scale=abs(out["V"]))
            Vdot = -2 * xi @ M @ xi + 2 * m @ M @ xi - 2 * m @ m
            vscale = 1e3 * (1 + np.abs(xi).max() + np.abs(m).max()) ** 2
            assert close(out["Vdot"], Vdot, scale=vscale, rtol=LYAPUNOV_RTOL)
            assert Vdot <= -(xi @ M @ xi) - m @ m + 1e-12
            assert out["Vdot"] <= LYAPUNOV_RTOL * vscale
            if zero_m:
                assert close(out["Vdot"], -2 * xi @ M @ xi, scale=vscale, rtol=LYAPUNOV_RTOL)


def test_refusals(plant):
    with pytest.raises(OptionsError, match="Gamma"):
        augmented_error(plant, gains=GAINS)
    with pytest.raises(OptionsError, match="bogus"):
        augmented_error(plant, gains=GAINS, Gamma=1.0, bogus=1)
    with pytest.raises(SynthesisError, match="relative degree"):
        augmented_error(load_model("ex5_6_1"), poles=[-6, -6], Gamma=1.0)
    x1, x2, u = sp.symbols("x1 x2 u", real=True)
    p1, p2, p3 = sp.symbols("p1 p2 p3", real=True)
    three = Plant(
        name="three",
        states=(x1, x2),
        inputs=(u,),
        rhs=(x2, p1 * x1 + p2 * x2 + p3 * sp.sin(x1) + u),
        outputs=(x1,),
        parameters={p1: 1.0, p2: 1.0, p3: 1.0},
    )
    with pytest.raises(SynthesisError, match="q <= 2"):
        augmented_error(three, gains=GAINS, Gamma=1.0)
