"""Running a sweep: locally (the compiled batch engine on this machine's cores) or on Dask.

The client plans the tasks (:mod:`._plan`), skips those whose part file exists, has
the rest computed (in this process, or by the workers of a ``dask.distributed``
cluster as futures that complete in any order) and writes each task's rows as it
arrives. Nothing but the counts and, for a bisection, the brackets is kept in memory.
"""

from __future__ import annotations

import functools
import itertools
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._sources import read_toml_source
from .._version import __version__
from ..scenarios import ClaimVerdict, Scenario, ScenarioError, bundled_scenarios
from ._claims import evaluate_sweep_claim
from ._linear import linearized_limits
from ._plan import (
    CONTINUOUS_ROUND,
    Bracket,
    bisection_round_tasks,
    bisection_rounds_estimate,
    grid_points,
    grid_tasks,
    monte_carlo_samples,
    random_tasks,
    tasks_of,
)
from ._runner import Job, Task, run_task, runner
from ._spec import MAX_ROUNDS, SweepSpec
from ._store import Store, SweepError
from ._summary import summarize

__all__ = ["SweepResult", "load_job", "run_sweep"]


@dataclass(frozen=True, kw_only=True)
class SweepResult:
    """What :func:`run_sweep` did: the folder, the summary (``summary.json``), the verdicts
    on the ``[[sweep.claim]]`` claims, and how many runs it computed (``computed``) or
    found finished from an earlier, interrupted call (``resumed``)."""

    folder: Path
    spec: SweepSpec
    scenario: Scenario
    summary: dict[str, Any]
    verdicts: tuple[ClaimVerdict, ...]
    computed: int
    resumed: int
    seconds: float


def load_job(source: str | Path, *, quick: bool = False) -> tuple[Job, Scenario, SweepSpec]:
    """The sweep of a scenario file or bundled name, checked before anything runs.

    Parameters
    ----------
    source
        A scenario file with a ``[sweep]`` table, or a bundled name.
    quick
        The reduced sweep (:meth:`SweepSpec.quick_version`).

    Returns
    -------
    tuple
        The :class:`Job` workers rebuild it from, the scenario and the (quick) spec.

    Raises
    ------
    ScenarioError
        When the file or its ``[sweep]`` table is invalid (one line, every field).
    """
    from importlib import resources

    root = resources.files("adaptrack.scenarios").joinpath("bundled")
    text, filename, path = read_toml_source(
        source,
        kind="scenario file or bundled scenario",
        bundled=bundled_scenarios(),
        bundled_text=lambda name: root.joinpath(f"{name}.toml").read_text(encoding="utf-8"),
        error=ScenarioError,
    )
    job = Job(
        text=text,
        filename=filename,
        base_dir=str(path.parent) if path is not None else None,
        quick=quick,
    )
    scenario, spec = job.load()
    return job, scenario, spec


class _Bar:
    """``tqdm`` progress (runs done / total and the rate) on a terminal; silent otherwise."""

    def __init__(self, total: int, label: str, show: bool | None) -> None:
        from tqdm import tqdm

        disable = (not sys.stderr.isatty()) if show is None else not show
        self.bar = tqdm(total=total, desc=label, unit="run", disable=disable, file=sys.stderr)

    def add(self, n: int) -> None:
        self.bar.update(n)

    def grow(self, total: int) -> None:
        if total > self.bar.total:
            self.bar.total = total
            self.bar.refresh()

    def close(self) -> None:
        self.bar.close()


def _local(job: Job, tasks: Iterable[Task]) -> Iterator[tuple[Task, list[dict[str, Any]]]]:
    for task in tasks:
        yield task, run_task(job, task)


def _dask_task(job: Job, task: Task) -> list[dict[str, Any]]:
    from distributed import get_worker

    return run_task(job, task, threads=get_worker().state.nthreads)


