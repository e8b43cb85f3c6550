"""Claims about a bisection sweep (``[[sweep.claim]]``), decided from its critical values.

The kinds (``docs/sweeps.md``), over the points of the sweep's first axis Y that lie in
``over = [lo, hi]``, for one ``criterion``; a critical value that passes even at the
bracket's upper end counts as +inf, one that fails already at its lower end as 0:

``critical_decreases``  ``design``'s critical value (each one's, for a list) does not
                        rise from one point to the next by more than the bisection's
                        resolution (2 ``rel_tol``),
                        and at the last point it is below that at the first by more than it
``critical_ratio``      at every point, ``a``'s critical value is at least ``factor``
                        times ``b``'s (and positive); a point where both lie beyond the
                        same end of the bracket is undecided, and makes the verdict
                        "not checked" unless another point fails
``critical_limit``      ``design`` fails at the lower end at every point from some Y_c
                        on, and ``|Y_c - value| <= tolerance``
``critical_exists``     every point of each of the ``design`` list has a finite critical
                        value inside the bracket (it passes at the lower end, fails at the
                        upper), and where the sweep has continuous runs (a bisection over
                        ``Ts``), each of them passes
``success_rate``        (grid and Monte Carlo) ``design``'s success rate under
                        ``criterion`` is at least ``at_least``
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace
from typing import Any

from ..scenarios import ClaimSpec, ClaimVerdict, Role, Verdict
from ..scenarios._claims import Check
from ..scenarios._schema import MISSING, Fields

__all__ = ["CLAIM_KINDS", "evaluate_sweep_claim", "parse_sweep_claims"]

CLAIM_KINDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "critical_decreases": (("design", "criterion"), ("over",)),
    "critical_ratio": (("a", "b", "criterion", "factor"), ("over",)),
    "critical_limit": (("design", "criterion", "value", "tolerance"), ()),
    "success_rate": (("design", "criterion", "at_least"), ()),
    "critical_exists": (("design", "criterion"), ()),
}


def parse_sweep_claims(
    tables: list[Fields], designs: tuple[str, ...], criteria: tuple[str, ...]
) -> list[ClaimSpec]:
    """The ``[[sweep.claim]]`` tables as :class:`~adaptrack.scenarios.ClaimSpec` (problems
    are appended to the tables' shared list)."""
    out = []
    for f in tables:
        f.allow(("id", "text", "source", "role", "check"))
        cid, text = f.string("id", required=True), f.string("text", required=True)
        source, role = f.string("source", ""), f.string("role", "thesis")
        if role not in [str(r) for r in Role]:
            f.fail(f"unknown role {role!r} (allowed: {', '.join(map(str, Role))})", key="role")
            continue
        c = f.table("check", required=True)
        if c is None or MISSING in (cid, text):
            continue
        kind = c.string("kind", required=True)
        if kind not in CLAIM_KINDS:
            c.fail(f"unknown kind {kind!r} (allowed: {', '.join(CLAIM_KINDS)})", key="kind")
            continue
        required, optional = CLAIM_KINDS[kind]
        c.allow(("kind", *required, *optional))
        n0 = len(f.problems)
        for key in required:
            c.raw(key, required=True)
        for key in ("design", "a", "b"):
            named = c.data.get(key, [])
            named = named if isinstance(named, list) and key == "design" else [named]
            if kind in ("critical_limit", "success_rate") and len(named) != 1:
                c.fail("must name one design", key=key)
            if key in c.data and (not named or any(d not in designs for d in named)):
                c.fail(f"not a swept design (known: {', '.join(designs)})", key=key)
        if "criterion" in c.data and c.data["criterion"] not in criteria:
            c.fail(f"not a criterion of the sweep (known: {', '.join(criteria)})", key="criterion")
        for key in ("factor", "value", "tolerance", "at_least"):
            if key in c.data:
                c.number(key)
        over = c.numbers("over", None)
        if over is not None and len(over) != 2:
            c.fail(f"must be [lo, hi]; got {over}", key="over")
        if len(f.problems) > n0:
            continue
        check = Check(kind=kind, raw=dict(c.data), groups=frozenset())
        out.append(ClaimSpec(id=cid, text=text, source=source, check=check, role=Role(role)))
    return out


def _value(rec: dict[str, Any]) -> float:
    if rec["state"] == "passes_at_upper":
        return math.inf
    if rec["state"] == "fails_at_lower":
        return 0.0
    return float(rec["critical"])


def _series(summary: dict[str, Any], design: str, criterion: str, over: Any) -> list[tuple]:
    y = summary["axes"][0] if summary.get("axes") else None
    out = []
    for rec in summary["critical"]:
        if rec["design"] != design or rec["criterion"] != criterion:
            continue
        yv = rec[y] if y else 0.0
        if over is None or over[0] <= yv <= over[1]:
            out.append((yv, _value(rec)))
    return sorted(out)


def _evidence(v: float) -> float | str:
    """A critical value for the evidence of claims.json (JSON has no infinity)."""
    if v == math.inf:
        return "passes at the upper end"
    return "fails at the lower end" if v == 0.0 else v


def _fmt(v: float) -> str:
    return "inf (passes at the upper end)" if v == math.inf else f"{v:.4g}"


def evaluate_sweep_claim(claim: ClaimSpec, summary: dict[str, Any]) -> ClaimVerdict:
    """Decide one sweep claim from ``summary.json`` (see the module docstring).

    Parameters
    ----------
    claim
        From the ``[[sweep.claim]]`` tables.
    summary
        The sweep's summary (``SweepResult.summary``).

    Returns
    -------
    ClaimVerdict
        With the numbers it was decided on in ``values``.
    """
    raw = claim.check.raw
    kind, crit = claim.kind, raw["criterion"]
    over = raw.get("over")
    if kind == "success_rate":
        rate = summary["designs"][raw["design"]][f"success_rate_{crit}"]
        if rate is None:
            return ClaimVerdict(claim=claim, verdict=Verdict.NOT_CHECKED, summary="no runs")
        ok = rate >= float(raw["at_least"])
        statuses = summary["designs"][raw["design"]]["status"]
        return ClaimVerdict(
            claim=claim,
            verdict=Verdict.HOLDS if ok else Verdict.DOES_NOT_HOLD,
            summary=f"success rate of {raw['design']} [{crit}] {100 * rate:.1f} % "
            f"({'>=' if ok else '<'} {100 * float(raw['at_least']):.1f} %); stops: "
            + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())),
            values={"success_rate": rate, "status": statuses},
        )
    if kind == "critical_exists":
        names = raw["design"] if isinstance(raw["design"], list) else [raw["design"]]
        recs = [r for r in summary["critical"] if r["design"] in names and r["criterion"] == crit]
        bad = [r for r in recs if r["state"] != "converged" or r.get("continuous_failed")]
        y = summary["axes"][0] if summary.get("axes") else None
        text = f"{len(recs) - len(bad)} of {len(recs)} (design, point) with a critical value"
        for r in bad[:3]:
            where = f" at {y} = {r[y]:g}" if y else ""
            cont = " (its continuous run fails)" if r.get("continuous_failed") else ""
            text += f"; {r['design']}{where}: {r['state']}{cont}"
        return ClaimVerdict(
            claim=claim,
            verdict=Verdict.DOES_NOT_HOLD if bad or not recs else Verdict.HOLDS,
            summary=text,
            values={
                "critical": [[r["design"], r.get(y) if y else None, r["critical"]] for r in recs]
            },
        )
    tol = 2 * float(summary["rel_tol"])
    if kind == "critical_decreases" and isinstance(raw["design"], list):
        parts = [
            evaluate_sweep_claim(
                replace(claim, check=replace(claim.check, raw={**raw, "design": d})), summary
            )
            for d in raw["design"]
        ]
        verdicts = {p.verdict for p in parts}
        verdict = (
            Verdict.DOES_NOT_HOLD
            if Verdict.DOES_NOT_HOLD in verdicts
            else Verdict.HOLDS
            if verdicts == {Verdict.HOLDS}
            else Verdict.NOT_CHECKED
        )
        return ClaimVerdict(
            claim=claim,
            verdict=verdict,
            summary="; ".join(p.summary for p in parts),
            values={d: p.values for d, p in zip(raw["design"], parts, strict=True)},
        )
    if kind == "critical_decreases":
        s = _series(summary, raw["design"], crit, over)
        if len(s) < 2:
            return ClaimVerdict(claim=claim, verdict=Verdict.NOT_CHECKED, summary="< 2 points")
        rises = [
            (y1, v0, v1)
            for (_, v0), (y1, v1) in itertools.pairwise(s)
            if v1 > v0 * (1 + tol) or (v0 != math.inf and v1 == math.inf)
        ]
        first, last = s[0][1], s[-1][1]
        drops = last < first * (1 - tol) or (first == math.inf and last < math.inf)
        ok = not rises and drops
        text = (
            f"{raw['design']} [{crit}]: critical value {_fmt(first)} at {s[0][0]:g}, "
            f"{_fmt(last)} at {s[-1][0]:g}; {len(rises)} rise(s) beyond {100 * tol:.0f} %"
        )
        if rises:
            y1, v0, v1 = rises[0]
            text += f" (first at {y1:g}: {_fmt(v0)} -> {_fmt(v1)})"
        return ClaimVerdict(
            claim=claim,
            verdict=Verdict.HOLDS if ok else Verdict.DOES_NOT_HOLD,
            summary=text,
            values={"points": [[y, _evidence(v)] for y, v in s], "rises": len(rises)},
        )
    if kind == "critical_ratio":
        a, b = _series(summary, raw["a"], crit, over), _series(summary, raw["b"], crit, over)
        if not a or len(a) != len(b):
            return ClaimVerdict(claim=claim, verdict=Verdict.NOT_CHECKED, summary="no points")
        factor = float(raw["factor"])
        pairs = [(y, va, vb) for (y, va), (_, vb) in zip(a, b, strict=True)]
        # both beyond the same end of the bracket: the sweep cannot compare them there
        open_ = [(y, va, vb) for y, va, vb in pairs if va == vb and va in (0.0, math.inf)]
        bad = [p for p in pairs if p not in open_ and not (p[1] > 0 and p[1] >= factor * p[2])]
        text = (
            f"{raw['a']} / {raw['b']} [{crit}] at {len(a)} point(s) in "
            f"[{a[0][0]:g}, {a[-1][0]:g}]: {len(a) - len(bad) - len(open_)} with a ratio "
            f">= {factor:g}"
        )
        if bad:
            y, va, vb = bad[0]
            text += f"; first not: {y:g} ({_fmt(va)} against {_fmt(vb)})"
        if open_:
            text += (
                f"; {len(open_)} undecided (both beyond the same end of the bracket, at "
                + ", ".join(f"{y:g}" for y, _, _ in open_)
                + ")"
            )
        verdict = Verdict.DOES_NOT_HOLD if bad else Verdict.NOT_CHECKED if open_ else Verdict.HOLDS
        return ClaimVerdict(
            claim=claim,
            verdict=verdict,
            summary=text,
            values={
                "a": [[y, _evidence(v)] for y, v in a],
                "b": [[y, _evidence(v)] for y, v in b],
            },
        )
    s = _series(summary, raw["design"], crit, None)
    limit = None
    for y, v in reversed(s):
        if v != 0.0:
            break
        limit = y
    value, tolerance = float(raw["value"]), float(raw["tolerance"])
    ok = limit is not None and abs(limit - value) <= tolerance
    text = f"{raw['design']} [{crit}]: " + (
        f"fails at the lower end from {limit:g} on (the thesis: {value:g})"
        if limit is not None
        else f"no point of the grid fails at the lower end from some value on (the thesis: "
        f"a limit at {value:g})"
    )
    return ClaimVerdict(
        claim=claim,
        verdict=Verdict.HOLDS if ok else Verdict.DOES_NOT_HOLD,
        summary=text,
        values={"limit": limit, "thesis": value},
    )
