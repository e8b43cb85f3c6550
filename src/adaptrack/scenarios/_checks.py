"""Deciding a claim from the numbers of the runs: one rule per check kind.

Every check reads the runs it selects through :class:`RunLike` and returns a
:class:`~._claims.Verdict`, a one-line summary with every number it used and those
numbers (``values``, stored in ``claims.json``). Three-valued logic throughout: a
definite failure (a number on the wrong side of its threshold, a run that did not
finish under the rule ``failed``) makes the check "does not hold"; otherwise a number
the runs do not define makes it "not checked"; otherwise it holds. ``docs/scenarios.md``
has the table of kinds and of the rules for unfinished runs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from ._claims import Check, ClaimSpec, ClaimVerdict, Unfinished, Verdict

__all__ = ["RunLike", "adaptation_end", "evaluate_claim"]

#: fraction of the run that forms the default window of ``signal_vanishes`` (as the metrics)
_TAIL = 0.2
_RULE_TEXT = {
    Unfinished.FAILED: "a run that did not finish counts as failed",
    Unfinished.MEASURED: "a run that did not finish is judged on the part that exists",
    Unfinished.NOT_CHECKED: "a run that did not finish leaves the check not checked",
}
_Result = tuple[Verdict, str, dict[str, Any]]


class RunLike(Protocol):
    """What a check reads from a run (``adaptrack.scenarios.RunResult`` provides it)."""

    @property
    def label(self) -> str: ...

    @property
    def status(self) -> str: ...

    @property
    def reason(self) -> str: ...

    @property
    def ok(self) -> bool: ...

    def value(self, name: str) -> Any: ...

    def signal(self, name: str) -> tuple[Any, Any] | None:
        """``(t, |s(t)|)`` of a derived signal (``STATE_SIGNALS``, ``c:<name>``) or None."""
        ...


def _g(v: float | None) -> str:
    return "undefined" if v is None else f"{v:.3g}"


def _status(run: RunLike) -> str:
    if run.ok:
        return ""
    t_stop = run.value("t_stop")
    at = f", at t = {t_stop:.4g}" if isinstance(t_stop, int | float) else ""
    return f" (stopped: {run.status}: {run.reason}{at})"


def _unfinished(c: Check, sel: Sequence[RunLike], values: dict[str, Any]) -> str:
    """Record the runs that did not finish; the summary's sentence on the rule ("" if none)."""
    stopped = [r for r in sel if not r.ok]
    if not stopped:
        return ""
    values["unfinished"] = {r.label: r.value("t_stop") for r in stopped}
    values["unfinished_rule"] = c.unfinished.value
    return f"; rule for unfinished runs: {_RULE_TEXT[c.unfinished]}"


def _combine(verdicts: Sequence[Verdict]) -> Verdict:
    for v in (Verdict.DOES_NOT_HOLD, Verdict.AMBIGUOUS, Verdict.NOT_CHECKED):
        if v in verdicts:
            return v
    return Verdict.HOLDS


def _good_side(c: Check, sel: Sequence[RunLike], values: Mapping[str, Any], ok) -> Verdict:
    """Verdict of a check that asks every run for good behaviour: ``ok(label, value)``."""
    verdicts = []
    for r in sel:
        if not r.ok and c.unfinished is Unfinished.FAILED:
            verdicts.append(Verdict.DOES_NOT_HOLD)
        elif not r.ok and c.unfinished is Unfinished.NOT_CHECKED:
            verdicts.append(Verdict.NOT_CHECKED)
        elif values[r.label] is None:
            verdicts.append(Verdict.NOT_CHECKED)
        else:
            verdicts.append(
                Verdict.HOLDS if ok(r.label, values[r.label]) else Verdict.DOES_NOT_HOLD
            )
    return _combine(verdicts)


