"""``adaptrack run`` and ``adaptrack reproduce``, in-process, end to end (with --quick)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from _contracts import METRIC_KEYS
from adaptrack.cli import main

try:  # the simulator is built in parallel; say so instead of failing to import
    from adaptrack.sim import simulate  # noqa: F401
except ImportError:  # pragma: no cover
    pytest.skip("adaptrack.sim.simulate is not available yet", allow_module_level=True)

FIRST_ORDER = """
name = "first_order"
title = "x' = a x + u"
states = ["x1"]
inputs = ["u"]
[parameters]
a = { value = 1.0 }
[dynamics]
x1 = "a*x1 + u"
[outputs]
y = "x1"
"""
CUSTOM = """
name = "custom"
title = "A user's own plant"
plant = "plants/first.toml"
[reference]
kind = "expression"
expression = "sin(t)"
[simulation]
t_final = 3.0
n_points = 301
backend = "numpy"  # no compile: keeps the test fast
x0 = [0.5]
[[design]]
label = "adaptive"
method = "mrac"
gains = [-2.0]
Gamma = 1.0
P0 = 1.0
phat0 = 0.0
[[design]]
label = "wrong"
method = "nonadaptive"
gains = [-1.0]
phat = -10.0
[[claim]]
id = "adaptive-tracks"
text = "the adaptive loop tracks"
check = { kind = "converges", runs = "adaptive", below = 0.5 }
[[claim]]
id = "wrong-diverges"
text = "the badly tuned loop is worse"
check = { kind = "better_than", a = "adaptive", b = "wrong", metric = "rms_e1" }
"""


def test_run_bundled_quick(tmp_path: Path, capsys):
    assert main(["run", "ex3_8_1", "--out", str(tmp_path), "--quick"]) == 0
    out, err = capsys.readouterr()
    folder = tmp_path / "ex3_8_1"
    assert f"wrote {folder}" in out and "error-converges: " in out
    assert err.count("[ex3_8_1 ") == 4  # one progress line per run
    metrics = json.loads((folder / "metrics.json").read_text())
    assert set(metrics) == {"scenario", "tail_fraction", "tail_definition", "runs"}
    assert [set(r) for r in metrics["runs"]] == [METRIC_KEYS] * 4
    assert [r["label"] for r in metrics["runs"]] == [
        "mrac phat0=2",
        "mrac phat0=5",
        "mrac phat0=10",
        "exact",
    ]
    exact = metrics["runs"][-1]
    assert exact["lyapunov_checked"] is None and exact["lyapunov_ok"] is None
    assert all(r["lyapunov_checked"] is True for r in metrics["runs"][:3])
    for name in ("config.json", "manifest.json", "claims.json", "report.html"):
        assert (folder / name).is_file()
    assert len(list((folder / "data").glob("*.nc"))) == 4
    for fig in ("e1", "u", "phat", "V"):
        assert (folder / "figures" / f"{fig}.png").is_file()
        assert (folder / "figures" / f"{fig}.svg").is_file()
    page = (folder / "report.html").read_text()
    assert 'src="http' not in page and "Quick mode" in page
    manifest = json.loads((folder / "manifest.json").read_text())
    assert set(manifest["kernel_cache_keys"]) == {r["label"] for r in metrics["runs"]}


def test_bad_scenario_exit_2_one_line(tmp_path: Path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "b"\nplant = "ex3_8_1"\n[reference]\nkind = "constant"\nvalue = 1\n'
        "[simulation]\nt_final = 1.0\nrtoll = 1e-6\n"
        '[[design]]\nlabel = "e"\nmethod = "exact"\ngains = [-1.0, -2.0]\n'
    )
    assert main(["run", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "bad.toml: simulation.rtoll: unknown key (did you mean 'rtol'?" in err
    assert main(["run", "no_such_scenario"]) == 2
    assert (
        "no scenario file or bundled scenario named 'no_such_scenario'" in capsys.readouterr().err
    )


def test_synthesis_refusal_is_exit_2(tmp_path: Path, capsys):
    bad = tmp_path / "refused.toml"
    bad.write_text(
        'name = "r"\nplant = "ex3_8_1"\n[reference]\nkind = "constant"\nvalue = 1\n'
        "[simulation]\nt_final = 1.0\n"
        '[[design]]\nlabel = "m"\nmethod = "mrac"\ngains = [-1.0, -2.0]\n'
        "Gamma = [[1.0, 0.0], [0.0, 1.0]]\nP0 = 1.0\n"
    )
    assert main(["run", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "refused.toml: design 'm': mrac: Gamma must be 1 x 1" in err


def test_unbundled_plant_end_to_end(tmp_path: Path, capsys):
    (tmp_path / "plants").mkdir()
    (tmp_path / "plants" / "first.toml").write_text(FIRST_ORDER)
    (tmp_path / "custom.toml").write_text(CUSTOM)
    # a run that diverges is a result, not an error: exit 0
    assert main(["run", str(tmp_path / "custom.toml"), "--out", str(tmp_path / "o")]) == 0
    folder = tmp_path / "o" / "custom"
    runs = {r["label"]: r for r in json.loads((folder / "metrics.json").read_text())["runs"]}
    assert runs["adaptive"]["status"] == "OK" and runs["adaptive"]["lyapunov_ok"] is True
    assert runs["wrong"]["status"] == "STATE_BOUND" and runs["wrong"]["status_reason"]
    claims = {c["claim"]: c["verdict"] for c in json.loads((folder / "claims.json").read_text())}
    assert claims == {"adaptive-tracks": "holds", "wrong-diverges": "holds"}
    config = json.loads((folder / "config.json").read_text())
    assert config["plant"]["file"] == str(tmp_path / "plants" / "first.toml")


def test_simulation_refusal_is_exit_2(tmp_path: Path, capsys):
    bad = tmp_path / "sat.toml"
    bad.write_text(
        'name = "s"\nplant = "ex3_8_1"\n[reference]\nkind = "constant"\nvalue = 1\n'
        "[simulation]\nt_final = 1.0\nu_min = 5.0\nu_max = -5.0\n"
        '[[design]]\nlabel = "e"\nmethod = "exact"\ngains = [-1.0, -2.0]\n'
    )
    assert main(["run", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "sat.toml: simulation ('e'): " in err and "u_min" in err
