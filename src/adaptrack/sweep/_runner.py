"""One task of a sweep: many runs of one design in one ``simulate_batch`` call, one row each.

A task is a plain, picklable :class:`Task` (its design label, its ZOH period and a
column of values per varied target), so the same function runs it in this process
or on a Dask worker. Each process builds a design's runner once (synthesis and the
compiled kernels, or the kernel cache) and keeps it for the next tasks.

Targets (``docs/sweeps.md``): ``x0.<state>`` (initial plant state), ``phat0.<parameter>``
(the initial estimate of an adaptive design; for a non-adaptive design its fixed
estimate, the design constant ``<parameter>_hat``), ``p.<parameter>`` (a true
parameter of the simulated plant), ``gains.<constant>`` (a design constant, such as
``Gammainv_1_1`` = 1/Gamma), ``mu`` (the small parameter of a full-order plant's fast
subsystem, the plant simulated under the design built on its reduced model) and ``Ts``
(the ZOH period of the whole task).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..scenarios import TAIL_FRACTION, Scenario, ScenarioError, parse_scenario
from ._spec import ROW_METRICS, UNBOUNDED, Criterion, SweepSpec, parse_sweep

__all__ = ["Job", "Runner", "Task", "run_task"]


@dataclass(frozen=True, kw_only=True)
class Job:
    """What a worker needs to rebuild the sweep: the scenario file's text and where it is."""

    text: str
    filename: str
    base_dir: str | None
    quick: bool

    def load(self) -> tuple[Scenario, SweepSpec]:
        scenario = parse_scenario(self.text, filename=self.filename, base_dir=self.base_dir)
        spec = parse_sweep(scenario)
        return scenario, spec.quick_version() if self.quick else spec


@dataclass(frozen=True, kw_only=True)
class Task:
    """Runs of one design at one ZOH period: ``coords[target][i]`` is run i's value.

    ``key`` names the task's part file; ``run``, ``point`` and ``round`` number the
    rows (``point``/``round``: the bisection's Y point and round, -1 otherwise).
    """

    key: str
    design: str
    Ts: float | None
    coords: dict[str, list[float]]
    run: list[int]
    point: list[int]
    round: int = -1

    @property
    def size(self) -> int:
        return len(self.run)


@dataclass(frozen=True, kw_only=True)
class Runner:
    """A design ready to simulate: synthesized once, its kernels compiled on first use."""

    scenario: Scenario
    spec: SweepSpec
    label: str
    design: Any = field(repr=False)
    plant: Any = field(repr=False)
    reference: Any = field(repr=False)
    adaptive: bool = False
    c0: np.ndarray | None = None

    @classmethod
    def build(cls, scenario: Scenario, spec: SweepSpec, label: str) -> Runner:
        from ..geometry import analyze
        from ..model import load_model
        from ..scenarios._run import _initial_state, _references, _synthesize

        dspec = next(d for d in scenario.designs if d.group == label)
        design = _synthesize(scenario, dspec, analyze(scenario.plant))
        plant = load_model(spec.plant) if spec.plant else scenario.plant
        reference = _references(scenario)
        x0 = np.asarray(scenario.simulation.x0, dtype=float)
        c0 = _initial_state(scenario, dspec, design, x0, reference)
        c0 = np.asarray(design.controller_init if c0 is None else c0, dtype=float)
        runner = cls(
            scenario=scenario,
            spec=spec,
            label=label,
            design=design,
            plant=plant,
            reference=reference,
            adaptive=dspec.adaptive,
            c0=c0,
        )
        runner.check_targets()
        return runner

    def check_targets(self) -> None:
        """Refuse a target this design cannot vary (before any run), naming it."""
        gains = [str(s) for s in self.design.gain_symbols]
        targets = [a.target for a in self.spec.axes] + [r.target for r in self.spec.random]
        if self.spec.bisection is not None:
            targets.append(self.spec.bisection.target)
        for t in targets:
            kind, _, name = t.partition(".")
            if kind == "gains" and name not in gains:
                raise ScenarioError(
                    f"sweep: target {t!r}: design {self.label!r} has no constant {name!r} "
                    f"(known: {', '.join(gains) or 'none'})",
                    source=self.scenario.path or self.scenario.name,
                )
            if kind == "phat0" and not self.adaptive and f"{name}_hat" not in gains:
                raise ScenarioError(
                    f"sweep: target {t!r}: design {self.label!r} has no estimate of {name}",
                    source=self.scenario.path or self.scenario.name,
                )

    def arguments(self, task: Task) -> dict[str, Any]:
        """The keyword arguments of ``simulate_batch`` for the task's runs."""
        from ..sim import SimOptions

        n = task.size
        sim = self.scenario.simulation
        plant, design = self.plant, self.design
        x0 = np.tile(np.asarray(sim.x0, dtype=float), (n, 1))
        p = np.tile(np.asarray(plant.true_values, dtype=float), (n, 1))
        gains = np.tile(np.asarray(design.gain_values, dtype=float), (n, 1))
        assert self.c0 is not None
        c0 = np.tile(self.c0, (n, 1))
        extra: dict[str, Any] = {}
        lo, _ = design.estimate_slice
        states = [str(s) for s in plant.states]
        params = [str(s) for s in plant.parameter_symbols]
        gain_names = [str(s) for s in design.gain_symbols]
        for target, values in task.coords.items():
            kind, _, name = target.partition(".")
            col = np.asarray(values, dtype=float)
            if kind == "x0":
                x0[:, states.index(name)] = col
            elif kind == "p":
                p[:, params.index(name)] = col
            elif kind == "gains":
                gains[:, gain_names.index(name)] = col
            elif kind == "phat0" and self.adaptive:
                c0[:, lo + params.index(name)] = col
            elif kind == "phat0":
                gains[:, gain_names.index(f"{name}_hat")] = col
            elif kind == "mu":
                extra["mu"] = col
        opts: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v for k, v in sim.options().items()
        }
        if task.Ts is not None:
            opts["Ts"] = task.Ts
        t_final = self.spec.t_final or sim.t_final
        return {
            "reference": self.reference,
            "t_final": t_final,
            "t_eval": np.linspace(0.0, t_final, self.spec.n_points),
            "x0": x0,
            "c0": c0,
            "p": p,
            "gains": gains,
            "options": SimOptions(**opts),
            "backend": sim.backend,
            **extra,
        }

    def rows(self, task: Task) -> list[dict[str, Any]]:
        """Simulate the task's runs and measure each; trajectories are dropped at once."""
        from ..sim import simulate_batch

        runs = simulate_batch(self.design, self.plant, **self.arguments(task))
        return [self.row(task, i, traj) for i, traj in enumerate(runs)]

    def row(self, task: Task, i: int, traj: Any) -> dict[str, Any]:
        """One row: coordinates, status, stop reason, metrics, Lyapunov check, verdicts."""
        from ..analysis import lyapunov_check, metrics

        m = metrics(traj, tail_fraction=TAIL_FRACTION)
        values = {**m.to_dict(), **peaks(traj)}
        row: dict[str, Any] = {
            "design": task.design,
            "run": task.run[i],
            "point": task.point[i],
            "round": task.round,
            **{t: float(v[i]) for t, v in task.coords.items()},
        }
        if task.Ts is not None:
            row["Ts"] = float(task.Ts)
        row.update(status=m.status, reason=m.status_reason, t_stop=float(m.t_stop))
        for name in ROW_METRICS:
            v = values.get(name)
            row[name] = None if v is None or not math.isfinite(v) else float(v)
        if self.adaptive:
            ly = lyapunov_check(traj, design=self.design)
            row["lyapunov_ok"] = ly.ok
        else:
            row["lyapunov_ok"] = None
        for c in self.spec.criteria:
            row[f"failed_{c.kind}"] = failed(c, row)
        return row


