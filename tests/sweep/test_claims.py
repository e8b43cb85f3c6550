"""Sweep claims decided from hand-made summaries, whose verdicts are known in advance."""

from __future__ import annotations

import tomllib

import pytest

from adaptrack.scenarios import ScenarioError, Verdict, parse_scenario
from adaptrack.scenarios._schema import Fields
from adaptrack.sweep import parse_sweep
from adaptrack.sweep._claims import evaluate_sweep_claim, parse_sweep_claims
from sweep._scenarios import BISECTION, HEAD


def _claim(check: str, designs=("nonadaptive",)):
    """The claim of one ``[[sweep.claim]]`` table (parsed as the sweep parser does)."""
    data = tomllib.loads(f"id = 'c'\ntext = 't'\ncheck = {check}\n")
    problems: list[str] = []
    claims = parse_sweep_claims(
        [Fields(data, "sweep.claim[0]", problems)], tuple(designs), ("not_regulated",)
    )
    if problems:
        raise ScenarioError(problems)
    (claim,) = claims
    return claim


def _summary(series: dict[str, list[tuple[float, str, float | None]]]) -> dict:
    """A bisection summary: per design, (phat0, state, critical) at each point."""
    critical = []
    for design, points in series.items():
        for i, (y, state, value) in enumerate(points):
            critical.append(
                {
                    "design": design,
                    "criterion": "not_regulated",
                    "point": i,
                    "phat0.p": y,
                    "state": state,
                    "critical": value,
                }
            )
    return {"axes": ["phat0.p"], "rel_tol": 0.01, "critical": critical}


DECREASES = "{ kind = 'critical_decreases', design = 'nonadaptive', criterion = 'not_regulated' }"


@pytest.mark.parametrize(
    ("points", "verdict"),
    [
        ([(1, "converged", 0.3), (2, "converged", 0.2), (3, "fails_at_lower", None)], "holds"),
        # a rise of 1 % is within the resolution (2 rel_tol); the ends still fall
        ([(1, "converged", 0.3), (2, "converged", 0.303), (3, "converged", 0.1)], "holds"),
        ([(1, "converged", 0.3), (2, "converged", 0.35), (3, "converged", 0.1)], "does not hold"),
        ([(1, "converged", 0.3), (2, "converged", 0.3), (3, "converged", 0.3)], "does not hold"),
        ([(1, "passes_at_upper", None), (2, "converged", 0.2)], "holds"),
        ([(1, "converged", 0.2), (2, "passes_at_upper", None)], "does not hold"),
    ],
)
def test_critical_decreases(points, verdict):
    got = evaluate_sweep_claim(_claim(DECREASES), _summary({"nonadaptive": points}))
    assert got.verdict == Verdict(verdict)


def test_critical_ratio_over_a_range():
    claim = _claim(
        "{ kind = 'critical_ratio', a = 'adaptive', b = 'nonadaptive', "
        "criterion = 'not_regulated', factor = 2.0, over = [2.0, 3.0] }",
        designs=("adaptive", "nonadaptive"),
    )
    summary = _summary(
        {
            "adaptive": [(1, "converged", 0.1), (2, "converged", 0.4), (3, "converged", 0.2)],
            "nonadaptive": [
                (1, "converged", 0.3),
                (2, "converged", 0.2),
                (3, "fails_at_lower", None),
            ],
        }
    )
    assert evaluate_sweep_claim(claim, summary).verdict == Verdict.HOLDS  # 0.4 >= 2 x 0.2; 0.2 > 0
    summary["critical"][1]["critical"] = 0.39
    assert evaluate_sweep_claim(claim, summary).verdict == Verdict.DOES_NOT_HOLD


@pytest.mark.parametrize(
    ("states", "verdict"),
    [
        (["converged", "converged", "fails_at_lower", "fails_at_lower"], "holds"),  # limit 3
        (["converged", "fails_at_lower", "fails_at_lower", "fails_at_lower"], "does not hold"),
        (["converged", "converged", "converged", "fails_at_lower"], "holds"),  # limit 4
        (["fails_at_lower", "converged", "converged", "converged"], "does not hold"),
    ],
)
def test_critical_limit(states, verdict):
    claim = _claim(
        "{ kind = 'critical_limit', design = 'nonadaptive', criterion = 'not_regulated', "
        "value = 3.5, tolerance = 0.5 }"
    )
    points = [
        (y, s, 0.1 if s == "converged" else None) for y, s in zip([1, 2, 3, 4], states, strict=True)
    ]
    assert evaluate_sweep_claim(claim, _summary({"nonadaptive": points})).verdict == Verdict(
        verdict
    )


def test_a_bad_claim_fails_the_sweep_before_any_run():
    sweep = BISECTION.format() + (
        "\n[[sweep.claim]]\nid = 'c'\ntext = 't'\ncheck = { kind = 'critical_limit', "
        "design = 'nonadaptive', criterion = 'not_regulated', value = 3.5 }\n"
    )
    with pytest.raises(ScenarioError, match=r"sweep\.claim\[0\]\.check\.tolerance: required"):
        parse_sweep(parse_scenario(HEAD.format(name="s", t_final=5.0) + sweep))


def test_claims_name_swept_designs_and_criteria():
    with pytest.raises(ScenarioError, match="not a swept design"):
        _claim("{ kind = 'critical_decreases', design = 'mrac', criterion = 'not_regulated' }")
    with pytest.raises(ScenarioError, match="not a criterion of the sweep"):
        _claim("{ kind = 'critical_decreases', design = 'nonadaptive', criterion = 'unbounded' }")
    with pytest.raises(ScenarioError, match="unknown kind 'critical'"):
        _claim("{ kind = 'critical', design = 'nonadaptive', criterion = 'not_regulated' }")


def test_critical_ratio_beyond_the_bracket_is_undecided():
    claim = _claim(
        "{ kind = 'critical_ratio', a = 'adaptive', b = 'nonadaptive', "
        "criterion = 'not_regulated', factor = 1.02 }",
        designs=("adaptive", "nonadaptive"),
    )
    both_pass = {
        "adaptive": [(1, "passes_at_upper", None), (2, "passes_at_upper", None)],
        "nonadaptive": [(1, "passes_at_upper", None), (2, "converged", 0.2)],
    }
    assert evaluate_sweep_claim(claim, _summary(both_pass)).verdict == Verdict.NOT_CHECKED
    both_pass["adaptive"][1] = (2, "converged", 0.1)  # 0.1 < 1.02 x 0.2 decides it
    assert evaluate_sweep_claim(claim, _summary(both_pass)).verdict == Verdict.DOES_NOT_HOLD
