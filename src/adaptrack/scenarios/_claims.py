"""The thesis's claims and the fixed vocabulary of checks that decide them.

A claim is the thesis's words (with page, figure or line reference) and one
machine-checkable ``check``. The verdict is computed from the numbers of the
runs, never tuned: ``"holds"``, ``"does not hold"`` (with the numbers) or
``"ambiguous"`` (a ``manual`` claim, or a number the runs do not define).

Check kinds (``docs/scenarios.md`` has the full table)

- ``metric_below``   ``{runs, metric, below}``: every run ends OK with ``metric < below``.
- ``tail_rms_below`` ``{run | runs, value}``: ``metric_below`` on ``rms_e1_tail``.
- ``converges``      ``{runs, metric = "max_abs_e1_tail", below, shrink?}``: every run
  ends OK, ``metric < below`` and, with ``shrink``, the tail value is at most
  ``shrink`` times the same metric over the whole run.
- ``metric_above``   ``{runs, metric, above}``: every run has ``metric > above``
  (a run that stopped early, e.g. diverged, counts as above).
- ``better_than``    ``{a, b, metric, factor = 1}``: every run of ``a`` ends OK and
  ``factor * max(a) < min(b)`` (a run of b that stopped early counts as worse).
- ``lyapunov_ok``    ``{runs}``: every run has a Lyapunov function that did not rise.
- ``bounded``        ``{runs, signal, below}``: every run ends OK with ``max |signal| < below``.
- ``parameters_converge`` ``{runs, rtol}``: ``|phat_i(T) - p_i| <= rtol |p_i|`` for all i.
- ``signal_vanishes`` ``{runs, signal, below, settle?, shrink?}``: a signal derived from
  the run's states (``epsilon``, ``xi`` of Algorithm IV, ``phat_dot``, ``e``, or
  ``c:<controller state>``; its Euclidean norm |s(t)|) is small once adaptation has ended.
  The window is the last 20 % of the run, ``[T - 0.2 D, T]``; with ``settle`` it starts
  no earlier than t_a, the first grid time after which ``|phat'(t)| < settle`` for good
  ("adaptation has ended", measured; phat' by differences on the output grid), i.e.
  ``[max(T - 0.2 D, t_a), T]``. Holds when every run ends OK, ``max |s|`` over the
  window is ``< below`` and, with ``shrink``, at most ``shrink`` times ``max |s|`` over
  the whole run. A run whose adaptation does not end (or whose window has < 2 samples,
  or that lacks the signal) makes the verdict "ambiguous": the claim's premise is not
  reached in the run.
- ``all_of``         ``{checks = [...]}``: every sub-check holds.
- ``manual``         ``{reason, runs?}``: not decidable by numbers; "ambiguous".

``runs``, ``a`` and ``b`` select runs: ``"all"``, ``"all-adaptive"``,
``"all-nonadaptive"``, a design label (all runs expanded from it), a run
label, or a list of these.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ._schema import MISSING, Fields

__all__ = [
    "HOLDS",
    "NOT_HOLDS",
    "STATE_SIGNALS",
    "UNCLEAR",
    "ClaimSpec",
    "ClaimVerdict",
    "adaptation_end",
    "evaluate_claim",
    "parse_claim",
]

HOLDS, NOT_HOLDS, UNCLEAR = "holds", "does not hold", "ambiguous"
_ID = re.compile(r"^[A-Za-z0-9_.-]+$")
_SIGNALS = ("x", "u", "phat", "e", "y")
#: signals derived from a run's states that ``signal_vanishes`` reads (``RunLike.signal``),
#: besides ``c:<controller state name>``
STATE_SIGNALS = ("epsilon", "xi", "phat_dot", "e")
#: fraction of the run that forms the default window of ``signal_vanishes`` (as the metrics)
_TAIL = 0.2
# kind -> (required keys, optional keys)
_KINDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "metric_below": (("runs", "metric", "below"), ()),
    "tail_rms_below": (("value",), ("run", "runs")),
    "converges": (("runs", "below"), ("metric", "shrink")),
    "metric_above": (("runs", "metric", "above"), ()),
    "better_than": (("a", "b", "metric"), ("factor",)),
    "lyapunov_ok": (("runs",), ()),
    "bounded": (("runs", "signal", "below"), ()),
    "parameters_converge": (("runs", "rtol"), ()),
    "signal_vanishes": (("runs", "signal", "below"), ("settle", "shrink")),
    "all_of": (("checks",), ()),
    "manual": (("reason",), ("runs",)),
}


class RunLike(Protocol):
    """What a check reads from a run (``adaptrack.scenarios.RunResult`` provides it)."""

    label: str
    status: str
    reason: str

    @property
    def ok(self) -> bool: ...

    def value(self, name: str) -> float | None: ...

    def signal(self, name: str) -> tuple[Any, Any] | None:
        """``(t, |s(t)|)`` of a derived signal (``STATE_SIGNALS``, ``c:<name>``) or None."""
        ...


@dataclass(frozen=True, kw_only=True)
class Check:
    """A parsed check: its kind, the resolved run labels and its numbers."""

    kind: str
    raw: dict[str, Any]
    runs: tuple[str, ...] = ()
    a: tuple[str, ...] = ()
    b: tuple[str, ...] = ()
    metric: str = ""
    threshold: float | None = None
    extra: float | None = None
    settle: float | None = None
    signal: str = ""
    reason: str = ""
    checks: tuple[Check, ...] = ()
    groups: frozenset[str] = frozenset()


@dataclass(frozen=True, kw_only=True)
class ClaimSpec:
    """A claim of the thesis: ``id``, the thesis's words, where, and its check."""

    id: str
    text: str
    source: str
    check: Check

    @property
    def kind(self) -> str:
        return self.check.kind

    @property
    def groups(self) -> frozenset[str]:
        """Design labels (groups) the check reads."""
        return self.check.groups

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "text": self.text, "source": self.source, "check": self.check.raw}


