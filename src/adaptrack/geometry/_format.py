"""Text, Markdown, LaTeX and JSON views of an :class:`Analysis`.

The JSON dictionary is a stable contract for scripts; its keys are documented
in ``docs/analysis.md``. Expressions appear as SymPy strings.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import sympy as sp

if TYPE_CHECKING:
    from ._analysis import Analysis
    from ._linearizability import Linearizability

__all__ = ["to_dict", "to_latex", "to_markdown", "to_text"]

JSON_VERSION = 1


def _s(e: Any) -> str:
    return str(e)


def _rd_value(a: Analysis) -> int | list[int | None] | None:
    rd = a.relative_degree
    if a.model.n_outputs == 1:
        return rd.degrees[0]
    return list(rd.degrees)


def _failing_bracket(lin: Linearizability) -> dict[str, Any] | None:
    inv = lin.involutivity
    if inv is None or inv.involutive or inv.failing_pair is None or inv.bracket is None:
        return None
    return {
        "pair": list(inv.failing_pair),
        "bracket": [_s(e) for e in inv.bracket],
        "distribution": lin.failing_distribution,
    }


def _singular_at_point(a: Analysis) -> bool | None:
    """Whether the operating point lies where ``det S`` vanishes (None: unknown)."""
    rd, m = a.relative_degree, a.model
    if rd.defined_at_operating_point is None:
        return None
    if rd.defined_at_operating_point:
        return False
    if rd.singular_set is None:
        return None
    point = dict(zip(m.states, m.operating_point, strict=True))
    return rd.singular_set.contains({**m.constant_values, **dict(m.parameters), **point})


def to_dict(a: Analysis) -> dict[str, Any]:
    """The JSON contract of ``adaptrack analyze --format json``."""
    m = a.model
    lin, rd, nf, tr = a.linearizability, a.relative_degree, a.normal_form, a.transformation
    inv = lin.involutivity
    out: dict[str, Any] = {
        "json_version": JSON_VERSION,
        "name": a.plant.name,
        "title": a.plant.title,
        "analysed_model": m.name,
        "reduced_from_full_order": a.plant.fast is not None,
        "states": [_s(s) for s in m.states],
        "inputs": [_s(s) for s in m.inputs],
        "outputs": {n: _s(h) for n, h in zip(m.output_names, m.outputs, strict=True)},
        "parameters": {_s(s): v for s, v in m.parameters},
        "constants": {_s(s): v for s, v in m.constants},
        "dynamics": {f"{x}'": _s(e) for x, e in zip(m.states, m.rhs, strict=True)},
        "affine_in_input": True,
        "linear_in_parameters": True,
        "psi": [[_s(e) for e in row] for row in m.psi.tolist()],
        "feedback_linearizable": lin.linearizable,
        "linearizability_reason": lin.reason,
        "linearizability_rank": lin.rank,
        "linearizability_rank_at_operating_point": lin.rank_at_operating_point,
        "linearizability_singular_set": lin.singular_set_text(),
        "linearizability_singular_set_computed": lin.singular_set is not None,
        "linearizability_parameter_conditions": (
            lin.singular_set.parameter_conditions() if lin.singular_set else []
        ),
        "linearizability_depends_on_parameters": lin.depends_on_parameters,
        "linearizability_violated_conditions": list(lin.violated_conditions),
        "linearizability_distributions": [
            {
                "index": c.index,
                "fields": list(c.labels),
                "rank": c.rank,
                "rank_at_true_parameters": c.rank_at_true_parameters,
                "rank_at_operating_point": c.rank_at_operating_point,
                "involutive": None if c.involutivity is None else c.involutivity.involutive,
            }
            for c in lin.distributions
        ],
        "failing_distribution": lin.failing_distribution,
        "involutive": None if inv is None else inv.involutive,
        "failing_bracket": _failing_bracket(lin),
        "relative_degree": _rd_value(a) if rd.defined or any(rd.degrees) else None,
        "relative_degree_defined": rd.defined and rd.defined_at_operating_point is not False,
        "relative_degree_defined_generically": rd.defined,
        "relative_degree_reason": rd.reason or rd.operating_point_reason,
        "decoupling_singular_at_operating_point": _singular_at_point(a),
        "decoupling_violated_conditions": list(rd.violated_conditions),
        "strong_relative_degree": rd.strong,
        "decoupling_matrix": (
            None
            if rd.decoupling_matrix is None
            else [[_s(e) for e in row] for row in rd.decoupling_matrix.tolist()]
        ),
        "decoupling_singular_set": rd.singular_set.describe() if rd.singular_set else "",
        "decoupling_parameter_conditions": (
            rd.singular_set.parameter_conditions() if rd.singular_set else []
        ),
        "pure_feedback": a.pure_feedback.holds,
        "pure_feedback_reason": a.pure_feedback.reason,
        "pure_feedback_singular_sets": list(a.pure_feedback.singular_sets),
        "extended_matching": a.extended_matching.holds,
        "extended_matching_reason": a.extended_matching.reason,
        "normal_form": None
        if nf is None
        else {
            "z1": [_s(e) for e in nf.z1],
            "z2": [_s(e) for e in nf.z2],
            "z2_source": nf.z2_source,
            "map_rank": nf.map_rank,
            "map_rank_at_operating_point": nf.map_rank_at_operating_point,
        },
        "zero_dynamics": []
        if nf is None
        else [
            f"{s}' = {e}" for s, e in zip(nf.zero_dynamics_states, nf.zero_dynamics, strict=True)
        ],
        "zero_dynamics_eigenvalues": []
        if nf is None
        else [[float(v.real), float(v.imag)] for v in nf.eigenvalues],
        "zero_dynamics_reason": "" if nf is None else nf.zero_dynamics_reason,
        "zero_dynamics_exponentially_stable": None if nf is None else nf.exponentially_stable,
        "minimum_phase": a.minimum_phase,
        "minimum_phase_reason": "" if nf is None else nf.reason,
        "operating_point": list(m.operating_point),
        "transformation": None
        if tr is None
        else {
            "estimates": [_s(s) for s in tr.estimates],
            "yhat": [_s(e) for e in tr.yhat],
            "alpha_hat": [_s(e) for e in tr.alpha_hat],
            "beta_hat": [[_s(e) for e in row] for row in tr.beta_hat.tolist()],
        },
        "analysis_seconds": {k: round(v, 4) for k, v in a.seconds.items()},
    }
    return out


def _verdict(v: bool | None) -> str:
    return {True: "yes", False: "no", None: "undetermined"}[v]


def _lines(a: Analysis) -> list[tuple[str, str]]:
    """(label, value) rows shared by the text and Markdown views."""
    d = to_dict(a)
    rows = [
        (
            "model",
            a.model.name
            + (" (mu = 0 reduction of the full-order model)" if a.plant.fast is not None else ""),
        ),
        ("states", ", ".join(d["states"])),
        ("inputs", ", ".join(d["inputs"])),
        ("outputs", ", ".join(f"{k} = {v}" for k, v in d["outputs"].items())),
        (
            "unknown parameters",
            ", ".join(f"{k} (true {v:g})" for k, v in d["parameters"].items()) or "none",
        ),
        ("affine in u and p", "yes"),
        (
            "feedback linearizable",
            _verdict(d["feedback_linearizable"])
            + (f" ({d['linearizability_reason']})" if d["linearizability_reason"] else ""),
        ),
        (
            "  rank of {g, ..., ad_f^k g}",
            f"{d['linearizability_rank']} generic, "
            f"{d['linearizability_rank_at_operating_point']} at the operating point",
        ),
        (
            "  singular set",
            d["linearizability_singular_set"]
            or (
                "none" if d["linearizability_singular_set_computed"] else "not computed (too large)"
            ),
        ),
        ("  parameter conditions", ", ".join(d["linearizability_parameter_conditions"]) or "none"),
    ]
    if d["failing_bracket"]:
        fb = d["failing_bracket"]
        rows.append(
            (
                "  failing bracket",
                f"[{fb['pair'][0]}, {fb['pair'][1]}] = ({', '.join(fb['bracket'])})",
            )
        )
    rows += [
        (
            "relative degree",
            _s(d["relative_degree"])
            + (
                ""
                if d["relative_degree_defined"]
                else (
                    " — not defined at the operating point"
                    if d["relative_degree_defined_generically"]
                    else " — not defined"
                )
                + f": {d['relative_degree_reason']}"
            ),
        ),
        ("  strong (nonzero everywhere)", _verdict(d["strong_relative_degree"])),
        ("  L_g L_f^(r-1) h / S(x) vanishes", d["decoupling_singular_set"] or "nowhere"),
        (
            "pure-feedback form",
            _verdict(d["pure_feedback"])
            + (f" ({d['pure_feedback_reason']})" if d["pure_feedback_reason"] else ""),
        ),
        (
            "extended matching",
            _verdict(d["extended_matching"])
            + (f" ({d['extended_matching_reason']})" if d["extended_matching_reason"] else ""),
        ),
    ]
    nf = d["normal_form"]
    if nf is not None:
        rows.append(("normal form z1", ", ".join(nf["z1"])))
        if nf["z2"]:
            rows.append(("normal form z2", ", ".join(nf["z2"]) + f" ({nf['z2_source']})"))
        rows.append(
            (
                "zero dynamics",
                "; ".join(d["zero_dynamics"])
                or (
                    "none (r = n)"
                    if nf["z2_source"] == "none"
                    else f"not written ({d['zero_dynamics_reason']})"
                ),
            )
        )
        if d["zero_dynamics_eigenvalues"]:
            rows.append(
                (
                    "  eigenvalues at x0",
                    ", ".join(_fmt_c(re, im) for re, im in d["zero_dynamics_eigenvalues"]),
                )
            )
        rows.append(
            (
                "minimum phase",
                _verdict(d["minimum_phase"])
                + (f" ({d['minimum_phase_reason']})" if d["minimum_phase_reason"] else ""),
            )
        )
    tr = d["transformation"]
    if tr is not None:
        rows.append(("yhat = T(x, phat)", ", ".join(tr["yhat"])))
        rows.append(
            ("beta_hat", _s(tr["beta_hat"] if len(tr["beta_hat"]) > 1 else tr["beta_hat"][0][0]))
        )
    rows.append(("analysis time", f"{a.seconds.get('total', 0.0):.2f} s"))
    return rows


def _fmt_c(re: float, im: float) -> str:
    return f"{re:.6g}" if abs(im) < 1e-12 else f"{re:.6g}{im:+.6g}j"


def _clip(s: str, n: int = 400) -> str:
    return s if len(s) <= n else s[: n - 20] + f" ... ({len(s)} chars)"


def to_text(a: Analysis) -> str:
    rows = _lines(a)
    width = max(len(k) for k, _ in rows)
    head = f"Analysis of {a.plant.name}" + (f" — {a.plant.title}" if a.plant.title else "")
    return (
        "\n".join([head, "=" * len(head), *(f"{k:<{width}}  {_clip(v)}" for k, v in rows)]) + "\n"
    )


def to_markdown(a: Analysis) -> str:
    head = f"## {a.plant.name}" + (f" — {a.plant.title}" if a.plant.title else "")
    out = [head, "", "| property | result |", "|---|---|"]
    for k, v in _lines(a):
        cell = _clip(v).replace("|", "\\|")
        out.append(f"| {k.strip()} | {cell} |")
    return "\n".join(out) + "\n"


def to_latex(a: Analysis) -> str:
    m = a.model
    lines = [r"\begin{align*}"]
    for x, e in zip(m.states, m.rhs, strict=True):
        lines.append(rf"\dot{{{sp.latex(x)}}} &= {sp.latex(e)} \\")
    for n, h in zip(m.output_names, m.outputs, strict=True):
        lines.append(rf"{sp.latex(sp.Symbol(n))} &= {sp.latex(h)} \\")
    tr = a.transformation
    if tr is not None:
        lines.append(rf"\hat y &= {sp.latex(tr.yhat)} \\")
        lines.append(rf"\hat\beta &= {sp.latex(tr.beta_hat)}")
    lines.append(r"\end{align*}")
    d = to_dict(a)
    lines.append(r"\begin{itemize}")
    lines.append(rf"\item feedback linearizable: {_verdict(d['feedback_linearizable'])}")
    if a.linearizability.singular_set is not None and not a.linearizability.singular_set.empty:
        facs = a.linearizability.singular_set.state_factors
        lines.append(
            r"\item singular set: $" + r" \lor ".join(f"{sp.latex(f)} = 0" for f in facs) + "$"
        )
    lines.append(rf"\item relative degree: {d['relative_degree']}")
    if a.normal_form is not None and a.normal_form.zero_dynamics:
        zd = ", ".join(
            rf"\dot{{{sp.latex(s)}}} = {sp.latex(e)}"
            for s, e in zip(
                a.normal_form.zero_dynamics_states, a.normal_form.zero_dynamics, strict=True
            )
        )
        lines.append(rf"\item zero dynamics: ${zd}$")
    lines.append(rf"\item minimum phase: {_verdict(d['minimum_phase'])}")
    lines.append(r"\end{itemize}")
    return "\n".join(lines) + "\n"