def peaks(traj: Any) -> dict[str, float | None]:
    """``max_abs_x``, ``max_abs_x_tail``, ``max_abs_u``, ``max_abs_phat`` as
    :func:`adaptrack.analysis.extra_metrics` defines them (without its other metrics,
    which a row does not keep: they cost as much as the run)."""
    from ..analysis._extra import _tail

    t = np.asarray(traj.t, dtype=float)
    measured = t.size >= 2 and t[-1] > t[0]
    out: dict[str, float | None] = {}
    for name in ("x", "u", "phat"):
        arr = np.asarray(getattr(traj, name), dtype=float)
        out[f"max_abs_{name}"] = float(np.max(np.abs(arr))) if arr.size and measured else None
    x = np.asarray(traj.x, dtype=float)
    out["max_abs_x_tail"] = None
    if measured and x.size:
        peak = np.max(np.abs(x.reshape(t.size, -1)), axis=1)
        out["max_abs_x_tail"] = float(np.max(peak[_tail(t, TAIL_FRACTION)]))
    return out


def failed(criterion: Criterion, row: Mapping[str, Any]) -> bool:
    """Whether a row fails ``criterion`` (``unbounded``: STATE_BOUND or NON_FINITE;
    ``not_regulated``: any non-OK stop, or the metric over the threshold or undefined)."""
    if criterion.kind == "unbounded":
        return row["status"] in UNBOUNDED
    if row["status"] != "OK":
        return True
    v = row.get(criterion.metric or "")
    return v is None or not v <= (criterion.threshold or 0.0)


#: runners of this process, by (job, design): built once, reused by every task
_RUNNERS: dict[tuple[Job, str], Runner] = {}


def runner(job: Job, label: str) -> Runner:
    """This process's runner of ``label`` (built on first use)."""
    key = (job, label)
    if key not in _RUNNERS:
        scenario, spec = job.load()
        _RUNNERS[key] = Runner.build(scenario, spec, label)
    return _RUNNERS[key]


def run_task(job: Job, task: Task, threads: int | None = None) -> list[dict[str, Any]]:
    """The rows of one task, computed in this process (the function Dask workers run).

    Parameters
    ----------
    job
        The sweep (scenario text and where it lives, quick or not).
    task
        The runs.
    threads
        numba threads of the batch (default: all of this process's).

    Returns
    -------
    list of dict
        One row per run, in the task's order.
    """
    if threads is not None:
        import numba

        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    return runner(job, task.design).rows(task)
