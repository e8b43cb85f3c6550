"""A run that stopped early never looks perfect: every check kind under each rule.

The issue's case: an Algorithm II run stopped at t = 0.0044 s and kept only its t = 0
sample (e1(0) = 0, u(0) = 0). It must not give ``max_abs_e1 = 0``, a Lyapunov "ok", or a
"holds" of a claim that asks for good behaviour; each check kind decides it by its stated
rule for unfinished runs (``unfinished``, default "failed").
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from adaptrack.analysis import extra_metrics, lyapunov_check, metrics
from adaptrack.scenarios import ScenarioError, Unfinished, Verdict, parse_scenario
from adaptrack.scenarios._checks import evaluate_claim
from adaptrack.sim._trajectory import Status
from scenarios.fakes import SCENARIO, run_result, trajectory

T_STOP = 0.0044
STOPPED = "ad phat0=5"


def _first_samples(traj, k: int, t_stop: float = T_STOP):
    """The run cut after its first k output samples, stopped SINGULAR at t_stop."""
    arrays = {
        f.name: getattr(traj, f.name)[:k]
        for f in dataclasses.fields(traj)
        if isinstance(getattr(traj, f.name), np.ndarray)
    }
    return dataclasses.replace(
        traj, **arrays, status=Status.SINGULAR, reason="beta_hat -> 0", t_stop=t_stop
    )


def _runs(s, k: int | None = 1, t_stop: float = T_STOP):
    """The fake runs; ``STOPPED`` cut after k samples (k None: every run finishes)."""
    out = {}
    for spec in s.designs:
        traj = trajectory(spec.label, decay=2.0 if spec.adaptive else 0.0, adaptive=spec.adaptive)
        if spec.label == STOPPED and k is not None:
            traj = _first_samples(traj, k, t_stop)
        out[spec.label] = run_result(spec, traj)
    return out


def _decide(check: str, k: int | None = 1, t_stop: float = T_STOP):
    text = SCENARIO.replace('{ kind = "lyapunov_ok", runs = "all-adaptive" }', check)
    s = parse_scenario(text)
    claim = next(c for c in s.claims if c.id == "lyap")
    return evaluate_claim(claim, _runs(s, k, t_stop))


def test_the_stopped_run_has_no_perfect_numbers():
    s = parse_scenario(SCENARIO)
    run = _runs(s)[STOPPED]
    m = run.metrics
    assert (m.complete, m.t_stop, m.samples) == (False, T_STOP, 1)
    for key in ("max_abs_e1", "max_abs_e1_tail", "rms_e1", "iae", "control_effort"):
        assert getattr(m, key) is None, key
    assert run.extra["max_abs_x"] is None and run.extra["e1_tail_sign_changes"] is None
    assert run.lyapunov.checked is False and run.lyapunov.ok is None
    assert run.value("t_stop") == T_STOP and run.value("complete") is False


GOOD_SIDE = [
    '{ kind = "metric_below", runs = "ad", metric = "max_abs_e1", below = 1.0 }',
    '{ kind = "tail_rms_below", runs = "ad", value = 1.0 }',
    '{ kind = "converges", runs = "ad", below = 1.0 }',
    '{ kind = "bounded", runs = "ad", signal = "x", below = 10.0 }',
    '{ kind = "parameters_converge", runs = "ad", rtol = 10.0 }',
    '{ kind = "signal_vanishes", runs = "ad", signal = "e", below = 1.0 }',
    '{ kind = "better_than", a = "ad", b = "fixed", metric = "max_abs_e1" }',
]


@pytest.mark.parametrize("check", GOOD_SIDE)
def test_good_behaviour_never_holds_from_a_stopped_run(check):
    # the same check holds when every run finishes: the stop alone decides
    assert _decide(check, k=None).verdict == Verdict.HOLDS
    v = _decide(check)
    assert v.verdict == Verdict.DOES_NOT_HOLD, v.summary
    assert "counts as failed" in v.summary
    assert f"at t = {T_STOP:.4g}" in v.summary


@pytest.mark.parametrize("check", GOOD_SIDE)
def test_rule_measured_gives_not_checked_from_one_sample(check):
    v = _decide(check.replace(" }", ', unfinished = "measured" }'))
    if "parameters_converge" in check:
        # phat at the stop is a state, measured even from one sample: phat(0) = 2, p = 1
        assert v.values["max_rel_parameter_error"][STOPPED] == pytest.approx(1.0, rel=1e-12)
        assert v.verdict == Verdict.HOLDS  # 1 <= rtol = 10, on the part that exists
    else:
        assert v.verdict == Verdict.NOT_CHECKED, v.summary
    assert "judged on the part that exists" in v.summary


@pytest.mark.parametrize("check", [*GOOD_SIDE, '{ kind = "lyapunov_ok", runs = "ad" }'])
def test_rule_not_checked(check):
    v = _decide(check.replace(" }", ', unfinished = "not_checked" }'))
    assert v.verdict == Verdict.NOT_CHECKED, v.summary


def test_lyapunov_of_a_stopped_run():
    # default rule: a stopped run leaves the Lyapunov claim not checked, never "holds"
    v = _decide('{ kind = "lyapunov_ok", runs = "ad" }')
    assert v.verdict == Verdict.NOT_CHECKED
    # measured: one sample is too few to check; 20 samples (V = 10 exp(-t)) are checked
    v = _decide('{ kind = "lyapunov_ok", runs = "ad", unfinished = "measured" }')
    assert v.verdict == Verdict.NOT_CHECKED and "only 1 samples of V" in v.summary
    v = _decide('{ kind = "lyapunov_ok", runs = "ad", unfinished = "measured" }', k=20, t_stop=0.4)
    assert v.verdict == Verdict.HOLDS and v.values["lyapunov_samples"][STOPPED] == 20
    # failed: the stop itself makes it not hold
    v = _decide('{ kind = "lyapunov_ok", runs = "ad", unfinished = "failed" }', k=20, t_stop=0.4)
    assert v.verdict == Verdict.DOES_NOT_HOLD


def test_bad_behaviour_counts_the_stop_as_bad_by_default():
    # metric_above (the claim is that something is large) and side b of better_than
    above = '{ kind = "metric_above", runs = "ad", metric = "max_abs_e1", above = 1e-9 }'
    v = _decide(above)
    assert v.verdict == Verdict.HOLDS and "counts as failed" in v.summary
    assert _decide(above.replace(" }", ', unfinished = "measured" }')).verdict == (
        Verdict.NOT_CHECKED
    )
    worse = '{ kind = "better_than", a = "fixed", b = "ad phat0=5", metric = "rms_e1" }'
    assert _decide(worse).verdict == Verdict.HOLDS  # the stopped b counts as worse


def test_stops_checks_the_status():
    v = _decide('{ kind = "stops", runs = "ad phat0=5", status = "SINGULAR" }')
    assert v.verdict == Verdict.HOLDS and v.values["t_stop"][STOPPED] == T_STOP
    assert _decide('{ kind = "stops", runs = "ad phat0=5", status = "STATE_BOUND" }').verdict == (
        Verdict.DOES_NOT_HOLD
    )
    assert _decide('{ kind = "stops", runs = "ad" }').verdict == Verdict.DOES_NOT_HOLD


def test_rule_names_are_checked():
    bad = '{ kind = "converges", runs = "ad", below = 1.0, unfinished = "ignore" }'
    with pytest.raises(ScenarioError, match=r"unfinished: must be one of failed, measured"):
        parse_scenario(SCENARIO.replace('{ kind = "lyapunov_ok", runs = "all-adaptive" }', bad))
    assert [u.value for u in Unfinished] == ["failed", "measured", "not_checked"]


def test_extra_metrics_of_a_partial_run_cover_its_part():
    traj = trajectory("x", decay=2.0, adaptive=True)
    part = dataclasses.replace(_first_samples(traj, 101, 2.0))
    m = metrics(part)
    x = extra_metrics(part, m)
    assert x["max_abs_x"] == pytest.approx(float(np.max(np.abs(traj.x[:101]))), rel=0, abs=0)
    assert lyapunov_check(part).checked and lyapunov_check(part).samples == 101


@pytest.mark.parametrize("depth", [9, 200])
def test_deep_all_of_is_refused_in_one_line(depth):
    # table headers, [[claim.check.checks.checks...]], nest without nesting the TOML
    # reader's recursion: the claim parser's own limit must refuse them
    lines = ["[[claim]]", 'id = "deep"', 'text = "deep"', "[claim.check]", 'kind = "all_of"']
    path = "claim.check"
    for _ in range(depth - 1):
        path += ".checks"
        lines += [f"[[{path}]]", 'kind = "all_of"']
    lines += [f"[[{path}.checks]]", 'kind = "lyapunov_ok"', 'runs = "ad"']
    text = SCENARIO + "\n".join(lines) + "\n"
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, filename="deep.toml")
    message = str(info.value)
    assert "nest deeper than 8 levels" in message and "\n" not in message
    assert message.count("nest deeper") == 1 and "deep.toml" in message


def test_eight_levels_are_accepted():
    check = '{ kind = "lyapunov_ok", runs = "ad" }'
    for _ in range(7):
        check = f'{{ kind = "all_of", checks = [{check}] }}'
    text = SCENARIO.replace('{ kind = "lyapunov_ok", runs = "all-adaptive" }', check)
    claim = next(c for c in parse_scenario(text).claims if c.id == "lyap")
    assert evaluate_claim(claim, _runs(parse_scenario(text), k=None)).verdict == (Verdict.HOLDS)
