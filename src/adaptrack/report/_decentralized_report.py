"""The report section and figures of a decentralized scenario (thesis Ch. 8).

Figures, from each run's series (:class:`~adaptrack.scenarios._decentralized_run.
DecentralizedRunResult`): ``||x(t)||`` against the certified envelope
``sqrt(delta/theta) ||x(0)|| e^{-alpha t}`` and, where the run has it, the envelope as
printed in (8.2.18), one panel per design (log scale); the Lyapunov functions; the tracking
errors of adaptive runs; the ratio of Assumption 8.3.1 along an actuator run.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ._html import _assumptions, _claims, _e, _figure, cites_a_source, table

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..scenarios._decentralized_run import DecentralizedScenarioResult

__all__ = ["decentralized_figures", "decentralized_section"]

_CAPTIONS = {
    "envelope": "||x(t)|| (solid) against the certified envelope sqrt(delta/theta) ||x(0)|| "
    "e^{-alpha t} (dashed, docs/errata.md D3) and the envelope printed in (8.2.18), "
    "(delta/theta) ||x(0)|| e^{-2 alpha t} (dotted), one panel per design",
    "lyapunov": "Lyapunov functions along the runs (log scale)",
    "errors": "tracking errors e1 = y_i - y_di of each subsystem",
    "assumption": "Assumption 8.3.1 along the run: |R_k dtau_k| / sum_j xi_kj ||dx_j|| per "
    "joint (the assumption holds where the ratio is at most 1)",
}
_FLOOR = 1e-14  # log-scale plots: values below are drawn at the floor


def _log_clip(v: np.ndarray) -> np.ndarray:
    """``|v|`` for a log axis: non-finite values dropped, at most 12 decades below the peak."""
    a = np.where(np.isfinite(v), np.abs(v), np.nan)
    top = np.nanmax(a) if np.any(np.isfinite(a)) else 1.0
    return np.maximum(a, max(top * 1e-12, _FLOOR))


def _groups(result: DecentralizedScenarioResult) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = {}
    for r in result.runs:
        out.setdefault(r.group, []).append(r)
    return out


def _axes(rows: int) -> tuple[Figure, list[Any]]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    height = 2.6 * rows + 0.6
    # fixed margins instead of constrained layout: that layout measured every tick label of
    # these many-decade log axes and took most of a scenario's reproduce time
    fig = Figure(figsize=(8.0, height))
    FigureCanvasAgg(fig)
    fig.subplots_adjust(
        left=0.1, right=0.98, top=1 - 0.3 / height, bottom=0.5 / height, hspace=0.45
    )
    return fig, [fig.add_subplot(rows, 1, i + 1) for i in range(rows)]


def _envelope_figure(result: DecentralizedScenarioResult) -> Figure | None:
    groups = {g: runs for g, runs in _groups(result).items() if "norm" in runs[0].series}
    if not groups:
        return None
    fig, axes = _axes(len(groups))
    for ax, (group, runs) in zip(axes, groups.items(), strict=True):
        many = len(runs) > 8
        for k, r in enumerate(runs):
            s = r.series
            colour = f"C{k % 10}"
            t = s["t"]
            ax.semilogy(t, _log_clip(s["norm"]), color=colour, lw=1.2, label=r.label)
            if not many or k == 0:
                ax.semilogy(t, _log_clip(s["envelope"]), "--", color=colour, lw=1)
                if "printed_envelope" in s:
                    ax.semilogy(t, _log_clip(s["printed_envelope"]), ":", color=colour)
        ax.set_title(group, fontsize=9)
        ax.set_ylabel("||x(t)||")
        ax.legend(fontsize=7, ncol=2 if len(runs) > 4 else 1)
    axes[-1].set_xlabel("t [s]")
    return fig


def _series_figure(
    result: DecentralizedScenarioResult, prefix: str, ylabel: str, *, log: bool
) -> Figure | None:
    """One panel per design with the series named ``prefix...`` of each of its runs."""
    groups = {
        g: runs
        for g, runs in _groups(result).items()
        if any(k.startswith(prefix) for k in runs[0].series)
    }
    if not groups:
        return None
    fig, axes = _axes(len(groups))
    for ax, (group, runs) in zip(axes, groups.items(), strict=True):
        lines = [
            (f"{r.label}: {name}" if len(runs) > 1 else name, r.series["t"], v)
            for r in runs
            for name, v in r.series.items()
            if name.startswith(prefix)
        ]
        for k, (name, t, v) in enumerate(lines):
            (ax.semilogy if log else ax.plot)(
                t, _log_clip(v) if log else v, color=f"C{k % 10}", lw=1.1, label=name
            )
        if prefix == "ratio_":
            ax.axhline(1.0, color="k", lw=0.8, ls="--")
        ax.set_title(group, fontsize=9)
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7, ncol=2 if len(lines) > 4 else 1)
    axes[-1].set_xlabel("t [s]")
    return fig


def decentralized_figures(result: DecentralizedScenarioResult) -> dict[str, Figure]:
    """The figures of a decentralized scenario's runs, by name (those the runs support).

    Parameters
    ----------
    result
        From :func:`adaptrack.scenarios.run_scenario` of a decentralized scenario.

    Returns
    -------
    dict
        ``envelope``, ``lyapunov``, ``errors``, ``assumption`` where the runs have the series.
    """
    made = {
        "envelope": _envelope_figure(result),
        "lyapunov": _series_figure(result, "V", "V(t)", log=True),
        "errors": _series_figure(result, "e1_", "e1(t)", log=False),
        "assumption": _series_figure(result, "ratio_", "ratio", log=True),
    }
    return {k: v for k, v in made.items() if v is not None}


_SHOWN = (
    ("alpha", "alpha"),
    ("bound_constant", "sqrt(delta/theta)"),
    ("lyapunov_ok", "V' <= -2 alpha V"),
    ("lyapunov_max_increase", "max (V' + 2 alpha V)/V"),
    ("lyapunov_rate", "Lyapunov rate"),
    ("fitted_rate", "fitted rate"),
    ("envelope_ratio", "max ||x|| / envelope"),
    ("printed_envelope_ratio", "max ||x|| / printed (8.2.18)"),
    ("assumption_ratio", "Assumption 8.3.1 ratio"),
    ("local_lyapunov_ok", "local V_i' <= dV_i/dx_i H_i"),
    ("max_abs_e1_tail", "max |e1| tail"),
    ("max_abs_x", "max |x|"),
)


def _metrics(result: DecentralizedScenarioResult) -> str:
    keys = [(k, h) for k, h in _SHOWN if any(k in r.values for r in result.runs)]
    rows = [
        (
            r.label,
            r.status + (f": {r.reason}" if r.reason and not r.ok else ""),
            *(r.values.get(k) for k, _ in keys),
            r.seconds,
        )
        for r in result.runs
    ]
    head = ("run", "status", *(h for _, h in keys), "time [s]")
    return table(head, rows, numeric=set(range(2, len(head))))


def decentralized_section(
    result: DecentralizedScenarioResult, figures: Mapping[str, bytes], *, level: int = 2
) -> str:
    """The HTML of one decentralized scenario: description, choices, claims, numbers, figures.

    Parameters
    ----------
    result
        The scenario's result.
    figures
        PNG bytes by figure name (:func:`decentralized_figures`, saved).
    level
        Heading level of the section title.

    Returns
    -------
    str
        HTML.
    """
    s = result.scenario
    h, h3 = f"h{level}", f"h{level + 1}"
    designs = table(
        ("design", "options", "runs"),
        [
            (
                d.label,
                ", ".join(f"{k} = {v}" for k, v in d.options.items()),
                len(s.run_labels[d.label]),
            )
            for d in s.designs
        ],
    )
    out = [
        f'<section class="scenario" id="{_e(s.name)}"><details class="scenario" open>',
        f"<summary><{h}>{_e(s.title)}</{h}></summary>",
        f"<p><b>Scenario</b> <code>{_e(s.name)}</code> (decentralized, problem "
        f"<code>{_e(s.problem)}</code>)"
        + (f"; <b>source</b>: {_e(s.source)}" if cites_a_source(result) else "")  # type: ignore[arg-type]
        + "</p>",
    ]
    if s.quick:
        out.append(
            '<p class="quick">Quick mode: the runs were shortened for a smoke test; the '
            "verdicts below are not the reproduction.</p>"
        )
    setup = ", ".join(f"{k} = {v}" for k, v in s.settings.items())
    out += [
        f"<p>{_e(s.description)}</p>".replace("\n", " "),
        f"<{h3}>Settings</{h3}>",
        f"<p>{_e(setup)}; t_final = {s.t_final:g} s on {s.n_points} points"
        + (f", x(0) = {_e(list(s.x0))}" if s.x0 else "")
        + ".</p>",
        designs,
        f"<{h3}>Settings the source does not give, and what we chose</{h3}>",
        _assumptions(result),  # type: ignore[arg-type]
        f"<{h3}>Claims and verdicts</{h3}>",
        _claims(result),  # type: ignore[arg-type]
        f"<{h3}>Numbers</{h3}>",
        _metrics(result),
        f"<{h3}>Figures</{h3}>",
    ]
    for name, caption in _CAPTIONS.items():
        if name in figures:
            out.append(_figure(figures[name], f"{s.name}: {caption}"))
    out.append("</details></section>")
    return "\n".join(out)
