"""Decentralized scenario files (thesis Ch. 8): the problem, its designs, claims and choices.

A decentralized scenario file has ``kind = "decentralized"`` at its top level and a
``problem``, one of :data:`PROBLEMS`:

- ``stabilization`` (§8.2, Theorem 8.2.1): an interconnected system (bundled name or file),
  one run per ``[[design]]`` (its ``alpha``, optional ``w``) from ``simulation.x0``;
- ``connective`` (§8.3.3, Theorem 8.3.3): the same, each design run under every structural
  perturbation ``e_ij`` in ``{0, 1}`` (or sampled ones, with a recorded seed);
- ``scale`` (§8.1): the chain of N perturbed second-order subsystems, one design per N;
- ``actuators`` (§8.3, Theorem 8.3.1): a manipulator driven by DC motors (8.3.1), one
  subsystem per joint, along a nominal trajectory per design;
- ``adaptive`` (§8.4, Theorem 8.4.1): interconnected pure-feedback subsystems, Algorithm I
  per subsystem plus the decentralized robust term (8.4.7).

The ``[setup]`` table and each ``[[design]]`` hold the keys of their problem (``_SCHEMA``);
claims and assumptions are those of every scenario (``docs/scenarios.md``), and the claims'
checks read the run metrics named in ``docs/decentralized.md``. Nothing is executed: the
expressions of a nominal trajectory or a reference go through the model layer's parser.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ._claims import ClaimSpec, parse_claim
from ._schema import MISSING, Fields, ScenarioError
from ._specs import AssumptionSpec, parse_assumption

__all__ = ["PROBLEMS", "DecentralizedDesignSpec", "DecentralizedScenario", "parse_decentralized"]

#: The problems a decentralized scenario can pose.
PROBLEMS = ("stabilization", "connective", "scale", "actuators", "adaptive")
#: ``--quick`` runs stop at this time.
QUICK_T_FINAL = 2.0
_SLUG = re.compile(r"[^A-Za-z0-9_.-]+")

# problem -> (problem keys, design keys); each key -> (kind, required)
_Keys = dict[str, tuple[str, bool]]
_SCHEMA: dict[str, tuple[_Keys, _Keys]] = {
    "stabilization": (
        {"system": ("str", True)},
        {"alpha": ("pos", True), "w": ("pos", False)},
    ),
    "connective": (
        {
            "system": ("str", True),
            "enumerate_up_to": ("int", False),
            "samples": ("count", False),
            "seed": ("int", False),
        },
        {"alpha": ("pos", True), "w": ("pos", False)},
    ),
    "scale": (
        {"link": ("pos", True), "seed": ("int", False)},
        {"N": ("count", True), "alpha": ("pos", True)},
    ),
    "actuators": (
        {
            "robot": ("str", True),
            "Jm": ("pos", True),
            "Bm": ("pos", True),
            "Kb": ("pos", True),
            "Km": ("pos", True),
            "R": ("pos", True),
            "r": ("pos", True),
        },
        {
            "alpha": ("pos", True),
            "xi": ("matrix", True),
            "nominal": ("strings", True),
            "offset": ("numbers", True),
        },
    ),
    "adaptive": (
        {"plants": ("strings", True), "coupling": ("table", True)},
        {
            "robust": ("bool", True),
            "alpha": ("pos", True),
            "xi": ("matrix", True),
            "gains": ("matrix_rows", True),
            "Gamma": ("pos", True),
            "a0": ("pos", True),
            "phat0": ("matrix_rows", True),
            "reference": ("strings", True),
        },
    ),
}
_TOP = (
    "kind",
    "name",
    "title",
    "description",
    "source",
    "problem",
    "setup",
    "simulation",
    "design",
    "claim",
    "assumption",
)


@dataclass(frozen=True, kw_only=True)
class DecentralizedDesignSpec:
    """One ``[[design]]``: its label and options (the keys of its problem)."""

    label: str
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def slug(self) -> str:
        return _SLUG.sub("_", self.label).strip("_") or "run"

    def to_dict(self) -> dict[str, Any]:
        return {"label": self.label, "options": self.options}


@dataclass(frozen=True, kw_only=True)
class DecentralizedScenario:
    """A decentralized scenario: everything its runner needs.

    Attributes
    ----------
    name, title, description, source
        Identification; ``source`` cites the thesis (section, equations).
    problem
        One of :data:`PROBLEMS`.
    settings
        The ``[setup]`` table (system, robot and motor data, chain data).
    t_final, n_points, x0
        The simulated span, its output grid and the initial state (``()`` where the
        problem sets it: ``scale`` draws it, ``actuators`` takes each design's offset).
    designs
        One :class:`DecentralizedDesignSpec` per ``[[design]]``.
    run_labels
        Design label -> the labels of its runs (a ``connective`` design has one run per
        structural perturbation; the others one run, labelled as the design).
    claims, assumptions
        The claims with their checks and the settings the thesis does not give.
    path
        The scenario file (None for text parsed without a file).
    quick
        True for the shortened version made by :meth:`quick_version`.
    """

    name: str
    title: str
    description: str
    source: str
    problem: str
    settings: dict[str, Any]
    t_final: float
    n_points: int
    x0: tuple[float, ...]
    designs: tuple[DecentralizedDesignSpec, ...]
    run_labels: dict[str, tuple[str, ...]]
    claims: tuple[ClaimSpec, ...]
    assumptions: tuple[AssumptionSpec, ...] = ()
    path: str | None = None
    quick: bool = False

    #: the optional capabilities of :class:`~._kind.ScenarioKind`: none for Ch. 8 (no
    #: sensitivity or [sweep] table, no source figures matched; compare and export take
    #: plant designs)
    sensitivity = None
    sweep = None
    thesis_figures = ()
    comparable = False
    exportable = False

    @property
    def kind(self) -> str:
        """``"decentralized"`` (:class:`~._kind.ScenarioKind`)."""
        return "decentralized"

    def run(self, *, out_dir: str | Path | None = None, progress: Any = None) -> Any:
        """Run every design and decide every claim (``run_decentralized_scenario``)."""
        from ._decentralized_run import run_decentralized_scenario

        return run_decentralized_scenario(self, out_dir=out_dir, progress=progress)

    def quick_version(self) -> DecentralizedScenario:
        """A shortened copy for smoke tests: at most ``QUICK_T_FINAL`` seconds."""
        return replace(
            self,
            t_final=min(self.t_final, QUICK_T_FINAL),
            n_points=min(self.n_points, 201),
            quick=True,
        )

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario as plain JSON types (``config.json``)."""
        return {
            "kind": "decentralized",
            "name": self.name,
            "title": self.title,
            "description": self.description,
            "source": self.source,
            "file": self.path,
            "quick": self.quick,
            "problem": self.problem,
            "settings": self.settings,
            "simulation": {"t_final": self.t_final, "n_points": self.n_points, "x0": list(self.x0)},
            "designs": [d.to_dict() for d in self.designs],
            "runs": {k: list(v) for k, v in self.run_labels.items()},
            "claims": [c.to_dict() for c in self.claims],
            "assumptions": [a.to_dict() for a in self.assumptions],
        }


def _value(f: Fields, key: str, kind: str, required: bool) -> Any:
    if kind == "str":
        return f.string(key, required=required)
    if kind in ("pos", "int", "count"):
        return f.number(
            key,
            required=required,
            positive=kind != "int",
            nonnegative=kind == "int",
            integer=kind != "pos",
        )
    if kind == "numbers":
        return f.numbers(key, required=required)
    if kind == "bool":
        v = f.raw(key, required=required)
        if v is not MISSING and not isinstance(v, bool):
            f.fail(f"must be true or false; got {v!r}", key=key)
            return MISSING
        return v
    v = f.raw(key, required=required)
    if v is MISSING:
        return v
    if kind == "table":
        if not (isinstance(v, dict) and all(isinstance(e, str) for e in v.values())):
            f.fail(f'must be a table of expressions (state = "text"); got {v!r}', key=key)
            return MISSING
        return dict(v)
    if kind == "strings":
        if not (isinstance(v, list) and v and all(isinstance(s, str) for s in v)):
            f.fail(f"must be a non-empty list of strings; got {v!r}", key=key)
            return MISSING
        return list(v)
    # matrix (square, non-negative) or matrix_rows (a list of lists of numbers)
    ok = isinstance(v, list) and v and all(isinstance(r, list) and r for r in v)
    ok = ok and all(
        isinstance(x, int | float) and not isinstance(x, bool)
        for r in v
        for x in r  # type: ignore[union-attr]
    )
    if kind == "matrix":
        ok = ok and all(len(r) == len(v) and min(r) >= 0 for r in v)
    if not ok:
        what = "a square table of non-negative numbers" if kind == "matrix" else "rows of numbers"
        f.fail(f"must be {what}; got {v!r}", key=key)
        return MISSING
    return [[float(x) for x in r] for r in v]


def _keys(f: Fields, schema: _Keys, also: tuple[str, ...] = ()) -> dict[str, Any] | None:
    f.allow((*schema, *also))
    n0 = len(f.problems)
    out = {}
    for key, (kind, required) in schema.items():
        v = _value(f, key, kind, required)
        if v is not MISSING:
            out[key] = v
    return out if len(f.problems) == n0 else None


def parse_decentralized(
    data: dict[str, Any],
    *,
    filename: str,
    base_dir: str | Path | None = None,
    run_labels: Any = None,
) -> DecentralizedScenario:
    """Build a :class:`DecentralizedScenario` from a parsed TOML table.

    Parameters
    ----------
    data
        The file's table (``kind = "decentralized"``).
    filename
        Prefix of error messages.
    base_dir
        Folder against which a relative ``system`` file is resolved.
    run_labels
        ``run_labels(problem, settings, design) -> labels`` for designs that expand to
        several runs (the runner module's, so the parser need not load systems itself);
        default: one run per design.

    Raises
    ------
    ScenarioError
        With every problem found, on one line.
    """
    problems: list[str] = []
    top = Fields(data, "", problems)
    top.allow(_TOP)
    name = top.string("name", required=True)
    problem = top.string("problem", required=True)
    if isinstance(problem, str) and problem not in PROBLEMS:
        top.fail(f"must be one of {', '.join(PROBLEMS)}; got {problem!r}", key="problem")
    if problems:
        raise ScenarioError(problems, source=filename)
    problem_keys, design_keys = _SCHEMA[problem]
    pf = top.table("setup", required=True)
    settings = _keys(pf, problem_keys) if pf is not None else None
    sim = top.table("simulation", required=True)
    t_final, n_points, x0 = 10.0, 1001, ()
    if sim is not None:
        sim.allow(("t_final", "n_points", "x0"))
        t_final = sim.number("t_final", required=True, positive=True)
        n_points = sim.number("n_points", 1001, positive=True, integer=True)
        if isinstance(n_points, int) and not 11 <= n_points <= 100_001:
            sim.fail(f"must be in [11, 100001]; got {n_points}", key="n_points")
        x0 = tuple(sim.numbers("x0", []) or ())
    designs: list[DecentralizedDesignSpec] = []
    for table in top.tables("design", required=True):
        label = table.string("label", required=True)
        options = _keys(table, design_keys, also=("label",))
        if isinstance(label, str) and options is not None:
            designs.append(DecentralizedDesignSpec(label=label, options=options))
    ref = settings.get("system") if settings else None
    if isinstance(ref, str) and ref.endswith(".toml") and not Path(ref).is_absolute():
        settings["system"] = str(Path(base_dir or Path.cwd()) / ref)  # type: ignore[index]
    labels_of: dict[str, tuple[str, ...]] = {}
    if settings is not None and not problems:
        for d in designs:
            try:
                labels_of[d.label] = (
                    tuple(run_labels(problem, settings, d)) if run_labels else (d.label,)
                )
            except (ValueError, ScenarioError) as exc:
                problems.append(f"design {d.label!r}: {exc}")
    seen = [lab for labs in labels_of.values() for lab in labs]
    for dup in sorted({s for s in seen if seen.count(s) > 1}):
        problems.append(f"design: label {dup!r} is used more than once")
    labels = set(seen)
    groups = {k: list(v) for k, v in labels_of.items()}
    claims = [parse_claim(c, labels, groups, set()) for c in top.tables("claim")]
    ids = [c.id for c in claims if c is not None]
    for dup in sorted({i for i in ids if ids.count(i) > 1}):
        problems.append(f"claim: id {dup!r} is used more than once")
    assumptions = [parse_assumption(a) for a in top.tables("assumption")]
    if problems or settings is None or not isinstance(t_final, float):
        raise ScenarioError(problems or ["invalid scenario"], source=filename)
    return DecentralizedScenario(
        name=name,
        title=top.string("title", "") or name,
        description=(top.string("description", "") or "").strip(),
        source=top.string("source", "") or "",
        problem=problem,
        settings=settings,
        t_final=t_final,
        n_points=int(n_points),
        x0=x0,
        designs=tuple(designs),
        run_labels=labels_of,
        claims=tuple(c for c in claims if c is not None),
        assumptions=tuple(a for a in assumptions if a is not None),
    )
