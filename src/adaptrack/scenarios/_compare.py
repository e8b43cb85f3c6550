"""Controller comparison: every design of a scenario on the same plant and reference.

:func:`compare` runs a scenario's designs with :func:`run_scenario` (the
sensitivity sweep is left out: a comparison is of the designs as written) and
tabulates one row of metrics per run (keys :data:`COLUMNS`, documented in
``docs/scenarios.md``). With ``out_dir`` the run folder
``out_dir/<scenario>-compare/<scenario>/`` is written;
:func:`adaptrack.report.write_comparison` adds ``comparison.json``,
``comparison.md``, the overlay figures and ``compare.html`` beside it (figures
and HTML belong to the report layer).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ._config import Scenario, load_scenario
from ._output import clean_json
from ._run import TAIL_FRACTION, Progress, RunResult, ScenarioResult, run_scenario
from ._schema import ScenarioError

__all__ = ["COLUMNS", "Comparison", "compare"]

#: the keys of every row of the comparison table, in order
COLUMNS: tuple[str, ...] = (
    "label",
    "design",
    "status",
    "status_reason",
    "complete",
    "t_stop",
    "rms_e1",
    "max_abs_e1",
    "rms_e1_tail",
    "max_abs_e1_tail",
    "iae",
    "control_effort",
    "max_abs_u",
    "settling_time",
    "final_phat",
    "true_p",
    "final_parameter_error",
    "lyapunov_checked",
    "lyapunov_ok",
    "lyapunov_max_increase",
)
#: columns of the Markdown and HTML tables (the vectors and the reason are left to the JSON)
TABLE_COLUMNS = (
    "label",
    "design",
    "status",
    "rms_e1",
    "max_abs_e1",
    "rms_e1_tail",
    "max_abs_e1_tail",
    "iae",
    "control_effort",
    "settling_time",
    "final_parameter_error",
    "lyapunov_ok",
)


def row(run: RunResult) -> dict[str, Any]:
    """One run's row of the comparison table (keys :data:`COLUMNS`)."""
    m, ly = run.metrics, run.lyapunov
    return {
        "label": run.label,
        "design": run.spec.method,
        "status": m.status,
        "status_reason": m.status_reason,
        "complete": m.complete,
        "t_stop": m.t_stop,
        "rms_e1": m.rms_e1,
        "max_abs_e1": m.max_abs_e1,
        "rms_e1_tail": m.rms_e1_tail,
        "max_abs_e1_tail": m.max_abs_e1_tail,
        "iae": m.iae,
        "control_effort": m.control_effort,
        "max_abs_u": m.max_abs_u,
        "settling_time": m.settling_time,
        "final_phat": list(m.final_phat),
        "true_p": list(m.true_p),
        "final_parameter_error": m.final_parameter_error,
        "lyapunov_checked": bool(ly.checked),
        "lyapunov_ok": ly.ok,
        "lyapunov_max_increase": ly.max_increase,
    }


@dataclass(frozen=True, kw_only=True)
class Comparison:
    """The result of :func:`compare`: the runs and one table row per run.

    ``rows`` holds one dict per run with the keys :data:`COLUMNS`; ``out_dir`` is
    ``<out_dir>/<scenario>-compare`` when the run folder was written. The figures are
    :func:`adaptrack.report.comparison_figures` of it.
    """

    scenario: Scenario
    result: ScenarioResult = field(repr=False)
    rows: tuple[dict[str, Any], ...]
    out_dir: Path | None = None

    @property
    def runs(self) -> tuple[RunResult, ...]:
        return self.result.runs

    def row(self, label: str) -> dict[str, Any]:
        for r in self.rows:
            if r["label"] == label:
                return r
        raise KeyError(label)

    def to_json(self, *, figures: Sequence[str] = ()) -> dict[str, Any]:
        """``comparison.json`` (plain JSON types; non-finite numbers as null).

        Parameters
        ----------
        figures
            The names of the figures written beside it (``report.write_comparison``).
        """
        first = self.result.runs[0].metrics if self.result.runs else None
        return clean_json(
            {
                "scenario": self.scenario.name,
                "title": self.scenario.title,
                "quick": bool(self.scenario.quick),
                "t_final": self.scenario.simulation.t_final,
                "tail_fraction": TAIL_FRACTION,
                "tail_definition": "last 20 % of the run",
                "settle_band": first.settle_band if first else None,
                "columns": list(COLUMNS),
                "runs": list(self.rows),
                "claims": [
                    {
                        "claim": c.claim.id,
                        "role": str(c.claim.role),
                        "verdict": str(c.verdict),
                        "summary": c.summary,
                    }
                    for c in self.result.claims
                ],
                "figures": list(figures),
                "run_folder": self.scenario.name,
            }
        )

    def to_markdown(self) -> str:
        """The table (and the claims' verdicts) as Markdown."""
        lines = [
            f"# Comparison: {self.scenario.title}",
            "",
            f"Scenario `{self.scenario.name}`; tail = the last 20 % of the run.",
            "",
            "| " + " | ".join(TABLE_COLUMNS) + " |",
            "|"
            + "|".join(
                "---" if k in ("label", "design", "status") else "---:" for k in TABLE_COLUMNS
            )
            + "|",
        ]
        for r in self.rows:
            lines.append("| " + " | ".join(_fmt(r[k]) for k in TABLE_COLUMNS) + " |")
        if self.result.claims:
            lines += ["", "| claim | verdict | numbers |", "|---|---|---|"]
            for c in self.result.claims:
                lines.append(f"| {c.claim.id} | {c.verdict} | {c.summary.replace('|', '/')} |")
        return "\n".join(lines) + "\n"


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def compare(
    scenario_or_name: Scenario | str | Path,
    *,
    out_dir: str | Path | None = None,
    quick: bool = False,
    progress: Progress | None = None,
) -> Comparison:
    """Run every design of a scenario on the same plant and reference and compare them.

    Parameters
    ----------
    scenario_or_name
        A :class:`Scenario`, a bundled scenario name or a scenario file.
    out_dir
        When given, the run folder ``out_dir/<scenario>-compare/<scenario>/`` is written
        and ``Comparison.out_dir`` set; ``adaptrack.report.write_comparison(comp)`` then
        writes the table, figures and page (module docstring).
    quick
        Use ``scenario.quick_version()`` (a smoke test).
    progress
        ``progress(index, total, run)`` after each run.

    Returns
    -------
    Comparison

    Raises
    ------
    ScenarioError
        A bad scenario (file, name or option).
    """
    scenario = (
        load_scenario(scenario_or_name)
        if isinstance(scenario_or_name, str | Path)
        else scenario_or_name
    )
    if not scenario.comparable:  # Ch. 8 and constrained robots: other runners
        raise ScenarioError(
            f"{scenario.name} is a {scenario.kind} scenario; compare runs the designs of a plant "
            f"scenario: use 'adaptrack run {scenario.name}'"
        )
    if quick and not scenario.quick:
        scenario = scenario.quick_version()
    scenario = dataclasses.replace(scenario, sensitivity=None)
    folder = Path(out_dir) / f"{scenario.name}-compare" if out_dir is not None else None
    result = run_scenario(scenario, out_dir=folder, progress=progress)
    comp = Comparison(
        scenario=scenario, result=result, rows=tuple(row(r) for r in result.runs), out_dir=folder
    )
    return comp
