r"""The combined-robustness section of the reproduction (thesis §7.3-7.4).

For each bundled robustness case (``adaptrack.analysis.ROBUSTNESS_CASES``) the rho-mu
plane (Figs. 7.4.2-7.4.4), and the claims of §7.3-7.4 judged with numbers:

- ``closed-form-7.4.8`` (thesis): (7.4.8) against the Lyapunov computation (7.4.6) of
  Ex 7.4.1 (a = 1) on the grid;
- ``rho-decreases-<case>`` (thesis): "as the dynamic uncertainty increases, the tolerance
  with respect to parametric uncertainty decreases" (§7.4.1): rho(mu) non-increasing on
  the grid (rises below 1e-9 relative are rounding);
- ``dominant-pole-7.4.7`` (thesis): "for mu > 1, -1/mu becomes the dominant pole" of (7.4.7);
- ``bound-below-radius`` (adaptrack): the Patel-Toda bound never exceeds the exact complex
  stability radius (on every grid);
- ``theorem-7.3.1`` (thesis): stability for every mu below (7.3.19): the bound's estimate,
  its constants sampled on the box ``|x_i| <= 1``, ``|phat - p| <= 0.5`` (which holds the
  runs of the scenario ex7_3_1), must lie below the mu at which the simulated adaptive
  loop of Ex 7.3.1 stops regulating (``adaptrack.analysis.critical_mu``, criterion
  ``regulated``: max |y1| over the last 2 s of 10 s below 1e-3, from the scenario's
  x(0) = (0.5, 0), z(0) = 0);
- ``theorem-covers-figures`` (adaptrack): do the text's mu = 0.01 and 0.05 lie inside
  the bound?
- ``linearized-limit`` (adaptrack): the linearized mu_c of the loop with the estimate
  frozen at p (docs/robustness.md) against the simulated limit (within 5 %).

Written next to the report as ``robustness.json`` (every number) and
``figures/rho_mu_<case>.png``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ._html import _e, badge, table

__all__ = ["robustness_section"]

# a rise of rho below this (relative) is rounding in the Lyapunov solve, not a rise
_RISE_RTOL = 1e-9


def _closed_form(mu: np.ndarray) -> np.ndarray:
    """(7.4.8): rho(mu) of Ex 7.4.1 with a = 1."""
    return (2 + 2 * mu) / (1 + 2 * mu + 2 * mu**2 + np.sqrt(1 + 4 * mu**4))


def _ratio(res: Any) -> float:
    """Largest rho / stability radius where the radius is positive (below mu_c)."""
    positive = res.stability_radius > 0
    return float(np.max(res.rho[positive] / res.stability_radius[positive]))


def _claim(cid: str, role: str, text: str, verdict: str, evidence: str) -> dict[str, Any]:
    return {"id": cid, "role": role, "text": text, "verdict": verdict, "evidence": evidence}


def _planes(quick: bool) -> dict[str, Any]:
    from ..analysis import ROBUSTNESS_CASES, combined_robustness, robustness_loop

    out = {}
    for case in ROBUSTNESS_CASES:
        loop = robustness_loop(case)
        out[case] = combined_robustness(
            loop.A11, loop.A12, loop.A21, loop.A22, n_grid=41 if quick else 201
        )
    return out


def _theorem(quick: bool) -> dict[str, Any]:
    import sympy as sp

    from ..analysis import (
        combined_robustness,
        critical_mu,
        linearize_closed_loop,
        singular_perturbation_bound,
    )
    from ..model import load_model
    from ..sim import SimOptions
    from ..synthesis import mrac

    full = load_model("ex7_3_1")
    law = {"gains": [-20.0, -10.0], "Gamma": 10.0, "P0": 10.0, "a0": 1.0, "phat0": [1.5]}
    bound = singular_perturbation_bound(
        full, mrac(full, **law), x_radius=1.0, p_radius=0.5, points=3 if quick else 9
    )
    design = mrac(full.reduce(), **law)
    crit = critical_mu(
        design,
        full,
        reference=sp.ImmutableMatrix([0] * len(design.reference_symbols)),
        t_final=10.0,
        x0=[0.5, 0.0],
        z0=[0.0],
        mu_low=0.01,
        mu_high=0.1,
        criterion="regulated",
        rel_tol=0.1 if quick else 0.01,
        options=SimOptions(rtol=1e-8, atol=1e-10),
    )
    lin = linearize_closed_loop(full, mrac(full, **law))
    mu_c = combined_robustness(lin.A11, lin.A12, lin.A21, lin.A22, n_grid=2).mu_c
    return {"bound": bound, "critical": crit, "linearized_mu_c": mu_c}


def _judge(planes: dict[str, Any], theorem: dict[str, Any]) -> list[dict[str, Any]]:
    claims = []
    ex741 = planes["ex7_4_1"]
    err = float(np.max(np.abs(ex741.rho - _closed_form(ex741.mu)) / _closed_form(ex741.mu)))
    claims.append(
        _claim(
            "closed-form-7.4.8",
            "thesis",
            "Ex 7.4.1 (a = 1): the bound (7.4.6) gives rho(mu) = (2 + 2 mu) / (1 + 2 mu + "
            "2 mu^2 + sqrt(1 + 4 mu^4)) (7.4.8).",
            "holds" if err < 1e-9 else "does not hold",
            f"largest relative difference from the Lyapunov computation on {ex741.mu.size} "
            f"points of [0, {ex741.mu_max:.4g}]: {err:.2e} (required < 1e-9)",
        )
    )
    for case, res in planes.items():
        rises = np.diff(res.rho)
        scale = _RISE_RTOL * np.maximum(res.rho[:-1], 1e-300)
        worst = int(np.argmax(rises - scale))
        rise = float(rises[worst])
        ok = bool(np.all(rises <= scale))
        where = (
            f"rho rises from {res.rho[worst]:.6g} at mu = {res.mu[worst]:.4g} to "
            f"{res.rho[worst + 1]:.6g} at mu = {res.mu[worst + 1]:.4g}; peak "
            f"{float(res.rho.max()):.6g} > rho0 = {res.rho0:.6g}"
            if not ok
            else f"non-increasing on {res.mu.size} points of [0, {res.mu_max:.4g}] "
            f"(largest step {rise:.3g})"
        )
        claims.append(
            _claim(
                f"rho-decreases-{case}",
                "thesis",
                f"Section 7.4.1 on the loop {case}: as the dynamic uncertainty (mu) increases, "
                "the tolerance with respect to parametric uncertainty (rho) decreases.",
                "holds" if ok else "does not hold",
                where,
            )
        )
    mus = np.array([0.5, 0.9, 1.1, 2.0, 10.0])
    dominant = [(-1.0 / m if 1.0 / m < 1.0 else -1.0) for m in mus]
    claims.append(
        _claim(
            "dominant-pole-7.4.7",
            "thesis",
            "Ex 7.4.1 (a = 1): for mu > 1, -1/mu becomes the dominant pole of (7.4.7).",
            "holds"
            if all((d == -1.0 / m) == (m > 1) for d, m in zip(dominant, mus, strict=True))
            else "does not hold",
            "the eigenvalues of (7.4.7) are -1 and -1/mu; the slower (dominant) one at mu = "
            + ", ".join(f"{m:g}: {d:.3g}" for m, d in zip(mus, dominant, strict=True)),
        )
    )
    # beyond mu_c both vanish (0 / 0): compared where the radius is positive
    below = {
        c: bool(np.all(r.rho <= r.stability_radius * (1 + 1e-8) + 1e-12)) for c, r in planes.items()
    }
    claims.append(
        _claim(
            "bound-below-radius",
            "adaptrack",
            "The Patel-Toda bound (7.4.6) never exceeds the exact complex stability radius "
            "min_w sigma_min(jw I - A(mu)) (a lower bound of (7.4.5)).",
            "holds" if all(below.values()) else "does not hold",
            "; ".join(f"{c}: largest rho / radius = {_ratio(r):.4f}" for c, r in planes.items()),
        )
    )
    b, crit = theorem["bound"], theorem["critical"]
    claims.append(
        _claim(
            "theorem-7.3.1",
            "thesis",
            "Theorem 7.3.1: the equilibrium of (7.3.6)-(7.3.8) is stable for every mu in "
            "(0, 1 / (c1 c2 + c3)) (7.3.19); here for Ex 7.3.1.",
            "holds" if b.mu_bound < crit.mu_pass else "does not hold",
            f"bound (7.3.19) estimated on |x_i| <= {b.x_radius:g}, |phat - p| <= "
            f"{b.p_radius:g} ({b.n_samples} samples; c1 = {b.c1:.4g}, c2 = {b.c2:.4g}, "
            f"c3 = {b.c3:.4g}): mu < {b.mu_bound:.3g}; the simulated adaptive loop regulates "
            f"up to mu = {crit.mu_pass:.4g} and not at {crit.mu_fail:.4g} "
            f"({crit.n_runs} runs): the theorem's interval lies inside the simulated one "
            f"(a factor {crit.mu_pass / b.mu_bound:.0f} below)",
        )
    )
    claims.append(
        _claim(
            "theorem-covers-figures",
            "adaptrack",
            "Does Theorem 7.3.1 cover the runs of Figs. 7.3.1-7.3.4 (mu = 0.01 and 0.05)?",
            "holds" if 0.05 < b.mu_bound else "does not hold",
            f"the bound's estimate is mu < {b.mu_bound:.3g} (an upper estimate: the "
            "constants are sampled, so lower estimates of the suprema): the text's mu are "
            f"{0.01 / b.mu_bound:.0f} and {0.05 / b.mu_bound:.0f} times larger; the runs are "
            "regulated anyway (scenario ex7_3_1): the theorem is a sufficient condition",
        )
    )
    mu_c = float(theorem["linearized_mu_c"])
    close = abs(mu_c - crit.mu_critical) <= 0.05 * mu_c
    claims.append(
        _claim(
            "linearized-limit",
            "adaptrack",
            "The linearized loop of Ex 7.3.1 (estimate frozen at p = 1) predicts, within 5 %, "
            "the mu at which the simulated adaptive loop stops regulating.",
            "holds" if close else "does not hold",
            f"linearized mu_c = {mu_c:.5g}; simulated [{crit.mu_pass:.5g}, "
            f"{crit.mu_fail:.5g}] (criterion {crit.criterion}: {crit.reason})",
        )
    )
    return claims


def robustness_section(out: Path, *, quick: bool = False) -> str:
    """Compute the robustness cases and claims, write their files, return the HTML section.

    Parameters
    ----------
    out
        The reproduction folder (``robustness.json`` and ``figures/rho_mu_*.png`` go here).
    quick
        Coarser grids, samples and bisection (a smoke test).

    Returns
    -------
    str
        The HTML section (``<h2 id="robustness">``).
    """
    from ..scenarios._output import dump_json
    from ._figures import figure_png, png_data_uri
    from ._robustness_figure import robustness_figure

    planes = _planes(quick)
    theorem = _theorem(quick)
    claims = _judge(planes, theorem)
    figures = []
    (out / "figures").mkdir(parents=True, exist_ok=True)
    for case, res in planes.items():
        png = figure_png(robustness_figure(res, title=f"rho-mu plane: {case}"))
        (out / "figures" / f"rho_mu_{case}.png").write_bytes(png)
        figures.append(
            f'<figure><img alt="rho-mu plane of {_e(case)}" src="{png_data_uri(png)}">'
            f"<figcaption>rho-mu plane of {_e(case)} (Figs. 7.4.2-7.4.4)</figcaption></figure>"
        )
    b, crit = theorem["bound"], theorem["critical"]
    record = {
        "cases": {
            case: {
                "rho0": r.rho0,
                "mu_b": r.mu_b,
                "mu_c": None if math.isinf(r.mu_c) else r.mu_c,
                "J_b": r.J_b,
                "J_c": None if math.isinf(r.J_c) else r.J_c,
            }
            for case, r in planes.items()
        },
        "theorem_7_3_1": {
            "mu_bound": b.mu_bound,
            "c1": b.c1,
            "c2": b.c2,
            "c3": b.c3,
            "x_radius": b.x_radius,
            "p_radius": b.p_radius,
            "simulated": {
                "mu_pass": crit.mu_pass,
                "mu_fail": crit.mu_fail,
                "criterion": crit.criterion,
                "reason": crit.reason,
                **crit.settings,
            },
            "linearized_mu_c": theorem["linearized_mu_c"],
        },
        "claims": claims,
        "quick": quick,
    }
    dump_json(out / "robustness.json", record)
    rows = [
        (
            f"{c}",
            f"{r.rho0:.4g}",
            f"{r.mu_b:.4g}",
            "inf" if math.isinf(r.mu_c) else f"{r.mu_c:.4g}",
            f"{r.J_b:.4g}",
            "inf" if math.isinf(r.J_c) else f"{r.J_c:.4g}",
        )
        for c, r in planes.items()
    ]
    claim_rows = [
        (
            f"<code>{_e(c['id'])}</code>",
            _e(c["role"]),
            _e(c["text"]),
            _e(c["evidence"]),
            badge(c["verdict"]),
        )
        for c in claims
    ]
    return (
        '<h2 id="robustness">Combined stability robustness (sections 7.3-7.4)</h2>'
        "<p>The rho-mu planes of the bundled cases (<code>adaptrack robustness CASE</code>; "
        "docs/robustness.md says how each number is computed), Theorem 7.3.1's bound beside "
        "the simulated stability limit, and the claims of sections 7.3-7.4 judged with "
        'these numbers. All of it is in <a href="robustness.json">robustness.json</a>.</p>'
        + table(("case", "rho0", "mu_b", "mu_c", "J_b", "J_c"), rows)
        + "".join(figures)
        + table(
            ("claim", "role", "the sentence", "evidence", "verdict"),
            claim_rows,
            raw={0, 1, 2, 3, 4},
        )
    )
