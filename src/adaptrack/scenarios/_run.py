"""Running a scenario: synthesize each design, simulate it, measure it, decide the claims."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import AdaptrackError
from ..analysis import (
    LyapunovCheck,
    Metrics,
    derived_signal,
    extra_metrics,
    lyapunov_check,
    metrics,
)
from ._checks import evaluate_claim
from ._claims import ClaimVerdict
from ._config import Scenario
from ._designs import DesignSpec
from ._kind import ScenarioKind
from ._schema import ScenarioError

__all__ = [
    "TAIL_FRACTION",
    "RunResult",
    "ScenarioResult",
    "SensitivityPoint",
    "run_scenario",
]

#: Fraction of the run that forms the "tail" of every tail metric (the last 20 %).
TAIL_FRACTION = 0.2
#: progress(index, total, run): called after each run (sweep runs included)
Progress = Callable[[int, int, "RunResult"], None]


@dataclass(frozen=True, kw_only=True)
class RunResult:
    """One simulated run with its metrics and Lyapunov check.

    ``value(name)`` reads any number a claim check may use: the fields of
    :class:`~adaptrack.analysis.Metrics`, the ``extra`` metrics (per error
    component ``rms_e2_tail``, ``max_abs_e2_tail``, ...; ``max_abs_x``,
    ``max_abs_phat``, ``max_rel_parameter_error``; for Algorithm IV runs
    ``max_abs_epsilon``, ``max_abs_epsilon_tail``, ``max_abs_xi``, ``max_abs_xi_tail``,
    None for other methods; :func:`adaptrack.analysis.extra_metrics`) and ``lyapunov_ok``,
    ``lyapunov_max_increase``, ``lyapunov_slack``, ``lyapunov_samples``,
    ``lyapunov_reason``. ``signal(name)`` gives ``(t, |s(t)|)`` of a signal derived from
    the states (:func:`adaptrack.analysis.derived_signal`), which the ``signal_vanishes``
    claims read.
    """

    spec: DesignSpec
    design: Any = field(repr=False, compare=False)
    trajectory: Any = field(repr=False, compare=False)
    metrics: Metrics
    extra: dict[str, Any]
    lyapunov: LyapunovCheck
    seconds: float
    kernel_key: str
    #: the effective adaptation gain and a suggested starting gain (adaptive runs;
    #: :func:`adaptrack.analysis.gain_guidance`), None otherwise
    guidance: Any = field(default=None, repr=False, compare=False)

    @property
    def label(self) -> str:
        return self.spec.label

    @property
    def status(self) -> str:
        return self.metrics.status

    @property
    def reason(self) -> str:
        return self.metrics.status_reason

    @property
    def ok(self) -> bool:
        return self.metrics.status == "OK"

    def value(self, name: str) -> Any:
        if name in self.extra:
            return self.extra[name]
        if name.startswith("lyapunov_"):
            key = {"lyapunov_slack": "slack"}.get(name, name.removeprefix("lyapunov_"))
            return getattr(self.lyapunov, key, None)
        if name in Metrics.__dataclass_fields__:
            return getattr(self.metrics, name)
        raise ScenarioError(f"unknown metric {name!r} (known: {', '.join(self.known())})")

    def known(self) -> list[str]:
        return [
            *Metrics.__dataclass_fields__,
            *self.extra,
            "lyapunov_ok",
            "lyapunov_max_increase",
            "lyapunov_slack",
            "lyapunov_samples",
            "lyapunov_reason",
        ]

    def signal(self, name: str) -> tuple[np.ndarray, np.ndarray] | None:
        """``(t, |signal(t)|)`` of a signal derived from the run
        (:func:`adaptrack.analysis.derived_signal`)."""
        return derived_signal(self.trajectory, name)

    def metrics_record(self) -> dict[str, Any]:
        """The run's record of ``metrics.json`` (the documented contract, exactly)."""
        m, ly = self.metrics, self.lyapunov
        return {
            "label": self.label,
            "design": self.spec.method,
            "status": m.status,
            "status_reason": m.status_reason,
            "complete": m.complete,
            "t_stop": m.t_stop,
            "rms_e1": m.rms_e1,
            "rms_e1_tail": m.rms_e1_tail,
            "max_abs_e1_tail": m.max_abs_e1_tail,
            "control_effort": m.control_effort,
            "final_phat": m.final_phat,
            "true_p": m.true_p,
            "lyapunov_checked": ly.checked if ly.checked else None,
            "lyapunov_max_increase": ly.max_increase,
            "lyapunov_ok": ly.ok,
        }


@dataclass(frozen=True, kw_only=True)
class SensitivityPoint:
    """One point of the sensitivity sweep: the settings, the run, the claims' verdicts."""

    Gamma: float
    P0_scale: float
    run: RunResult
    verdicts: dict[str, str]


