"""Controller comparison: every design of a scenario on the same plant and reference.

:func:`compare` runs a scenario's designs with :func:`run_scenario` (the
sensitivity sweep is left out: a comparison is of the designs as written),
tabulates one row of metrics per run and draws overlay figures of e1, u and
phat (all runs on shared axes, the true parameter values dashed).

With ``out_dir`` it writes ``out_dir/<scenario>-compare/``::

    comparison.json    {"scenario", ..., "columns", "runs": [row, ...], "claims": [...]}
    comparison.md      the table in Markdown
    compare.html       one self-contained page (figures embedded as base64 PNG)
    figures/<name>.png|svg   e1, u, phat (phat only when a run is adaptive)
    <scenario>/        the run folder of run_scenario (config, data/<label>.nc, metrics, claims)

The keys of a row are :data:`COLUMNS` (documented in ``docs/scenarios.md``).
matplotlib is imported only inside the figure functions.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._config import Scenario, load_scenario
from ._output import clean_json, dump_json
from ._run import TAIL_FRACTION, Progress, RunResult, ScenarioResult, run_scenario

if TYPE_CHECKING:
    from matplotlib.figure import Figure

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
#: columns of the Markdown / HTML table (the vectors and the reason are left to the JSON)
_SHOWN = (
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
_STYLES = ("-", "--", "-.", ":")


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
    """The result of :func:`compare`: the runs, one table row per run, the figures.

    ``rows`` holds one dict per run with the keys :data:`COLUMNS`;
    :meth:`figures` draws the overlay figures (matplotlib ``Figure`` objects);
    ``out_dir`` is ``<out_dir>/<scenario>-compare`` when the comparison was written.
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

    def to_json(self) -> dict[str, Any]:
        """``comparison.json`` (plain JSON types; non-finite numbers as null)."""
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
                    {"claim": c.claim.id, "verdict": c.verdict, "summary": c.summary}
                    for c in self.result.claims
                ],
                "figures": list(figure_names(self.result.runs)),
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
            "| " + " | ".join(_SHOWN) + " |",
            "|"
            + "|".join("---" if k in ("label", "design", "status") else "---:" for k in _SHOWN)
            + "|",
        ]
        for r in self.rows:
            lines.append("| " + " | ".join(_fmt(r[k]) for k in _SHOWN) + " |")
        if self.result.claims:
            lines += ["", "| claim | verdict | numbers |", "|---|---|---|"]
            for c in self.result.claims:
                lines.append(f"| {c.claim.id} | {c.verdict} | {c.summary.replace('|', '/')} |")
        return "\n".join(lines) + "\n"

    def figures(self) -> dict[str, Figure]:
        """The overlay figures by name: ``e1``, ``u`` and (with an adaptive run) ``phat``."""
        return overlay_figures(self.result.runs, self.scenario.name)


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


# ------------------------------------------------------------------ figures
def _figure(rows: int) -> tuple[Figure, list[Any]]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 2.8 * rows + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, [fig.add_subplot(rows, 1, i + 1) for i in range(rows)]


