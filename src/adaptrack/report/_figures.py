"""Figures of a scenario's runs, drawn with matplotlib's object API and rendered by Agg.

matplotlib is imported inside the functions only: importing adaptrack never
loads it. Figures are ``matplotlib.figure.Figure`` objects attached to an Agg
canvas (no pyplot, no window, nothing registered globally), so thousands of
them do not leak. Each figure overlays every run of the scenario:

- ``tracking``  y and y_d (thesis Figs. 6.3.1-6.3.4),
- ``e1``        e1(t) and, below it, |e1(t)| on a log scale (Figs. 3.6, 6.3.5),
- ``e2``        the second error component (velocity error, Fig. 6.3.6), when it exists,
- ``u``         the applied input (Fig. 6.3.9),
- ``x``         every plant state, one panel each,
- ``beta_hat``  |beta_hat| (or |det S_hat|), the distance to the singular set, log scale,
- ``phat``      each estimate with its true value dashed (Figs. 6.3.7-6.3.8),
- ``V``         the Lyapunov function of the adaptive runs on a log scale,
- ``sensitivity`` the sweep's tail RMS of e1 over Gamma x P0 scale.

Figures cope with what a diverging or singular run leaves: NaN and inf are not drawn
and values beyond ``±CLIP`` are drawn at the clip, each with a note on the axis, so an
axis never gets non-finite or astronomically large limits (``x0 = [1e154, 0]``, a
reference singular at t = 0). Each run keeps one colour in every figure. Above
``LEGEND_MAX`` runs the figures are summaries: thin lines in two colours (runs that
finished, runs that stopped early) with a two-entry legend instead of one per run.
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

__all__ = [
    "CLIP",
    "LEGEND_MAX",
    "figure_png",
    "figure_svg",
    "save_figure",
    "scenario_figures",
    "sensitivity_figure",
]

_STYLES = ("-", "--", "-.", ":")
#: values beyond +-CLIP are drawn at the clip (with a note): matplotlib's tick locators
#: fail on spans near the float range ("arange: cannot compute length"), and a curve at
#: 1e154 says no more than one at the clip with a label giving the true peak
CLIP = 1e12
#: more runs than this: summary figures (two colours, two legend entries)
LEGEND_MAX = 40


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


def plottable(values: Any, *, clip: float = CLIP) -> tuple[np.ndarray, str]:
    """``values`` as floats that an axis can show, and a note of what was changed.

    NaN and inf become NaN (matplotlib leaves a gap); finite values beyond ``clip`` in
    magnitude are set to ``+-clip``.

    Parameters
    ----------
    values : array_like
        The samples.
    clip : float
        The largest magnitude drawn.

    Returns
    -------
    tuple of numpy.ndarray and str
        The values to draw, and ``""`` or a note such as ``"not finite from t index 3;
        clipped at ±1e+12 (peak 1e+154)"``.

    Examples
    --------
    >>> v, note = plottable([1.0, 1e154, np.inf, np.nan])
    >>> v.tolist()[:2]
    [1.0, 1000000000000.0]
    >>> note.split("; ")
    ['2 samples not finite (not drawn)', 'clipped at ±1e+12 (peak |value| 1e+154)']
    """
    with np.errstate(invalid="ignore"):
        v = np.array(values, dtype=float)
    bad = ~np.isfinite(v)
    notes = []
    if bad.any():
        notes.append(f"{int(bad.sum())} samples not finite (not drawn)")
        v[bad] = np.nan
    big = np.abs(np.nan_to_num(v)) > clip
    if big.any():
        notes.append(f"clipped at ±{clip:g} (peak |value| {np.nanmax(np.abs(v)):.3g})")
        v[big] = np.sign(v[big]) * clip
    return v, "; ".join(notes)


def _summary_mode(runs: Sequence[RunResult]) -> bool:
    return len(runs) > LEGEND_MAX


def _each(runs: Sequence[RunResult], every: Sequence[RunResult] | None = None):
    """(run, label, style) per run; the colour follows the run's place in ``every`` (all
    runs of the figure set), so a run has the same colour in every figure."""
    order = {id(r): i for i, r in enumerate(every if every is not None else runs)}
    summary = _summary_mode(every if every is not None else runs)
    shown = {"finished": False, "stopped": False}
    for run in runs:
        i = order.get(id(run), 0)
        if summary:
            key = "finished" if run.ok else "stopped"
            label = None
            if not shown[key]:
                n = sum((r.ok if key == "finished" else not r.ok) for r in every or runs)
                label = (
                    f"{n} runs that finished"
                    if key == "finished"
                    else (f"{n} runs that stopped early")
                )
                shown[key] = True
            color = "tab:blue" if run.ok else "tab:red"
            yield run, label, {"color": color, "linewidth": 0.6, "alpha": 0.5}
        else:
            style = {"color": f"C{i % 10}", "linestyle": _STYLES[(i // 10) % 4], "linewidth": 1.1}
            yield run, _label(run), style


def _note(ax: Any, notes: Sequence[str]) -> None:
    """Say on the axis what the drawing changed (clipped, not finite, nothing to draw)."""
    text = "; ".join(dict.fromkeys(n for n in notes if n))
    if text:
        ax.text(
            0.01,
            0.98,
            text,
            transform=ax.transAxes,
            ha="left",
            va="top",
            fontsize="x-small",
            color="tab:red",
            wrap=True,
        )


def _plot(ax: Any, t: Any, values: Any, notes: list[str], *, log: bool = False, **style: Any):
    """Draw one curve with its non-finite and huge samples handled (note appended)."""
    v, note = plottable(values)
    tt, _ = plottable(t)
    if log:
        v = np.abs(v)
        v[v <= 0] = np.nan
    if note:
        notes.append(note)
    if np.isfinite(v).any():
        (ax.semilogy if log else ax.plot)(tt, v, **style)


def _finish(ax: Any, ylabel: str, *, legend: bool = True, notes: Sequence[str] = ()) -> None:
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if not ax.lines and not ax.collections:
        ax.text(0.5, 0.5, "no finite values to draw", transform=ax.transAxes, ha="center")
    _note(ax, notes)
    if legend and ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small", loc="best")


def tracking_figure(
    runs: Sequence[RunResult], title: str, every: Sequence[RunResult] | None = None
) -> Figure:
    """y against y_d (the longest run's y_d, thick grey), one panel per output."""
    n_out = max(r.trajectory.y.shape[1] for r in runs)
    fig, axes = _figure(n_out)
    ref = max(runs, key=lambda r: len(r.trajectory.t)).trajectory
    for j, ax in enumerate(axes):
        notes: list[str] = []
        _plot(
            ax, ref.t, ref.y_d[:, j], notes, color="black", linewidth=2.0, alpha=0.35, label="y_d"
        )
        for run, label, style in _each(runs, every):
            if run.trajectory.y.shape[1] > j:
                _plot(ax, run.trajectory.t, run.trajectory.y[:, j], notes, label=label, **style)
        _finish(ax, f"y{j + 1}, y_d{j + 1}" if n_out > 1 else "y, y_d", notes=notes)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{title}: output and desired output")
    return fig


def error_figure(
    runs: Sequence[RunResult],
    title: str,
    component: int = 0,
    every: Sequence[RunResult] | None = None,
) -> Figure:
    """e_k (top) and |e_k| on a log scale (bottom), every run; the tail shaded."""
    fig, (ax, axlog) = _figure(2)
    name = f"e{component + 1}"
    # zero crossings and an exact e(0) = 0 would pull a log axis down to 1e-300:
    # show ten decades below the largest (finite, drawn) error of all runs
    peaks = [
        np.nanmax(np.abs(plottable(r.trajectory.e[:, component])[0]))
        for r in runs
        if r.trajectory.e.shape[0] and np.isfinite(plottable(r.trajectory.e[:, component])[0]).any()
    ]
    peak = float(max(peaks, default=1.0))
    floor = max(peak, 1e-300) * 1e-10
    notes: list[str] = []
    for run, label, style in _each(runs, every):
        t, e = run.trajectory.t, run.trajectory.e[:, component]
        _plot(ax, t, e, notes, label=label, **style)
        drawn, _ = plottable(e)
        _plot(axlog, t, np.maximum(np.abs(drawn), floor), [], log=True, **style)
    if axlog.lines:
        axlog.set_ylim(bottom=floor)
    _finish(ax, name, notes=notes)
    _finish(axlog, f"|{name}| (log)", legend=False)
    axlog.set_xlabel("t [s]")
    ends = [float(r.trajectory.t[-1]) for r in runs if len(r.trajectory.t)]
    t_end = max(ends) if ends and np.isfinite(max(ends)) else 0.0
    for a in (ax, axlog):
        a.axvspan(0.8 * t_end, t_end, color="grey", alpha=0.08, lw=0)
    fig.suptitle(f"{title}: tracking error {name} (shaded: the last 20 %, the tail)")
    return fig


def _columns_figure(
    runs: Sequence[RunResult],
    title: str,
    field: str,
    names: Sequence[str],
    every: Sequence[RunResult] | None,
    *,
    what: str,
) -> Figure:
    fig, axes = _figure(len(names), height=2.2 if len(names) > 2 else 2.6)
    for j, ax in enumerate(axes):
        notes: list[str] = []
        for run, label, style in _each(runs, every):
            arr = np.asarray(getattr(run.trajectory, field), dtype=float)
            if arr.ndim == 2 and arr.shape[1] > j:
                _plot(
                    ax, run.trajectory.t, arr[:, j], notes, label=label if j == 0 else None, **style
                )
        _finish(ax, names[j], notes=notes, legend=j == 0)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{title}: {what}")
    return fig


def input_figure(
    runs: Sequence[RunResult], title: str, every: Sequence[RunResult] | None = None
) -> Figure:
    """The applied input, one panel per channel, every run."""
    names = runs[0].trajectory.input_names or ("u",)
    return _columns_figure(runs, title, "u", list(names), every, what="control input u")


def state_figure(
    runs: Sequence[RunResult], title: str, every: Sequence[RunResult] | None = None
) -> Figure:
    """Every plant state, one panel each, every run."""
    names = runs[0].trajectory.state_names or tuple(
        f"x{j + 1}" for j in range(runs[0].trajectory.x.shape[1])
    )
    return _columns_figure(runs, title, "x", list(names), every, what="plant states x")


def guard_figure(
    runs: Sequence[RunResult], title: str, every: Sequence[RunResult] | None = None
) -> Figure:
    """|beta_hat| (|det S_hat| for several inputs), the distance of the estimated model
    from its singular set, on a log scale: a run stops SINGULAR where it reaches 0."""
    fig, (ax,) = _figure(1)
    notes: list[str] = []
    for run, label, style in _each(runs, every):
        _plot(ax, run.trajectory.t, run.trajectory.guard, notes, log=True, label=label, **style)
    ax.set_xlabel("t [s]")
    _finish(ax, "|beta_hat| (log)", notes=notes)
    fig.suptitle(f"{title}: beta_hat, the distance to the singular set")
    return fig


def estimate_figure(
    runs: Sequence[RunResult], title: str, every: Sequence[RunResult] | None = None
) -> Figure | None:
    """Each estimate of the adaptive runs with its true value dashed (None: none adaptive)."""
    adaptive = [r for r in runs if r.trajectory.phat.shape[1] > 0]
    if not adaptive:
        return None
    names = adaptive[0].trajectory.parameter_names
    fig, axes = _figure(len(names))
    true = adaptive[0].trajectory.true_parameters
    for j, ax in enumerate(axes):
        notes: list[str] = []
        for run, label, style in _each(adaptive, every or runs):
            _plot(ax, run.trajectory.t, run.trajectory.phat[:, j], notes, label=label, **style)
        if j < len(true) and np.isfinite(true[j]):
            ax.axhline(
                true[j],
                color="black",
                linestyle="--",
                linewidth=1.2,
                label=f"true {names[j]} = {true[j]:g}",
            )
        _finish(ax, f"{names[j]}hat", notes=notes)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{title}: parameter estimates (true values dashed)")
    return fig


def lyapunov_figure(
    runs: Sequence[RunResult], title: str, every: Sequence[RunResult] | None = None
) -> Figure | None:
    """V of the adaptive runs on a log scale (None when no run has a V)."""
    adaptive = [r for r in runs if r.trajectory.V is not None]
    if not adaptive:
        return None
    fig, (ax,) = _figure(1)
    notes: list[str] = []
    for run, label, style in _each(adaptive, every or runs):
        V = np.asarray(run.trajectory.V, dtype=float)
        _plot(ax, run.trajectory.t, np.maximum(V, 1e-300), notes, log=True, label=label, **style)
    ax.set_xlabel("t [s]")
    _finish(ax, "V (log)", notes=notes)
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


def run_figures(runs: Sequence[RunResult], title: str) -> dict[str, Figure]:
    """The overlay figures of a set of runs, by name (see the module docstring).

    Parameters
    ----------
    runs
        The runs, each drawn in the same colour in every figure.
    title
        Prefix of every figure's title.

    Returns
    -------
    dict
        ``tracking``, ``e1``, ``e2`` (when the error has two components), ``u``, ``x``,
        ``beta_hat``, ``phat`` and ``V`` (when some run is adaptive).
    """
    runs = list(runs)
    figs: dict[str, Any] = {
        "tracking": tracking_figure(runs, title, runs),
        "e1": error_figure(runs, title, 0, runs),
    }
    if runs[0].trajectory.e.shape[1] > 1:
        figs["e2"] = error_figure(runs, title, 1, runs)
    figs["u"] = input_figure(runs, title, runs)
    figs["x"] = state_figure(runs, title, runs)
    figs["beta_hat"] = guard_figure(runs, title, runs)
    figs["phat"] = estimate_figure(runs, title, runs)
    figs["V"] = lyapunov_figure(runs, title, runs)
    return {k: v for k, v in figs.items() if v is not None}


def scenario_figures(result: ScenarioResult) -> dict[str, Figure]:
    """Every figure of a scenario result, by name (see the module docstring).

    Parameters
    ----------
    result
        From :func:`adaptrack.scenarios.run_scenario`.

    Returns
    -------
    dict
        :func:`run_figures` of its runs and, with a sweep, ``sensitivity``.
    """
    if getattr(result.scenario, "constrained", False):  # a robot on a constraint
        from ._constrained_figures import constrained_figures

        return constrained_figures(result)
    figs = run_figures(result.runs, result.scenario.name)
    if result.scenario.robot is not None:  # lambda_min(Mhat) in place of beta_hat
        from ._robot_figures import robot_figures

        figs = robot_figures(result, figs)
    sens = sensitivity_figure(result)
    if sens is not None:
        figs["sensitivity"] = sens
    return figs


def figure_png(fig: Figure, *, dpi: int = 110) -> bytes:
    """The figure as a palette PNG (256 colours).

    Line plots have few colours: reducing the antialiased RGBA image to a
    256-colour palette (octree, which keeps rare colours such as a run that
    stopped after a few samples; no dithering) makes the file about 3.5 times
    smaller with no visible change, which keeps the self-contained reports small.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure with an Agg canvas.
    dpi : int, default 110
        Resolution.

    Returns
    -------
    bytes
    """
    from PIL import Image  # matplotlib's own dependency

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    image = Image.open(io.BytesIO(buf.getvalue())).convert("RGB")
    palette = image.quantize(colors=256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
    out = io.BytesIO()
    palette.save(out, format="PNG", optimize=True)
    return out.getvalue()


def figure_svg(fig: Figure) -> str:
    """The figure as SVG text (no external references).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure with an Agg canvas.

    Returns
    -------
    str
    """
    buf = io.StringIO()
    fig.savefig(buf, format="svg")
    return buf.getvalue()


def png_data_uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def save_figure(fig: Figure, folder: Path, name: str) -> bytes:
    """Write ``folder/name.png`` and ``folder/name.svg``; return the PNG bytes.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    folder : pathlib.Path
        Created when missing.
    name : str
        File stem.

    Returns
    -------
    bytes
        The PNG.
    """
    folder.mkdir(parents=True, exist_ok=True)
    png = figure_png(fig)
    (folder / f"{name}.png").write_bytes(png)
    (folder / f"{name}.svg").write_text(figure_svg(fig), encoding="utf-8")
    return png
