"""Claim checks decide from the numbers: holds, does not hold, ambiguous."""

from __future__ import annotations

import dataclasses
import json

import pytest

from adaptrack.scenarios import Verdict, parse_scenario
from adaptrack.scenarios._checks import evaluate_claim
from adaptrack.sim._trajectory import Status
from scenarios.fakes import SCENARIO, fake_result, run_result, trajectory


def _verdicts(result):
    return {c.claim.id: c.verdict for c in result.claims}


def test_good_runs_hold_and_manual_is_ambiguous():
    r = fake_result(good=True)
    assert _verdicts(r) == {
        "conv": Verdict.HOLDS,
        "better": Verdict.HOLDS,
        "lyap": Verdict.HOLDS,
        "look": Verdict.AMBIGUOUS,
    }
    look = next(c for c in r.claims if c.claim.id == "look")
    assert "a matter of taste" in look.summary
    assert look.values["ad phat0=2"]["final_phat"] == pytest.approx([1.0], abs=1e-3)


def test_bad_runs_do_not_hold_with_numbers():
    r = fake_result(good=False)
    v = _verdicts(r)
    assert v["conv"] == Verdict.DOES_NOT_HOLD and v["better"] == Verdict.DOES_NOT_HOLD
    conv = next(c for c in r.claims if c.claim.id == "conv")
    assert "ad phat0=2: max_abs_e1_tail = " in conv.summary and "required < 0.001" in conv.summary
    assert conv.values["max_abs_e1_tail"]["ad phat0=2"] > 1e-3


def test_records_have_the_contract_keys():
    rec = fake_result().claim_records()
    assert [set(x) for x in rec] == [{"scenario", "claim", "role", "verdict", "evidence"}] * 4
    assert rec[0]["scenario"] == "fake" and rec[0]["claim"] == "conv"
    # serialised as plain strings, the values of the enums
    assert [type(x["verdict"]) for x in rec] == [str] * 4 and rec[0]["role"] == "thesis"
    assert json.loads(json.dumps(rec))[0]["verdict"] == "holds"
    assert rec[0]["evidence"]["claim_text"] == "the error converges"


def _runs(s, **overrides):
    out = {}
    for spec in s.designs:
        kw = dict(decay=2.0 if spec.adaptive else 0.0, adaptive=spec.adaptive)
        kw.update(overrides.get(spec.label, {}))
        out[spec.label] = run_result(spec, trajectory(spec.label, **kw))
    return out


def test_a_stopped_run_does_not_converge():
    s = parse_scenario(SCENARIO)
    runs = _runs(s, **{"ad phat0=5": {"status": Status.STATE_BOUND}})
    conv = evaluate_claim(next(c for c in s.claims if c.id == "conv"), runs)
    assert (
        conv.verdict == Verdict.DOES_NOT_HOLD and "stopped: STATE_BOUND: diverged" in conv.summary
    )
    # b diverging makes a look better, not worse
    better = next(c for c in s.claims if c.id == "better")
    runs = _runs(s, fixed={"status": Status.STATE_BOUND})
    assert evaluate_claim(better, runs).verdict == Verdict.HOLDS


def test_lyapunov_rise_is_caught():
    s = parse_scenario(SCENARIO)
    runs = _runs(s)
    spec = s.designs[0]
    traj = runs[spec.label].trajectory
    V = traj.V.copy()
    V[300:] += 1.0
    runs[spec.label] = run_result(spec, dataclasses.replace(traj, V=V))
    lyap = evaluate_claim(next(c for c in s.claims if c.id == "lyap"), runs)
    assert lyap.verdict == Verdict.DOES_NOT_HOLD and "max rise" in lyap.summary


@pytest.mark.parametrize(
    "check,verdict",
    [
        ('{ kind = "tail_rms_below", run = "fixed", value = 1.0 }', Verdict.HOLDS),
        ('{ kind = "tail_rms_below", runs = "all", value = 1e-6 }', Verdict.DOES_NOT_HOLD),
        (
            '{ kind = "metric_above", runs = "fixed", metric = "rms_e1_tail", above = 0.01 }',
            Verdict.HOLDS,
        ),
        (
            '{ kind = "metric_below", runs = "all-nonadaptive", metric = "max_abs_e2_tail", '
            "below = 1e-6 }",
            Verdict.DOES_NOT_HOLD,
        ),
        ('{ kind = "bounded", runs = "all", signal = "x", below = 10.0 }', Verdict.HOLDS),
        ('{ kind = "parameters_converge", runs = "ad", rtol = 0.01 }', Verdict.HOLDS),
        ('{ kind = "parameters_converge", runs = "fixed", rtol = 0.01 }', Verdict.NOT_CHECKED),
        ('{ kind = "lyapunov_ok", runs = "fixed" }', Verdict.NOT_CHECKED),
        (
            '{ kind = "all_of", checks = [{ kind = "lyapunov_ok", runs = "ad" }, '
            '{ kind = "tail_rms_below", runs = "fixed", value = 1e-9 }] }',
            Verdict.DOES_NOT_HOLD,
        ),
    ],
)
def test_check_kinds(check, verdict):
    text = SCENARIO.replace('{ kind = "lyapunov_ok", runs = "all-adaptive" }', check)
    s = parse_scenario(text)
    claim = next(c for c in s.claims if c.id == "lyap")
    assert evaluate_claim(claim, _runs(s)).verdict == verdict


def test_tail_rms_below_needs_one_selector():
    text = SCENARIO.replace(
        '{ kind = "lyapunov_ok", runs = "all-adaptive" }',
        '{ kind = "tail_rms_below", value = 1.0 }',
    )
    with pytest.raises(ValueError, match=r"claim\[2\]\.check: give exactly one of run, runs"):
        parse_scenario(text, filename="x.toml")