def _styles(runs: tuple[RunResult, ...] | list[RunResult]):
    for i, run in enumerate(runs):
        label = (
            run.label
            if run.ok
            else f"{run.label} ({run.status} at t = {run.trajectory.t_stop:.3g})"
        )
        yield (
            run,
            label,
            {"color": f"C{i % 10}", "linestyle": _STYLES[(i // 10) % 4], "linewidth": 1.1},
        )


def _finish(ax: Any, ylabel: str) -> None:
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small", loc="best")


def figure_names(runs: tuple[RunResult, ...] | list[RunResult]) -> tuple[str, ...]:
    adaptive = any(r.trajectory.phat.shape[1] > 0 for r in runs)
    return ("e1", "u", "phat") if adaptive else ("e1", "u")


def overlay_figures(runs: tuple[RunResult, ...] | list[RunResult], title: str) -> dict[str, Figure]:
    """e1 (linear and |e1| on a log axis), u and phat of every run on shared axes."""
    figs: dict[str, Any] = {}
    fig, (ax, axlog) = _figure(2)
    peak = max(
        (float(np.nanmax(np.abs(r.trajectory.e[:, 0]))) for r in runs if r.trajectory.e.shape[0]),
        default=1.0,
    )
    floor = max(peak, 1e-300) * 1e-10
    for run, label, style in _styles(runs):
        t, e = run.trajectory.t, run.trajectory.e[:, 0]
        ax.plot(t, e, label=label, **style)
        axlog.semilogy(t, np.maximum(np.abs(e), floor), **style)
    axlog.set_ylim(bottom=floor)
    _finish(ax, "e1")
    _finish(axlog, "|e1| (log)")
    axlog.set_xlabel("t [s]")
    fig.suptitle(f"{title}: tracking error e1 of every controller")
    figs["e1"] = fig

    fig, (ax,) = _figure(1)
    for run, label, style in _styles(runs):
        ax.plot(run.trajectory.t, run.trajectory.u[:, 0], label=label, **style)
    ax.set_xlabel("t [s]")
    _finish(ax, "u")
    fig.suptitle(f"{title}: control input u of every controller")
    figs["u"] = fig

    adaptive = [r for r in runs if r.trajectory.phat.shape[1] > 0]
    if adaptive:
        names = adaptive[0].trajectory.parameter_names
        true = adaptive[0].trajectory.true_parameters
        fig, axes = _figure(len(names))
        for j, ax in enumerate(axes):
            for run, label, style in _styles(adaptive):
                ax.plot(run.trajectory.t, run.trajectory.phat[:, j], label=label, **style)
            ax.axhline(
                true[j],
                color="black",
                linestyle="--",
                linewidth=1.2,
                label=f"true {names[j]} = {true[j]:g}",
            )
            _finish(ax, f"{names[j]}hat")
        axes[-1].set_xlabel("t [s]")
        fig.suptitle(f"{title}: parameter estimates (true values dashed)")
        figs["phat"] = fig
    return figs


def _save(fig: Figure, folder: Path, name: str) -> bytes:
    folder.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    png = buf.getvalue()
    (folder / f"{name}.png").write_bytes(png)
    svg = io.StringIO()
    fig.savefig(svg, format="svg")
    (folder / f"{name}.svg").write_text(svg.getvalue(), encoding="utf-8")
    return png


def _html(comp: Comparison, pngs: dict[str, bytes]) -> str:
    e = html.escape
    head = "".join(f"<th>{e(k)}</th>" for k in _SHOWN)
    body = "".join(
        "<tr>" + "".join(f"<td>{e(_fmt(r[k]))}</td>" for k in _SHOWN) + "</tr>" for r in comp.rows
    )
    claims = "".join(
        f"<tr><td>{e(c.claim.id)}</td><td>{e(c.verdict)}</td><td>{e(c.summary)}</td></tr>"
        for c in comp.result.claims
    )
    figs = "".join(
        f'<figure><img alt="{e(name)}" src="data:image/png;base64,'
        f'{base64.b64encode(png).decode("ascii")}"><figcaption>{e(name)}</figcaption></figure>'
        for name, png in pngs.items()
    )
    claim_table = (
        (
            f"<h2>Claims</h2><table><tr><th>claim</th><th>verdict</th><th>numbers</th>"
            f"</tr>{claims}</table>"
        )
        if claims
        else ""
    )
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>adaptrack compare: {e(comp.scenario.name)}</title><style>"
        "body{font-family:sans-serif;max-width:70em;margin:1em auto;padding:0 1em}"
        "table{border-collapse:collapse;font-size:90%}td,th{border:1px solid #ccc;"
        "padding:2px 6px;text-align:right}img{max-width:100%}</style></head><body>"
        f"<h1>Comparison: {e(comp.scenario.title)}</h1>"
        f"<p>Scenario <code>{e(comp.scenario.name)}</code>"
        f"{' (quick)' if comp.scenario.quick else ''}; tail = the last 20 % of the run.</p>"
        f"<h2>Metrics</h2><table><tr>{head}</tr>{body}</table>{claim_table}"
        f"<h2>Figures</h2>{figs}</body></html>\n"
    )


def write_comparison(comp: Comparison) -> Path:
    """Write comparison.json, comparison.md, figures and compare.html into ``comp.out_dir``."""
    folder = comp.out_dir
    if folder is None:
        raise ValueError("the comparison has no out_dir")
    folder.mkdir(parents=True, exist_ok=True)
    dump_json(folder / "comparison.json", comp.to_json())
    (folder / "comparison.md").write_text(comp.to_markdown(), encoding="utf-8")
    pngs = {name: _save(fig, folder / "figures", name) for name, fig in comp.figures().items()}
    path = folder / "compare.html"
    path.write_text(_html(comp, pngs), encoding="utf-8")
    return path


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
        When given, ``out_dir/<scenario>-compare/`` is written (module docstring).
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
        scenario_or_name
        if isinstance(scenario_or_name, Scenario)
        else load_scenario(scenario_or_name)
    )
    if quick and not scenario.quick:
        scenario = scenario.quick_version()
    scenario = dataclasses.replace(scenario, sensitivity=None)
    folder = Path(out_dir) / f"{scenario.name}-compare" if out_dir is not None else None
    result = run_scenario(scenario, out_dir=folder, progress=progress)
    comp = Comparison(
        scenario=scenario, result=result, rows=tuple(row(r) for r in result.runs), out_dir=folder
    )
    if folder is not None:
        write_comparison(comp)
    return comp


def load_comparison(path: str | Path) -> dict[str, Any]:
    """Read a ``comparison.json`` back (a plain dict)."""
    return json.loads(Path(path).read_text(encoding="utf-8"))
