"""The report section of a sweep: Fig. 7.4.1-style critical values, Monte Carlo histograms.

A bisection sweep is drawn as its critical value against the first axis, one panel
per failure criterion, one line per design (a point that passes even at the upper end
of the bracket is drawn there as a triangle up, one that fails at the lower end as a
triangle down), with the linearized limit of a non-adaptive design dashed. A grid or
Monte Carlo sweep is drawn as histograms of the tail error per design, with its
success table. matplotlib is imported inside the functions only (Agg canvas).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ._html import _e, table

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..sweep import SweepResult

__all__ = ["sweep_figure", "sweep_section"]


def _critical_figure(summary: dict[str, Any], title: str) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    criteria = list(summary["criteria"])
    fig = Figure(figsize=(6.0 * len(criteria), 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    y = summary["axes"][0] if summary["axes"] else None
    designs = list(dict.fromkeys(r["design"] for r in summary["critical"]))
    for k, crit in enumerate(criteria):
        ax = fig.add_subplot(1, len(criteria), k + 1)
        for j, design in enumerate(designs):
            recs = [
                r for r in summary["critical"] if r["design"] == design and r["criterion"] == crit
            ]
            xs = [r[y] if y else float(i) for i, r in enumerate(recs)]
            ys = [r["critical"] if r["state"] == "converged" else math.nan for r in recs]
            color = f"C{j}"
            ax.plot(xs, ys, "o-", color=color, markersize=3, label=design)
            for r, xv in zip(recs, xs, strict=True):
                if r["state"] == "passes_at_upper":
                    ax.plot(xv, r["largest_passing"], "^", color=color, markersize=6)
                elif r["state"] == "fails_at_lower":
                    ax.plot(xv, r["smallest_failing"], "v", color=color, markersize=6)
        for j, design in enumerate(designs):
            lin = [r for r in summary.get("linearized", []) if r["design"] == design]
            if lin and k == criteria.index(crit):
                ax.plot(
                    [r[y] for r in lin],
                    [r["critical"] if r["critical"] else math.nan for r in lin],
                    "--",
                    color=f"C{j}",
                    linewidth=1.0,
                    label=f"{design}: linearized limit",
                )
        ax.set_yscale("log")
        ax.set_xlabel(y or "point")
        ax.set_ylabel(f"critical {summary['target']}")
        ax.set_title(f"{title}: {crit}" if title else crit, fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    return fig


def _histogram_figure(folder: Path, summary: dict[str, Any], title: str) -> Figure:
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ..sweep import read_rows

    df = read_rows(folder)
    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for j, design in enumerate(summary["designs"]):
        values = df[df["design"] == design]["max_abs_e1_tail"].dropna().to_numpy()
        values = values[values > 0]
        if values.size:
            bins = list(np.geomspace(values.min(), values.max() * 1.0001, 30))
            ax.hist(values, bins=bins, alpha=0.6, color=f"C{j}", label=design)
    for crit in summary["criteria"].values():
        if "max_abs_e1_tail >" in crit:
            threshold = float(crit.split(">")[1].split()[0])
            ax.axvline(threshold, color="0.3", linestyle=":", label="threshold")
    ax.set_xscale("log")
    ax.set_xlabel("max |e1| over the last 20 % of the run")
    ax.set_ylabel("runs")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    return fig


def sweep_figure(result: SweepResult) -> Figure:
    """The figure of a sweep (see the module docstring).

    Parameters
    ----------
    result
        From :func:`adaptrack.sweep.run_sweep`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if "critical" in result.summary:
        return _critical_figure(result.summary, result.scenario.name)
    return _histogram_figure(result.folder, result.summary, result.scenario.name)


def _fmt(v: Any) -> str:
    return "-" if v is None else f"{v:.4g}"


def _critical_table(summary: dict[str, Any]) -> str:
    y = summary["axes"][0] if summary["axes"] else None
    lin = {(r["design"], r["point"]): r["critical"] for r in summary.get("linearized", [])}
    rows = []
    for r in summary["critical"]:
        value = {
            "passes_at_upper": f"> {_fmt(r['largest_passing'])}",
            "fails_at_lower": f"< {_fmt(r['smallest_failing'])}",
        }.get(r["state"], _fmt(r["critical"]))
        row = [r["design"], r["criterion"], _fmt(r[y]) if y else "-", value, r["state"]]
        row.append(_fmt(lin.get((r["design"], r["point"]))))
        if "continuous_status" in r:
            row.append(r["continuous_status"] + (" (fails)" if r["continuous_failed"] else ""))
        rows.append(row)
    header = [
        "design",
        "criterion",
        y or "point",
        f"critical {summary['target']}",
        "state",
        "linearized limit",
    ]
    if any("continuous_status" in r for r in summary["critical"]):
        header.append("continuous run")
    return table(header, rows)