def _threshold(c: Check, runs: Mapping[str, RunLike]) -> _Result:
    sel = [runs[lab] for lab in c.runs]
    vals = {r.label: r.value(c.metric) for r in sel}
    values: dict[str, Any] = {c.metric: vals}
    parts = [f"{lab}: {c.metric} = {_g(v)}{_status(runs[lab])}" for lab, v in vals.items()]
    rule = _unfinished(c, sel, values)
    thr = float(c.threshold or 0.0)
    if c.kind == "metric_above":
        verdicts = []
        for r in sel:
            v = vals[r.label]
            if not r.ok and c.unfinished is Unfinished.FAILED:
                verdicts.append(Verdict.HOLDS)  # a failed run counts as above
            elif (not r.ok and c.unfinished is Unfinished.NOT_CHECKED) or v is None:
                verdicts.append(Verdict.NOT_CHECKED)
            else:
                verdicts.append(Verdict.HOLDS if v > thr else Verdict.DOES_NOT_HOLD)
        verdict = _combine(verdicts)
        return verdict, "; ".join(parts) + f"; required > {thr:g}" + rule, values
    ratios: dict[str, float | None] = {}
    if c.kind == "converges" and c.extra is not None:
        whole = c.metric.removesuffix("_tail")
        for r in sel:
            tail, full = r.value(c.metric), r.value(whole)
            ratios[r.label] = None if tail is None or full is None else tail / max(full, 1e-300)
        values[f"{c.metric}/{whole}"] = ratios
        defined = [q for q in ratios.values() if q is not None]
        parts.append(
            f"tail/whole ratio max {_g(max(defined) if defined else None)} (needs <= {c.extra:g})"
        )

    def ok(label: str, v: float) -> bool:
        q = ratios.get(label)
        return v < thr and (
            c.extra is None or c.kind != "converges" or (q is not None and q <= c.extra)
        )

    verdict = _good_side(c, sel, vals, ok)
    return verdict, "; ".join(parts) + f"; required < {thr:g}" + rule, values


def _better_than(c: Check, runs: Mapping[str, RunLike]) -> _Result:
    a, b = [runs[x] for x in c.a], [runs[x] for x in c.b]
    va, vb = {r.label: r.value(c.metric) for r in a}, {r.label: r.value(c.metric) for r in b}
    factor = c.extra or 1.0
    values: dict[str, Any] = {"a": va, "b": vb, "factor": factor}
    text = (
        f"{c.metric}: a: {', '.join(f'{k} {_g(v)}{_status(runs[k])}' for k, v in va.items())}; "
        f"b: {', '.join(f'{k} {_g(v)}{_status(runs[k])}' for k, v in vb.items())}"
    )
    rule = _unfinished(c, [*a, *b], values)
    rule_c = c.unfinished
    if any(not r.ok for r in a) and rule_c is Unfinished.FAILED:
        return Verdict.DOES_NOT_HOLD, f"{text}; a run of a did not finish{rule}", values
    if any(not r.ok for r in [*a, *b]) and rule_c is Unfinished.NOT_CHECKED:
        return Verdict.NOT_CHECKED, text + rule, values
    # rule failed: a run of b that did not finish counts as worse than any run of a
    b_vals = [v for k, v in vb.items() if runs[k].ok or rule_c is Unfinished.MEASURED]
    if any(v is None for v in va.values()) or any(v is None for v in b_vals):
        return Verdict.NOT_CHECKED, f"{text} (a value is undefined){rule}", values
    worst_a = max(v for v in va.values() if v is not None)
    b_def = [v for v in b_vals if v is not None]
    holds = all(worst_a * factor < v for v in b_def)
    ratio = (min(b_def) / worst_a if worst_a > 0 else math.inf) if b_def else math.inf
    values["ratio_min_b_over_max_a"] = ratio
    verdict = Verdict.HOLDS if holds else Verdict.DOES_NOT_HOLD
    return verdict, f"{text}; min(b)/max(a) = {ratio:.3g} (needs > {factor:g}){rule}", values


