"""Claims, their roles and verdicts, and the parser of the fixed vocabulary of checks.

A claim is one sentence (the thesis's words, with section, equation or figure
numbers, or adaptrack's own statement) and one machine-checkable ``check``. The
verdict (:class:`Verdict`) is computed from the numbers of the runs, never tuned
(:mod:`._checks` decides it); the rule of every kind is in ``docs/scenarios.md``.

Every claim has a :class:`Role`: ``thesis`` (what the thesis says, at its printed
settings or at documented choices where it gives none), ``variant`` (a thesis
sentence checked at a clearly labelled setting that is not the thesis's) or
``adaptrack`` (adaptrack's own correctness check or record, not a thesis claim: a
comparison or condition the sentence does not make belongs here, under its own
id). Reports count the three separately.

Every check over runs has a rule for runs that did not finish (:class:`Unfinished`,
the ``unfinished`` key), so a run that stopped early can never pass silently.
"""

from __future__ import annotations

import enum
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ._schema import MISSING, Fields

__all__ = [
    "MAX_CHECK_DEPTH",
    "STATE_SIGNALS",
    "Check",
    "ClaimSpec",
    "ClaimVerdict",
    "Role",
    "Unfinished",
    "Verdict",
    "parse_claim",
]


class Verdict(enum.StrEnum):
    """The decision on a claim; the value is what ``claims.json`` stores."""

    HOLDS = "holds"
    DOES_NOT_HOLD = "does not hold"
    #: the words cannot be decided by numbers (``manual``) or the sentence's premise
    #: (e.g. "once adaptation is completed") is not reached in the runs
    AMBIGUOUS = "ambiguous"
    #: the runs do not define what the check needs (an undefined metric, a Lyapunov
    #: check over too few samples, a signal the run lacks)
    NOT_CHECKED = "not checked"


class Role(enum.StrEnum):
    """Whose statement a claim is; the report gives one tally per role."""

    THESIS = "thesis"
    VARIANT = "variant"
    ADAPTRACK = "adaptrack"


class Unfinished(enum.StrEnum):
    """What a run that stopped before ``t_final`` means for a check (the ``unfinished`` key).

    ``failed``: the run counts as a failed run: it fails a check that asks for good
    behaviour (``metric_below``, ``converges``, ``bounded``, ...; side ``a`` of
    ``better_than``) and counts as bad where the check asks for bad behaviour
    (``metric_above``: above; side ``b`` of ``better_than``: worse). ``measured``: the
    check is decided on the numbers of the part of the run that exists (metrics flagged
    ``complete: false``; undefined ones make the verdict "not checked"). ``not_checked``:
    the verdict is "not checked".
    """

    FAILED = "failed"
    MEASURED = "measured"
    NOT_CHECKED = "not_checked"


#: nesting limit of ``all_of`` checks (a deeper file is refused with a one-line error,
#: not a RecursionError); real claims nest one level
MAX_CHECK_DEPTH = 8
_ID = re.compile(r"^[A-Za-z0-9_.-]+$")
_SIGNALS = ("x", "u", "phat", "e", "y")
#: signals derived from a run's states that ``signal_vanishes`` reads (``RunLike.signal``),
#: besides ``c:<controller state name>``
STATE_SIGNALS = ("epsilon", "xi", "phat_dot", "e")
# kind -> (required keys, optional keys)
_KINDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "metric_below": (("runs", "metric", "below"), ("unfinished",)),
    "tail_rms_below": (("value",), ("run", "runs", "unfinished")),
    "converges": (("runs", "below"), ("metric", "shrink", "unfinished")),
    "metric_above": (("runs", "metric", "above"), ("unfinished",)),
    "better_than": (("a", "b", "metric"), ("factor", "unfinished")),
    "lyapunov_ok": (("runs",), ("unfinished",)),
    "bounded": (("runs", "signal", "below"), ("unfinished",)),
    "parameters_converge": (("runs", "rtol"), ("unfinished",)),
    "signal_vanishes": (("runs", "signal", "below"), ("settle", "shrink", "unfinished")),
    "stops": (("runs",), ("status",)),
    "all_of": (("checks",), ()),
    "manual": (("reason",), ("runs",)),
}
#: the rule for unfinished runs when a check does not name one: "failed", except for
#: the Lyapunov check (a run that stopped says nothing about V on the rest of the span)
_DEFAULT_UNFINISHED = {"lyapunov_ok": Unfinished.NOT_CHECKED}
_STATUSES = ("STATE_BOUND", "SINGULAR", "NON_FINITE", "STEP_TOO_SMALL", "MAX_STEPS")


