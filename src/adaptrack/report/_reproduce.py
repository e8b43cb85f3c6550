"""The thesis reproduction: every bundled scenario run, checked and reported in one HTML file.

``reproduce(out)`` writes into ``out/``:

- ``report.html``   one self-contained page: per scenario its description, the
  settings the thesis does not give (and what was chosen), figures, metrics and
  every claim with its verdict and numbers; then the analysis of the bundled plants;
- ``claims.json``   one ``{"scenario", "claim", "verdict", "evidence"}`` record per claim;
- ``plants.md``, ``plants.json`` the plant analysis (:func:`write_plants_report`);
- ``<scenario>/``   each scenario's run folder (:func:`write_run_report`).
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._version import __version__
from ._html import (
    _e,
    badge,
    claim_anchor,
    html_document,
    scenario_section,
    table,
    verdict_counts,
)

if TYPE_CHECKING:
    from ..scenarios import RunResult, ScenarioResult

__all__ = ["reproduce", "write_run_report"]

Progress = Callable[[str, int, int, "RunResult"], None]


@dataclass(frozen=True, kw_only=True)
class KindReport:
    """How the report draws the results of one scenario kind (``ScenarioKind.kind``).

    Attributes
    ----------
    figures
        ``figures(result) -> {name: Figure}``: every figure of a result.
    section
        ``section(result, pngs) -> html``: its section of a page, given the PNG
        bytes of its figures by name.
    """

    figures: Callable[[Any], dict[str, Any]]
    section: Callable[[Any, dict[str, bytes]], str]


def _plant_figures(result: Any) -> dict[str, Any]:
    from ._figures import scenario_figures

    return scenario_figures(result)


def _constrained_figures(result: Any) -> dict[str, Any]:
    from ._constrained_figures import constrained_figures

    return constrained_figures(result)


def _decentralized_figures(result: Any) -> dict[str, Any]:
    from ._decentralized_report import decentralized_figures

    return decentralized_figures(result)


def _decentralized_section(result: Any, pngs: dict[str, bytes]) -> str:
    from ._decentralized_report import decentralized_section

    return decentralized_section(result, pngs)


#: the report part of the scenario-kind protocol (``adaptrack.scenarios`` cannot import
#: this later layer): each kind's figures and section, by ``ScenarioKind.kind``
KIND_REPORTS: dict[str, KindReport] = {
    "plant": KindReport(figures=_plant_figures, section=scenario_section),
    "robot": KindReport(figures=_plant_figures, section=scenario_section),
    "constrained": KindReport(figures=_constrained_figures, section=scenario_section),
    "decentralized": KindReport(figures=_decentralized_figures, section=_decentralized_section),
}


def _report_of(result: Any) -> KindReport:
    kind = result.scenario.kind
    if kind not in KIND_REPORTS:
        raise ValueError(
            f"no report for scenario kind {kind!r} (known: {', '.join(KIND_REPORTS)}); "
            "add it to adaptrack.report._reproduce.KIND_REPORTS"
        )
    return KIND_REPORTS[kind]


def _figures(result: ScenarioResult, folder: Path) -> dict[str, bytes]:
    """Write ``folder/figures/<name>.png|svg``; return the PNG bytes by name."""
    from ._figures import save_figure

    figures = _report_of(result).figures(result)
    return {name: save_figure(fig, folder / "figures", name) for name, fig in figures.items()}


def _section(result: ScenarioResult, pngs: dict[str, bytes]) -> str:
    return _report_of(result).section(result, pngs)


def write_run_report(result: ScenarioResult, folder: str | Path | None = None) -> Path:
    """Add ``figures/*.png|svg`` and a self-contained ``report.html`` to a run folder.

    Parameters
    ----------
    result
        From :func:`adaptrack.scenarios.run_scenario`.
    folder
        The run folder; default ``result.out_dir`` (set when the run was written).

    Returns
    -------
    pathlib.Path
        The path of ``report.html``.
    """
    folder = Path(folder) if folder is not None else result.out_dir
    if folder is None:
        raise ValueError("the result was not written to a folder; pass folder=")
    return _write_run(result, folder)[0]


def _write_run(result: ScenarioResult, folder: Path) -> tuple[Path, dict[str, bytes]]:
    folder.mkdir(parents=True, exist_ok=True)
    pngs = _figures(result, folder)
    page = html_document(
        f"adaptrack run: {result.scenario.title}", [_section(result, pngs)], intro=_stamp()
    )
    path = folder / "report.html"
    path.write_text(page, encoding="utf-8")
    return path, pngs


def _stamp() -> str:
    return (
        f"<p>adaptrack {_e(__version__)}, Python {_e(platform.python_version())}, "
        f"{_e(platform.platform())}; generated {_e(time.strftime('%Y-%m-%d %H:%M:%S'))}."
        "</p>"
    )


_TALLY = {
    "thesis": "claims of the thesis at its printed settings",
    "adaptrack": "adaptrack's own correctness checks and records",
    "variant": "thesis claims at clearly labelled settings that are not the thesis's",
}


def tally(counts: dict[str, dict[str, int]]) -> str:
    """One HTML list item per role: ``<b>role</b>: n (what): a hold, b do not hold, ...``.

    Parameters
    ----------
    counts
        From :func:`verdict_counts`.

    Returns
    -------
    str
        An HTML ``<ul>``.
    """
    items = []
    for role, by_verdict in counts.items():
        n = sum(by_verdict.values())
        parts = ", ".join(f"{k} {v}" for v, k in by_verdict.items() if k) or "none"
        items.append(f"<li><b>{_e(role)}</b>: {n} ({_e(_TALLY.get(role, role))}): {_e(parts)}</li>")
    return "<ul>" + "".join(items) + "</ul>"


def _verdict_filter() -> str:
    from ..scenarios import Verdict

    boxes = "".join(
        f'<label><input type="checkbox" checked data-verdict-filter="{_e(v)}"> {badge(v)}</label>'
        for v in Verdict
    )
    return f'<div class="filters no-print"><b>Show claims that</b>: {boxes}</div>'


def _summary(results: Sequence[ScenarioResult]) -> str:
    """Three tallies and tables, one per role (the thesis's claims first), each row
    linking to the claim's row in its scenario's section."""
    from ..scenarios import Role

    counts = verdict_counts(results)
    out = [
        '<h2 id="summary">Summary</h2>',
        "<p>Verdicts are computed from the numbers with thresholds fixed in the scenario "
        "files before the runs; nothing was tuned until a claim held. A run that did not "
        "finish is decided by its check's stated rule (by default it counts as failed). "
        "Three kinds of claim are counted apart: the thesis's own claims at its printed "
        "settings, adaptrack's correctness checks, and thesis claims at labelled settings "
        "that are not the thesis's. Click a column header to sort.</p>",
        _verdict_filter(),
    ]
    for role in (Role.THESIS, Role.ADAPTRACK, Role.VARIANT):
        key = str(role)
        rows, attrs = [], []
        for r in results:
            for c in r.claims:
                if str(c.claim.role) != key:
                    continue
                anchor = claim_anchor(r.scenario.name, c.claim.id)
                rows.append(
                    (
                        f'<a href="#{_e(r.scenario.name)}">{_e(r.scenario.name)}</a>',
                        f'<a href="#{_e(anchor)}"><code>{_e(c.claim.id)}</code></a>',
                        _e(c.claim.text),
                        badge(c.verdict),
                    )
                )
                attrs.append({"data-verdict": str(c.verdict), "data-role": key})
        by_verdict = counts[key]
        n = sum(by_verdict.values())
        parts = ", ".join(f"{k} {v}" for v, k in by_verdict.items() if k) or "none"
        out.append(
            f'<h3 id="summary-{_e(key)}">{_e(_TALLY.get(key, key)).capitalize()}: '
            f"{n} ({_e(parts)})</h3>"
        )
        if rows:
            out.append(
                table(
                    ("scenario", "claim", "the sentence", "verdict"),
                    rows,
                    raw={0, 1, 2, 3},
                    sortable=True,
                    row_attrs=attrs,
                )
            )
    return "".join(out)


def _plants_section(out: Path) -> str:
    md = (out / "plants.md").read_text(encoding="utf-8")
    return (
        '<h2 id="plants">Analysis of the bundled plants</h2>'
        "<p>The first part of the reproduction: every bundled plant analysed by "
        "<code>adaptrack.analyze</code> (linearizability, relative degree, zero dynamics, "
        'pure-feedback form). Also written as <a href="plants.md">plants.md</a> and '
        '<a href="plants.json">plants.json</a> next to this file; the Markdown follows.</p>'
        f"<details><summary>plants.md</summary><pre>{_e(md)}</pre></details>"
    )


def reproduce(
    out_dir: str | Path,
    *,
    quick: bool = False,
    scenarios: Sequence[str] | None = None,
    progress: Progress | None = None,
    analysis_progress: Callable[[str, int, int], None] | None = None,
) -> Path:
    """Run every bundled scenario and write the reproduction report; return its path.

    Parameters
    ----------
    out_dir
        Output folder (created); see the module docstring for what goes in it.
    quick
        Shortened runs (``Scenario.quick_version``), for smoke tests.
    scenarios
        Names or files to run instead of every bundled scenario. The combined-robustness
        section (sections 7.3-7.4: rho-mu planes, Theorem 7.3.1) is added when every
        scenario runs or ``ex7_3_1`` is among these.
    progress
        ``progress(scenario, index, total, run)`` after each run.
    analysis_progress
        Passed to :func:`write_plants_report` (``progress(plant, index, total)``).

    Returns
    -------
    pathlib.Path
        ``out_dir/report.html``.
    """
    from ..scenarios import bundled_scenarios, load_scenario, run_scenario
    from ._plants import write_plants_report

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_plants_report(out, progress=analysis_progress)
    names = list(scenarios) if scenarios is not None else bundled_scenarios()
    results: list[ScenarioResult] = []
    sections: list[str] = []
    for name in names:
        scenario = load_scenario(name)
        if quick:
            scenario = scenario.quick_version()

        def report(i: int, total: int, run: RunResult, _n: str = scenario.name) -> None:
            if progress is not None:
                progress(_n, i, total, run)

        result = run_scenario(scenario, out_dir=out, progress=report)
        assert result.out_dir is not None  # run_scenario was given out_dir
        sweep = ""
        if scenario.sweep is not None:  # its sweep, with the claims it decides
            from ._sweep_report import run_sweep_section

            result, sweep = run_sweep_section(name, result, quick=quick)
        assert result.out_dir is not None
        _, pngs = _write_run(result, result.out_dir)
        results.append(result)
        sections.append(_section(result, pngs) + sweep)
    records = [rec for r in results for rec in r.claim_records()]
    from ..scenarios._output import dump_json

    dump_json(out / "claims.json", records)
    toc = "".join(
        f'<li><a href="#{_e(r.scenario.name)}">{_e(r.scenario.title)}</a></li>' for r in results
    )
    if scenarios is None or "ex7_3_1" in names:
        from ._robustness_section import robustness_section

        # sections 7.3-7.4 beyond the runs: rho-mu planes, Theorem 7.3.1 (docs/robustness.md)
        sections.append(robustness_section(out, quick=quick))
        toc += '<li><a href="#robustness">Combined stability robustness</a></li>'
    intro = (
        _stamp() + "<p>Every simulation example of the thesis <i>Adaptive Tracking in "
        "Feedback Linearizable Systems</i> that adaptrack ships, run and checked against "
        "the thesis's own words.</p>"
        + (
            '<p class="quick">Quick mode: shortened runs for a smoke test; these verdicts '
            "are not the reproduction.</p>"
            if quick
            else ""
        )
        + f'<ul><li><a href="#summary">Summary of the claims</a></li>{toc}'
        + '<li><a href="#plants">Analysis of the bundled plants</a></li></ul>'
        + _summary(results)
    )
    page = html_document(
        "adaptrack — thesis reproduction", [*sections, _plants_section(out)], intro=intro
    )
    path = out / "report.html"
    path.write_text(page, encoding="utf-8")
    return path