def _lyapunov(c: Check, runs: Mapping[str, RunLike]) -> _Result:
    sel = [runs[lab] for lab in c.runs]
    oks = {r.label: r.value("lyapunov_ok") for r in sel}
    values: dict[str, Any] = {
        "lyapunov_max_increase": {r.label: r.value("lyapunov_max_increase") for r in sel},
        "lyapunov_ok": oks,
        "lyapunov_slack": {r.label: r.value("lyapunov_slack") for r in sel},
        "lyapunov_samples": {r.label: r.value("lyapunov_samples") for r in sel},
    }
    parts = []
    for r in sel:
        why = r.value("lyapunov_reason")
        parts.append(
            f"{r.label}: "
            + (
                f"not checked ({why})"
                if oks[r.label] is None
                else f"max rise {_g(values['lyapunov_max_increase'][r.label])} "
                f"(slack {_g(values['lyapunov_slack'][r.label])})"
            )
            + _status(r)
        )
    rule = _unfinished(c, sel, values)

    def ok(label: str, v: bool) -> bool:
        return bool(v)

    verdict = _good_side(c, sel, oks, ok)
    return verdict, "; ".join(parts) + rule, values


def _bounded(c: Check, runs: Mapping[str, RunLike]) -> _Result:
    sel = [runs[lab] for lab in c.runs]
    name = f"max_abs_{c.signal}"
    vals = {r.label: r.value(name) for r in sel}
    values: dict[str, Any] = {name: vals}
    rule = _unfinished(c, sel, values)
    thr = float(c.threshold or 0.0)
    verdict = _good_side(c, sel, vals, lambda _lab, v: v < thr)
    summary = "; ".join(f"{k}: {name} = {_g(v)}{_status(runs[k])}" for k, v in vals.items())
    return verdict, summary + f"; required < {thr:g}" + rule, values


def _parameters(c: Check, runs: Mapping[str, RunLike]) -> _Result:
    sel = [runs[lab] for lab in c.runs]
    vals = {r.label: r.value("max_rel_parameter_error") for r in sel}
    values: dict[str, Any] = {"max_rel_parameter_error": vals}
    rule = _unfinished(c, sel, values)
    thr = float(c.threshold or 0.0)
    verdict = _good_side(c, sel, vals, lambda _lab, v: v <= thr)
    summary = "; ".join(
        f"{k}: max_i |phat_i(T) - p_i|/|p_i| = {_g(v)}{_status(runs[k])}" for k, v in vals.items()
    )
    return verdict, summary + f"; required <= {thr:g}" + rule, values


def _stops(c: Check, runs: Mapping[str, RunLike]) -> _Result:
    sel = [runs[lab] for lab in c.runs]
    values: dict[str, Any] = {
        "status": {r.label: r.status for r in sel},
        "t_stop": {r.label: r.value("t_stop") for r in sel},
    }
    parts = [
        f"{r.label}: {r.status} at t = {_g(r.value('t_stop'))}"
        + (f" ({r.reason})" if r.reason else "")
        for r in sel
    ]
    holds = all(not r.ok and r.status in c.statuses for r in sel)
    verdict = Verdict.HOLDS if holds else Verdict.DOES_NOT_HOLD
    return (
        verdict,
        "; ".join(parts) + f"; required: stopped early with {' or '.join(c.statuses)}",
        values,
    )


def _manual(c: Check, runs: Mapping[str, RunLike]) -> _Result:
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
    return (
        Verdict.AMBIGUOUS,
        f"not decided by numbers: {c.reason}" + (f"; {shown}" if shown else ""),
        values,
    )


def _all_of(c: Check, runs: Mapping[str, RunLike]) -> _Result:
    results = [_evaluate(s, runs) for s in c.checks]
    summary = " | ".join(
        f"[{s.kind}: {v}] {t}" for s, (v, t, _) in zip(c.checks, results, strict=True)
    )
    values = {
        f"{i}:{s.kind}": val
        for i, (s, (_, _, val)) in enumerate(zip(c.checks, results, strict=True))
    }
    return _combine([v for v, _, _ in results]), summary, values


