"""Claims that read controller states: ``signal_vanishes`` and the Algorithm IV signals.

Synthetic runs carry an Algorithm IV controller state built so that epsilon, xi and
phat' have closed forms (chosen below), so every number the check reports is compared
with the closed form on the grid. A short real run (numpy backend) checks
``filter_init`` and epsilon recomputed here from the saved states with our own slicing.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from _tolerances import ROUNDING_ATOL, ROUNDING_RTOL
from adaptrack.analysis import derived_signal
from adaptrack.scenarios import ScenarioError, Verdict, parse_scenario
from adaptrack.scenarios._checks import adaptation_end, evaluate_claim
from adaptrack.scenarios._run import run_scenario
from adaptrack.sim._trajectory import Status
from scenarios.fakes import run_result, trajectory
from scenarios.pin_verdicts import scenario_result

T_FINAL, N = 10.0, 1001
TGRID = np.linspace(0.0, T_FINAL, N)

BASE = """
name = "ctl"
title = "controller-state claims"
description = "synthetic"
plant = "ex3_8_1"
[reference]
kind = "sinusoid"
amplitude = 0.25
frequency = 2.0
[simulation]
t_final = 10.0
x0 = [0.0, 0.0]
[[design]]
label = "ae"
method = "augmented_error"
gains = [-100.0, -50.0]
Gamma = 1.0
phat0 = [[2.0], [5.0]]
[[design]]
label = "ad"
method = "mrac"
gains = [-100.0, -50.0]
Gamma = 0.1
P0 = 1.0
[[claim]]
id = "c"
text = "epsilon vanishes"
check = CHECK
"""


def _eps(t, amp):
    """The chosen augmented error: amp e^{-t} (1, -1/2) (closed form, 2 components)."""
    return amp * np.exp(-t)[:, None] * np.array([1.0, -0.5])


def _ae_trajectory(label: str, *, amp: float, rate: float, status: Status = Status.OK):
    """An Algorithm IV run (q = 1, N = 2) with phat = 1 + e^{-rate t} (phat' closed form),
    Sigma = (0.1 sin t, 0.05 cos t), w = Sigma phat - epsilon, s = e - eta - epsilon - xi
    with xi = Sigma (1 - phat) (so xi = Sigma ptilde, as (4.3.18) with p = 1)."""
    base = trajectory(label, decay=1.0, adaptive=True, n=N, t_final=T_FINAL, status=status)
    t, e = base.t, base.e
    ph = 1.0 + np.exp(-rate * t)
    Sig = np.column_stack([0.1 * np.sin(t), 0.05 * np.cos(t)])
    eps = _eps(t, amp)
    w = Sig * ph[:, None] - eps
    eta = 0.01 * np.column_stack([np.cos(3 * t), np.sin(t)])
    xi = Sig * (1.0 - ph)[:, None]
    s = e + eta - eps - xi
    c = np.column_stack([ph, Sig, w, eta, s])
    names = ("p_hat", "Sigma_1_1", "Sigma_2_1", "w_1", "w_2", "eta_1", "eta_2", "s_1", "s_2")
    return dataclasses.replace(
        base, c=c, phat=ph[:, None], controller_names=names, design="augmented_error"
    )


def _scenario(check: str):
    return parse_scenario(BASE.replace("CHECK", check), filename="ctl.toml")


def _runs(s, *, amp=0.2, rate=1.0, **over):
    out = {}
    for spec in s.designs:
        if spec.method == "augmented_error":
            kw = dict(amp=amp, rate=rate)
            kw.update(over.get(spec.label, {}))
            traj = _ae_trajectory(spec.label, **kw)
        else:
            traj = trajectory(spec.label, decay=1.0, adaptive=True, n=N, t_final=T_FINAL)
        out[spec.label] = run_result(spec, traj)
    return out


def _decide(check: str, **kw):
    s = _scenario(check)
    return evaluate_claim(s.claims[0], _runs(s, **kw))


def test_signals_match_the_closed_forms():
    traj = _ae_trajectory("x", amp=0.2, rate=1.0)
    t, eps = derived_signal(traj, "epsilon")
    np.testing.assert_array_equal(t, TGRID)
    np.testing.assert_allclose(
        eps, np.linalg.norm(_eps(TGRID, 0.2), axis=1), rtol=ROUNDING_RTOL, atol=ROUNDING_ATOL
    )
    _, xi = derived_signal(traj, "xi")
    Sig = np.column_stack([0.1 * np.sin(TGRID), 0.05 * np.cos(TGRID)])
    np.testing.assert_allclose(
        xi, np.linalg.norm(Sig * np.exp(-TGRID)[:, None], axis=1), atol=ROUNDING_ATOL
    )
    # phat' = -e^{-t}; second-order differences on a 0.01 grid: error ~ h^2/6 |phat'''|
    _, rate = derived_signal(traj, "phat_dot")
    assert np.abs(rate[1:-1] - np.exp(-TGRID[1:-1])).max() < 2e-5
    _, s1 = derived_signal(traj, "c:s_1")
    np.testing.assert_array_equal(s1, np.abs(traj.c[:, 7]))
    # not an Algorithm IV run, or no such state: no signal
    other = trajectory("m", decay=1.0, adaptive=True)
    assert derived_signal(other, "epsilon") is None and derived_signal(traj, "c:nope") is None


def test_adaptation_end_is_the_last_crossing():
    # rate = e^{-t} falls below 1e-3 for good at t = ln 1000 = 6.9078: the next grid point
    t_a = adaptation_end(TGRID, np.exp(-TGRID), 1e-3)
    assert t_a == pytest.approx(6.91, abs=ROUNDING_ATOL)
    rate = np.exp(-TGRID)
    rate[800] = 1.0  # a late burst: adaptation ends only after it
    assert adaptation_end(TGRID, rate, 1e-3) == pytest.approx(TGRID[801], abs=ROUNDING_ATOL)
    assert adaptation_end(TGRID, np.ones(N), 1e-3) is None
    assert adaptation_end(TGRID, np.zeros(N), 1e-3) == 0.0


def test_tail_window_numbers():
    # window = last 20 %: [8, 10]; max |epsilon| there = 0.2 e^{-8} sqrt(1 + 1/4)
    v = _decide('{ kind = "signal_vanishes", runs = "ae", signal = "epsilon", below = 1e-4 }')
    assert v.verdict == Verdict.HOLDS, v.summary
    rec = v.values["epsilon"]["ae phat0=2"]
    expect = 0.2 * np.exp(-8.0) * np.sqrt(1.25)
    assert rec["window_start"] == pytest.approx(8.0, abs=ROUNDING_ATOL)
    assert rec["window_max"] == pytest.approx(expect, rel=ROUNDING_RTOL)
    assert rec["run_max"] == pytest.approx(0.2 * np.sqrt(1.25), rel=ROUNDING_RTOL)
    assert rec["ratio"] == pytest.approx(np.exp(-8.0), rel=ROUNDING_RTOL)
    # a threshold just below the closed-form value fails it
    below = f"{expect * 0.99:.6e}"
    v = _decide(
        '{ kind = "signal_vanishes", runs = "ae", signal = "epsilon", below = ' + below + " }"
    )
    assert v.verdict == Verdict.DOES_NOT_HOLD


def test_settle_moves_the_window_after_adaptation_ends():
    # phat' = -0.5 e^{-0.5 t} (rate 0.5): |phat'| < 1e-2 for good after t = 2 ln 50 = 7.824
    # (grid 7.83), before the tail start 8: the window stays [8, 10]
    chk = (
        '{ kind = "signal_vanishes", runs = "ae", signal = "epsilon", below = 1e-3, '
        "settle = SET, shrink = 1e-2 }"
    )
    v = evaluate_claim(
        _scenario(chk.replace("SET", "1e-2")).claims[0],
        _runs(_scenario(chk.replace("SET", "1e-2")), rate=0.5),
    )
    rec = v.values["epsilon"]["ae phat0=2"]
    assert v.verdict == Verdict.HOLDS, v.summary
    assert rec["adaptation_end"] == pytest.approx(7.83, abs=ROUNDING_ATOL)
    assert rec["window_start"] == pytest.approx(8.0, abs=ROUNDING_ATOL)
    # settle = 2e-3: the end moves to t = 2 ln 250 = 11.04 > T: adaptation has not ended
    s = _scenario(chk.replace("SET", "2e-3"))
    v = evaluate_claim(s.claims[0], _runs(s, rate=0.5))
    assert v.verdict == Verdict.AMBIGUOUS and "adaptation has not ended" in v.summary
    # settle = 5e-3: ends at t = 2 ln 100 = 9.21 (grid 9.22): window [9.22, 10]
    s = _scenario(chk.replace("SET", "5e-3"))
    v = evaluate_claim(s.claims[0], _runs(s, rate=0.5))
    rec = v.values["epsilon"]["ae phat0=5"]
    assert rec["window_start"] == pytest.approx(9.22, abs=ROUNDING_ATOL)
    assert rec["window_max"] == pytest.approx(
        0.2 * np.exp(-9.22) * np.sqrt(1.25), rel=ROUNDING_RTOL
    )
    assert v.verdict == Verdict.HOLDS


def test_shrink_and_stopped_runs_and_missing_signal():
    chk = '{ kind = "signal_vanishes", runs = "ae", signal = "xi", below = 1.0, shrink = 1e-9 }'
    assert _decide(chk).verdict == Verdict.DOES_NOT_HOLD  # xi ratio ~ e^{-8} > 1e-9
    ok = '{ kind = "signal_vanishes", runs = "ae", signal = "xi", below = 1.0 }'
    assert _decide(ok).verdict == Verdict.HOLDS
    stopped = _decide(ok, **{"ae phat0=5": {"amp": 0.2, "rate": 1.0, "status": Status.STATE_BOUND}})
    assert stopped.verdict == Verdict.DOES_NOT_HOLD and "stopped: STATE_BOUND" in stopped.summary
    v = _decide('{ kind = "signal_vanishes", runs = "ad", signal = "epsilon", below = 1.0 }')
    # a run without the signal cannot decide it: not checked (ambiguous is kept for a
    # premise the run does not reach, "adaptation has ended")
    assert v.verdict == Verdict.NOT_CHECKED and "no signal 'epsilon'" in v.summary
    v = _decide('{ kind = "signal_vanishes", runs = "ae", signal = "c:eta_1", below = 0.02 }')
    assert v.verdict == Verdict.HOLDS


@pytest.mark.parametrize(
    "bad,key",
    [
        ('{ kind = "signal_vanishes", runs = "ae", signal = "zeta", below = 1.0 }', "signal"),
        ('{ kind = "signal_vanishes", runs = "ae", signal = "epsilon", below = -1.0 }', "below"),
        (
            '{ kind = "signal_vanishes", runs = "ae", signal = "epsilon", below = 1.0, settle = 0 }',  # noqa: E501
            "settle",
        ),
        ('{ kind = "signal_vanishes", runs = "ae", signal = "epsilon" }', "below"),
    ],
)
def test_bad_checks_are_refused(bad, key):
    with pytest.raises(ScenarioError, match=key):
        _scenario(bad)


def test_epsilon_metrics_inextra_metrics():
    s = _scenario(
        '{ kind = "metric_below", runs = "ae", metric = "max_abs_epsilon_tail", below = 1e-4 }'
    )
    runs = _runs(s)
    r = runs["ae phat0=2"]
    assert r.value("max_abs_epsilon_tail") == pytest.approx(
        0.2 * np.exp(-8.0) * np.sqrt(1.25), rel=ROUNDING_RTOL
    )
    assert runs["ad"].value("max_abs_epsilon") is None
    assert evaluate_claim(s.claims[0], runs).verdict == Verdict.HOLDS


REAL = """
name = "real"
title = "short Algorithm IV run"
description = "filter_init and epsilon from the saved states"
plant = "ex3_8_1"
[reference]
kind = "sinusoid"
amplitude = 0.25
frequency = 2.0
[simulation]
t_final = 1.0
n_points = 201
rtol = 1e-10
atol = 1e-12
x0 = [0.0, 0.0]
backend = "numpy"
[[design]]
label = "ae"
method = "augmented_error"
gains = [-100.0, -50.0]
Gamma = 100.0
phat0 = [2.0]
filter_init = "INIT"
[[claim]]
id = "eps"
text = "epsilon small at the end"
check = { kind = "signal_vanishes", runs = "ae", signal = "epsilon", below = 1.0 }
"""


@pytest.mark.parametrize("init", ["error", "zero"])
def test_real_run_filter_init_and_epsilon(init):
    res = run_scenario(parse_scenario(REAL.replace("INIT", init), filename="real.toml"))
    run = res.runs[0]
    traj = run.trajectory
    assert run.ok
    c, e = traj.c, traj.e
    # s(0): e(0) = (x1 - yd(0), phat sin x2 - yd'(0)) = (0, -0.5), or 0
    np.testing.assert_allclose(
        c[0, -2:], [0.0, -0.5] if init == "error" else [0.0, 0.0], atol=ROUNDING_ATOL
    )
    # epsilon = Sigma phat - w from the layout (phat, Sigma_1, Sigma_2, w_1, w_2, eta, s)
    eps = c[:, 1:3] * c[:, :1] - c[:, 3:5]
    v = res.claims[0]
    rec = v.values["epsilon"]["ae"]
    tail = traj.t >= 0.8
    assert rec["window_max"] == pytest.approx(
        np.linalg.norm(eps[tail], axis=1).max(), rel=ROUNDING_RTOL
    )
    assert run.value("max_abs_epsilon") == pytest.approx(
        np.linalg.norm(eps, axis=1).max(), rel=ROUNDING_RTOL
    )
    assert np.abs(eps).max() > 1e-3  # epsilon is not identically zero
    # xi = Sigma ptilde (4.3.18) exactly when s(0) = e(0), up to integration error
    xi = e - c[:, 7:9] + c[:, 5:7] - eps
    gap = np.abs(xi - c[:, 1:3] * (1.0 - c[:, :1])).max()
    assert (gap < 1e-7) == (init == "error")
    assert run.lyapunov.ok


def test_bad_filter_init_is_refused():
    s = parse_scenario(REAL.replace("INIT", "half"), filename="real.toml")
    with pytest.raises(ScenarioError, match="filter_init must be 'error'"):
        run_scenario(s)


def test_theorem_4_3_1_region_scenario():
    """The bundled sweep: where tracking succeeds against the ball (0, 2) of Theorem 4.3.1.

    The verdicts are the scenario's record (docs/augmented-error.md); the numbers they rest
    on are the runs' own statuses and tail RMS values, checked here against the threshold.
    """
    res = scenario_result("thm4_3_1_region")
    runs = {r.spec.options["phat0"][0]: r for r in res.runs}
    assert sorted(runs) == [-1.0, 0.1, 0.5, 1.5, 1.9, 2.5, 3.0, 5.0, 10.0]
    tracks = {p: r.ok and r.value("rms_e1_tail") < 1e-3 for p, r in runs.items()}
    assert tracks == {p: p not in (0.1, -1.0) for p in runs}
    assert runs[0.1].status == "SINGULAR" and runs[-1.0].status == "SINGULAR"
    verdicts = {c.claim.id: c.verdict for c in res.claims}
    assert verdicts == {
        "ball-tracks": Verdict.DOES_NOT_HOLD,
        "ball-tracks-away-from-0": Verdict.HOLDS,
        "outside-positive-tracks": Verdict.HOLDS,
        "outside-negative-fails": Verdict.HOLDS,
        # phat(0) = 0.1 stops after its first output sample: one value of V is no check
        "lyapunov-decreases": Verdict.NOT_CHECKED,
    }
    assert runs[0.1].lyapunov.checked is False and runs[0.1].lyapunov.samples == 1
    assert all(r.lyapunov.ok for p, r in runs.items() if p != 0.1)


def test_ex4_3_alg4_comment_1():
    """Comment 1 of §4.3.3 on the bundled scenario, with epsilon recomputed from c here."""
    res = scenario_result("ex4_3_alg4")
    verdicts = {c.claim.id: c.verdict for c in res.claims}
    assert verdicts == {
        "error-converges": Verdict.DOES_NOT_HOLD,
        "lyapunov-decreases": Verdict.HOLDS,
        "augmented-error-vanishes": Verdict.HOLDS,
        "augmented-error-vanishes-gamma1": Verdict.AMBIGUOUS,
    }
    for r in res.runs:
        if r.spec.group != "augmented_error_fast":
            continue
        c, t = r.trajectory.c, r.trajectory.t
        eps = np.linalg.norm(c[:, 1:3] * c[:, :1] - c[:, 3:5], axis=1)
        tail = t >= 0.8 * t[-1]
        assert eps[tail].max() < 1e-6 < 1e-3 * eps.max()  # the claim's numbers, recomputed
        assert np.abs(np.gradient(r.trajectory.phat[:, 0], t)[tail]).max() < 1e-3


def test_sensitivity_sweep_keeps_filter_init():
    # the sweep re-runs the design with other Gammas and no P0 (augmented_error has none)
    text = REAL.replace("INIT", "error") + '[sensitivity]\ndesign = "ae"\nGamma = [1.0]\n'
    res = run_scenario(parse_scenario(text, filename="real.toml"))
    (point,) = res.sensitivity
    assert point.run.ok and point.run.spec.options["Gamma"] == 1.0
    np.testing.assert_allclose(point.run.trajectory.c[0, -2:], [0.0, -0.5], atol=ROUNDING_ATOL)
    # Gamma = 1 adapts 100 times slower than the base run's Gamma = 100
    moved = {r.label: abs(r.trajectory.phat[-1, 0] - 2.0) for r in (res.runs[0], point.run)}
    assert moved[point.run.label] < 0.1 * moved["ae"]
