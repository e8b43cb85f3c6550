"""Figures of a scenario's runs, drawn with matplotlib's object API and rendered by Agg.

matplotlib is imported inside the functions only: importing adaptrack never
loads it. Figures are ``matplotlib.figure.Figure`` objects attached to an Agg
canvas (no pyplot, no window, nothing registered globally), so thousands of
them do not leak. Each figure overlays every run of the scenario:

- ``tracking``  y and y_d (thesis Figs. 6.3.1-6.3.4),
- ``e1``        e1(t) and, below it, |e1(t)| on a log scale (Figs. 3.6, 6.3.5),
- ``e2``        the second error component (velocity error, Fig. 6.3.6), when it exists,
- ``u``         the applied input (Fig. 6.3.9),
- ``phat``      each estimate with its true value dashed (Figs. 6.3.7-6.3.8),
- ``V``         the Lyapunov function of the adaptive runs on a log scale,
- ``sensitivity`` the sweep's tail RMS of e1 over Gamma x P0 scale.
"""

from __future__ import annotations

import base64
import io
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..scenarios import RunResult, ScenarioResult

__all__ = ["figure_png", "figure_svg", "save_figure", "scenario_figures", "sensitivity_figure"]

_STYLES = ("-", "--", "-.", ":")


def _figure(rows: int, *, height: float = 2.6, width: float = 8.0) -> tuple[Figure, list[Any]]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height * rows + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(rows, 1, i + 1) for i in range(rows)]
    return fig, axes


def _label(run: RunResult) -> str:
    t = run.trajectory
    if run.ok:
        return run.label
    return f"{run.label} (stopped at t = {t.t_stop:.3g}: {run.status})"


