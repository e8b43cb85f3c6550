"""The command line, in-process (exit codes, formats, the JSON contract)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from adaptrack.cli import main

JSON_KEYS = {
    "name",
    "states",
    "inputs",
    "outputs",
    "parameters",
    "affine_in_input",
    "linear_in_parameters",
    "feedback_linearizable",
    "linearizability_singular_set",
    "relative_degree",
    "decoupling_singular_set",
    "pure_feedback",
    "extended_matching",
    "zero_dynamics",
    "zero_dynamics_eigenvalues",
    "minimum_phase",
}


def test_analyze_json_contract(capsys):
    assert main(["analyze", "ex5_6_1", "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert JSON_KEYS <= set(d)
    assert d["relative_degree"] == 2
    assert d["zero_dynamics"] == ["x3' = -4*x3"]
    assert d["zero_dynamics_eigenvalues"] == [[-4.0, 0.0]]
    assert d["minimum_phase"] is True and d["feedback_linearizable"] is True
    assert d["parameters"] == {"p": 1.0}


def test_analyze_mimo_json(capsys):
    assert main(["analyze", "flexible_arm_2link", "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["relative_degree"] == [4, 4]
    assert d["zero_dynamics"] == [] and d["minimum_phase"] is True


@pytest.mark.parametrize(
    "fmt,needle",
    [
        ("text", "relative degree"),
        ("markdown", "| property | result |"),
        ("latex", r"\begin{align*}"),
    ],
)
def test_analyze_formats(capsys, fmt, needle):
    assert main(["analyze", "ex3_8_1", "--format", fmt]) == 0
    assert needle in capsys.readouterr().out


def test_bad_model_exit_2_one_line(tmp_path: Path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "b"\nstates = ["x1"]\ninputs = ["u"]\n[dynamics]\nx1 = "q3 + u"\n'
        '[outputs]\ny = "x1"\n'
    )
    assert main(["analyze", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "bad.toml: dynamics.x1: unknown name 'q3' (declared: x1, u)" in err


def test_debug_shows_traceback(tmp_path: Path, capsys):
    assert main(["--debug", "analyze", str(tmp_path / "none.toml")]) == 2
    assert "Traceback" in capsys.readouterr().err


def test_usage_error_exit_2(capsys):
    assert main(["analyze", "ex3_8_1", "--format", "pdf"]) == 2
    assert main([]) == 2


def _redecide(check: dict, values: dict, runs: dict) -> str | None:
    """The verdict of a threshold check recomputed from its evidence (None: not such a
    check). Only runs that finished, so the rule for unfinished runs does not enter."""
    kind = check["kind"]
    if kind not in ("metric_below", "metric_above", "tail_rms_below") or not all(
        runs[lab]["complete"] for lab in next(iter(values.values()))
    ):
        return None
    (vals,) = [v for k, v in values.items() if k not in ("unfinished", "unfinished_rule")]
    if any(v is None for v in vals.values()):
        return "not checked"
    if kind == "metric_above":
        return "holds" if all(v > check["above"] for v in vals.values()) else "does not hold"
    limit = check["value"] if kind == "tail_rms_below" else check["below"]
    return "holds" if all(v < limit for v in vals.values()) else "does not hold"


def test_list_and_reproduce(tmp_path: Path, capsys):
    from scenarios.pin_verdicts import PINNED

    assert main(["list"]) == 0
    assert "ex6_3_1" in capsys.readouterr().out
    assert main(["reproduce", "--quick", "--out", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    report = (tmp_path / "r" / "plants.md").read_text()
    assert "| `flexible_arm_2link` |" in report
    records = json.loads((tmp_path / "r" / "plants.json").read_text())
    assert {r["name"] for r in records} >= {"ex3_8_1", "ex6_3_1"}

    # claims.json: one record per claim of every bundled scenario, the pinned claims
    # with their roles (quick runs are shortened, so the verdicts are not the pinned ones)
    claims = json.loads((tmp_path / "r" / "claims.json").read_text())
    pinned = json.loads(PINNED.read_text())["scenarios"]
    assert [(c["scenario"], c["claim"], c["role"]) for c in claims] == [
        (name, cid, rec["role"]) for name, sc in pinned.items() for cid, rec in sc["claims"].items()
    ]
    assert {c["verdict"] for c in claims} <= {"holds", "does not hold", "ambiguous", "not checked"}
    # the command prints exactly those verdicts, and each run folder holds its own records
    lines = [ln for ln in out.splitlines() if not ln.startswith("wrote ")]
    assert lines == [f"{c['scenario']}/{c['claim']}: {c['verdict']}" for c in claims]
    page = (tmp_path / "r" / "report.html").read_text()
    for name in pinned:
        own = json.loads((tmp_path / "r" / name / "claims.json").read_text())
        assert own == [c for c in claims if c["scenario"] == name]
        runs = {
            r["label"]: r
            for r in json.loads((tmp_path / "r" / name / "metrics.json").read_text())["runs"]
        }
        for c in own:
            assert f"<code>{c['claim']}</code>" in page
            ev = c["evidence"]
            again = _redecide(ev["check"], ev["values"], runs)
            assert again in (None, c["verdict"]), (name, c["claim"], again, c["verdict"])
    # the summary states the three tallies of claims.json
    for role in ("thesis", "adaptrack", "variant"):
        n = sum(c["role"] == role for c in claims)
        assert re.search(rf'<h3 id="summary-{role}">[^<]*: {n} \(', page), role
    # one self-contained page: nothing fetched, inline script only, a section per scenario
    assert 'src="http' not in page and "<script src" not in page
    for name in pinned:
        assert f'id="{name}"' in page
    assert "Analysis of the bundled plants" in page and "Sensitivity to the settings" in page


def test_console_script_module_entry():
    out = subprocess.run(
        [sys.executable, "-m", "adaptrack", "analyze", "nope"], capture_output=True, text=True
    )
    assert out.returncode == 2 and "no model file or bundled plant named 'nope'" in out.stderr
