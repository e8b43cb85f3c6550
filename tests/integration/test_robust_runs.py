"""Robust modifications along simulated runs (docs/robust.md), Ex 4.3.1 with Algorithm I.

From phat(0) = (1, 2, 0.5, 0.05) (true (1, 2, 0.5, 1.5)) the estimate a3hat leaves its
true value and falls to ~0.32 within 5 s. yhat = (x1, a1 fbar1, L_f(a1 fbar1)) contains
neither a3hat nor b1hat, so a modification acting on a3 only keeps the proof ((R.2) = 0).

- box projection a3hat >= 0.4 (layer 0.05): the estimate must stay >= 0.35 and V must not
  rise (the plain form of the check);
- sigma-modification on a3 (sigma = 0.5, center 0): V' <= r = 0.5 (0.5 - 0)^2 = 0.125
  (R.4), so V - r t must not rise; V itself does rise here (asserted, so the test shows
  the sigma form is needed).

The numpy backend avoids a numba compile of these large kernels (tens of seconds cold).
Tolerances: the slack of ``lyapunov_check`` (10 (atol + rtol max|V|)); the box bound with
1e-9, far above the solver's error on phat (rtol 1e-8 of O(1) values, ~1e-8 absolute is
the worst case; the bound is approached smoothly, not crossed).
"""

from __future__ import annotations

import numpy as np
import pytest

from adaptrack import load_model
from adaptrack.analysis import lyapunov_check
from adaptrack.sim import SimOptions, simulate
from adaptrack.synthesis import mrac, sinusoid

KW = dict(poles=[-2.0, -2.0, -2.0], Gamma=1.0, P0=1.0, phat0=[1.0, 2.0, 0.5, 0.05])
OPTS = SimOptions(rtol=1e-8, atol=1e-10)
T_FINAL = 5.0


def _run(design):
    return simulate(
        design,
        reference=sinusoid(0.5, 1.0),
        t_final=T_FINAL,
        x0=[0.0, 0.0, 0.0],
        options=OPTS,
        backend="numpy",
    )


@pytest.fixture(scope="module")
def plant():
    return load_model("ex4_3_1")


def test_box_projection_keeps_the_estimate_and_v(plant):
    d = mrac(plant, **KW, projection={"lower": {"a3": 0.4}, "epsilon": 0.05})
    tr = _run(d)
    assert tr.ok, tr.reason
    a3 = tr.phat[:, 2]
    assert a3.min() >= 0.35 - 1e-6  # inside box + layer
    assert a3.min() < 0.4  # the projection acted (the unprojected a3hat reaches ~0.32)
    check = lyapunov_check(tr, design=d)
    assert check.form == "V non-increasing"
    assert check.ok, check
    # independent statistic: running-minimum rise of V, computed here
    V = tr.V
    assert np.max(V[1:] - np.minimum.accumulate(V[:-1])) <= check.slack


def test_sigma_modification_obeys_its_rate_bound(plant):
    d = mrac(plant, **KW, sigma={"sigma": {"a3": 0.5}, "center": [0.0, 0.0, 0.0, 0.0]})
    tr = _run(d)
    assert tr.ok, tr.reason
    check = lyapunov_check(tr, design=d)
    assert check.rate_bound == pytest.approx(0.125, rel=1e-15)
    assert check.form.startswith("V - r t non-increasing")
    assert check.ok, check
    r = 0.5 * (0.5 - 0.0) ** 2
    W = tr.V - r * tr.t
    assert np.max(W[1:] - np.minimum.accumulate(W[:-1])) <= check.slack
    # V itself rises: the plain form would (rightly) not apply to this law
    assert not lyapunov_check(tr).ok


def test_dead_zone_freezes_the_estimates_inside_and_is_checked_outside():
    # Ex 3.8.1 (Algorithm I, phat(0) = 2, true 1) with dead_zone e0 = 0.02: the factor
    # min(1, max(0, |e|/e0 - 1)) is 0 while |e| <= e0, so phat must not move over any
    # stretch of the grid where |e| stays below e0 (up to the solver's error), and the
    # Lyapunov check covers only the samples with |e| >= 2 e0, where the law is whole.
    e0 = 0.02
    d = mrac(
        load_model("ex3_8_1"), gains=[-100.0, -50.0], Gamma=0.1, P0=1.0, phat0=[2.0], dead_zone=e0
    )
    tr = simulate(
        d, reference=sinusoid(0.25, 2.0), t_final=4.0, x0=[0.0, 0.0], options=OPTS, backend="numpy"
    )
    assert tr.ok, tr.reason
    norm = np.linalg.norm(tr.e, axis=1)
    inside = norm < e0
    assert inside.sum() > 20 and (~inside).sum() > 20  # both regimes occur
    # a stretch counts as frozen when |e| < 0.8 e0 at both of its grid points (the margin
    # keeps out stretches where |e| may cross e0 between two samples, 4 ms apart)
    deep = norm < 0.8 * e0
    frozen = deep[1:] & deep[:-1]
    assert frozen.sum() > 10
    steps = np.abs(np.diff(tr.phat[:, 0]))
    assert steps[~frozen].max() > 1e-4  # the estimate does adapt outside the zone
    assert steps[frozen].max() <= 1e-12  # phat' = 0 exactly there: only rounding is left
    check = lyapunov_check(tr, design=d)
    assert "outside the dead zone" in check.form
    assert 0 < check.fraction_checked < 1
    assert check.fraction_checked == pytest.approx(np.mean(norm >= 2 * e0), abs=0.02)
