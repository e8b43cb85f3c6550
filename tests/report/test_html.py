"""Run folders, figures and the self-contained HTML, from synthetic results (no simulation)."""

from __future__ import annotations

import dataclasses
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import adaptrack
from _contracts import METRIC_KEYS
from adaptrack.report import write_run_report
from adaptrack.report._figures import scenario_figures
from adaptrack.report._html import html_document, scenario_section
from adaptrack.scenarios import SensitivityPoint, write_results
from adaptrack.scenarios._specs import SensitivitySpec
from scenarios.fakes import fake_result


def test_run_folder_contract(tmp_path: Path):
    result = fake_result()
    folder = write_results(result, tmp_path)
    assert folder == tmp_path / "fake"
    m = json.loads((folder / "metrics.json").read_text())
    assert set(m) == {"scenario", "tail_fraction", "tail_definition", "runs"}
    assert m["tail_fraction"] == 0.2 and m["tail_definition"] == "last 20 % of the run"
    assert all(set(r) == METRIC_KEYS for r in m["runs"])
    fixed = next(r for r in m["runs"] if r["label"] == "fixed")
    assert fixed["lyapunov_checked"] is None and fixed["lyapunov_ok"] is None
    ad = next(r for r in m["runs"] if r["label"] == "ad phat0=2")
    assert ad["lyapunov_checked"] is True and ad["lyapunov_ok"] is True
    manifest = json.loads((folder / "manifest.json").read_text())
    assert {"versions", "python", "platform", "git_revision", "kernel_cache_keys", "seeds"} <= set(
        manifest
    )
    assert set(manifest["versions"]) >= {"adaptrack", "numpy", "sympy", "numba"}
    assert (folder / "data" / "ad_phat0_2.nc").is_file()
    config = json.loads((folder / "config.json").read_text())
    assert config["designs"][0]["options"]["phat0"] == [2.0]
    claims = json.loads((folder / "claims.json").read_text())
    assert [c["verdict"] for c in claims] == ["holds", "holds", "holds", "ambiguous"]


def test_matplotlib_is_loaded_only_to_draw():
    code = (
        "import sys\n"
        "import adaptrack.cli, adaptrack.report, adaptrack.scenarios\n"
        "adaptrack.scenarios.load_scenario('ex6_3_1')\n"
        "assert 'matplotlib' not in sys.modules, 'matplotlib imported eagerly'\n"
    )
    src = str(Path(adaptrack.__file__).parents[1])
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": src},
    )
    assert out.returncode == 0, out.stderr


def test_figures_and_report(tmp_path: Path):
    result = dataclasses.replace(fake_result(), out_dir=tmp_path / "fake")
    figs = scenario_figures(result)
    assert {"tracking", "e1", "e2", "u", "phat", "V"} <= set(figs)
    path = write_run_report(result)
    for name in figs:
        assert (tmp_path / "fake" / "figures" / f"{name}.png").stat().st_size > 1000
        assert (tmp_path / "fake" / "figures" / f"{name}.svg").read_text().startswith("<?xml")
    page = path.read_text()
    assert 'src="http' not in page and "<script src" not in page  # inline script only
    assert page.count('src="data:image/png;base64,') == len(figs)
    assert "thesis silent" in page and "the error converges" in page
    assert 'class="verdict holds"' in page and 'class="verdict ambiguous"' in page


def test_sensitivity_table_and_escaping():
    base = fake_result()
    run = base.runs[0]
    points = tuple(
        SensitivityPoint(Gamma=g, P0_scale=1.0, run=run, verdicts={"conv": "holds"})
        for g in (0.1, 1.0)
    )
    spec = SensitivitySpec(design="ad", Gamma=(0.1, 1.0), P0_scale=(1.0,), claims=("conv",))
    sens = dataclasses.replace(base.scenario, sensitivity=spec)
    result = dataclasses.replace(base, sensitivity=points, scenario=sens)
    figs = scenario_figures(result)
    assert "sensitivity" in figs
    evil = dataclasses.replace(result.scenario, title="<script>alert(1)</script>")
    html = scenario_section(dataclasses.replace(result, scenario=evil), {})
    assert "<script>" not in html and "&lt;script&gt;" in html
    assert "Sensitivity to Gamma and P1(0)" in html and "P1(0) scale" in html
    # a user's own scenario (no source) is not spoken of as the thesis's
    assert "the thesis" not in html.lower()  # ("thesis silent" is the file's own text)
    cited = dataclasses.replace(evil, source="thesis section 3.8")
    html = scenario_section(dataclasses.replace(result, scenario=cited), {})
    assert "Sensitivity to the settings the thesis does not give" in html
    assert "Settings the source does not give" in html and "the thesis&#x27;s claim" in html
    doc = html_document("t", [html])
    assert doc.startswith("<!DOCTYPE html>") and re.search(r"<style>.*</style>", doc, re.S)
