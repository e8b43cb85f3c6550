"""``[[design]]`` tables: one synthesis method with its options, expanded into runs.

A table whose ``phat0`` (mrac) or ``phat`` (nonadaptive) is a list of vectors
becomes one run per vector, labelled ``"<label> phat0=<value>"``.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from ..model import Plant
from ._schema import MISSING, Fields

__all__ = ["METHODS", "SELECTORS", "DesignSpec", "parse_designs"]

_GAIN_KEYS = ("poles", "coefficients", "gains")
#: options of every adaptive design that keep the estimates where the design is valid
#: (projection, sigma-modification, dead zone: ``adaptrack.synthesis`` validates them)
_ROBUST_KEYS = ("projection", "sigma", "dead_zone")
#: keys passed to synthesis as written (TOML numbers, lists, tables); synthesis
#: validates them and its one-line OptionsError names the key
_PASS_THROUGH = (*_ROBUST_KEYS, "zero_dynamics_feedback", "algorithm", "filter_init")
#: method -> option keys a ``[[design]]`` table may give (besides label and method)
METHODS: dict[str, tuple[str, ...]] = {
    "exact": _GAIN_KEYS,
    "nonadaptive": (*_GAIN_KEYS, "phat"),
    "mrac": (*_GAIN_KEYS, "Gamma", "P0", "a0", "Q", "phat0", "variant", *_ROBUST_KEYS),
    "pole_placement": (*_GAIN_KEYS, "Gamma", "Q2", "phat0", *_ROBUST_KEYS),
    "input_output": (
        *_GAIN_KEYS,
        "Gamma",
        "P0",
        "a0",
        "phat0",
        "zero_dynamics_feedback",
        "algorithm",
        "Q2",
        *_ROBUST_KEYS,
    ),
    "augmented_error": (*_GAIN_KEYS, "Gamma", "phat0", "filter_init", *_ROBUST_KEYS),
}
#: the adaptive methods and the option that holds their initial estimates
_ADAPTIVE = ("mrac", "pole_placement", "input_output", "augmented_error")
_VARIANTS = ("theorem_3_4_1", "corollary_3_4_1", "corollary_3_4_2", "theorem_3_6_1")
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

    @property
    def adaptive(self) -> bool:
        return self.method in _ADAPTIVE

    @property
    def slug(self) -> str:
        return _SLUG.sub("_", self.label).strip("_") or "run"

    def to_dict(self) -> dict[str, Any]:
        return {
            "label": self.label,
            "group": self.group,
            "method": self.method,
            "options": self.options,
        }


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
    label = f.string("label", required=True)
    method = f.string("method", required=True)
    if not isinstance(label, str) or not isinstance(method, str):
        return []
    if not label.strip() or label in SELECTORS:
        f.fail(
            f"must be a non-empty name other than {', '.join(SELECTORS)}; got {label!r}",
            key="label",
        )
    if method not in METHODS:
        f.fail(f"unknown method {method!r} (allowed: {', '.join(METHODS)})", key="method")
        return []
    f.allow(("label", "method", *METHODS[method]))
    n0 = len(f.problems)
    given = [k for k in _GAIN_KEYS if k in f.data]
    if len(given) != 1:
        f.fail(
            f"give exactly one of {', '.join(_GAIN_KEYS)}; got {', '.join(given) or 'none'}",
            key=None,
        )
    opts: dict[str, Any] = {}
    for key in given:
        v = f.raw(key)
        if isinstance(v, list) and v and all(isinstance(r, list) for r in v):
            # one list per output (MIMO)
            bad = [x for r in v for x in r if isinstance(x, bool) or not isinstance(x, int | float)]
            if bad:
                f.fail(f"must hold numbers only; got {v!r}", key=key)
            opts[key] = [[float(x) for x in r] for r in v] if not bad else None
        else:
            opts[key] = f.numbers(key)
    for key in ("Gamma", "P0", "Q", "Q2"):
        v = f.matrix(key)
        if v is not MISSING:
            opts[key] = v
    a0 = f.number("a0", positive=True)
    if a0 is not MISSING:
        opts["a0"] = a0
    for key in _PASS_THROUGH:
        v = f.raw(key)
        if v is not MISSING:
            opts[key] = v
    variant = f.string("variant")
    if variant is not MISSING:
        if variant not in _VARIANTS:
            f.fail(f"unknown variant {variant!r} (allowed: {', '.join(_VARIANTS)})", key="variant")
        opts["variant"] = variant
    if method == "mrac":
        if "Gamma" not in f.data:
            f.fail("required for method = 'mrac' (the adaptation law uses Gamma^-1)", key="Gamma")
        if "P0" not in f.data:
            f.fail("required for method = 'mrac' (P1(0) > 0: a number times I or n x n)", key="P0")
    if method == "pole_placement" and "Gamma" not in f.data:
        f.fail(
            "required for method = 'pole_placement' (the adaptation law uses Gamma^-1)", key="Gamma"
        )
    if method == "augmented_error" and "Gamma" not in f.data:
        f.fail(
            "required for method = 'augmented_error' (the adaptation law uses Gamma)", key="Gamma"
        )
    estimate_key = {
        "nonadaptive": "phat",
        "mrac": "phat0",
        "pole_placement": "phat0",
        "input_output": "phat0",
        "augmented_error": "phat0",
    }.get(method)
    vectors: list[list[float]] | None = [None]  # type: ignore[list-item]
    if estimate_key is not None:
        q = plant.n_parameters if plant is not None else 0
        if estimate_key in f.data:
            vectors = _vector_or_list(f, estimate_key, q)
        elif method == "nonadaptive":
            f.fail("required for method = 'nonadaptive' (the fixed estimates)", key="phat")
    if len(f.problems) > n0 or vectors is None:
        return []
    out = []
    for vec in vectors:
        o = dict(opts)
        run_label = label
        if vec is not None:
            o[estimate_key] = vec
            if len(vectors) > 1:
                run_label = f"{label} {estimate_key}={_fmt_vector(vec)}"
        out.append(DesignSpec(label=run_label, group=label, method=method, options=o))
    return out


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
