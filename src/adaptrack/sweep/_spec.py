"""The ``[sweep]`` table of a scenario file: what is varied, how, and what counts as failure.

Three kinds share one format (``docs/sweeps.md``):

- ``grid``: the Cartesian product of the ``[[sweep.axis]]`` values, one run each;
- ``monte_carlo``: ``n`` runs whose ``[[sweep.random]]`` coordinates are drawn from
  their distributions by a seeded generator (the seed is recorded);
- ``bisection``: for every point of the ``[[sweep.axis]]`` grid (the "Y" values), the
  critical value of the ``[sweep.bisection]`` target X at which the runs change from
  success to failure, bracketed by ``lower`` and ``upper`` and bisected to ``rel_tol``.

The failure criterion is always stated: ``unbounded`` (the run stopped with
``STATE_BOUND`` or ``NON_FINITE``) or ``not_regulated`` (unbounded, or ``metric`` over
``threshold``). Every problem of the table is collected and raised once as a one-line
:class:`~adaptrack.scenarios.ScenarioError` before anything runs.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, replace
from typing import Any

from ..scenarios import Scenario, ScenarioError
from ..scenarios._schema import MISSING, Fields

__all__ = [
    "KINDS",
    "ROW_METRICS",
    "Axis",
    "Bisection",
    "Criterion",
    "RandomAxis",
    "SweepSpec",
    "parse_sweep",
]

KINDS = ("grid", "monte_carlo", "bisection")
CRITERIA = ("unbounded", "not_regulated")
#: statuses that make a run "unbounded"
UNBOUNDED = ("STATE_BOUND", "NON_FINITE")
#: the metrics of every row (``docs/sweeps.md``); ``not_regulated`` may name any of them
ROW_METRICS = (
    "rms_e1",
    "rms_e1_tail",
    "max_abs_e1",
    "max_abs_e1_tail",
    "max_abs_x",
    "max_abs_x_tail",
    "max_abs_u",
    "max_abs_phat",
    "final_parameter_error",
)
DISTRIBUTIONS = {
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "loguniform": ("low", "high"),
}
#: the target prefixes: per-run vectors of simulate_batch, and the batch-wide ZOH period
TARGET_KINDS = ("x0", "phat0", "p", "gains")
#: largest number of runs of one sweep (a grid product or n)
MAX_RUNS = 10_000_000
MAX_ROUNDS = 60


@dataclass(frozen=True, kw_only=True)
class Axis:
    """One grid axis: a target (``"x0.x1"``, ``"phat0.p"``, ``"p.p"``, ``"gains.k_1"``,
    ``"mu"``, ``"Ts"``) and its values."""

    target: str
    values: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"target": self.target, "values": list(self.values)}


@dataclass(frozen=True, kw_only=True)
class RandomAxis:
    """One Monte Carlo coordinate: a target and its distribution with the parameters."""

    target: str
    distribution: str
    a: float
    b: float

    def to_dict(self) -> dict[str, Any]:
        names = DISTRIBUTIONS[self.distribution]
        return {
            "target": self.target,
            "distribution": self.distribution,
            names[0]: self.a,
            names[1]: self.b,
        }


@dataclass(frozen=True, kw_only=True)
class Bisection:
    """The critical value of ``target`` in ``[lower, upper]``, to ``rel_tol`` of it.

    ``scale = "log"`` bisects at the geometric mean (for targets spanning decades, such
    as mu); ``"linear"`` at the arithmetic mean.
    """

    target: str
    lower: float
    upper: float
    rel_tol: float = 0.01
    scale: str = "log"

    def midpoint(self, lo: float, hi: float) -> float:
        return math.sqrt(lo * hi) if self.scale == "log" else 0.5 * (lo + hi)

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True, kw_only=True)
class Criterion:
    """What counts as a failed run: ``unbounded`` or ``not_regulated`` (metric > threshold)."""

    kind: str
    metric: str | None = None
    threshold: float | None = None

    def describe(self) -> str:
        if self.kind == "unbounded":
            return "unbounded: the run stopped with STATE_BOUND or NON_FINITE"
        return (
            f"not regulated: unbounded, or {self.metric} > {self.threshold:g} "
            "(a run that stopped for another reason counts as failed)"
        )

    def to_dict(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if v is not None}


@dataclass(frozen=True, kw_only=True)
class SweepSpec:
    """A checked ``[sweep]`` table (see the module docstring for the kinds)."""

    kind: str
    designs: tuple[str, ...]
    criteria: tuple[Criterion, ...]
    axes: tuple[Axis, ...] = ()
    random: tuple[RandomAxis, ...] = ()
    n: int = 0
    seed: int | None = None
    bisection: Bisection | None = None
    t_final: float | None = None
    n_points: int = 201
    runs_per_task: int = 64
    plant: str | None = None
    quick: bool = False
    quick_settings: dict[str, Any] | None = None
    linearized: tuple[str, ...] = ()
    claims: tuple[Any, ...] = ()

    @property
    def criterion(self) -> Criterion:
        """The criterion the bisection follows (the first one listed)."""
        return self.criteria[0]

    def quick_version(self) -> SweepSpec:
        """The reduced sweep of ``--quick``: axes cut to their ends and middle (or to
        ``quick.axis_points`` values), ``quick.n`` Monte Carlo runs (default 16), the
        bisection to ``quick.rel_tol`` (default 0.1), ``quick.t_final`` when given."""
        q = dict(self.quick_settings or {})
        points = int(q.get("axis_points", 3))

        def cut(values: tuple[float, ...]) -> tuple[float, ...]:
            if len(values) <= points:
                return values
            idx = sorted({round(i * (len(values) - 1) / (points - 1)) for i in range(points)})
            return tuple(values[i] for i in idx) if points > 1 else values[:1]

        bis = self.bisection
        if bis is not None:
            bis = replace(bis, rel_tol=float(q.get("rel_tol", max(bis.rel_tol, 0.1))))
        return replace(
            self,
            axes=tuple(replace(a, values=cut(a.values)) for a in self.axes),
            n=min(self.n, int(q.get("n", 16))),
            bisection=bis,
            t_final=q.get("t_final", self.t_final),
            quick=True,
        )

    def n_points_total(self) -> int:
        """Runs of a grid (per design) or of the Monte Carlo; points of the Y grid of a
        bisection."""
        if self.kind == "monte_carlo":
            return self.n
        return math.prod(len(a.values) for a in self.axes) if self.axes else 1

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "designs": list(self.designs),
            "criteria": [c.to_dict() for c in self.criteria],
            "axes": [a.to_dict() for a in self.axes],
            "random": [r.to_dict() for r in self.random],
            "n": self.n,
            "seed": self.seed,
            "bisection": self.bisection.to_dict() if self.bisection else None,
            "t_final": self.t_final,
            "n_points": self.n_points,
            "runs_per_task": self.runs_per_task,
            "plant": self.plant,
            "quick": self.quick,
        }

    def content_hash(self, scenario: Scenario) -> str:
        """A hash of everything the rows depend on: this spec and the scenario's plant,
        reference, simulation settings and designs (not its text, claims or choices)."""
        resolved = scenario.to_dict()
        rows_from = {k: resolved[k] for k in ("plant", "reference", "simulation", "designs")}
        text = json.dumps(
            {"sweep": self.to_dict(), "scenario": rows_from}, sort_keys=True, default=str
        )
        return hashlib.sha256(text.encode()).hexdigest()[:24]


# ------------------------------------------------------------------ parsing
def _target(f: Fields, key: str, scenario: Scenario) -> Any:
    text = f.string(key, required=True)
    if not isinstance(text, str):
        return None
    if text == "Ts":
        return text
    if text == "mu":
        if scenario.plant.fast is None:
            f.fail(
                f"target 'mu' needs a plant with a fast subsystem ([fast]); plant "
                f"{scenario.plant.name} has none",
                key=key,
            )
            return None
        return text
    kind, _, name = text.partition(".")
    plant = scenario.plant
    known = {
        "x0": [str(s) for s in plant.states],
        "phat0": [str(s) for s in plant.parameter_symbols],
        "p": [str(s) for s in plant.parameter_symbols],
    }
    if kind not in TARGET_KINDS or not name:
        f.fail(
            f"unknown target {text!r}: give x0.<state>, phat0.<parameter>, p.<parameter>, "
            "gains.<design constant>, mu or Ts",
            key=key,
        )
        return None
    if kind in known and name not in known[kind]:
        f.fail(
            f"{text!r}: no {'state' if kind == 'x0' else 'parameter'} {name!r} in plant "
            f"{plant.name} (known: {', '.join(known[kind]) or 'none'})",
            key=key,
        )
        return None
    return text


def _values(f: Fields) -> tuple[float, ...] | None:
    """``values = [...]``, or ``start``/``stop``/``num`` (``spacing = "linear" | "log"``)."""
    if "values" in f.data:
        f.allow(("target", "values"))
        v = f.numbers("values")
        return tuple(v) if isinstance(v, list) else None
    f.allow(("target", "start", "stop", "num", "spacing"))
    start = f.number("start", required=True)
    stop = f.number("stop", required=True)
    num = f.number("num", required=True, positive=True, integer=True)
    spacing = f.string("spacing", "linear")
    if spacing not in ("linear", "log"):
        f.fail(f"must be 'linear' or 'log'; got {spacing!r}", key="spacing")
        return None
    if not all(isinstance(v, float | int) for v in (start, stop, num)):
        return None
    if num > MAX_RUNS:
        f.fail(f"at most {MAX_RUNS}; got {num}", key="num")
        return None
    if spacing == "log" and not (start > 0 and stop > 0):
        f.fail(f"log spacing needs start, stop > 0; got {start}, {stop}", key="spacing")
        return None
    if num == 1:
        return (float(start),)
    if spacing == "log":
        ratio = math.log(stop / start)
        return tuple(start * math.exp(ratio * i / (num - 1)) for i in range(num))
    return tuple(start + (stop - start) * i / (num - 1) for i in range(num))


def _criteria(f: Fields) -> tuple[Criterion, ...]:
    raw = f.raw("criterion", required=True)
    items = raw if isinstance(raw, list) else [raw]
    out = []
    for i, item in enumerate(items):
        where = "criterion" if not isinstance(raw, list) else f"criterion[{i}]"
        if isinstance(item, str):
            item = {"kind": item}
        c = Fields(item, f.where(where), f.problems)
        c.allow(("kind", "metric", "threshold"))
        kind = c.string("kind", required=True)
        if kind is MISSING:
            continue
        if kind not in CRITERIA:
            c.fail(f"unknown criterion {kind!r} (allowed: {', '.join(CRITERIA)})", key="kind")
            continue
        if kind == "unbounded":
            if "metric" in c.data or "threshold" in c.data:
                c.fail("'unbounded' takes no metric or threshold", key=None)
            out.append(Criterion(kind=kind))
            continue
        metric = c.string("metric", required=True)
        threshold = c.number("threshold", required=True, positive=True)
        if isinstance(metric, str) and metric not in ROW_METRICS:
            c.fail(f"unknown metric {metric!r} (allowed: {', '.join(ROW_METRICS)})", key="metric")
            continue
        if isinstance(metric, str) and isinstance(threshold, float):
            out.append(Criterion(kind=kind, metric=metric, threshold=threshold))
    return tuple(out)


def parse_sweep(scenario: Scenario) -> SweepSpec:
    """The checked ``[sweep]`` table of ``scenario``.

    Parameters
    ----------
    scenario
        A loaded scenario (``Scenario.sweep`` holds the table as read).

    Returns
    -------
    SweepSpec

    Raises
    ------
    ScenarioError
        When the scenario has no ``[sweep]`` table or it is invalid; one line with
        every problem, naming each field (``sweep.axis[0].target: ...``).
    """
    where = scenario.path or f"{scenario.name}.toml"
    if getattr(scenario, "sweep", None) is None:  # robot and Ch. 8 scenarios have none
        raise ScenarioError(
            f"scenario {scenario.name!r} has no [sweep] table (see docs/sweeps.md)", source=where
        )
    problems: list[str] = []
    f = Fields(scenario.sweep, "sweep", problems)
    f.allow(
        (
            "kind",
            "designs",
            "criterion",
            "axis",
            "random",
            "n",
            "seed",
            "bisection",
            "t_final",
            "n_points",
            "runs_per_task",
            "plant",
            "quick",
            "linearized",
            "claim",
        )
    )
    kind = f.string("kind", required=True)
    if isinstance(kind, str) and kind not in KINDS:
        f.fail(f"unknown kind {kind!r} (allowed: {', '.join(KINDS)})", key="kind")
    groups = scenario.groups
    designs = f.raw("designs", list(groups))
    if isinstance(designs, str):
        designs = [designs]
    if not isinstance(designs, list) or not designs or any(d not in groups for d in designs):
        f.fail(
            f"must be a list of [[design]] labels (known: {', '.join(groups)}); got {designs!r}",
            key="designs",
        )
        designs = []
    for d in designs:
        if len([x for x in scenario.designs if x.group == d]) > 1:
            f.fail(
                f"design {d!r} expands to several runs (a list of phat0); sweep phat0 "
                "with an axis instead",
                key="designs",
            )
    criteria = _criteria(f)
    axes = []
    for a in f.tables("axis"):
        target = _target(a, "target", scenario)
        values = _values(a)
        if target is not None and values is not None:
            axes.append(Axis(target=target, values=values))
    targets = [a.target for a in axes]
    random = []
    for r in f.tables("random"):
        target = _target(r, "target", scenario)
        dist = r.string("distribution", required=True)
        if dist is MISSING:
            continue
        if dist not in DISTRIBUTIONS:
            r.fail(
                f"unknown distribution {dist!r} (allowed: {', '.join(DISTRIBUTIONS)})",
                key="distribution",
            )
            continue
        names = DISTRIBUTIONS[dist]
        r.allow(("target", "distribution", *names))
        a_, b_ = (r.number(k, required=True) for k in names)
        if not (isinstance(a_, float) and isinstance(b_, float)):
            continue
        if dist == "normal" and not b_ > 0:
            r.fail(f"std must be > 0; got {b_}", key="std")
        elif dist != "normal" and not b_ > a_:
            r.fail(f"needs low < high; got {a_}, {b_}", key="high")
        elif dist == "loguniform" and not a_ > 0:
            r.fail(f"needs low > 0; got {a_}", key="low")
        elif target is not None:
            if target == "Ts":
                r.fail("Ts cannot be random (it is one value per batch); use an axis", key="target")
                continue
            random.append(RandomAxis(target=target, distribution=dist, a=a_, b=b_))
    targets += [r.target for r in random]
    for dup in sorted({t for t in targets if targets.count(t) > 1}):
        f.fail(f"target {dup!r} is varied twice", key=None)
    n = f.number("n", 0, positive=True, integer=True)
    seed = f.number("seed", None, nonnegative=True, integer=True)
    bisection = None
    b = f.table("bisection")
    if b is not None:
        b.allow(("target", "lower", "upper", "rel_tol", "scale"))
        target = _target(b, "target", scenario)
        lower = b.number("lower", required=True, nonnegative=True)
        upper = b.number("upper", required=True, positive=True)
        rel_tol = b.number("rel_tol", 0.01, positive=True)
        scale = b.string("scale", "log")
        if scale not in ("log", "linear"):
            b.fail(f"must be 'log' or 'linear'; got {scale!r}", key="scale")
        elif isinstance(lower, float) and isinstance(upper, float):
            if not upper > lower:
                b.fail(f"needs lower < upper; got {lower}, {upper}", key="upper")
            elif scale == "log" and not lower > 0:
                b.fail(
                    f"log bisection needs lower > 0; got {lower} (or scale = 'linear')", key="lower"
                )
            elif isinstance(rel_tol, float) and not rel_tol < 1:
                b.fail(f"must be in (0, 1); got {rel_tol}", key="rel_tol")
            elif target is not None and target in targets:
                b.fail(f"target {target!r} is also an axis", key="target")
            elif target is not None:
                bisection = Bisection(
                    target=target, lower=lower, upper=upper, rel_tol=rel_tol, scale=scale
                )
    if kind == "monte_carlo":
        if not random:
            f.fail("a monte_carlo sweep needs [[sweep.random]] tables", key="random")
        if not n:
            f.fail("a monte_carlo sweep needs n (the number of runs) > 0", key="n")
        if seed is None:
            f.fail("a monte_carlo sweep needs a seed (recorded with the results)", key="seed")
        if axes:
            f.fail("a monte_carlo sweep takes [[sweep.random]], not [[sweep.axis]]", key="axis")
    elif kind in ("grid", "bisection"):
        if random or n:
            f.fail(f"a {kind} sweep takes no [[sweep.random]] or n", key="random")
        if kind == "grid" and not axes:
            f.fail("a grid sweep needs at least one [[sweep.axis]]", key="axis")
        if kind == "bisection" and b is None:
            f.fail("a bisection sweep needs a [sweep.bisection] table", key="bisection")
        if kind == "grid" and b is not None:
            f.fail("a grid sweep takes no [sweep.bisection] (kind = 'bisection')", key="bisection")
    t_final = f.number("t_final", None, positive=True)
    n_points = f.number("n_points", 201, positive=True, integer=True)
    if isinstance(n_points, int) and not 2 <= n_points <= 100_000:
        f.fail(f"must be in [2, 100000]; got {n_points}", key="n_points")
    runs_per_task = f.number("runs_per_task", 64, positive=True, integer=True)
    plant = f.string("plant", None)
    quick = f.table("quick")
    quick_settings = None
    if quick is not None:
        quick.allow(("n", "rel_tol", "axis_points", "t_final"))
        quick_settings = {
            "n": quick.number("n", 16, positive=True, integer=True),
            "rel_tol": quick.number("rel_tol", 0.1, positive=True),
            "axis_points": quick.number("axis_points", 3, positive=True, integer=True),
        }
        tq = quick.number("t_final", None, positive=True)
        if tq is not None:
            quick_settings["t_final"] = tq
    linearized = f.raw("linearized", [])
    if not isinstance(linearized, list) or any(d not in designs for d in linearized):
        f.fail(f"must be a list of swept designs; got {linearized!r}", key="linearized")
        linearized = []
    elif linearized and kind != "bisection":
        f.fail("the linearized limit belongs to a bisection sweep", key="linearized")
    elif linearized and scenario.plant.fast is None:
        f.fail("the linearized limit needs a plant with a fast subsystem", key="linearized")
    elif any(d.adaptive for d in scenario.designs if d.group in linearized):
        f.fail("the linearized limit is for non-adaptive designs only", key="linearized")
    from ._claims import parse_sweep_claims

    claims = parse_sweep_claims(f.tables("claim"), tuple(designs), tuple(c.kind for c in criteria))
    size = (math.prod(len(a.values) for a in axes) if axes else 1) * max(len(designs), 1)
    if kind == "monte_carlo" and isinstance(n, int):
        size = n * max(len(designs), 1)
    if size > MAX_RUNS:
        f.fail(f"{size} runs (or bisection points) are over the limit of {MAX_RUNS}", key=None)
    if problems or not criteria or not isinstance(kind, str):
        raise ScenarioError(problems or ["sweep: invalid"], source=where)
    return SweepSpec(
        kind=kind,
        designs=tuple(designs),
        criteria=criteria,
        axes=tuple(axes),
        random=tuple(random),
        n=int(n or 0),
        seed=seed,
        bisection=bisection,
        t_final=t_final,
        n_points=n_points,
        runs_per_task=runs_per_task,
        plant=plant,
        quick_settings=quick_settings,
        linearized=tuple(linearized),
        claims=tuple(claims),
    )
