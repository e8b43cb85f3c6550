"""The report section of a sweep: the figure, the table and the claims it adds."""

from __future__ import annotations

import json
from pathlib import Path

from adaptrack.report._sweep_report import run_sweep_section, sweep_figure
from adaptrack.scenarios import Verdict, load_scenario, run_scenario
from sweep._scenarios import BISECTION, write

CLAIM = """
[[sweep.claim]]
id = "limit-rises"
text = "the critical mu is lower at phat(0) = 3 than at 1"
role = "adaptrack"
check = {{ kind = "critical_decreases", design = "nonadaptive", criterion = "not_regulated" }}
"""


def test_sweep_section_and_claims(tmp_path: Path):
    path = write(
        tmp_path, "bis", BISECTION.replace("rel_tol = 0.01", "rel_tol = 0.1") + CLAIM, t_final=20.0
    )
    scenario = load_scenario(path)
    result = run_scenario(scenario, out_dir=tmp_path / "out")
    result, html = run_sweep_section(str(path), result)
    summary = json.loads((result.out_dir / "sweep" / "bis" / "summary.json").read_text())
    # the sweep's claim joins the scenario's claims, decided from the summary's numbers
    (verdict,) = [c for c in result.claims if c.claim.id == "limit-rises"]
    crit = {r["phat0.p"]: r["critical"] for r in summary["critical"]}
    assert verdict.verdict == (Verdict.HOLDS if crit[3.0] < crit[1.0] else Verdict.DOES_NOT_HOLD)
    assert (result.out_dir / "figures" / "sweep.png").stat().st_size > 0
    for r in summary["critical"]:
        assert f"{r['critical']:.4g}" in html
    assert "not regulated: unbounded, or max_abs_e1_tail &gt; 0.01" in html
    from adaptrack.sweep import run_sweep

    fig = sweep_figure(run_sweep(path, tmp_path / "out" / "bis" / "sweep"))  # resumed: no runs
    (ax,) = fig.axes  # one panel per criterion
    labels = [line.get_label() for line in ax.get_lines()]
    assert "nonadaptive" in labels and "nonadaptive: linearized limit" in labels
