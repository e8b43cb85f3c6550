"""Robust modifications (docs/robust.md): the rewritten phat' rows, pointwise.

Every check evaluates the modified and the original ``controller_rhs`` at seeded random
points with the plain SymPy/NumPy path (``lambdify``) and compares with what the formulas
(R.3)-(R.4) of ``adaptrack.synthesis._robust`` give when written out by hand here.
Tolerance: both sides are double-precision evaluations of expressions of at most a few
hundred operations, ~1e-13 relative; ``RTOL = 1e-9`` (as ``synthesis._support``) still
catches any wrong sign or factor (O(1) relative).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from adaptrack import load_model
from adaptrack.synthesis import (
    OptionsError,
    SynthesisError,
    augmented_error,
    exact,
    modify,
    mrac,
)
from adaptrack.synthesis._mrac import mrac as mrac_unwrapped

SEED = 2026_12_12
RTOL = 1e-9
POINTS = 20


@pytest.fixture(scope="module")
def ex381():
    return load_model("ex3_8_1")


@pytest.fixture(scope="module")
def ex431():
    return load_model("ex4_3_1")


def _fn(design, rows):
    args = [
        *design.states,
        *design.controller_states,
        *design.reference_symbols,
        *design.gain_symbols,
        *design.inputs,
    ]
    return sp.lambdify(args, sp.Matrix(rows), modules="numpy", cse=True)


def _point(design, rng, phat=None, gains=None):
    nx, nc = len(design.states), len(design.controller_states)
    x = rng.uniform(-1, 1, nx)
    c = rng.uniform(-1, 1, nc)
    lo, hi = design.estimate_slice
    if phat is not None:
        c[lo:hi] = phat
    r = rng.uniform(-1, 1, len(design.reference_symbols))
    d = np.array(design.gain_values if gains is None else gains, dtype=float)
    u = rng.uniform(-1, 1, len(design.inputs))
    return [*x, *c, *r, *d, *u]


def test_no_option_gives_the_method_design(ex381):
    kw = dict(gains=[-100.0, -50.0], Gamma=0.1, P0=1.0, phat0=[2.0])
    assert mrac(ex381, **kw) == mrac_unwrapped(ex381, **kw)


def test_box_inside_is_unchanged_and_edges_point_inward(ex381):
    kw = dict(gains=[-100.0, -50.0], Gamma=0.1, P0=1.0, phat0=[2.0])
    base = mrac(ex381, **kw)
    d = mrac(ex381, **kw, projection={"lower": [0.5], "upper": [3.0], "epsilon": 0.2})
    f_new, f_old = _fn(d, d.controller_rhs), _fn(base, base.controller_rhs)
    rng = np.random.default_rng(SEED)
    for _ in range(POINTS):  # inside the box: every row (phat' and Pinv') unchanged
        a = _point(d, rng, phat=[rng.uniform(0.5, 3.0)])
        new, old = np.ravel(f_new(*a)), np.ravel(f_old(*a))
        assert np.allclose(new, old, rtol=RTOL, atol=RTOL), SEED
    outward = 0
    for edge, sign in ((3.2, 1.0), (0.3, -1.0)):  # outer edges of the layer: c = 1
        for _ in range(POINTS):
            a = _point(d, rng, phat=[edge])
            new, old = float(np.ravel(f_new(*a))[0]), float(np.ravel(f_old(*a))[0])
            # grad f^T phat' = sign * phat' = sign*old - max(0, sign*old) <= 0
            assert sign * new <= 1e-15, SEED
            assert np.isclose(sign * new, min(0.0, sign * old), rtol=RTOL, atol=1e-15), SEED
            outward += sign * old > 0
    assert outward > 0  # some points had an outward law, so the projection acted


def test_ball_in_a_non_diagonal_metric(ex431):
    """(R.3) for a ball with a full Gamma: the edge rate points inward, and the extra term
    -2 ptilde^T W^{-1} Delta of V' is <= 0 for every p inside the ball (R.1)."""
    rng = np.random.default_rng(SEED + 1)
    A = rng.normal(size=(4, 4))
    Gamma = A @ A.T + 4 * np.eye(4)
    center, R, eps = np.array([1.0, 2.0, 0.5, 1.5]), 1.0, 0.1
    kw = dict(poles=[-2.0, -2.0, -2.0], Gamma=Gamma.tolist(), P0=1.0, phat0=[1.0, 2.0, 0.5, 1.2])
    base = mrac(ex431, **kw)
    d = mrac(ex431, **kw, projection={"center": center.tolist(), "radius": R, "epsilon": eps})
    assert d.options["modifications"]["projection"]["kind"] == "ball"
    W = np.linalg.inv(Gamma)  # mrac: phat' = Gamma^{-1} (...), V has ptilde^T Gamma ptilde
    f_new = _fn(d, d.controller_rhs[:4])
    f_old = _fn(base, base.controller_rhs[:4])
    for k in range(6):  # each point is cheap; the lambdify of q = 4 rows is not
        direction = rng.normal(size=4)
        direction /= np.linalg.norm(direction)
        on_edge = center + (R + eps) * direction
        a = _point(d, rng, phat=on_edge)
        new, old = np.ravel(f_new(*a)), np.ravel(f_old(*a))
        g = 2 * (on_edge - center)
        assert g @ new <= 1e-12 * np.abs(g @ old) + 1e-14, (SEED, k)
        # hand-written (R.3) at c = 1
        expect = old - max(0.0, g @ old) * (W @ g) / (g @ W @ g)
        assert np.allclose(new, expect, rtol=RTOL, atol=RTOL * np.max(np.abs(old))), (SEED, k)
        delta = new - old
        for _ in range(5):
            v = rng.normal(size=4)
            p = center + R * rng.uniform() * v / np.linalg.norm(v)
            ptilde = p - on_edge
            assert -2 * ptilde @ Gamma @ delta <= 1e-12 * max(1.0, np.abs(delta).max()), SEED
        inside = center + 0.5 * R * direction  # inside: unchanged
        a = _point(d, rng, phat=inside)
        assert np.allclose(np.ravel(f_new(*a)), np.ravel(f_old(*a)), rtol=RTOL, atol=RTOL)


