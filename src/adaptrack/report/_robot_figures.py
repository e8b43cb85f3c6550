"""Figures of robot scenarios (``robot = ...``): the estimated inertia matrix's margin.

A robot run's ``guard`` is ``lambda_min(Mhat(q))``, the smallest eigenvalue of the
estimated inertia matrix (computed torque and Craig et al.; Slotine-Li never inverts
Mhat and records 1), not beta_hat: :func:`robot_figures` puts the ``mhat`` figure in
place of ``beta_hat``. Joint tracking and the estimates are the common figures
(``tracking``, ``phat``), with one panel per joint.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..scenarios import ScenarioResult

__all__ = ["robot_figures"]


def robot_figures(result: ScenarioResult, figures: Mapping[str, Figure]) -> dict[str, Figure]:
    """``figures`` with ``beta_hat`` replaced by ``mhat`` (lambda_min(Mhat(q)), log scale).

    Parameters
    ----------
    result
        A robot scenario's result.
    figures
        Its common figures (:func:`adaptrack.report._figures.run_figures`).

    Returns
    -------
    dict
    """
    from ._figures import _each, _figure, _finish, _plot

    out = {k: v for k, v in figures.items() if k != "beta_hat"}
    runs = [r for r in result.runs if r.spec.method != "slotine_li"]
    if not runs:
        return out
    fig, (ax,) = _figure(1)
    notes: list[str] = []
    style: Any
    for run, label, style in _each(runs, result.runs):
        _plot(ax, run.trajectory.t, run.trajectory.guard, notes, log=True, label=label, **style)
    ax.set_xlabel("t [s]")
    _finish(ax, "lambda_min(Mhat) (log)", notes=notes)
    fig.suptitle(f"{result.scenario.name}: smallest eigenvalue of the estimated inertia matrix")
    out["mhat"] = fig
    return out
