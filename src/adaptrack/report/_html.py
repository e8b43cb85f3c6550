"""Self-contained HTML: one document, inline CSS, figures as base64 PNG data URIs.

Nothing in the output refers to another file or to the network, so the report
can be mailed or archived as one file. Every text from a scenario file is
escaped.
"""

from __future__ import annotations

import html
import json
from collections.abc import Iterable, Mapping, Sequence
from collections.abc import Set as AbstractSet
from typing import TYPE_CHECKING, Any

from ._figures import png_data_uri

if TYPE_CHECKING:
    from ..scenarios import ScenarioResult

__all__ = ["claim_anchor", "html_document", "scenario_section", "verdict_counts"]

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto;
       max-width: 72em; padding: 0 1em; color: #222; line-height: 1.45; }
h1 { border-bottom: 2px solid #444; padding-bottom: .2em; }
h2 { border-bottom: 1px solid #999; margin-top: 2.5em; }
table { border-collapse: collapse; margin: .8em 0; font-size: .9em; }
th, td { border: 1px solid #bbb; padding: .25em .55em; vertical-align: top; text-align: left; }
th { background: #eee; }
td.num { text-align: right; font-family: ui-monospace, monospace; white-space: nowrap; }
.verdict { font-weight: bold; padding: .1em .45em; border-radius: .3em; white-space: nowrap; }
.holds { background: #d7f0d4; color: #185c12; }
.does-not-hold { background: #f8d3d0; color: #8a1b12; }
.ambiguous { background: #fbeec2; color: #6d5300; }
.not-checked { background: #e4e4e4; color: #444; }
.note { background: #f4f4f4; border-left: 4px solid #888; padding: .5em 1em; }
.quick { background: #fbeec2; border-left: 4px solid #c49a00; padding: .5em 1em; }
pre { background: #f7f7f7; padding: .6em; overflow-x: auto; font-size: .85em; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
code { font-size: .92em; }
table.sortable th { cursor: pointer; user-select: none; }
table.sortable th[aria-sort="ascending"]::after { content: " \\25B2"; font-size: .7em; }
table.sortable th[aria-sort="descending"]::after { content: " \\25BC"; font-size: .7em; }
.filters { position: sticky; top: 0; background: #fff; padding: .4em 0; z-index: 1;
           border-bottom: 1px solid #ddd; }
.filters label { margin-right: 1em; white-space: nowrap; }
tr.filtered { display: none; }
details.scenario > summary { cursor: pointer; list-style-position: outside; }
details.scenario > summary h2 { display: inline; border: none; }
section.scenario { border-bottom: 1px solid #999; margin-top: 2.5em; }
figcaption { font-size: .9em; color: #444; }
:target { outline: 2px solid #c49a00; }
@media print {
  body { max-width: none; margin: 0; font-size: 10pt; }
  .filters, .no-print { display: none; }
  tr.filtered { display: table-row; }
  details.scenario > summary { list-style: none; }
  figure, table { break-inside: avoid; }
  h2, h3 { break-after: avoid; }
  a { color: inherit; text-decoration: none; }
}
"""

# Plain script, no external code: sortable tables, the verdict filter, and opening the
# collapsed section that holds the target of an in-page link (and every section to print).
_SCRIPT = """
(function () {
  "use strict";
  function cellValue(row, i) {
    var cell = row.cells[i];
    var text = cell ? (cell.getAttribute("data-sort") || cell.textContent).trim() : "";
    var num = parseFloat(text.replace(/[\u2212]/g, "-"));
    return isNaN(num) || !/^[-+\u2212]?[0-9.]/.test(text) ? [1, text.toLowerCase()] : [0, num];
  }
  function sortBy(table, th, i) {
    var asc = th.getAttribute("aria-sort") !== "ascending";
    table.querySelectorAll("th").forEach(function (h) { h.removeAttribute("aria-sort"); });
    th.setAttribute("aria-sort", asc ? "ascending" : "descending");
    var body = table.tBodies[0];
    var rows = Array.prototype.slice.call(body.rows);
    rows.sort(function (a, b) {
      var x = cellValue(a, i), y = cellValue(b, i);
      var c = x[0] - y[0] || (x[1] < y[1] ? -1 : x[1] > y[1] ? 1 : 0);
      return asc ? c : -c;
    });
    rows.forEach(function (r) { body.appendChild(r); });
  }
  document.querySelectorAll("table.sortable").forEach(function (table) {
    table.querySelectorAll("thead th").forEach(function (th, i) {
      th.title = "sort by this column";
      th.addEventListener("click", function () { sortBy(table, th, i); });
    });
  });
  function applyFilter() {
    var shown = {};
    document.querySelectorAll("input[data-verdict-filter]").forEach(function (box) {
      shown[box.getAttribute("data-verdict-filter")] = box.checked;
    });
    document.querySelectorAll("tr[data-verdict]").forEach(function (row) {
      var visible = shown[row.getAttribute("data-verdict")] !== false;
      row.classList.toggle("filtered", !visible);
    });
  }
  document.querySelectorAll("input[data-verdict-filter]").forEach(function (box) {
    box.addEventListener("change", applyFilter);
  });
  function openTarget() {
    var id = decodeURIComponent(location.hash.slice(1));
    var el = id && document.getElementById(id);
    for (var p = el; p; p = p.parentElement) {
      if (p.tagName === "DETAILS") { p.open = true; }
    }
    if (el) { el.scrollIntoView(); }
  }
  window.addEventListener("hashchange", openTarget);
  window.addEventListener("beforeprint", function () {
    document.querySelectorAll("details").forEach(function (d) { d.open = true; });
  });
  applyFilter();
  openTarget();
})();
"""


def _e(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _num(value: Any) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int | float):
        return f"{value:.4g}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_num(v) for v in value) + "]"
    return _e(value)


def table(
    header: Sequence[str],
    rows: Iterable[Sequence[Any]],
    *,
    numeric: AbstractSet[int] = frozenset(),
    raw: AbstractSet[int] = frozenset(),
    sortable: bool = False,
    row_attrs: Sequence[Mapping[str, str]] | None = None,
) -> str:
    """An HTML table; columns in ``numeric`` are formatted as numbers, ``raw`` as HTML.

    ``sortable`` lets the reader sort by a column (a click on its header);
    ``row_attrs[i]`` are HTML attributes of row i (an ``id``, ``data-verdict``).
    """
    cls = ' class="sortable"' if sortable else ""
    out = [f"<table{cls}><thead><tr>", *(f"<th>{_e(h)}</th>" for h in header)]
    out.append("</tr></thead><tbody>")
    for k, row in enumerate(rows):
        attrs = row_attrs[k] if row_attrs is not None else {}
        out.append("<tr" + "".join(f' {a}="{_e(v)}"' for a, v in attrs.items()) + ">")
        for i, cell in enumerate(row):
            if i in raw:
                out.append(f"<td>{cell}</td>")
            elif i in numeric:
                out.append(f'<td class="num">{_num(cell)}</td>')
            else:
                out.append(f"<td>{_e(cell)}</td>")
        out.append("</tr>")
    out.append("</tbody></table>")
    return "".join(out)


def badge(verdict: str) -> str:
    """A verdict as a coloured label (its CSS class is the verdict with dashes)."""
    return f'<span class="verdict {str(verdict).replace(" ", "-")}">{_e(verdict)}</span>'


def verdict_counts(results: Sequence[ScenarioResult]) -> dict[str, dict[str, int]]:
    """``{role: {verdict: count}}`` over every claim of the results (every role and
    verdict present, zeros included, in the order of the enums).

    Parameters
    ----------
    results
        Scenario results.

    Returns
    -------
    dict
        Counts by role, then by verdict (string values of ``Role`` and ``Verdict``).
    """
    from ..scenarios import Role, Verdict

    counts = {str(r): {str(v): 0 for v in Verdict} for r in Role}
    for r in results:
        for c in r.claims:
            counts[str(c.claim.role)][str(c.verdict)] += 1
    return counts


def cites_a_source(result: ScenarioResult) -> bool:
    """Whether the scenario cites a source (the thesis, for the bundled ones): only then
    does the report speak of what the source says or does not give."""
    return bool(result.scenario.source.strip())


def _options(opts: Mapping[str, Any]) -> str:
    return ", ".join(f"{k} = {json.dumps(v)}" for k, v in opts.items())


def _settings(result: ScenarioResult) -> str:
    s = result.scenario
    sim = s.simulation
    plant = s.plant
    true = ", ".join(
        f"{p} = {v:g}" for p, v in zip(plant.parameter_symbols, plant.true_values, strict=True)
    )
    rows = [
        (
            "plant",
            f"{plant.name} — {plant.title}"
            + (f" (file {s.plant_file})" if s.plant_file else " (bundled)"),
        ),
        ("true parameters", true or "none"),
        ("reference", "; ".join(r.describe() for r in s.reference)),
        ("time span / output grid", f"t in [0, {sim.t_final:g}] s, {sim.n_points} points"),
        (
            "solver",
            f"rtol = {sim.rtol:g}, atol = {sim.atol:g}"
            + (f", max_step = {sim.max_step:g}" if sim.max_step else ""),
        ),
        ("x(0)", "(" + ", ".join(f"{v:g}" for v in sim.x0) + ")"),
        (
            "sampling / saturation",
            f"Ts = {sim.Ts:g}"
            + (" (continuous)" if not sim.Ts else "")
            + f"; u in [{sim.u_min if sim.u_min is not None else '-inf'}, "
            f"{sim.u_max if sim.u_max is not None else 'inf'}]",
        ),
    ]
    designs = [(d.label, d.method, _options(d.options)) for d in s.designs]
    return (
        table(("setting", "value"), rows)
        + "<h4>Designs</h4>"
        + table(("run", "method", "options"), designs)
        + guidance_table(result.runs)
    )


def _numbers_text(values: Any) -> str:
    """``[1, 0.25]`` or ``[[2, 0], [0, 2]]`` with 4 significant digits."""
    if getattr(values, "ndim", 1) == 2:
        return "[" + ", ".join(_numbers_text(row) for row in values) + "]"
    return "[" + ", ".join(f"{float(v):.4g}" for v in values) + "]"


def guidance_table(runs: Sequence[Any]) -> str:
    """The adaptation gain W of each adaptive run and the suggested starting W (HTML).

    Parameters
    ----------
    runs : sequence of RunResult
        Runs of a scenario; those without ``guidance`` (not adaptive) are left out.

    Returns
    -------
    str
        ``<h4>Adaptation gains</h4>`` and a table, or ``""`` when no run is adaptive.
    """
    rows = []
    for r in runs:
        g = getattr(r, "guidance", None)
        if g is None:
            continue
        rows.append(
            (
                r.label,
                ", ".join(g.estimate_names),
                _numbers_text(g.adaptation_gain),
                _numbers_text(g.tau_rms),
                "none" if g.suggested is None else _numbers_text(g.suggested.diagonal()),
                f"T_a = {g.adaptation_time:.3g} s, Delta = {_numbers_text(g.uncertainty)}"
                + (f"; {g.note}" if g.note else ""),
            )
        )
    if not rows:
        return ""
    return (
        "<h4>Adaptation gains</h4><p>W of phat' = W tau as the run used it; tau measured "
        "along the nominal run (W = 0: the estimates stay at phat(0)); suggested W_jj = "
        "Delta_j / (T_a RMS tau_j), the rule of docs/synthesis.md: a starting point for a "
        "first try, not a guarantee.</p>"
        + table(
            ("run", "estimates", "W", "RMS tau (nominal)", "suggested diag W", "rule inputs"),
            rows,
        )
    )


def _assumptions(result: ScenarioResult) -> str:
    items = result.scenario.assumptions
    if not items:
        if cites_a_source(result):
            return "<p>The source gives every setting this scenario uses.</p>"
        return "<p>The scenario lists no choices.</p>"
    return table(
        ("setting", "what we chose", "why"), [(a.setting, a.value, a.reason) for a in items]
    )


def _metrics(result: ScenarioResult) -> str:
    rows = []
    for r in result.runs:
        m, ly = r.metrics, r.lyapunov
        rows.append(
            (
                r.label,
                r.spec.method,
                m.status + (f": {m.status_reason}" if m.status_reason else ""),
                m.rms_e1,
                m.rms_e1_tail,
                m.max_abs_e1_tail,
                r.extra.get("max_abs_e2_tail"),
                m.control_effort,
                m.final_phat or None,
                m.true_p or None,
                ly.max_increase if ly.checked else None,
                (ly.ok if ly.checked else None),
                r.seconds,
            )
        )
    head = (
        "run",
        "design",
        "status",
        "RMS e1",
        "RMS e1 tail",
        "max |e1| tail",
        "max |e2| tail",
        "∫u² dt",
        "phat(T)",
        "true p",
        "V max rise",
        "V ok",
        "time [s]",
    )
    return table(head, rows, numeric=set(range(3, 13)), sortable=True)


_ROLE_NAMES = {
    "thesis": "the thesis's claim",
    "variant": "a thesis claim at a setting that is not the thesis's",
    "adaptrack": "adaptrack's own check or record, not a thesis claim",
}


def _claims(result: ScenarioResult) -> str:
    cites = cites_a_source(result)
    rows = []
    for c in result.claims:
        check = json.dumps(c.claim.check.raw)
        role = str(c.claim.role)
        rows.append(
            (
                f"<code>{_e(c.claim.id)}</code>"
                + (f"<br><small>{_e(_ROLE_NAMES.get(role, role))}</small>" if cites else ""),
                f"“{_e(c.claim.text)}”<br><small>{_e(c.claim.source)}</small>",
                f"<code>{_e(check)}</code>",
                badge(c.verdict),
                _e(c.summary),
            )
        )
    said = "the sentence and where it is from" if cites else "the claim"
    attrs = [
        {"id": claim_anchor(result.scenario.name, c.claim.id), "data-verdict": str(c.verdict)}
        for c in result.claims
    ]
    return table(
        ("claim", said, "check", "verdict", "the numbers"),
        rows,
        raw={0, 1, 2, 3, 4},
        row_attrs=attrs,
    )


def claim_anchor(scenario: str, claim: str) -> str:
    """The in-page id of a claim's row in its scenario's section."""
    return f"claim-{scenario}-{claim}"


def _sensitivity(result: ScenarioResult, figures: Mapping[str, bytes]) -> str:
    if not result.sensitivity:
        return ""
    sens = result.scenario.sensitivity
    assert sens is not None  # a result with sweep points comes from a scenario with a sweep
    ids = list(sens.claims)
    rows = []
    for p in result.sensitivity:
        m = p.run.metrics
        rows.append(
            (
                p.Gamma,
                p.P0_scale,
                m.status,
                m.rms_e1_tail,
                m.max_abs_e1_tail,
                p.run.extra.get("max_abs_e2_tail"),
                m.final_phat,
                *(badge(p.verdicts[i]) for i in ids),
            )
        )
    n = 7
    out = [
        "<h3>Sensitivity to the settings the thesis does not give</h3>"
        if cites_a_source(result)
        else "<h3>Sensitivity to Gamma and P1(0)</h3>",
        f"<p>The design <code>{_e(sens.design)}</code> re-run with Gamma = each value times I "
        "and P1(0) = each scale times the chosen P1(0); the other settings as above. The last "
        "columns give each claim's verdict when this run replaces the chosen one.</p>",
        table(
            (
                "Gamma",
                "P1(0) scale",
                "status",
                "RMS e1 tail",
                "max |e1| tail",
                "max |e2| tail",
                "phat(T)",
                *ids,
            ),
            rows,
            numeric={0, 1, 3, 4, 5, 6},
            raw=set(range(n, n + len(ids))),
            sortable=True,
        ),
    ]
    if "sensitivity" in figures:
        out.append(_figure(figures["sensitivity"], figure_caption(result, "sensitivity")))
    return "".join(out)


def _figure(png: bytes, caption: str) -> str:
    return (
        f'<figure><img alt="{_e(caption)}" src="{png_data_uri(png)}">'
        f"<figcaption>{_e(caption)}</figcaption></figure>"
    )


_CAPTIONS = {
    "tracking": "output y and desired output y_d, every run",
    "e1": "tracking error e1 = y - y_d (top) and |e1| on a log scale (bottom), every run",
    "e2": "second error component e2 (velocity error when yhat2 = x2), every run",
    "u": "control input u, every run",
    "x": "plant states, every run",
    "beta_hat": "|beta_hat|, the distance of the estimated model to its singular set (log scale)",
    "mhat": "lambda_min(Mhat(q)), the smallest eigenvalue of the estimated inertia matrix (log)",
    "phat": "parameter estimates of the adaptive runs, true values dashed",
    "V": "Lyapunov function V of the adaptive runs (log scale); it must not increase",
    "sensitivity": "tail RMS of e1 over the sweep",
}


def figure_caption(result: ScenarioResult, name: str) -> str:
    """The caption of report figure ``name`` of a scenario, with the source's figure
    number where the scenario file names it (``[thesis_figures]``)."""
    s = result.scenario
    cited = dict(getattr(s, "thesis_figures", ())).get(name)  # constrained: none
    text = f"{s.name}: {_CAPTIONS.get(name, name)}"
    if cited and cites_a_source(result):
        return f"{text} (redraws thesis {cited})"
    return text


def scenario_section(
    result: ScenarioResult, figures: Mapping[str, bytes], *, level: int = 2
) -> str:
    """The HTML of one scenario, collapsible: description, settings, choices, claims,
    metrics, figures."""
    s = result.scenario
    h, h3 = f"h{level}", f"h{level + 1}"
    out = [
        f'<section class="scenario" id="{_e(s.name)}"><details class="scenario" open>',
        f"<summary><{h}>{_e(s.title)}</{h}></summary>",
        f"<p><b>Scenario</b> <code>{_e(s.name)}</code>"
        + (f"; <b>source</b>: {_e(s.source)}" if cites_a_source(result) else "")
        + "</p>",
    ]
    if s.quick:
        out.append(
            '<p class="quick">Quick mode: the runs were shortened for a smoke test '
            "(t_final and the sweep cut); the verdicts below are not the reproduction."
            "</p>"
        )
    out += [
        f"<p>{_e(s.description)}</p>".replace("\n", " "),
        f"<{h3}>Settings</{h3}>",
        _settings(result),
        (
            f"<{h3}>Settings the source does not give, and what we chose</{h3}>"
            if cites_a_source(result)
            else f"<{h3}>Choices</{h3}>"
        ),
        _assumptions(result),
        f"<{h3}>Claims and verdicts</{h3}>",
        _claims(result),
        f"<{h3}>Metrics</{h3}>",
        "<p>Tail = the last 20 % of the run. ∫u² dt is the control effort.</p>",
        _metrics(result),
        f"<{h3}>Figures</{h3}>",
    ]
    for name in _CAPTIONS:
        if name in figures and name != "sensitivity":  # drawn with its sweep table
            out.append(_figure(figures[name], figure_caption(result, name)))
    out.append(_sensitivity(result, figures))
    out.append("</details></section>")
    return "\n".join(out)


def html_document(title: str, body: Sequence[str], *, intro: str = "") -> str:
    """A complete HTML page with the inline style sheet."""
    return "\n".join(
        [
            "<!DOCTYPE html>",
            '<html lang="en"><head><meta charset="utf-8">',
            f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>",
            f"<h1>{_e(title)}</h1>",
            intro,
            *body,
            f"<script>{_SCRIPT}</script>",
            "</body></html>",
            "",
        ]
    )