@dataclass(frozen=True, kw_only=True)
class ClaimVerdict:
    """The decision on one claim and the numbers behind it."""

    claim: ClaimSpec
    verdict: str
    summary: str
    values: dict[str, Any] = field(default_factory=dict)

    def record(self, scenario: str) -> dict[str, Any]:
        """``{"scenario", "claim", "verdict", "evidence"}`` (one record of claims.json)."""
        return {
            "scenario": scenario,
            "claim": self.claim.id,
            "verdict": self.verdict,
            "evidence": {
                "claim_text": self.claim.text,
                "source": self.claim.source,
                "check": self.claim.check.raw,
                "summary": self.summary,
                "values": self.values,
            },
        }


# -------------------------------------------------------------------- parsing
def _select(
    f: Fields, key: str, labels: set[str], groups: Mapping[str, list[str]], adaptive: set[str]
) -> tuple[tuple[str, ...], set[str]]:
    v = f.raw(key)
    items = v if isinstance(v, list) else [v]
    order = [lab for g in groups.values() for lab in g]
    out: list[str] = []
    used: set[str] = set()
    for item in items:
        if not isinstance(item, str):
            f.fail(
                f"must be a run selector (a label, a design label, 'all', 'all-adaptive', "
                f"'all-nonadaptive') or a list of them; got {item!r}",
                key=key,
            )
            return (), used
        if item == "all":
            chosen = order
        elif item == "all-adaptive":
            chosen = [lab for lab in order if lab in adaptive]
        elif item == "all-nonadaptive":
            chosen = [lab for lab in order if lab not in adaptive]
        elif item in groups:
            chosen = groups[item]
        elif item in labels:
            chosen = [item]
        else:
            known = ", ".join(sorted(set(groups) | labels))
            f.fail(f"no run or design labelled {item!r} (known: {known})", key=key)
            return (), used
        if not chosen:
            f.fail(f"{item!r} selects no run", key=key)
        out += [c for c in chosen if c not in out]
        used |= {g for g, labs in groups.items() if set(labs) & set(chosen)}
    return tuple(out), used