def _each(runs: Sequence[RunResult]):
    for i, run in enumerate(runs):
        yield run, {"color": f"C{i % 10}", "linestyle": _STYLES[(i // 10) % 4], "linewidth": 1.1}


def _finish(ax: Any, ylabel: str, *, legend: bool = True) -> None:
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if legend and ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small", loc="best")


def tracking_figure(runs: Sequence[RunResult], title: str) -> Figure:
    fig, (ax,) = _figure(1)
    ref = runs[0].trajectory
    ax.plot(ref.t, ref.y_d[:, 0], color="black", linewidth=2.0, alpha=0.35, label="y_d")
    for run, style in _each(runs):
        ax.plot(run.trajectory.t, run.trajectory.y[:, 0], label=_label(run), **style)
    ax.set_xlabel("t [s]")
    _finish(ax, "y, y_d")
    fig.suptitle(f"{title}: output and desired output")
    return fig


def error_figure(runs: Sequence[RunResult], title: str, component: int = 0) -> Figure:
    fig, (ax, axlog) = _figure(2)
    name = f"e{component + 1}"
    # zero crossings and an exact e(0) = 0 would pull a log axis down to 1e-300:
    # show ten decades below the largest error of all runs
    peak = max(
        (
            float(np.nanmax(np.abs(r.trajectory.e[:, component])))
            for r in runs
            if r.trajectory.e.shape[0]
        ),
        default=1.0,
    )
    floor = max(peak, 1e-300) * 1e-10
    for run, style in _each(runs):
        t, e = run.trajectory.t, run.trajectory.e[:, component]
        ax.plot(t, e, label=_label(run), **style)
        axlog.semilogy(t, np.maximum(np.abs(e), floor), **style)
    axlog.set_ylim(bottom=floor)
    _finish(ax, name)
    _finish(axlog, f"|{name}| (log)", legend=False)
    axlog.set_xlabel("t [s]")
    t_end = runs[0].trajectory.t[-1] if len(runs[0].trajectory.t) else 0.0
    for a in (ax, axlog):
        a.axvspan(0.8 * t_end, t_end, color="grey", alpha=0.08, lw=0)
    fig.suptitle(f"{title}: tracking error {name} (shaded: the last 20 %, the tail)")
    return fig


def input_figure(runs: Sequence[RunResult], title: str) -> Figure:
    fig, (ax,) = _figure(1)
    for run, style in _each(runs):
        ax.plot(run.trajectory.t, run.trajectory.u[:, 0], label=_label(run), **style)
    ax.set_xlabel("t [s]")
    _finish(ax, "u")
    fig.suptitle(f"{title}: control input u")
    return fig


def estimate_figure(runs: Sequence[RunResult], title: str) -> Figure | None:
    adaptive = [r for r in runs if r.trajectory.phat.shape[1] > 0]
    if not adaptive:
        return None
    names = adaptive[0].trajectory.parameter_names
    fig, axes = _figure(len(names))
    true = adaptive[0].trajectory.true_parameters
    for j, ax in enumerate(axes):
        for run, style in _each(adaptive):
            ax.plot(run.trajectory.t, run.trajectory.phat[:, j], label=_label(run), **style)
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
    return fig


def lyapunov_figure(runs: Sequence[RunResult], title: str) -> Figure | None:
    adaptive = [r for r in runs if r.trajectory.V is not None]
    if not adaptive:
        return None
    fig, (ax,) = _figure(1)
    for run, style in _each(adaptive):
        V = np.asarray(run.trajectory.V, dtype=float)
        ax.semilogy(run.trajectory.t, np.maximum(V, 1e-300), label=_label(run), **style)
    ax.set_xlabel("t [s]")
    _finish(ax, "V (log)")
    fig.suptitle(f"{title}: Lyapunov function V = e' P1^-1 e + ptilde' Gamma ptilde")
    return fig


def sensitivity_figure(result: ScenarioResult) -> Figure | None:
    """Tail RMS of e1 over the Gamma x P0-scale grid (a heat map, log colour scale)."""
    points = result.sensitivity
    if not points:
        return None
    from matplotlib.colors import LogNorm

    gammas = sorted({p.Gamma for p in points})
    scales = sorted({p.P0_scale for p in points})
    grid = np.full((len(scales), len(gammas)), np.nan)
    for p in points:
        v = p.run.metrics.rms_e1_tail
        if v is not None and p.run.ok:
            grid[scales.index(p.P0_scale), gammas.index(p.Gamma)] = max(v, 1e-300)
    fig, (ax,) = _figure(1, height=3.2, width=6.5)
    finite = grid[np.isfinite(grid)]
    norm = (
        LogNorm(vmin=finite.min(), vmax=max(finite.max(), finite.min() * 1.0001))
        if finite.size
        else None
    )
    im = ax.imshow(grid, origin="lower", cmap="viridis", norm=norm, aspect="auto")
    ax.set_xticks(range(len(gammas)), [f"{g:g}" for g in gammas])
    ax.set_yticks(range(len(scales)), [f"{s:g}" for s in scales])
    ax.set_xlabel("Gamma (multiple of I)")
    ax.set_ylabel("P1(0) scale")
    for p in points:
        i, j = scales.index(p.P0_scale), gammas.index(p.Gamma)
        v = p.run.metrics.rms_e1_tail
        if v is not None and p.run.ok:
            text, color = f"{v:.2g}", "white"
        else:  # blank cell: say why, in black
            text, color = f"{p.run.status}\nat t = {p.run.trajectory.t_stop:.3g}", "black"
        ax.text(j, i, text, ha="center", va="center", color=color, fontsize="small")
    fig.colorbar(im, ax=ax, label="RMS e1 over the last 20 %")
    fig.suptitle(f"{result.scenario.name}: sensitivity of the tail error to Gamma and P1(0)")
    return fig


def scenario_figures(result: ScenarioResult) -> dict[str, Figure]:
    """Every figure of a scenario result, by name (see the module docstring)."""
    runs = list(result.runs)
    title = result.scenario.name
    figs: dict[str, Any] = {
        "tracking": tracking_figure(runs, title),
        "e1": error_figure(runs, title, 0),
    }
    if runs[0].trajectory.e.shape[1] > 1:
        figs["e2"] = error_figure(runs, title, 1)
    figs["u"] = input_figure(runs, title)
    figs["phat"] = estimate_figure(runs, title)
    figs["V"] = lyapunov_figure(runs, title)
    figs["sensitivity"] = sensitivity_figure(result)
    return {k: v for k, v in figs.items() if v is not None}


def figure_png(fig: Figure, *, dpi: int = 110) -> bytes:
    """The figure as PNG bytes."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def figure_svg(fig: Figure) -> str:
    """The figure as SVG text (no external references)."""
    buf = io.StringIO()
    fig.savefig(buf, format="svg")
    return buf.getvalue()


def png_data_uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def save_figure(fig: Figure, folder: Path, name: str) -> bytes:
    """Write ``folder/name.png`` and ``folder/name.svg``; return the PNG bytes."""
    folder.mkdir(parents=True, exist_ok=True)
    png = figure_png(fig)
    (folder / f"{name}.png").write_bytes(png)
    (folder / f"{name}.svg").write_text(figure_svg(fig), encoding="utf-8")
    return png
