"""``[[design]]`` tables: one synthesis method with its options, expanded into runs.

The methods, their options, which are required and how each is checked come from
the synthesis registry (``adaptrack.synthesis.method``); nothing here lists methods.
A table whose estimate option (``phat0`` of an adaptive method, ``phat`` of
nonadaptive) is a list of vectors becomes one run per vector, labelled
``"<label> phat0=<value>"``. A table with ``mu`` (a number or a list) runs the design
on the full-order plant (its fast subsystem, with that mu; thesis §7.3), one run per
value, labelled ``"<label> mu=<value>"`` when there are several.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from ..model import Plant
from ._schema import MISSING, Fields

__all__ = ["SELECTORS", "DesignSpec", "parse_designs"]

#: run selectors of claim checks; no design may take these labels
SELECTORS = ("all", "all-adaptive", "all-nonadaptive")
_SLUG = re.compile(r"[^A-Za-z0-9_.-]+")


@dataclass(frozen=True, kw_only=True)
class DesignSpec:
    """One run: a synthesis method, its options and (for expanded lists) its phat0.

    ``group`` is the label written in the file; ``label`` is unique per run
    (``"mrac phat0=2"`` when a list of phat0 was expanded); ``slug`` is the
    label made safe for file names (``data/<slug>.nc``).
    """

    label: str
    group: str
    method: str
    options: dict[str, Any] = field(default_factory=dict)
    #: run on the full-order plant with this mu (None: on the design model)
    mu: float | None = None

    @property
    def adaptive(self) -> bool:
        """True when the method adapts estimates (the registry's ``adaptive``)."""
        from ..synthesis import method

        return method(self.method).adaptive

    @property
    def slug(self) -> str:
        return _SLUG.sub("_", self.label).strip("_") or "run"

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "label": self.label,
            "group": self.group,
            "method": self.method,
            "options": self.options,
        }
        if self.mu is not None:
            out["mu"] = self.mu
        return out


def _vector_or_list(f: Fields, key: str, q: int) -> list[list[float]] | None:
    """A vector (q numbers, or a bare number when q = 1) or a list of vectors."""
    v = f.raw(key)
    if isinstance(v, int | float) and not isinstance(v, bool):
        v = [v]
    if isinstance(v, list) and v and all(isinstance(x, list) for x in v):
        vectors = v
    elif isinstance(v, list):
        vectors = [v]
    else:
        f.fail(f"must be {q} numbers or a list of such vectors; got {v!r}", key=key)
        return None
    out = []
    for i, vec in enumerate(vectors):
        vals = [f.check_number(x, f"{key}[{i}]") for x in vec]
        if any(x is None for x in vals):
            return None
        if len(vals) != q:
            f.fail(
                f"each vector needs {q} entries (one per unknown parameter); got {vec!r}", key=key
            )
            return None
        out.append(vals)
    return out


def _fmt_vector(vec: Sequence[float]) -> str:
    s = [f"{v:g}" for v in vec]
    return s[0] if len(s) == 1 else "(" + ", ".join(s) + ")"


