"""Every bundled scenario's verdicts and the numbers they rest on, against the pinned file.

A change that flips a claim or moves a number the report prints fails here; so does a
claim added or removed. The expected values are ``pinned_verdicts.json`` (regenerate
deliberately with ``tests/scenarios/pin_verdicts.py``, then review the diff and update
``docs/reproduction.md``); this test never writes it. It runs the whole reproduction
(~1 min with a warm kernel cache): marked ``slow``, and run by the default ``pytest -q``.
"""

from __future__ import annotations

import json
import re
from collections import Counter
from pathlib import Path

import pytest

from _tolerances import PINNED_ABS, PINNED_REL, PINNED_UNFINISHED_REL
from adaptrack.scenarios import Role, Verdict, bundled_scenarios
from scenarios.pin_verdicts import PINNED, close, collect

DOCS = Path(__file__).resolve().parents[2] / "docs" / "reproduction.md"


@pytest.fixture(scope="module")
def pinned() -> dict:
    return json.loads(PINNED.read_text(encoding="utf-8"))


def test_the_file_states_the_tolerance_the_test_uses(pinned):
    assert pinned["tolerance"] == {
        "rel": PINNED_REL,
        "abs": PINNED_ABS,
        "rel_unfinished_runs": PINNED_UNFINISHED_REL,
    }
    assert sorted(pinned["scenarios"]) == sorted(bundled_scenarios())


def _unfinished_labels(numbers: dict) -> set[str]:
    """Labels of the runs that did not finish (``.../unfinished/<label>`` leaves)."""
    parts = [k.split("/") for k in numbers]
    return {p[i + 1] for p in parts for i in range(len(p) - 1) if p[i] == "unfinished"}


def _diff(expected: dict, got: dict, where: str, *, loose: bool = False) -> list[str]:
    """Differences beyond the tolerance; a leaf of a run that did not finish (its label
    in the path, or ``loose``) is compared to ``PINNED_UNFINISHED_REL``."""
    problems = []
    stopped = _unfinished_labels(expected)
    for key in sorted(set(expected) | set(got)):
        rel = PINNED_UNFINISHED_REL if loose or set(key.split("/")) & stopped else PINNED_REL
        if key not in got or key not in expected:
            problems.append(f"{where}/{key}: pinned {expected.get(key)!r}, got {got.get(key)!r}")
        elif not close(got[key], expected[key], rel=rel, abs_=PINNED_ABS):
            problems.append(f"{where}/{key}: pinned {expected[key]!r}, got {got[key]!r}")
    return problems


@pytest.mark.slow
@pytest.mark.parametrize("name", bundled_scenarios())
def test_verdicts_and_numbers_are_the_pinned_ones(pinned, name):
    want = pinned["scenarios"][name]
    got = collect([name])[name]
    problems = []
    assert list(got["claims"]) == list(want["claims"]), "claims added, removed or reordered"
    for cid, exp in want["claims"].items():
        g = got["claims"][cid]
        if (g["role"], g["verdict"]) != (exp["role"], exp["verdict"]):
            problems.append(f"{cid}: pinned {exp['role']} {exp['verdict']!r}, got {g}")
        problems += _diff(exp["numbers"], g["numbers"], cid)
    assert len(got["sensitivity"]) == len(want["sensitivity"])
    for i, (g, exp) in enumerate(zip(got["sensitivity"], want["sensitivity"], strict=True)):
        flat = {k: v for k, v in exp.items() if k != "verdicts"}
        rest = {k: v for k, v in g.items() if k != "verdicts"}
        problems += _diff(flat, rest, f"sweep[{i}]", loose=not exp["complete"])
        if g["verdicts"] != exp["verdicts"]:
            problems.append(f"sweep[{i}] verdicts: pinned {exp['verdicts']}, got {g['verdicts']}")
    assert not problems, "\n".join(problems)


def _tallies(pinned: dict) -> dict[str, Counter]:
    out: dict[str, Counter] = {r.value: Counter() for r in Role}
    for scenario in pinned["scenarios"].values():
        for claim in scenario["claims"].values():
            out[claim["role"]][claim["verdict"]] += 1
    return out


def test_pinned_roles_and_verdicts_are_known_values(pinned):
    for scenario in pinned["scenarios"].values():
        for claim in scenario["claims"].values():
            assert claim["role"] in {r.value for r in Role}
            assert claim["verdict"] in {v.value for v in Verdict}


def test_reproduction_doc_states_the_pinned_tallies(pinned):
    # docs/reproduction.md gives one tally line per role; it must be the pinned one
    text = DOCS.read_text(encoding="utf-8")
    for role, counts in _tallies(pinned).items():
        line = re.search(rf"^- \*\*{role}\*\*: (.*)$", text, flags=re.M)
        assert line, f"docs/reproduction.md has no tally line for {role}"
        stated = {
            v: int(n)
            for n, v in re.findall(
                r"(\d+) (holds?|do(?:es)? not hold|ambiguous|not checked)", line.group(1)
            )
        }
        stated = {_verdict(k): n for k, n in stated.items()}
        assert stated == {k: n for k, n in counts.items() if n}, (role, line.group(1))


def _verdict(words: str) -> str:
    return {"hold": "holds", "holds": "holds", "do not hold": "does not hold"}.get(words, words)


def test_the_comparison_catches_a_moved_number_and_a_missing_one():
    want = {"a": 1.0, "b": "OK", "c": None}
    assert _diff(want, {"a": 1.0 + 5e-7, "b": "OK", "c": None}, "x") == []
    assert _diff(want, {"a": 1.0 + 2e-6, "b": "OK", "c": None}, "x") == [
        "x/a: pinned 1.0, got 1.000002"
    ]
    assert len(_diff(want, {"a": 1.0, "b": "SINGULAR"}, "x")) == 2
    # the numbers of a run that did not finish are compared to 1 %
    stopped = {"m/r": 100.0, "unfinished/r": 3.5, "m/s": 1.0}
    assert _diff(stopped, {"m/r": 100.5, "unfinished/r": 3.5, "m/s": 1.0}, "x") == []
    assert _diff(stopped, {"m/r": 102.0, "unfinished/r": 3.5, "m/s": 1.0}, "x") != []
    assert _diff(stopped, {"m/r": 100.0, "unfinished/r": 3.51, "m/s": 1.0}, "x") == []
    assert _diff(stopped, {"m/r": 100.0, "unfinished/r": 3.5, "m/s": 1.001}, "x") != []