def test_sigma_and_dead_zone_rows(ex381):
    kw = dict(gains=[-100.0, -50.0], Gamma=0.1, P0=1.0, phat0=[2.0])
    base = mrac(ex381, **kw)
    sig = mrac(ex381, **kw, sigma={"sigma": 0.3, "center": [0.5]})
    dz = mrac(ex381, **kw, dead_zone=0.1)
    f_old, f_sig, f_dz = (_fn(x, x.controller_rhs[:1]) for x in (base, sig, dz))
    f_e = _fn(base, base.error)
    rng = np.random.default_rng(SEED + 2)
    Winv = base.gain_values[-1]  # Gammainv_1_1 = 10: W of the sigma term
    assert Winv == pytest.approx(10.0, rel=1e-15)
    for _ in range(POINTS):
        a = _point(base, rng)
        phat, old = a[2], float(np.ravel(f_old(*a))[0])
        assert float(np.ravel(f_sig(*a))[0]) == pytest.approx(
            old - 0.3 * Winv * (phat - 0.5), rel=RTOL, abs=RTOL
        )
        ne = float(np.linalg.norm(np.ravel(f_e(*a))))
        phi = min(1.0, max(0.0, ne / 0.1 - 1.0))
        assert float(np.ravel(f_dz(*a))[0]) == pytest.approx(phi * old, rel=RTOL, abs=RTOL)
    rec = sig.options["modifications"]["lyapunov"]
    # (R.4): r = sigma (p - center)^2 = 0.3 * (1 - 0.5)^2 at the true p = 1
    assert rec["form"] == "rate_bound" and rec["rate_bound"] == pytest.approx(0.075, rel=1e-15)
    assert dz.options["modifications"]["lyapunov"]["check_where_error_norm_at_least"] == 0.2