@dataclass(frozen=True, kw_only=True)
class ScenarioResult:
    """Everything a scenario produced: runs, claim verdicts, sweep, timings."""

    scenario: Scenario
    runs: tuple[RunResult, ...]
    claims: tuple[ClaimVerdict, ...]
    sensitivity: tuple[SensitivityPoint, ...] = ()
    seconds: float = 0.0
    out_dir: Path | None = None

    def run(self, label: str) -> RunResult:
        for r in self.runs:
            if r.label == label:
                return r
        raise KeyError(label)

    def metrics_json(self) -> dict[str, Any]:
        """``metrics.json``: scenario, tail definition and one record per run."""
        return {
            "scenario": self.scenario.name,
            "tail_fraction": TAIL_FRACTION,
            "tail_definition": "last 20 % of the run",
            "runs": [r.metrics_record() for r in self.runs],
        }

    def claim_records(self) -> list[dict[str, Any]]:
        """One ``{"scenario", "claim", "verdict", "evidence"}`` record per claim."""
        return [c.record(self.scenario.name) for c in self.claims]


# ------------------------------------------------------------------ building
def _references(scenario: Scenario) -> Any:
    from ..synthesis import Reference

    refs = [r.build() for r in scenario.reference]
    return refs[0] if len(refs) == 1 else Reference.stack(refs)


def _synthesize(scenario: Scenario, spec: DesignSpec, analysis: Any) -> Any:
    from ..synthesis import method

    try:
        # the registry's factory; run options (filter_init) set c0 in simulate_design
        return method(spec.method).synthesize(scenario.plant, analysis=analysis, **spec.options)
    except AdaptrackError as exc:
        raise ScenarioError(f"design {spec.label!r}: {exc}", source=_where(scenario)) from None


def _initial_state(scenario: Scenario, spec: DesignSpec, design: Any, x0: Any, ref: Any) -> Any:
    """The run's c0 from the method's run options (registry ``initial_state``), or None."""
    from ..synthesis import method

    try:
        return method(spec.method).initial(design, x0, ref, spec.options)
    except AdaptrackError as exc:
        raise ScenarioError(f"design {spec.label!r}: {exc}", source=_where(scenario)) from None


def _where(scenario: Scenario) -> str:
    return Path(scenario.path or f"{scenario.name}.toml").name


def kernel_key(design: Any, trajectory: Any = None) -> str:
    """The codegen cache key of a run's kernels (from the trajectory's settings), or a
    hash of the design's expressions when the simulator does not report one."""
    import hashlib

    settings = getattr(trajectory, "settings", None) or {}
    if settings.get("kernel_key"):
        return str(settings["kernel_key"])
    return hashlib.sha256(design.content_key().encode()).hexdigest()[:20]


def simulate_design(
    scenario: Scenario, spec: DesignSpec, analysis: Any = None, *, guidance: bool = True
) -> RunResult:
    """Synthesize ``spec`` for the scenario's plant, simulate it and measure the run.

    With ``guidance`` (the default), an adaptive run also carries its
    :func:`~adaptrack.analysis.gain_guidance` (one more run, W = 0, on the same kernels).
    """
    from ..analysis import gain_guidance
    from ..sim import SimOptions, SimulationError, simulate

    if scenario.robot is not None:  # robot laws run in the robot closed loop
        from ._robot_specs import simulate_robot_design

        return simulate_robot_design(scenario, spec)
    sim = scenario.simulation
    t0 = time.perf_counter()
    design = _synthesize(scenario, spec, analysis)
    t_eval = np.linspace(0.0, sim.t_final, sim.n_points)
    opts: dict[str, Any] = {
        k: tuple(v) if isinstance(v, list) else v for k, v in sim.options().items()
    }
    if scenario.stops:
        opts["events"] = scenario.events()
    reference, x0 = _references(scenario), np.asarray(sim.x0, dtype=float)
    c0 = _initial_state(scenario, spec, design, x0, reference)
    # a design with mu runs on the full-order plant (its fast subsystem, thesis §7.3)
    full: dict[str, Any] = {}
    if spec.mu is not None:
        full = {"plant": scenario.plant, "mu": spec.mu, "z0": sim.z0}
    try:
        traj = simulate(
            design,
            **full,
            reference=reference,
            t_final=sim.t_final,
            t_eval=t_eval,
            x0=x0,
            c0=c0,
            options=SimOptions(**opts),
            label=spec.label,
            backend=sim.backend,
        )
    except SimulationError as exc:  # a setting the simulator refuses: the file's fault
        raise ScenarioError(
            f"simulation ({spec.label!r}): {exc}", source=_where(scenario)
        ) from None
    m = metrics(traj, tail_fraction=TAIL_FRACTION)
    seconds = time.perf_counter() - t0  # the run itself, not its guidance
    advice = None
    if guidance and design.adaptation is not None:
        advice = gain_guidance(
            design,
            reference=reference,
            t_final=sim.t_final,
            t_eval=t_eval,
            x0=x0,
            c0=c0,
            options=SimOptions(**opts),
            # always compiled: advice need not pay the numpy backend's cost (a check path)
            backend="numba",
        )
    return RunResult(
        spec=spec,
        design=design,
        trajectory=traj,
        metrics=m,
        extra=extra_metrics(traj, m, tail_fraction=TAIL_FRACTION),
        lyapunov=lyapunov_check(traj, design=design),
        seconds=seconds,
        kernel_key=kernel_key(design, traj),
        guidance=advice,
    )


