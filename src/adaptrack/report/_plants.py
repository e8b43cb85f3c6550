"""The analysis part of the reproduction report: every bundled thesis plant.

One Markdown document: a summary table (linearizability, relative degree,
minimum phase, analysis time) followed by each plant's equations and full
analysis. Later parts of the reproduction (simulations, claims) extend the
same report.
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable
from pathlib import Path

import sympy as sp

from .._version import __version__
from ..geometry import Analysis, analyze
from ..model import bundled_names, load_model

__all__ = ["analyze_bundled", "plants_report", "write_plants_report"]


def analyze_bundled(progress: Callable[[str, int, int], None] | None = None) -> list[Analysis]:
    """Analyse every bundled plant, in name order.

    Parameters
    ----------
    progress : callable, optional
        ``progress(plant, index, total)`` before each plant.

    Returns
    -------
    list of Analysis
    """
    names = bundled_names()
    out = []
    for i, name in enumerate(names):
        if progress is not None:
            progress(name, i, len(names))
        out.append(analyze(load_model(name)))
    return out


def _v(b: bool | None) -> str:
    return {True: "yes", False: "no", None: "undetermined"}[b]


def plants_report(analyses: list[Analysis]) -> str:
    """Markdown report of the given analyses.

    Parameters
    ----------
    analyses : list of Analysis
        From :func:`analyze_bundled` (or ``adaptrack.analyze``).

    Returns
    -------
    str
        A summary table, then each plant's equations and analysis.
    """
    lines = [
        "# adaptrack — thesis reproduction, part 1: analysis of the bundled plants",
        "",
        f"adaptrack {__version__}, SymPy {sp.__version__}, Python {platform.python_version()}; "
        f"generated {time.strftime('%Y-%m-%d %H:%M:%S')}.",
        "",
        "Every plant of the thesis that adaptrack ships, analysed by `adaptrack.analyze`: "
        "input-state linearizability (Theorem 2.3.4), relative degree (Definition 5.2.1, "
        "(5.4.3)-(5.4.4)), normal form and zero dynamics (5.2.4)-(5.2.8), pure-feedback form "
        "(Assumption 3.2.2) and extended matching (Assumptions 4.2.1/4.2.2). Plants with fast "
        "dynamics are analysed through their mu = 0 design model (7.2.10)-(7.2.11).",
        "",
        "| plant | n | m | unknown p | linearizable | singular set | relative degree | "
        "pure feedback | ext. matching | minimum phase | time [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for a in analyses:
        d = a.to_dict()
        sing = d["linearizability_singular_set"] or "none"
        lines.append(
            f"| `{a.plant.name}` | {a.model.n_states} | {a.model.n_inputs} | "
            f"{', '.join(d['parameters']) or '-'} | {_v(d['feedback_linearizable'])} | "
            f"{sing if len(sing) < 60 else sing[:57] + '...'} | {d['relative_degree']} | "
            f"{_v(d['pure_feedback'])} | {_v(d['extended_matching'])} | "
            f"{_v(d['minimum_phase'])} | {a.seconds['total']:.2f} |"
        )
    lines.append("")
    for a in analyses:
        lines += ["---", "", a.plant.to_markdown(), a.to_markdown(), ""]
    return "\n".join(lines)


def write_plants_report(
    out_dir: str | Path, progress: Callable[[str, int, int], None] | None = None
) -> Path:
    """Analyse the bundled plants and write ``out_dir/plants.md`` and ``plants.json``.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Created when missing.
    progress : callable, optional
        Passed to :func:`analyze_bundled`.

    Returns
    -------
    pathlib.Path
        The path of ``plants.md``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    analyses = analyze_bundled(progress)
    path = out / "plants.md"
    path.write_text(plants_report(analyses), encoding="utf-8")
    import json

    (out / "plants.json").write_text(
        json.dumps([a.to_dict() for a in analyses], indent=2), encoding="utf-8"
    )
    return path