def _success_table(summary: dict[str, Any]) -> str:
    rows = []
    for design, rec in summary["designs"].items():
        for crit in summary["criteria"]:
            rate = rec[f"success_rate_{crit}"]
            q = rec["quantiles"].get("max_abs_e1_tail", {})
            rows.append(
                [
                    design,
                    crit,
                    rec["runs"],
                    rec[f"success_{crit}"],
                    "-" if rate is None else f"{100 * rate:.1f} %",
                    ", ".join(f"{k} {v}" for k, v in sorted(rec["status"].items())),
                    _fmt(q.get("q5")),
                    _fmt(q.get("q50")),
                    _fmt(q.get("q95")),
                ]
            )
    header = [
        "design",
        "criterion",
        "runs",
        "successes",
        "success rate",
        "stops",
        "max|e1| tail q5",
        "q50",
        "q95",
    ]
    return table(header, rows)


def sweep_section(result: SweepResult, png: bytes, *, level: int = 3) -> str:
    """The HTML of a sweep: what was swept, the criteria, the figure and the table.

    Parameters
    ----------
    result
        From :func:`adaptrack.sweep.run_sweep`.
    png
        The PNG of :func:`sweep_figure`.
    level
        Heading level.

    Returns
    -------
    str
    """
    from ._figures import png_data_uri

    s, spec = result.summary, result.spec
    h = f"h{level}"
    what = ", ".join(f"{a.target} ({len(a.values)} values)" for a in spec.axes)
    if spec.kind == "monte_carlo":
        what = ", ".join(f"{r.target} ~ {r.distribution}({r.a:g}, {r.b:g})" for r in spec.random)
        what += f"; {spec.n} runs per design, seed {spec.seed}"
    elif spec.bisection is not None:
        b = spec.bisection
        what += (
            f"; critical {b.target} by bisection in [{b.lower:g}, {b.upper:g}] "
            f"({b.scale} scale) to {100 * b.rel_tol:g} %"
        )
    against = s["axes"][0] if s.get("axes") else "point"
    caption = (
        f"{result.scenario.name}: critical {s['target']} against {against}"
        if "critical" in s
        else f"{result.scenario.name}: distribution of the tail error"
    )
    out = [
        f"<{h}>Sweep ({_e(spec.kind)})</{h}>",
        f"<p>{_e(what)}. Designs: {_e(', '.join(spec.designs))}. Failure criteria: "
        + "; ".join(f"<b>{_e(k)}</b>: {_e(v)}" for k, v in s["criteria"].items())
        + f". {result.computed + result.resumed} runs; rows in <code>"
        f"{_e(result.folder.name)}/parts/*.parquet</code>, summary in <code>summary.json</code>."
        "</p>",
        f'<figure><img alt="{_e(caption)}" src="{png_data_uri(png)}">'
        f"<figcaption>{_e(caption)}</figcaption></figure>",
        _critical_table(s) if "critical" in s else _success_table(s),
    ]
    return "\n".join(out)


def run_sweep_section(source: str, result: Any, *, quick: bool = False) -> tuple[Any, str]:
    """Run the sweep of a scenario beside its runs, for the reproduction report.

    Parameters
    ----------
    source
        The scenario's name or file (it has a ``[sweep]`` table).
    result
        Its :class:`~adaptrack.scenarios.ScenarioResult`, written to a folder.
    quick
        The reduced sweep.

    Returns
    -------
    tuple
        The result with the sweep's claim verdicts appended (also in the run folder's
        ``claims.json``), and the sweep's HTML (the sweep is written to
        ``<run folder>/sweep/``, its figure to ``figures/sweep``).
    """
    import dataclasses

    from ..sweep import run_sweep
    from ._figures import save_figure

    assert result.out_dir is not None
    sweep = run_sweep(source, result.out_dir / "sweep", quick=quick)
    png = save_figure(sweep_figure(sweep), result.out_dir / "figures", "sweep")
    result = dataclasses.replace(result, claims=result.claims + sweep.verdicts)
    from ..scenarios._output import dump_json

    dump_json(result.out_dir / "claims.json", result.claim_records())  # the run's own records
    return result, sweep_section(sweep, png)