def _parse_check(
    f: Fields, labels: set[str], groups: Mapping[str, list[str]], adaptive: set[str]
) -> Check | None:
    kind = f.string("kind", required=True)
    if kind is MISSING:
        return None
    if kind not in _KINDS:
        f.fail(f"unknown check kind {kind!r} (allowed: {', '.join(_KINDS)})", key="kind")
        return None
    required, optional = _KINDS[kind]
    f.allow(("kind", *required, *optional))
    n0 = len(f.problems)
    for key in required:
        f.raw(key, required=True)
    if len(f.problems) > n0:
        return None
    kw: dict[str, Any] = {"kind": kind, "raw": dict(f.data)}
    used: set[str] = set()
    for key in ("runs", "a", "b"):
        if key in f.data:
            kw[key], g = _select(f, key, labels, groups, adaptive)
            used |= g
    if kind == "tail_rms_below":
        if ("run" in f.data) == ("runs" in f.data):
            f.fail("give exactly one of run, runs", key=None)
        elif "run" in f.data:
            kw["runs"], used = _select(f, "run", labels, groups, adaptive)
        kw["metric"], kw["threshold"] = "rms_e1_tail", f.number("value")
    elif kind in ("metric_below", "metric_above", "better_than", "converges"):
        metric = f.string("metric", "max_abs_e1_tail")
        if not isinstance(metric, str) or not re.match(r"^[a-z_0-9]+$", metric):
            f.fail(f"must be a metric name such as rms_e1_tail; got {metric!r}", key="metric")
        kw["metric"] = metric
        tkey = {"metric_below": "below", "converges": "below", "metric_above": "above"}.get(kind)
        if tkey:
            kw["threshold"] = f.number(tkey, positive=True)
        ekey = {"better_than": "factor", "converges": "shrink"}.get(kind)
        if ekey and ekey in f.data:
            kw["extra"] = f.number(ekey, positive=True)
    elif kind == "bounded":
        signal = f.string("signal")
        if signal not in _SIGNALS:
            f.fail(f"must be one of {', '.join(_SIGNALS)}; got {signal!r}", key="signal")
        kw["signal"], kw["threshold"] = signal, f.number("below", positive=True)
    elif kind == "parameters_converge":
        kw["threshold"] = f.number("rtol", positive=True)
    elif kind == "signal_vanishes":
        signal = f.string("signal")
        if not isinstance(signal, str) or not (
            signal in STATE_SIGNALS or (signal.startswith("c:") and len(signal) > 2)
        ):
            f.fail(
                f"must be one of {', '.join(STATE_SIGNALS)} or c:<controller state name>; "
                f"got {signal!r}",
                key="signal",
            )
        kw["signal"], kw["threshold"] = signal, f.number("below", positive=True)
        if "settle" in f.data:
            kw["settle"] = f.number("settle", positive=True)
        if "shrink" in f.data:
            kw["extra"] = f.number("shrink", positive=True)
    elif kind == "manual":
        kw["reason"] = f.string("reason")
    elif kind == "all_of":
        subs = f.tables("checks")
        parsed = [_parse_check(s, labels, groups, adaptive) for s in subs]
        if any(p is None for p in parsed):
            return None
        kw["checks"] = tuple(parsed)
        for p in parsed:
            used |= p.groups
    if len(f.problems) > n0:
        return None
    kw["groups"] = frozenset(used)
    return Check(**kw)


