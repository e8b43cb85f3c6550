"""The summary of a finished sweep (``summary.json``): critical values or success rates."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..scenarios import Scenario
from ._plan import Bracket
from ._spec import ROW_METRICS, SweepSpec
from ._store import read_rows

__all__ = ["QUANTILES", "summarize"]

#: the quantiles of every metric in a grid or Monte Carlo summary
QUANTILES = (0.05, 0.5, 0.95)


def _number(v: Any) -> float | None:
    return None if v is None or v != v else float(v)


def summarize(
    spec: SweepSpec, scenario: Scenario, folder: Path, brackets: Sequence[Bracket] | None
) -> dict[str, Any]:
    """``summary.json`` of a sweep.

    A bisection gives one record per (design, criterion, Y point): its state
    (``converged``, ``fails_at_lower``: it fails already at ``lower``,
    ``passes_at_upper``: it passes even at ``upper``), the largest passing and the
    smallest failing X, and the critical value (their midpoint on the bisection's
    scale; 0 when a linear bisection from 0 fails at 0). A grid or Monte Carlo sweep
    gives per design the number of runs, per criterion the successes and the success
    rate, the count of each stop status and the 5 %, 50 % and 95 % quantiles of every
    metric over the runs that define it.
    """
    out: dict[str, Any] = {
        "scenario": scenario.name,
        "kind": spec.kind,
        "criteria": {c.kind: c.describe() for c in spec.criteria},
        "quick": spec.quick,
        "seed": spec.seed,
    }
    if brackets is not None:
        assert spec.bisection is not None
        out["target"] = spec.bisection.target
        out["axes"] = [a.target for a in spec.axes]
        out["rel_tol"] = spec.bisection.rel_tol
        out["critical"] = [b.summary(spec) for b in brackets]
        return out
    df = read_rows(folder)
    designs = {}
    for design in spec.designs:
        sub = df[df["design"] == design] if len(df) else df
        n = len(sub)
        rec: dict[str, Any] = {"runs": n, "status": {}}
        if n:
            rec["status"] = {str(k): int(v) for k, v in sub["status"].value_counts().items()}
        for c in spec.criteria:
            ok = int((~sub[f"failed_{c.kind}"].astype(bool)).sum()) if n else 0
            rec[f"success_{c.kind}"] = ok
            rec[f"success_rate_{c.kind}"] = ok / n if n else None
        quantiles = {}
        for m in ROW_METRICS:
            col = sub[m].dropna() if n else None
            if col is not None and len(col):
                quantiles[m] = {f"q{round(100 * q)}": _number(col.quantile(q)) for q in QUANTILES}
        rec["quantiles"] = quantiles
        designs[design] = rec
    out["designs"] = designs
    return out
