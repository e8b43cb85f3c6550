"""The tasks of a sweep: grid and Monte Carlo runs in chunks, bisection rounds.

Every task has a deterministic key (a hash of the sweep's content hash, the design,
the round and the runs' coordinates), so a resumed sweep plans the same tasks and
finds the finished ones by their part files.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._runner import Task, failed
from ._spec import Criterion, SweepSpec

#: the ``round`` of the continuous runs (Ts = 0) beside a bisection over Ts
CONTINUOUS_ROUND = -2

__all__ = [
    "CONTINUOUS_ROUND",
    "Bracket",
    "grid_tasks",
    "monte_carlo_samples",
    "random_tasks",
    "tasks_of",
]


def _key(content_hash: str, design: str, round_: int, runs: Sequence[int], coords: Any) -> str:
    text = json.dumps([content_hash, design, round_, list(runs), coords], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def tasks_of(
    spec: SweepSpec,
    content_hash: str,
    design: str,
    runs: Sequence[tuple[int, int, dict[str, float]]],
    round_: int = -1,
) -> list[Task]:
    """Group runs ``(run, point, {target: value})`` of one design into tasks of at most
    ``spec.runs_per_task`` runs that share one ZOH period (``Ts``, when varied)."""
    by_ts: dict[float | None, list[tuple[int, int, dict[str, float]]]] = {}
    for r in runs:
        by_ts.setdefault(r[2].get("Ts"), []).append(r)
    out = []
    for ts, group in by_ts.items():
        for i in range(0, len(group), spec.runs_per_task):
            chunk = group[i : i + spec.runs_per_task]
            targets = [t for t in chunk[0][2] if t != "Ts"]
            coords = {t: [float(c[2][t]) for c in chunk] for t in targets}
            run, point = [c[0] for c in chunk], [c[1] for c in chunk]
            key = _key(content_hash, design, round_, run, [ts, coords])
            out.append(
                Task(
                    key=key, design=design, Ts=ts, coords=coords, run=run, point=point, round=round_
                )
            )
    return out


def grid_points(spec: SweepSpec) -> Iterator[dict[str, float]]:
    """The points of the axes' product, in order (the last axis fastest)."""
    targets = [a.target for a in spec.axes]
    for values in itertools.product(*(a.values for a in spec.axes)):
        yield dict(zip(targets, values, strict=True))


def grid_tasks(spec: SweepSpec, content_hash: str, design: str) -> Iterator[Task]:
    """The tasks of a grid sweep for one design, produced chunk by chunk."""
    points = grid_points(spec)
    index = itertools.count()
    while True:
        chunk = [
            (i, i, pt)
            for i, pt in zip(index, itertools.islice(points, spec.runs_per_task), strict=False)
        ]
        if not chunk:
            return
        yield from tasks_of(spec, content_hash, design, chunk)


def monte_carlo_samples(spec: SweepSpec) -> dict[str, np.ndarray]:
    """The ``n`` draws of every random target from ``numpy.random.default_rng(seed)``,
    target by target in the file's order (the same samples for every design)."""
    rng = np.random.default_rng(spec.seed)
    out = {}
    for r in spec.random:
        if r.distribution == "uniform":
            out[r.target] = rng.uniform(r.a, r.b, spec.n)
        elif r.distribution == "normal":
            out[r.target] = rng.normal(r.a, r.b, spec.n)
        else:
            out[r.target] = np.exp(rng.uniform(math.log(r.a), math.log(r.b), spec.n))
    return out


def random_tasks(
    spec: SweepSpec, content_hash: str, design: str, samples: dict[str, np.ndarray]
) -> Iterator[Task]:
    """The tasks of a Monte Carlo sweep for one design."""
    for start in range(0, spec.n, spec.runs_per_task):
        stop = min(start + spec.runs_per_task, spec.n)
        chunk = [(i, i, {t: float(v[i]) for t, v in samples.items()}) for i in range(start, stop)]
        yield from tasks_of(spec, content_hash, design, chunk)