def parse_claim(
    f: Fields, labels: set[str], groups: Mapping[str, list[str]], adaptive: set[str]
) -> ClaimSpec | None:
    """One ``[[claim]]`` table: ``id``, ``text``, optional ``source``, ``check``."""
    f.allow(("id", "text", "source", "check"))
    n0 = len(f.problems)
    cid = f.string("id", required=True)
    if isinstance(cid, str) and not _ID.match(cid):
        f.fail(f"must be letters, digits, '_', '.', '-'; got {cid!r}", key="id")
    text = f.string("text", required=True)
    source = f.string("source", "")
    check_fields = f.table("check", required=True)
    check = _parse_check(check_fields, labels, groups, adaptive) if check_fields else None
    if len(f.problems) > n0 or check is None:
        return None
    return ClaimSpec(id=cid, text=text, source=source, check=check)


# ----------------------------------------------------------------- evaluation
def _g(v: float | None) -> str:
    return "undefined" if v is None else f"{v:.3g}"


def _status(run: RunLike) -> str:
    return "" if run.ok else f" (stopped: {run.status}: {run.reason})"


def _evaluate(c: Check, runs: Mapping[str, RunLike]) -> tuple[str, str, dict[str, Any]]:
    sel = [runs[lab] for lab in c.runs]
    if c.kind in ("metric_below", "tail_rms_below", "converges", "metric_above"):
        vals = {r.label: r.value(c.metric) for r in sel}
        values: dict[str, Any] = {c.metric: vals}
        above = c.kind == "metric_above"
        rel = ">" if above else "<"
        parts = [f"{lab}: {c.metric} = {_g(v)}{_status(runs[lab])}" for lab, v in vals.items()]
        # a run that stopped early decides by the rule (below: fails; above: counts as
        # above) even where its metric is undefined (e.g. no tail: it stopped at t = 0+)
        if any(v is None and runs[lab].ok for lab, v in vals.items()):
            return UNCLEAR, "; ".join(parts) + " (a value is undefined)", values
        if above:
            ok = all(not runs[lab].ok or v > c.threshold for lab, v in vals.items())
        else:
            ok = all(r.ok for r in sel) and all(v < c.threshold for v in vals.values())
        if c.kind == "converges" and c.extra is not None:
            whole = c.metric.removesuffix("_tail")
            ratios = {
                r.label: (r.value(c.metric) or 0.0) / max(r.value(whole) or 0.0, 1e-300)
                for r in sel
            }
            values[f"{c.metric}/{whole}"] = ratios
            ok = ok and all(q <= c.extra for q in ratios.values())
            parts.append(f"tail/whole ratio max {max(ratios.values()):.3g} (needs <= {c.extra:g})")
        summary = "; ".join(parts) + f"; required {rel} {c.threshold:g}"
        return (HOLDS if ok else NOT_HOLDS), summary, values
    if c.kind == "better_than":
        a, b = [runs[x] for x in c.a], [runs[x] for x in c.b]
        va, vb = {r.label: r.value(c.metric) for r in a}, {r.label: r.value(c.metric) for r in b}
        values = {"a": va, "b": vb, "factor": c.extra or 1.0}
        text = (
            f"a: {', '.join(f'{k} {_g(v)}{_status(runs[k])}' for k, v in va.items())}; "
            f"b: {', '.join(f'{k} {_g(v)}{_status(runs[k])}' for k, v in vb.items())}"
        )
        if not all(r.ok for r in a):
            return NOT_HOLDS, f"{c.metric}: {text}; a run of a did not end OK", values
        b_ok = [v for k, v in vb.items() if runs[k].ok]
        if any(v is None for v in va.values()) or any(v is None for v in b_ok):
            return UNCLEAR, f"{c.metric}: {text} (a value is undefined)", values
        worst_a = max(va.values())
        ok = all(worst_a * (c.extra or 1.0) < v for v in b_ok)
        ratio = (min(b_ok) / worst_a if worst_a > 0 else math.inf) if b_ok else math.inf
        values["ratio_min_b_over_max_a"] = ratio
        return (
            (HOLDS if ok else NOT_HOLDS),
            (f"{c.metric}: {text}; min(b)/max(a) = {ratio:.3g} (needs > {c.extra or 1.0:g})"),
            values,
        )
    if c.kind == "lyapunov_ok":
        checks = {r.label: r.value("lyapunov_max_increase") for r in sel}
        oks = {r.label: r.value("lyapunov_ok") for r in sel}
        values = {
            "lyapunov_max_increase": checks,
            "lyapunov_ok": oks,
            "lyapunov_slack": {r.label: r.value("lyapunov_slack") for r in sel},
        }
        summary = "; ".join(
            f"{k}: max rise {_g(v)} (slack {_g(values['lyapunov_slack'][k])}){_status(runs[k])}"
            for k, v in checks.items()
        )
        if any(v is None for v in oks.values()):
            return UNCLEAR, summary + " (a run has no Lyapunov function)", values
        return (HOLDS if all(oks.values()) else NOT_HOLDS), summary, values
    if c.kind == "bounded":
        name = f"max_abs_{c.signal}"
        vals = {r.label: r.value(name) for r in sel}
        summary = "; ".join(f"{k}: {name} = {_g(v)}{_status(runs[k])}" for k, v in vals.items())
        if any(v is None for v in vals.values()):
            return UNCLEAR, summary + " (undefined)", {name: vals}
        ok = all(r.ok for r in sel) and all(v < c.threshold for v in vals.values())
        return (HOLDS if ok else NOT_HOLDS), summary + f"; required < {c.threshold:g}", {name: vals}
    if c.kind == "parameters_converge":
        vals = {r.label: r.value("max_rel_parameter_error") for r in sel}
        summary = "; ".join(
            f"{k}: max_i |phat_i(T) - p_i|/|p_i| = {_g(v)}{_status(runs[k])}"
            for k, v in vals.items()
        )
        if any(v is None for v in vals.values()):
            return UNCLEAR, summary, {"max_rel_parameter_error": vals}
        ok = all(r.ok for r in sel) and all(v <= c.threshold for v in vals.values())
        return (
            (HOLDS if ok else NOT_HOLDS),
            summary + f"; required <= {c.threshold:g}",
            {"max_rel_parameter_error": vals},
        )
    if c.kind == "signal_vanishes":
        return _signal_vanishes(c, sel, runs)
    if c.kind == "all_of":
        results = [_evaluate(s, runs) for s in c.checks]
        verdicts = [v for v, _, _ in results]
        if NOT_HOLDS in verdicts:
            verdict = NOT_HOLDS
        elif UNCLEAR in verdicts:
            verdict = UNCLEAR
        else:
            verdict = HOLDS
        summary = " | ".join(
            f"[{s.kind}: {v}] {t}" for s, (v, t, _) in zip(c.checks, results, strict=True)
        )
        return (
            verdict,
            summary,
            {
                f"{i}:{s.kind}": val
                for i, (s, (_, _, val)) in enumerate(zip(c.checks, results, strict=True))
            },
        )
    # manual
    values = {
        lab: {
            "final_phat": runs[lab].value("final_phat"),
            "true_p": runs[lab].value("true_p"),
            "status": runs[lab].status,
        }
        for lab in c.runs
    }
    shown = "; ".join(
        f"{lab}: phat(T) = {_list(v['final_phat'])} (true {_list(v['true_p'])}){_status(runs[lab])}"
        for lab, v in values.items()
    )
    return UNCLEAR, f"not decided by numbers: {c.reason}" + (f"; {shown}" if shown else ""), values


