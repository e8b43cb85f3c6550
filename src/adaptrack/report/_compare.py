"""The written comparison of a scenario's designs: table, overlay figures, one HTML page.

:func:`adaptrack.scenarios.compare` runs the designs and returns a
:class:`~adaptrack.scenarios.Comparison` (one row of metrics per run);
:func:`write_comparison` writes, into its folder ``<out_dir>/<scenario>-compare/``::

    comparison.json    {"scenario", ..., "columns", "runs": [row, ...], "claims", "figures"}
    comparison.md      the table in Markdown
    compare.html       one self-contained page (figures embedded as base64 PNG)
    figures/<name>.png|svg   tracking (y against y_d), e1, u, x, beta_hat, phat (when a
                       run is adaptive): every run on shared axes, one colour per run
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..scenarios._compare import TABLE_COLUMNS
from ._figures import (
    error_figure,
    estimate_figure,
    guard_figure,
    input_figure,
    save_figure,
    state_figure,
    tracking_figure,
)
from ._html import _e, badge, guidance_table, html_document, table

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..scenarios import Comparison

__all__ = ["comparison_figures", "write_comparison"]


def comparison_figures(comp: Comparison) -> dict[str, Figure]:
    """The overlay figures of a comparison, by name.

    Parameters
    ----------
    comp : Comparison
        From :func:`adaptrack.scenarios.compare`.

    Returns
    -------
    dict
        ``tracking`` (y against y_d), ``e1`` (with a log panel of |e1|), ``u``, ``x``,
        ``beta_hat`` and, when a run is adaptive, ``phat``; every run keeps its colour
        in every figure.
    """
    runs, title = list(comp.runs), comp.scenario.name
    figs: dict[str, Any] = {
        "tracking": tracking_figure(runs, f"{title}: every controller", runs),
        "e1": error_figure(runs, f"{title}: every controller", 0, runs),
        "u": input_figure(runs, f"{title}: every controller", runs),
        "x": state_figure(runs, f"{title}: every controller", runs),
        "beta_hat": guard_figure(runs, f"{title}: every controller", runs),
        "phat": estimate_figure(runs, f"{title}: every controller", runs),
    }
    return {k: v for k, v in figs.items() if v is not None}


def _page(comp: Comparison, pngs: dict[str, bytes]) -> str:
    from ._figures import png_data_uri

    rows = [[r[k] for k in TABLE_COLUMNS] for r in comp.rows]
    metrics = table(TABLE_COLUMNS, rows, numeric=set(range(3, len(TABLE_COLUMNS))))
    body = [
        f"<p>Scenario <code>{_e(comp.scenario.name)}</code>"
        f"{' (quick)' if comp.scenario.quick else ''}; tail = the last 20 % of the run; "
        "a run that stopped early is measured up to where it stopped.</p>",
        "<h2>Metrics</h2>",
        metrics,
        guidance_table(comp.result.runs),
    ]
    if comp.result.claims:
        claims = [
            (
                f"<code>{_e(c.claim.id)}</code>",
                _e(str(c.claim.role)),
                badge(c.verdict),
                _e(c.summary),
            )
            for c in comp.result.claims
        ]
        body += [
            "<h2>Claims</h2>",
            table(("claim", "role", "verdict", "numbers"), claims, raw={0, 1, 2, 3}),
        ]
    body.append("<h2>Figures</h2>")
    body += [
        f'<figure><img alt="{_e(name)}" src="{png_data_uri(png)}">'
        f"<figcaption>{_e(name)}</figcaption></figure>"
        for name, png in pngs.items()
    ]
    return html_document(f"Comparison: {comp.scenario.title}", body)


def write_comparison(comp: Comparison, folder: str | Path | None = None) -> Path:
    """Write comparison.json, comparison.md, the figures and compare.html.

    Parameters
    ----------
    comp : Comparison
        From :func:`adaptrack.scenarios.compare`.
    folder : str or pathlib.Path, optional
        Default ``comp.out_dir`` (set when ``compare`` was given ``out_dir``).

    Returns
    -------
    pathlib.Path
        The path of ``compare.html``.
    """
    from ..scenarios._output import dump_json

    out = Path(folder) if folder is not None else comp.out_dir
    if out is None:
        raise ValueError("the comparison has no out_dir; pass folder=")
    out.mkdir(parents=True, exist_ok=True)
    figs = comparison_figures(comp)
    pngs = {name: save_figure(fig, out / "figures", name) for name, fig in figs.items()}
    dump_json(out / "comparison.json", comp.to_json(figures=tuple(pngs)))
    (out / "comparison.md").write_text(comp.to_markdown(), encoding="utf-8")
    path = out / "compare.html"
    path.write_text(_page(comp, pngs), encoding="utf-8")
    return path
