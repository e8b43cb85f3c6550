"""lyapunov_check(): flags a real rise, passes solver-sized noise, skips non-adaptive runs."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _tolerances import ROUNDING_RTOL
from adaptrack._errors import AnalysisError
from adaptrack.analysis import MIN_SAMPLES, SLACK_FACTOR, LyapunovCheck, lyapunov_check
from adaptrack.sim._trajectory import Status, Trajectory

# solver tolerances typical of an adaptrack run; the slack they give is
# 10 * (1e-9 + 1e-6 * max|V|) ~ 1e-5 for max|V| = 1
RTOL, ATOL = 1e-6, 1e-9


def _traj(t, V, *, solver_settings=None):
    t = np.asarray(t, dtype=float)
    n = t.size
    z = np.zeros((n, 0))
    return Trajectory(
        t=t,
        x=np.zeros((n, 1)),
        c=z,
        u=np.zeros((n, 1)),
        y=np.zeros((n, 1)),
        y_d=np.zeros((n, 1)),
        r=np.zeros((n, 1)),
        e=np.zeros((n, 1)),
        phat=z,
        V=None if V is None else np.asarray(V, dtype=float),
        guard=np.ones(n),
        status=Status.OK,
        reason="",
        t_stop=float(t[-1]),
        state_names=("x1",),
        input_names=("u",),
        output_names=("y",),
        controller_names=(),
        parameter_names=(),
        true_parameters=(),
        settings={"rtol": RTOL, "atol": ATOL} if solver_settings is None else solver_settings,
    )


T = np.linspace(0.0, 10.0, 2001)


def test_an_injected_bump_is_flagged():
    # a 1e-3 bump at t = 8, where exp(-t) falls only ~3e-4 per unit time: V rises by
    # nearly the full bump, 100x the slack
    V = np.exp(-T) + 1e-3 * np.exp(-(((T - 8.0) / 0.05) ** 2))
    check = lyapunov_check(_traj(T, V))
    assert check.checked and check.ok is False
    assert check.max_increase == pytest.approx(1e-3, rel=0.05)
    assert check.t_max_increase == pytest.approx(8.0, abs=0.1)
    assert check.slack == pytest.approx(SLACK_FACTOR * (ATOL + RTOL * 1.0), rel=ROUNDING_RTOL)


def test_monotone_v_with_rounding_noise_passes():
    rng = np.random.default_rng(20240611)
    V = np.exp(-T) + 1e-12 * rng.standard_normal(T.size)
    check = lyapunov_check(_traj(T, V))
    assert check.ok is True
    assert check.max_increase <= 1e-10


def test_slow_creep_is_measured_from_the_running_minimum():
    # each step rises 1e-7 (below the slack), but V ends 1e-4 above its minimum
    V = 1.0 + 1e-7 * np.arange(T.size)
    check = lyapunov_check(_traj(T, V))
    assert check.max_increase == pytest.approx(1e-7 * (T.size - 1), rel=1e-9)
    assert check.ok is False
    assert check.t_max_increase == T[-1]


def test_constant_v_never_rises():
    check = lyapunov_check(_traj(T, np.full(T.size, 2.0)))
    assert check.ok is True and check.max_increase == 0.0 and check.t_max_increase is None


def test_non_adaptive_run_is_not_checked():
    check = lyapunov_check(_traj(T, None))
    assert check == LyapunovCheck(
        checked=False, reason="no Lyapunov function (the design is not adaptive)"
    )
    assert all(v is None for k, v in check.to_dict().items() if k not in ("checked", "reason"))


@pytest.mark.parametrize("n", [1, 2, MIN_SAMPLES - 1])
def test_too_few_samples_are_not_checked_not_ok(n):
    # a run that stopped after its first output times: a falling V over n < MIN_SAMPLES
    # samples is no evidence (issue: a run stopped at t = 0.0044 s reported ok = True)
    t = np.linspace(0.0, 0.0044, n)
    traj = dataclasses.replace(
        _traj(t, np.exp(-t)), status=Status.SINGULAR, reason="beta_hat", t_stop=0.0044
    )
    check = lyapunov_check(traj)
    assert check.checked is False and check.ok is None and check.max_increase is None
    assert check.samples == n and f"only {n} samples" in check.reason
    assert "stopped at t = 0.0044" in check.reason


def test_a_stopped_run_with_enough_samples_is_checked_on_its_part():
    t = np.linspace(0.0, 1.0, MIN_SAMPLES)
    V = np.exp(-t)
    V[-1] = V[0] + 1.0  # a rise of 1 at the last sample before the stop
    traj = dataclasses.replace(_traj(t, V), status=Status.STATE_BOUND, t_stop=1.0)
    check = lyapunov_check(traj, rtol=RTOL, atol=ATOL)
    assert check.checked and check.samples == MIN_SAMPLES and check.ok is False
    assert check.max_increase == pytest.approx(1.0 + V[0] - np.exp(-t[-2]), rel=ROUNDING_RTOL)


def test_tolerances_come_from_settings_then_arguments_then_defaults():
    V = np.exp(-T)
    from_settings = lyapunov_check(_traj(T, V, solver_settings={"rtol": 1e-8, "atol": 1e-11}))
    assert (from_settings.rtol, from_settings.atol) == (1e-8, 1e-11)
    assert "rtol from the settings" in from_settings.slack_rule
    nested = lyapunov_check(_traj(T, V, solver_settings={"solver": {"rtol": 1e-5, "atol": 1e-7}}))
    assert (nested.rtol, nested.atol) == (1e-5, 1e-7)
    override = lyapunov_check(_traj(T, V), rtol=1e-4)
    assert (override.rtol, override.atol) == (1e-4, ATOL)
    assert "rtol from the argument" in override.slack_rule
    default = lyapunov_check(_traj(T, V, solver_settings={}))
    assert (default.rtol, default.atol) == (1e-3, 1e-6)  # solve_ivp's defaults
    assert "default" in default.slack_rule


def test_vector_atol_counts_by_its_largest_entry():
    check = lyapunov_check(
        _traj(T, np.exp(-T), solver_settings={"rtol": 0.0, "atol": [1e-9, 3e-8]})
    )
    assert check.atol == 3e-8
    assert check.slack == pytest.approx(SLACK_FACTOR * 3e-8, rel=ROUNDING_RTOL)


def test_slack_scales_with_the_size_of_v():
    check = lyapunov_check(_traj(T, 1e4 * np.exp(-T)))
    assert check.max_abs_V == 1e4
    assert check.slack == pytest.approx(SLACK_FACTOR * (ATOL + RTOL * 1e4), rel=ROUNDING_RTOL)


def test_non_finite_v_fails():
    V = np.exp(-T)
    V[1500:] = np.nan
    check = lyapunov_check(_traj(T, V))
    assert check.ok is False and check.max_increase == float("inf")
    assert check.t_max_increase == T[1500]


def test_negative_tolerance_is_an_error():
    with pytest.raises(AnalysisError, match="atol from the argument must be finite"):
        lyapunov_check(_traj(T, np.exp(-T)), atol=-1.0)


def test_to_dict_is_json_ready():
    d = lyapunov_check(_traj(T, np.exp(-T))).to_dict()
    assert json.loads(json.dumps(d)) == d
    assert d["checked"] is True and d["ok"] is True


@settings(max_examples=100, deadline=None, print_blob=True)
@given(st.lists(st.floats(-1e3, 1e3), min_size=MIN_SAMPLES, max_size=30))
def test_max_increase_matches_the_definition(values):
    V = np.array(values)
    t = np.arange(V.size, dtype=float)
    brute = max(V[j] - min(V[:j]) for j in range(1, V.size))
    check = lyapunov_check(_traj(t, V))
    assert check.max_increase == max(brute, 0.0)