def adaptation_end(t: np.ndarray, rate: np.ndarray, settle: float) -> float | None:
    """First grid time after which ``rate < settle`` at every later sample (None: never)."""
    above = np.flatnonzero(~(rate < settle))  # NaN counts as not settled
    if above.size == 0:
        return float(t[0])
    j = int(above[-1]) + 1
    return float(t[j]) if j < t.size else None


def _window(run: RunLike, c: Check, t: np.ndarray) -> tuple[float | None, str]:
    """Start of the window of ``signal_vanishes`` and, when undefined, why."""
    tail = float(t[-1] - _TAIL * (t[-1] - t[0]))
    if c.settle is None:
        return tail, ""
    rate = run.signal("phat_dot")
    if rate is None:
        return None, "the run has no estimates (phat'), so adaptation cannot end"
    t_a = adaptation_end(
        np.asarray(rate[0], dtype=float), np.asarray(rate[1], dtype=float), c.settle
    )
    if t_a is None:
        return None, f"|phat'| >= {c.settle:g} at the end: adaptation has not ended"
    return max(tail, t_a), ""


def _signal_vanishes(
    c: Check, sel: list[RunLike], runs: Mapping[str, RunLike]
) -> tuple[str, str, dict[str, Any]]:
    per: dict[str, dict[str, Any]] = {}
    parts, undefined, failed = [], False, False
    for r in sel:
        sig = r.signal(c.signal)
        rec: dict[str, Any] = {
            "status": r.status,
            "adaptation_end": None,
            "window_start": None,
            "window_max": None,
            "run_max": None,
            "ratio": None,
        }
        per[r.label] = rec
        why = ""
        if sig is None:
            why = f"the run has no signal {c.signal!r}"
        else:
            t, v = np.asarray(sig[0], dtype=float), np.asarray(sig[1], dtype=float)
            t_a, why = _window(r, c, t)
            if c.settle is not None and r.signal("phat_dot") is not None:
                rate = r.signal("phat_dot")
                rec["adaptation_end"] = adaptation_end(
                    np.asarray(rate[0], dtype=float), np.asarray(rate[1], dtype=float), c.settle
                )
            if t_a is not None:
                inside = v[t >= t_a]
                if inside.size < 2:
                    why = f"the window [{t_a:.4g}, {t[-1]:.4g}] holds < 2 samples"
                else:
                    rec["window_start"] = t_a
                    rec["window_max"] = float(np.max(inside))
                    rec["run_max"] = float(np.max(v))
                    rec["ratio"] = rec["window_max"] / max(rec["run_max"], 1e-300)
        if not r.ok:
            failed = True
        if why:
            undefined = True
            parts.append(f"{r.label}: undefined ({why}){_status(r)}")
            continue
        ok = rec["window_max"] < c.threshold and (c.extra is None or rec["ratio"] <= c.extra)
        failed = failed or not ok
        ended = (
            f"adaptation ended at t = {rec['adaptation_end']:.4g}, "
            if rec["adaptation_end"] is not None
            else ""
        )
        parts.append(
            f"{r.label}: {ended}max |{c.signal}| on [{rec['window_start']:.4g}, T] = "
            f"{rec['window_max']:.3g} (whole run {rec['run_max']:.3g}, ratio "
            f"{rec['ratio']:.3g}){_status(r)}"
        )
    need = f"required < {c.threshold:g}" + (
        f" and ratio <= {c.extra:g}" if c.extra is not None else ""
    )
    window = "window: last 20 % of the run" + (
        f", from when |phat'| < {c.settle:g} for good" if c.settle is not None else ""
    )
    summary = "; ".join(parts) + f"; {need}; {window}"
    verdict = NOT_HOLDS if failed else (UNCLEAR if undefined else HOLDS)
    return verdict, summary, {c.signal: per}


def _list(values: Any) -> str:
    return "[" + ", ".join(f"{v:.4g}" for v in values or []) + "]"


def evaluate_claim(claim: ClaimSpec, runs: Mapping[str, RunLike]) -> ClaimVerdict:
    """Decide ``claim`` on the runs (by label); see the module docstring for each kind."""
    verdict, summary, values = _evaluate(claim.check, runs)
    return ClaimVerdict(claim=claim, verdict=verdict, summary=summary, values=values)