@dataclass(kw_only=True)
class Bracket:
    """The bisection of one (design, criterion, Y point): the largest X that passed
    (``lo``) and the smallest that failed (``hi``), as far as known."""

    design: str
    criterion: Criterion
    point: int
    coords: dict[str, float]
    lo: float
    hi: float
    state: str = "start"  # start, bracketing, converged, fails_at_lower, passes_at_upper
    #: the continuous run (Ts = 0) of a bisection over Ts, beside the bracket
    continuous: dict[str, Any] | None = None

    @property
    def active(self) -> bool:
        return self.state in ("start", "bracketing")

    def trial(self, spec: SweepSpec) -> list[float]:
        """The X values of the next round: both ends first, then the midpoint."""
        assert spec.bisection is not None
        if self.state == "start":
            return [self.lo, self.hi]
        return [spec.bisection.midpoint(self.lo, self.hi)]

    def update(self, spec: SweepSpec, results: list[tuple[float, dict[str, Any]]]) -> None:
        """Take the round's rows ``(x, row)`` of this bracket and move its ends."""
        assert spec.bisection is not None
        verdict = {x: failed(self.criterion, row) for x, row in results}
        if self.state == "start":
            if verdict[self.lo]:
                self.state, self.hi = "fails_at_lower", self.lo
                return
            if not verdict[self.hi]:
                self.state, self.lo = "passes_at_upper", self.hi
                return
            self.state = "bracketing"
        else:
            ((x, bad),) = verdict.items()
            if bad:
                self.hi = x
            else:
                self.lo = x
        if self.hi - self.lo <= spec.bisection.rel_tol * self.hi:
            self.state = "converged"

    def summary(self, spec: SweepSpec) -> dict[str, Any]:
        """The bracket as a record of ``summary.json``."""
        assert spec.bisection is not None
        critical = None
        if self.state == "converged":
            critical = spec.bisection.midpoint(self.lo, self.hi)
        elif self.state == "fails_at_lower":
            critical = 0.0 if spec.bisection.lower == 0 else None
        return {
            "design": self.design,
            "criterion": self.criterion.kind,
            "point": self.point,
            **self.coords,
            "state": self.state,
            "largest_passing": self.lo if self.state in ("converged", "passes_at_upper") else None,
            "smallest_failing": self.hi if self.state in ("converged", "fails_at_lower") else None,
            "critical": critical,
            **(
                {}
                if self.continuous is None
                else {
                    "continuous_status": self.continuous["status"],
                    "continuous_failed": failed(self.criterion, self.continuous),
                    "continuous_max_abs_e1_tail": self.continuous["max_abs_e1_tail"],
                }
            ),
        }


def bisection_round_tasks(
    spec: SweepSpec, content_hash: str, brackets: Sequence[Bracket], round_: int
) -> tuple[list[Task], dict[tuple[str, int], tuple[Bracket, float]]]:
    """One round's tasks over every active bracket, and which bracket each run serves."""
    assert spec.bisection is not None
    target = spec.bisection.target
    per_design: dict[str, list[tuple[int, int, dict[str, float]]]] = {}
    owner: dict[tuple[str, int], tuple[Bracket, float]] = {}
    n_chains = len(spec.criteria)
    stride = 2 * n_chains * max(spec.n_points_total(), 1)
    for b in brackets:
        if not b.active:
            continue
        chain = [c.kind for c in spec.criteria].index(b.criterion.kind)
        for j, x in enumerate(b.trial(spec)):
            run = round_ * stride + (b.point * n_chains + chain) * 2 + j
            per_design.setdefault(b.design, []).append((run, b.point, {**b.coords, target: x}))
            owner[(b.design, run)] = (b, x)
    tasks = [
        t
        for design, runs in per_design.items()
        for t in tasks_of(spec, content_hash, design, runs, round_)
    ]
    return tasks, owner


def bisection_rounds_estimate(spec: SweepSpec) -> int:
    """About how many rounds a bracket needs (for the progress bar's total)."""
    b = spec.bisection
    assert b is not None
    if b.scale == "log":
        steps = math.log(b.upper / b.lower) / math.log1p(b.rel_tol)
    else:
        steps = (b.upper - b.lower) / (b.rel_tol * max(b.upper, 1e-300))
    return 1 + max(1, math.ceil(math.log2(max(steps, 2.0))))