def _evaluate(c: Check, runs: Mapping[str, RunLike]) -> _Result:
    if c.kind in ("metric_below", "tail_rms_below", "converges", "metric_above"):
        return _threshold(c, runs)
    handler = {
        "better_than": _better_than,
        "lyapunov_ok": _lyapunov,
        "bounded": _bounded,
        "parameters_converge": _parameters,
        "signal_vanishes": _signal_vanishes,
        "stops": _stops,
        "all_of": _all_of,
        "manual": _manual,
    }[c.kind]
    return handler(c, runs)


def adaptation_end(t: np.ndarray, rate: np.ndarray, settle: float) -> float | None:
    """First grid time after which ``rate < settle`` at every later sample (None: never).

    Parameters
    ----------
    t
        The output grid.
    rate
        ``|phat'(t)|`` on that grid.
    settle
        The rate below which adaptation counts as ended.

    Returns
    -------
    float or None
        ``t[0]`` when the rate is below ``settle`` throughout; None when it is not
        below at the last sample (NaN counts as not below).

    Examples
    --------
    >>> adaptation_end(np.array([0.0, 1.0, 2.0, 3.0]), np.array([1.0, 0.1, 1.0, 0.1]), 0.5)
    3.0
    """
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


def _signal_vanishes(c: Check, runs: Mapping[str, RunLike]) -> _Result:
    sel = [runs[lab] for lab in c.runs]
    per: dict[str, dict[str, Any]] = {}
    parts: list[str] = []
    verdicts: list[Verdict] = []
    thr = float(c.threshold or 0.0)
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
        why, premise = "", False
        if sig is None:
            why = f"the run has no signal {c.signal!r}"
        else:
            t, v = np.asarray(sig[0], dtype=float), np.asarray(sig[1], dtype=float)
            t_a, why = _window(r, c, t)
            premise = "adaptation has not ended" in why
            rate = r.signal("phat_dot") if c.settle is not None else None
            if rate is not None and c.settle is not None:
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
        if not r.ok and c.unfinished is Unfinished.FAILED:
            verdicts.append(Verdict.DOES_NOT_HOLD)
        elif not r.ok and c.unfinished is Unfinished.NOT_CHECKED:
            verdicts.append(Verdict.NOT_CHECKED)
        if why:
            # the sentence's premise ("once adaptation is completed") not reached: ambiguous;
            # a signal or window the run does not have: not checked
            verdicts.append(Verdict.AMBIGUOUS if premise else Verdict.NOT_CHECKED)
            parts.append(f"{r.label}: undefined ({why}){_status(r)}")
            continue
        ok = rec["window_max"] < thr and (c.extra is None or rec["ratio"] <= c.extra)
        verdicts.append(Verdict.HOLDS if ok else Verdict.DOES_NOT_HOLD)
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
    need = f"required < {thr:g}" + (f" and ratio <= {c.extra:g}" if c.extra is not None else "")
    window = "window: last 20 % of the run" + (
        f", from when |phat'| < {c.settle:g} for good" if c.settle is not None else ""
    )
    values: dict[str, Any] = {c.signal: per}
    rule = _unfinished(c, sel, values)
    return _combine(verdicts), "; ".join(parts) + f"; {need}; {window}" + rule, values


def _list(values: Any) -> str:
    return "[" + ", ".join(f"{v:.4g}" for v in values or []) + "]"


def evaluate_claim(claim: ClaimSpec, runs: Mapping[str, RunLike]) -> ClaimVerdict:
    """Decide ``claim`` on the runs (by label); ``docs/scenarios.md`` has each kind's rule.

    Parameters
    ----------
    claim
        A parsed claim (``Scenario.claims``).
    runs
        Run label -> the run (every label the claim's check selects).

    Returns
    -------
    ClaimVerdict
        The verdict, a summary with every number used, and those numbers.
    """
    verdict, summary, values = _evaluate(claim.check, runs)
    return ClaimVerdict(claim=claim, verdict=verdict, summary=summary, values=values)