def _parse_design(f: Fields, plant: Plant | None) -> list[DesignSpec]:
    from ..synthesis import method as registered
    from ..synthesis import methods

    label = f.string("label", required=True)
    name = f.string("method", required=True)
    if not isinstance(label, str) or not isinstance(name, str):
        return []
    if not label.strip() or label in SELECTORS:
        f.fail(
            f"must be a non-empty name other than {', '.join(SELECTORS)}; got {label!r}",
            key="label",
        )
    if name not in methods():
        f.fail(f"unknown method {name!r} (allowed: {', '.join(methods())})", key="method")
        return []
    record = registered(name)
    f.allow(("label", "method", "mu", *record.option_names))
    n0 = len(f.problems)
    gain_keys = [o.name for o in record.options if o.kind == "gains"]
    given = [k for k in gain_keys if k in f.data]
    if gain_keys and len(given) != 1:
        f.fail(
            f"give exactly one of {', '.join(gain_keys)}; got {', '.join(given) or 'none'}",
            key=None,
        )
    opts: dict[str, Any] = {}
    for option in record.options:
        key = option.name
        if option.kind == "gains":
            if key in f.data:
                opts[key] = _gains(f, key)
        elif option.kind == "matrix":
            v = f.matrix(key)
            if v is not MISSING:
                opts[key] = v
        elif option.kind == "positive":
            v = f.number(key, positive=True)
            if v is not MISSING:
                opts[key] = v
        elif option.kind == "choice":
            v = f.string(key)
            if v is not MISSING:
                if v not in option.choices:
                    f.fail(f"unknown {key} {v!r} (allowed: {', '.join(option.choices)})", key=key)
                opts[key] = v
        elif option.kind == "value":
            v = f.raw(key)
            if v is not MISSING:
                opts[key] = v
        if option.required and key not in f.data and not set(option.unless) & set(f.data):
            f.fail(f"required for method = {name!r} ({option.required})", key=key)
    estimate_key = record.estimate
    vectors: list[list[float] | None] | None = [None]
    if estimate_key is not None and estimate_key in f.data:
        q = plant.n_parameters if plant is not None else 0
        listed = _vector_or_list(f, estimate_key, q)
        vectors = None if listed is None else list(listed)
    mus = _mus(f, plant)
    if len(f.problems) > n0 or vectors is None:
        return []
    out = []
    for vec in vectors:
        o = dict(opts)
        run_label = label
        if vec is not None:
            o[str(estimate_key)] = vec
            if len(vectors) > 1:
                run_label = f"{label} {estimate_key}={_fmt_vector(vec)}"
        for mu in mus:
            mu_label = f"{run_label} mu={mu:g}" if len(mus) > 1 else run_label
            out.append(DesignSpec(label=mu_label, group=label, method=name, options=o, mu=mu))
    return out


def _mus(f: Fields, plant: Plant | None) -> list[float | None]:
    """``mu``: absent (the design model), or positive numbers (the full-order plant)."""
    if "mu" not in f.data:
        return [None]
    if plant is not None and plant.fast is None:
        f.fail(
            f"plant {plant.name} has no fast subsystem; mu applies only to a full-order plant",
            key="mu",
        )
        return [None]
    values = f.numbers("mu")
    if not isinstance(values, list) or not values:
        return [None]
    if any(not (v > 0 and v < float("inf")) for v in values):
        f.fail(f"must be positive finite numbers; got {values!r}", key="mu")
        return [None]
    return list(values)


def _gains(f: Fields, key: str) -> Any:
    """A gain option: numbers, or one list of numbers per output (MIMO)."""
    v = f.raw(key)
    if isinstance(v, list) and v and all(isinstance(r, list) for r in v):
        bad = [x for r in v for x in r if isinstance(x, bool) or not isinstance(x, int | float)]
        if bad:
            f.fail(f"must hold numbers only; got {v!r}", key=key)
            return None
        return [[float(x) for x in r] for r in v]
    return f.numbers(key)


def parse_designs(
    tables: list[Fields], plant: Plant | None, problems: list[str]
) -> list[DesignSpec]:
    """Every ``[[design]]`` table, expanded; labels and file names must be unique."""
    out: list[DesignSpec] = []
    for f in tables:
        out += _parse_design(f, plant)
    labels = [d.label for d in out]
    groups = [f.data.get("label") for f in tables]
    for dup in sorted({x for x in groups if isinstance(x, str) and groups.count(x) > 1}):
        problems.append(f"design: label {dup!r} is used by more than one [[design]] table")
    slugs = [d.slug for d in out]
    for dup in sorted({s for s in slugs if slugs.count(s) > 1}):
        if labels.count(dup) <= 1:
            problems.append(f"design: two labels give the same file name {dup!r}; rename one")
    return out