@dataclass(frozen=True, kw_only=True)
class Check:
    """A parsed check: its kind, the resolved run labels, its numbers and its rules."""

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
    statuses: tuple[str, ...] = ()
    unfinished: Unfinished = Unfinished.FAILED
    checks: tuple[Check, ...] = ()
    groups: frozenset[str] = frozenset()


@dataclass(frozen=True, kw_only=True)
class ClaimSpec:
    """A claim: ``id``, its sentence, where it is from, its role and its check."""

    id: str
    text: str
    source: str
    check: Check
    role: Role = Role.THESIS

    @property
    def kind(self) -> str:
        return self.check.kind

    @property
    def groups(self) -> frozenset[str]:
        """Design labels (groups) the check reads."""
        return self.check.groups

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "text": self.text,
            "source": self.source,
            "role": str(self.role),
            "check": self.check.raw,
        }


@dataclass(frozen=True, kw_only=True)
class ClaimVerdict:
    """The decision on one claim and the numbers behind it."""

    claim: ClaimSpec
    verdict: Verdict
    summary: str
    values: dict[str, Any] = field(default_factory=dict)

    def record(self, scenario: str) -> dict[str, Any]:
        """``{"scenario", "claim", "role", "verdict", "evidence"}`` (one record of
        claims.json; the verdict as its string value)."""
        return {
            "scenario": scenario,
            "claim": self.claim.id,
            "role": str(self.claim.role),
            "verdict": str(self.verdict),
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


def _choice(f: Fields, key: str, allowed: tuple[str, ...], default: str) -> str:
    value = f.string(key, default)
    if value not in allowed:
        f.fail(f"must be one of {', '.join(allowed)}; got {value!r}", key=key)
        return default
    return str(value)


def _parse_check(
    f: Fields,
    labels: set[str],
    groups: Mapping[str, list[str]],
    adaptive: set[str],
    depth: int = 1,
) -> Check | None:
    if depth > MAX_CHECK_DEPTH:
        f.fail(
            f"all_of checks nest deeper than {MAX_CHECK_DEPTH} levels; flatten them "
            "(an all_of of all_of checks is one all_of of their sub-checks)",
            key=None,
        )
        return None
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
    if "unfinished" in optional:
        default = _DEFAULT_UNFINISHED.get(kind, Unfinished.FAILED)
        kw["unfinished"] = Unfinished(
            _choice(f, "unfinished", tuple(u.value for u in Unfinished), default.value)
        )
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
    elif kind == "stops":
        statuses = f.raw("status", list(_STATUSES))
        statuses = [statuses] if isinstance(statuses, str) else statuses
        if (
            not isinstance(statuses, list)
            or not statuses
            or any(s not in _STATUSES for s in statuses)
        ):
            f.fail(
                f"must be a status or a list of them from {', '.join(_STATUSES)}; "
                f"got {f.raw('status')!r}",
                key="status",
            )
        else:
            kw["statuses"] = tuple(statuses)
    elif kind == "manual":
        kw["reason"] = f.string("reason")
    elif kind == "all_of":
        subs = f.tables("checks")
        parsed = [_parse_check(s, labels, groups, adaptive, depth + 1) for s in subs]
        if any(p is None for p in parsed):
            return None
        kw["checks"] = tuple(p for p in parsed if p is not None)
        for p in kw["checks"]:
            used |= p.groups
    if len(f.problems) > n0:
        return None
    kw["groups"] = frozenset(used)
    return Check(**kw)


def parse_claim(
    f: Fields, labels: set[str], groups: Mapping[str, list[str]], adaptive: set[str]
) -> ClaimSpec | None:
    """One ``[[claim]]`` table: ``id``, ``text``, optional ``source`` and ``role``, ``check``.

    Parameters
    ----------
    f
        The table's fields (problems are collected in ``f.problems``).
    labels
        Every run label of the scenario.
    groups
        Design label -> the run labels expanded from it.
    adaptive
        The labels of the adaptive runs (for ``all-adaptive``, ``all-nonadaptive``).

    Returns
    -------
    ClaimSpec or None
        None when the table has a problem (it is in ``f.problems``).
    """
    f.allow(("id", "text", "source", "role", "check"))
    n0 = len(f.problems)
    cid = f.string("id", required=True)
    if isinstance(cid, str) and not _ID.match(cid):
        f.fail(f"must be letters, digits, '_', '.', '-'; got {cid!r}", key="id")
    text = f.string("text", required=True)
    source = f.string("source", "")
    role = _choice(f, "role", tuple(r.value for r in Role), Role.THESIS.value)
    check_fields = f.table("check", required=True)
    check = _parse_check(check_fields, labels, groups, adaptive) if check_fields else None
    if len(f.problems) > n0 or check is None:
        return None
    return ClaimSpec(id=cid, text=text, source=source, check=check, role=Role(role))