def _dask(client: Any, job: Any) -> Callable[[Iterable[Task]], Iterator[tuple[Task, Any]]]:
    """An executor on ``client``: a window of submitted tasks, refilled as each completes."""
    from distributed import as_completed

    window = 2 * max(sum(client.nthreads().values()), 1) + 2

    def execute(tasks: Iterable[Task]) -> Iterator[tuple[Task, Any]]:
        it = iter(tasks)
        pending: dict[Any, Task] = {}
        done = as_completed()

        def submit(n: int) -> None:
            for task in itertools.islice(it, n):
                future = client.submit(_dask_task, job, task, key=f"sweep-{task.key}", pure=False)
                pending[future] = task
                done.add(future)

        submit(window)
        try:
            for future in done:
                task = pending.pop(future)
                rows = future.result()
                future.release()
                submit(1)
                yield task, rows
        finally:
            for future in pending:
                future.cancel()

    return execute


def _skip(store: Store, done: set[str], tasks: Iterable[Task], counts: dict[str, int]):
    for task in tasks:
        if task.key in done:
            counts["resumed"] += task.size
        else:
            yield task


def run_sweep(
    source: str | Path,
    out: str | Path,
    *,
    scheduler: str | None = None,
    quick: bool = False,
    progress: bool | None = None,
) -> SweepResult:
    """Run (or resume) the sweep of a scenario and write it to ``out/<name>/``.

    Parameters
    ----------
    source
        A scenario file with a ``[sweep]`` table, or a bundled name (``fig7_4_1``).
    out
        The output folder; the sweep goes into ``out/<name>/`` (``out/<name>-quick/``
        with ``quick``). A folder that holds the same sweep is resumed: finished tasks
        are not run again and no row is written twice.
    scheduler
        The address of a running ``dask.distributed`` scheduler (``tcp://host:8786``),
        or a ``distributed.Client``; None runs on this machine's cores.
    quick
        The reduced sweep (:meth:`SweepSpec.quick_version`).
    progress
        Show a progress bar on stderr (default: when stderr is a terminal).

    Returns
    -------
    SweepResult

    Raises
    ------
    ScenarioError
        When the scenario or its sweep is invalid (before any run).
    SweepError
        When ``out/<name>/`` holds a different sweep, or the scheduler is unreachable.
    """
    t0 = time.perf_counter()
    job, scenario, spec = load_job(source, quick=quick)
    for label in spec.designs:
        runner(job, label)  # synthesize and check every target before any run
    content_hash = spec.content_hash(scenario)
    folder = Path(out) / (scenario.name + ("-quick" if quick else ""))
    manifest = {
        "scenario": scenario.name,
        "scenario_file": scenario.path,
        "content_hash": content_hash,
        "spec": spec.to_dict(),
        "seed": spec.seed,
        "adaptrack": __version__,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    store = Store(folder, manifest, spec)
    done = store.done()
    counts = {"computed": 0, "resumed": 0}
    client, owned = None, False
    execute: Callable[[Iterable[Task]], Iterator[tuple[Task, Any]]]
    if scheduler is None:
        execute = functools.partial(_local, job)
    else:
        client, owned = _client(scheduler)
        execute = _dask(client, client.scatter(job, broadcast=True))
    try:
        if spec.kind == "bisection":
            brackets = _bisect(
                spec, content_hash, store, done, execute, counts, scenario.name, progress
            )
        else:
            _grid(spec, content_hash, store, done, execute, counts, scenario.name, progress)
            brackets = None
    finally:
        if client is not None and owned:
            client.close()
    summary = summarize(spec, scenario, folder, brackets)
    if spec.linearized:
        summary["linearized"] = [
            rec for label in spec.linearized for rec in linearized_limits(runner(job, label), spec)
        ]
    verdicts = tuple(evaluate_sweep_claim(c, summary) for c in spec.claims)
    summary["claims"] = [v.record(scenario.name) for v in verdicts]
    store.write_json("summary.json", summary)
    return SweepResult(
        folder=folder,
        spec=spec,
        scenario=scenario,
        summary=summary,
        verdicts=verdicts,
        computed=counts["computed"],
        resumed=counts["resumed"],
        seconds=time.perf_counter() - t0,
    )


def _client(scheduler: Any) -> tuple[Any, bool]:
    if not isinstance(scheduler, str):
        return scheduler, False
    try:
        from distributed import Client
    except ImportError:
        raise SweepError(
            "--scheduler needs dask.distributed: pip install 'adaptrack[cluster]'"
        ) from None
    try:
        return Client(scheduler, timeout="10s"), True
    except (OSError, TimeoutError, ValueError) as exc:
        raise SweepError(f"cannot reach the Dask scheduler at {scheduler!r}: {exc}") from None


def _grid(spec, content_hash, store, done, execute, counts, name, progress) -> None:
    per_design = spec.n if spec.kind == "monte_carlo" else spec.n_points_total()
    bar = _Bar(per_design * len(spec.designs), name, progress)
    samples = monte_carlo_samples(spec) if spec.kind == "monte_carlo" else None

    def tasks() -> Iterator[Task]:
        for design in spec.designs:
            if samples is not None:
                yield from random_tasks(spec, content_hash, design, samples)
            else:
                yield from grid_tasks(spec, content_hash, design)

    try:
        todo = _skip(store, done, tasks(), counts)
        for task, rows in execute(todo):
            store.write(task.key, [{**r, "criterion": None} for r in rows])
            counts["computed"] += task.size
            bar.add(task.size)
    finally:
        bar.close()


def _continuous(spec, content_hash, store, done, execute, counts, brackets, points, bar) -> None:
    """The continuous run (Ts = 0) of every design at every point, beside a Ts bisection:
    ``round`` -2, ``run`` = -1 - point."""
    tasks = [
        t
        for d in spec.designs
        for t in tasks_of(
            spec,
            content_hash,
            d,
            [(-1 - i, i, {**pt, "Ts": 0.0}) for i, pt in enumerate(points)],
            CONTINUOUS_ROUND,
        )
    ]
    rows = store.read(t.key for t in tasks if t.key in done)
    counts["resumed"] += len(rows)
    for task, new in execute(t for t in tasks if t.key not in done):
        store.write(task.key, [{**r, "criterion": None} for r in new])
        counts["computed"] += task.size
        rows += new
    bar.add(len(rows))
    by_point = {(r["design"], r["point"]): r for r in rows}
    for b in brackets:
        b.continuous = by_point[(b.design, b.point)]


def _bisect(spec, content_hash, store, done, execute, counts, name, progress) -> list[Bracket]:
    assert spec.bisection is not None
    points = list(grid_points(spec)) if spec.axes else [{}]
    brackets = [
        Bracket(
            design=d,
            criterion=c,
            point=i,
            coords=pt,
            lo=spec.bisection.lower,
            hi=spec.bisection.upper,
        )
        for d in spec.designs
        for c in spec.criteria
        for i, pt in enumerate(points)
    ]
    bar = _Bar(len(brackets) * (1 + bisection_rounds_estimate(spec)), name, progress)
    try:
        if spec.bisection.target == "Ts":
            _continuous(spec, content_hash, store, done, execute, counts, brackets, points, bar)
        for round_ in range(MAX_ROUNDS):
            tasks, owner = bisection_round_tasks(spec, content_hash, brackets, round_)
            if not tasks:
                break
            results: dict[int, list[tuple[float, dict[str, Any]]]] = {}
            finished = [t for t in tasks if t.key in done]
            for row in store.read(t.key for t in finished):
                bracket, x = owner[(row["design"], row["run"])]
                results.setdefault(id(bracket), []).append((x, row))
            counts["resumed"] += sum(t.size for t in finished)
            bar.add(sum(t.size for t in finished))
            for task, rows in execute(t for t in tasks if t.key not in done):
                labelled = []
                for row in rows:
                    bracket, x = owner[(row["design"], row["run"])]
                    row = {**row, "criterion": bracket.criterion.kind}
                    results.setdefault(id(bracket), []).append((x, row))
                    labelled.append(row)
                store.write(task.key, labelled)
                counts["computed"] += task.size
                bar.add(task.size)
            for b in brackets:
                if b.active:
                    b.update(spec, results[id(b)])
            bar.grow(bar.bar.n + sum(1 for b in brackets if b.active))
    finally:
        bar.close()
    return brackets