def _scaled(P0: Any, scale: float) -> Any:
    if P0 is None:
        return scale
    if isinstance(P0, list):
        return [[scale * v for v in row] for row in P0]
    return scale * float(P0)


def _sweep(
    scenario: Scenario,
    runs: dict[str, RunResult],
    analysis: Any,
    report: Callable[[RunResult], None],
) -> list[SensitivityPoint]:
    from ..synthesis import method

    sens = scenario.sensitivity
    if sens is None:
        return []
    base = next(d for d in scenario.designs if d.group == sens.design)
    claims = [c for c in scenario.claims if c.id in sens.claims]
    out = []
    for gamma in sens.Gamma:
        for scale in sens.P0_scale:
            opts = dict(base.options, Gamma=gamma)
            opts.pop("adaptation_gain", None)  # the sweep is over the thesis's Gamma
            if "P0" in method(base.method).option_names:  # methods with P1(0) only
                opts["P0"] = _scaled(base.options.get("P0"), scale)
            spec = dataclasses.replace(
                base, options=opts, label=f"{base.label} Gamma={gamma:g} P0x{scale:g}"
            )
            run = simulate_design(scenario, spec, analysis, guidance=False)
            report(run)
            swapped = dict(runs)
            # the claims select runs by label: the sweep run stands in under the base label
            swapped[base.label] = dataclasses.replace(run, spec=base)
            verdicts = {c.id: str(evaluate_claim(c, swapped).verdict) for c in claims}
            out.append(SensitivityPoint(Gamma=gamma, P0_scale=scale, run=run, verdicts=verdicts))
    return out


def run_scenario(
    scenario: ScenarioKind,
    *,
    out_dir: str | Path | None = None,
    progress: Progress | None = None,
) -> Any:
    """Run every design of a scenario, measure the runs and decide every claim.

    A run that diverges or hits a singularity is a result (its status and
    reason are recorded and the claims see it), not an error.

    Parameters
    ----------
    scenario
        From :func:`load_scenario` (``scenario.quick_version()`` for a smoke test), of
        any kind (:class:`~._kind.ScenarioKind`: each runs with its own ``run``).
    out_dir
        When given, the run folder ``out_dir/<scenario.name>/`` is written with
        ``config.json``, ``manifest.json``, ``data/<label>.nc``, ``metrics.json``,
        ``claims.json`` and ``sensitivity.json`` (figures and ``report.html`` are
        added by :func:`adaptrack.report.write_run_report`).
    progress
        ``progress(index, total, run)`` after each run (sweep runs included).

    Returns
    -------
    ScenarioResult
        Or a :class:`~._decentralized_run.DecentralizedScenarioResult` for a decentralized
        scenario (thesis Ch. 8).

    Raises
    ------
    ScenarioError
        When a design's options are refused by its synthesis method.
    """
    return scenario.run(out_dir=out_dir, progress=progress)


def run_plant_scenario(
    scenario: Scenario, *, out_dir: str | Path | None = None, progress: Progress | None = None
) -> ScenarioResult:
    """:func:`run_scenario` of a plant or robot scenario (``Scenario.run``).

    Parameters
    ----------
    scenario, out_dir, progress
        As in :func:`run_scenario`.
    """
    from ..geometry import analyze

    t0 = time.perf_counter()
    analysis = analyze(scenario.plant) if scenario.robot is None else None
    sens = scenario.sensitivity
    total = len(scenario.designs) + (len(sens.Gamma) * len(sens.P0_scale) if sens else 0)
    done = [0]

    def report(run: RunResult) -> None:
        if progress is not None:
            progress(done[0], total, run)
        done[0] += 1

    runs: dict[str, RunResult] = {}
    for spec in scenario.designs:
        runs[spec.label] = simulate_design(scenario, spec, analysis)
        report(runs[spec.label])
    verdicts = tuple(evaluate_claim(c, runs) for c in scenario.claims)
    points = _sweep(scenario, runs, analysis, report)
    result = ScenarioResult(
        scenario=scenario,
        runs=tuple(runs.values()),
        claims=verdicts,
        sensitivity=tuple(points),
        seconds=time.perf_counter() - t0,
    )
    if out_dir is not None:
        from ._output import write_results

        folder = write_results(result, out_dir)
        result = dataclasses.replace(result, out_dir=folder)
    return result