def test_augmented_error_eta_rows_follow_the_modified_rate(ex381):
    """eta' = A1 eta + Y_p phat' with Y_p = [0, -sin x2]^T typed by hand (3.8.8)."""
    kw = dict(gains=[-100.0, -50.0], Gamma=1.0, phat0=[2.0])
    base = augmented_error(ex381, **kw)
    d = augmented_error(ex381, **kw, projection={"upper": [2.5], "epsilon": 0.5})
    names = [str(s) for s in d.controller_states]
    rows = [names.index("p_hat"), names.index("eta_1"), names.index("eta_2")]
    f_new = _fn(d, [d.controller_rhs[i] for i in rows])
    f_old = _fn(base, [base.controller_rhs[i] for i in rows])
    rng = np.random.default_rng(SEED + 3)
    acted = 0
    for _ in range(POINTS):
        a = _point(d, rng, phat=[rng.uniform(2.5, 3.0)])
        new, old = np.ravel(f_new(*a)), np.ravel(f_old(*a))
        delta = new[0] - old[0]
        x2 = a[1]
        assert new[1] == pytest.approx(old[1], rel=RTOL, abs=RTOL)
        assert new[2] - old[2] == pytest.approx(-np.sin(x2) * delta, rel=1e-7, abs=1e-9)
        acted += delta != 0
    assert acted > 0
    assert d.options["modifications"]["lyapunov"]["guaranteed"] is True
    assert d.options["modifications"]["metric"].startswith("W = Gamma,")


def test_guarantee_follows_the_error_sensitivity(ex431):
    kw = dict(poles=[-2.0, -2.0, -2.0], Gamma=1.0, P0=1.0, phat0=[1.0, 2.0, 0.5, 0.05])
    # yhat = (x1, a1 fbar1, L_f(a1 fbar1)) does not contain b1hat or a3hat: J W e_b1 = 0
    ok = mrac(ex431, **kw, projection={"lower": {"b1": 0.02, "a3": 0.1}})
    assert ok.options["modifications"]["lyapunov"]["guaranteed"] is True
    bad = mrac(ex431, **kw, projection={"lower": {"a1": 0.3, "b1": 0.02}})
    rec = bad.options["modifications"]["lyapunov"]
    assert rec["guaranteed"] is False and "a1_hat" in rec["reason"]
    assert "not guaranteed" in bad.description


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(projection={"lower": [0.1, 0.2]}), "projection.lower must have 1 entries"),
        (dict(projection={"lower": [2.0], "upper": [1.0]}), "lower < upper"),
        (dict(projection={"lowr": [0.0]}), "unknown option 'lowr'"),
        (dict(projection={"center": [1.0]}), "needs both center and radius"),
        (dict(projection={"center": [1.0], "radius": -1.0}), "projection.radius must be"),
        (dict(projection=1.0), "projection must be a table"),
        (dict(projection={"lower": [3.0]}), "phat0 = [2.0] lies outside"),
        (dict(sigma=-1.0), "sigma must be >= 0"),
        (dict(sigma={"sigma": 1.0, "centre": [0.0]}), "unknown option 'centre'"),
        (dict(dead_zone=0.0), "dead_zone must be a positive number"),
        (dict(dead_zone={"e": 1.0}), "unknown option 'e'"),
    ],
)
def test_option_errors_are_one_line(ex381, kwargs, message):
    with pytest.raises(OptionsError) as info:
        mrac(ex381, gains=[-100.0, -50.0], Gamma=0.1, P0=1.0, phat0=[2.0], **kwargs)
    text = str(info.value)
    assert message in text and "\n" not in text
    assert text.startswith("mrac: ")


def test_modify_refuses_a_static_design(ex381):
    with pytest.raises(SynthesisError, match="adaptive methods"):
        modify(exact(ex381, gains=[-100.0, -50.0]), sigma=1.0)
