"""The rho-mu plane (thesis Figs. 7.4.2-7.4.4) of a :class:`~adaptrack.analysis.CombinedRobustness`.

matplotlib is imported inside the function only, and the figure is attached to
an Agg canvas (no pyplot), as for every figure of the report layer.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..analysis import CombinedRobustness

__all__ = ["robustness_figure"]


def robustness_figure(result: CombinedRobustness, *, title: str = "") -> Figure:
    """Draw the rho-mu plane: rho(mu), rho0, mu_b, mu_c, the region Omega and the radius.

    Drawn on the result's grid: the Patel-Toda curve rho(mu) (7.4.6) with the
    stability robustness region Omega under it (Fig. 7.4.4; up to mu_c, or to
    the end of the grid when mu_c is infinite), the level rho0 and the 90 %
    level that defines mu_b (Fig. 7.4.3), the lines mu = mu_b and mu = mu_c
    (when inside the grid), J_b and J_c (7.4.10)-(7.4.11) in the legend, and,
    beyond the thesis, the exact complex stability radius (dashed), which is
    never below rho.

    Parameters
    ----------
    result
        The output of :func:`~adaptrack.analysis.combined_robustness`.
    title
        Axes title (default: none).

    Returns
    -------
    matplotlib.figure.Figure
        One axes, mu horizontal and rho vertical (the thesis's rho-mu plane).

    Examples
    --------
    >>> from adaptrack.analysis import combined_robustness
    >>> fig = robustness_figure(combined_robustness(-1.0, 1.0, 0.0, -1.0, n_grid=21))
    >>> [t.get_text() for t in fig.axes[0].get_legend().get_texts()][:2]
    ['rho(mu), Patel-Toda bound (7.4.6)', 'complex stability radius']
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    def num(v: float) -> str:
        return "inf" if math.isinf(v) else f"{v:.4g}"

    fig = Figure(figsize=(7.0, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    mu, rho = result.mu, result.rho
    ax.plot(mu, rho, color="C0", linewidth=1.6, label="rho(mu), Patel-Toda bound (7.4.6)")
    ax.plot(
        mu,
        result.stability_radius,
        color="C1",
        linestyle="--",
        linewidth=1.3,
        label="complex stability radius",
    )
    inside = mu <= min(result.mu_c, result.mu_max)
    ax.fill_between(
        mu[inside],
        0.0,
        rho[inside],
        color="C0",
        alpha=0.15,
        label=f"Omega: J_c = {num(result.J_c)} (7.4.11)",
    )
    ax.axhline(result.rho0, color="0.4", linestyle=":", linewidth=1.0)
    ax.annotate(
        f"rho0 = {num(result.rho0)}",
        (0.5 * mu[-1], result.rho0),
        xytext=(0, 3),
        textcoords="offset points",
        ha="center",
        va="bottom",
    )
    if result.mu_b <= result.mu_max:
        ax.axvline(
            result.mu_b,
            color="C2",
            linestyle="-.",
            linewidth=1.0,
            label=f"mu_b = {num(result.mu_b)} (0.9 rho0), J_b = {num(result.J_b)} (7.4.10)",
        )
        ax.plot([result.mu_b], [0.9 * result.rho0], "o", color="C2", markersize=4)
    if result.mu_c <= result.mu_max:
        ax.axvline(
            result.mu_c,
            color="C3",
            linestyle="-.",
            linewidth=1.0,
            label=f"mu_c = {num(result.mu_c)}",
        )
    ax.set_xlim(0.0, float(mu[-1]))
    # headroom for the rho0 label above the highest curve
    ax.set_ylim(0.0, 1.12 * max(float(rho.max()), float(result.stability_radius.max())))
    ax.set_xlabel("mu (dynamic uncertainty)")
    ax.set_ylabel("rho (tolerated ||Delta A||)")
    if title:
        ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return fig
