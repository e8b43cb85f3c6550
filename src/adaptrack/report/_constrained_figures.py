"""Figures of a constrained-robot scenario (§6.4, §7.6), drawn like the plant scenarios'.

- ``cartesian``  the tool's path p(t) against the desired path on the constraint (Fig. 6.4.1),
- ``position_error`` the Cartesian errors p - p_d (Fig. 6.4.4),
- ``force``      the contact force lambda against lambda_d, and |lambda - lambda_d| on a log
  scale (Figs. 6.4.5, 7.6.5),
- ``phat``       the estimates with their true values dashed (Figs. 6.4.6, 7.6.12),
- ``u``          the joint (motor) torques (Figs. 6.4.7, 7.6.11),
- ``drift``      |phi| and |J q'| on a log scale (how well the DAE keeps the constraint),
- ``V``          the Lyapunov function of the adaptive runs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ._figures import (
    _each,
    _figure,
    _finish,
    _plot,
    estimate_figure,
    input_figure,
    lyapunov_figure,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..scenarios import ScenarioResult

__all__ = ["constrained_figures"]


def _col(run: Any, name: str) -> np.ndarray:
    t = run.trajectory
    return t.y[:, t.output_names.index(name)]


def _cartesian(runs: list[Any], title: str) -> Figure:
    fig, (ax,) = _figure(1, height=5.0, width=6.0)
    notes: list[str] = []
    first = runs[0].trajectory
    ax.plot(
        first.y_d[:, 0],
        first.y_d[:, 1],
        color="black",
        linewidth=3,
        alpha=0.3,
        label="desired path",
    )
    for run, label, style in _each(runs):
        _plot(ax, _col(run, "px"), _col(run, "py"), notes, label=label, **style)
    ax.set_xlabel("x [m]")
    ax.set_aspect("equal", adjustable="datalim")
    _finish(ax, "y [m]", notes=notes)
    fig.suptitle(f"{title}: tool path on the constraint")
    return fig


def _position_error(runs: list[Any], title: str) -> Figure:
    fig, axes = _figure(2)
    for j, (ax, name) in enumerate(zip(axes, ("x", "y"), strict=True)):
        notes: list[str] = []
        for run, label, style in _each(runs):
            _plot(ax, run.trajectory.t, run.trajectory.e[:, j], notes, label=label, **style)
        _finish(ax, f"{name} - {name}_d [m]", notes=notes)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{title}: position tracking errors")
    return fig


def _force(runs: list[Any], title: str) -> Figure:
    fig, axes = _figure(2)
    notes: list[str] = []
    lam_d = runs[0].trajectory.y_d[:, runs[0].trajectory.output_names.index("lambda1")]
    axes[0].plot(runs[0].trajectory.t, lam_d, color="black", linestyle="--", label="lambda_d")
    for run, label, style in _each(runs):
        _plot(axes[0], run.trajectory.t, _col(run, "lambda1"), notes, label=label, **style)
    _finish(axes[0], "lambda [N]", notes=notes)
    notes = []
    for run, label, style in _each(runs):
        err = _col(run, "lambda1") - lam_d[: len(run.trajectory.t)]
        _plot(axes[1], run.trajectory.t, err, notes, log=True, label=label, **style)
    _finish(axes[1], "|lambda - lambda_d| [N]", legend=False, notes=notes)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{title}: contact force (normal force on the tool)")
    return fig


def _drift(runs: list[Any], title: str) -> Figure:
    fig, axes = _figure(2)
    for ax, name, what in ((axes[0], "phi1", "|phi|"), (axes[1], "Jqd1", "|J q'|")):
        notes: list[str] = []
        for run, label, style in _each(runs):
            _plot(ax, run.trajectory.t, _col(run, name), notes, log=True, label=label, **style)
        _finish(ax, what, legend=ax is axes[0], notes=notes)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{title}: constraint drift")
    return fig


def constrained_figures(result: ScenarioResult) -> dict[str, Figure]:
    """Every figure of a constrained scenario's result, by name (module docstring).

    Parameters
    ----------
    result
        From :func:`adaptrack.scenarios.run_scenario` on a constrained scenario.

    Returns
    -------
    dict
        ``cartesian`` (with a surface constraint), ``position_error``, ``force``,
        ``phat`` and ``V`` (adaptive runs), ``u``, ``drift``.
    """
    runs, title = list(result.runs), result.scenario.name
    figs: dict[str, Any] = {}
    if "px" in runs[0].trajectory.output_names:
        figs["cartesian"] = _cartesian(runs, title)
        figs["position_error"] = _position_error(runs, title)
    figs["force"] = _force(runs, title)
    figs["phat"] = estimate_figure(runs, title, runs)
    figs["u"] = input_figure(runs, title, runs)
    figs["drift"] = _drift(runs, title)
    figs["V"] = lyapunov_figure(runs, title, runs)
    return {k: v for k, v in figs.items() if v is not None}
