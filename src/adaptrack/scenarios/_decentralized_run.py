"""Running a decentralized scenario (thesis Ch. 8): design, simulate, measure, decide claims.

Each problem of :data:`~._decentralized_specs.PROBLEMS` makes its runs with
:mod:`adaptrack.decentralized`; every run is a :class:`DecentralizedRunResult`, which the
claim checks read through the same interface as a plant scenario's runs
(``value(name)``, ``ok``, ``status``), so claims, roles and verdicts are the scenario
machinery's own. The metrics a check can name are listed in ``docs/decentralized.md``.
"""

from __future__ import annotations

import dataclasses
import itertools
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import AdaptrackError
from ._checks import evaluate_claim
from ._claims import ClaimVerdict
from ._decentralized_specs import DecentralizedDesignSpec, DecentralizedScenario
from ._schema import ScenarioError

__all__ = [
    "DecentralizedRunResult",
    "DecentralizedScenarioResult",
    "run_decentralized_scenario",
    "run_labels",
]

#: ||x|| below this fraction of ||x(0)|| is left out of the envelope ratios (the noise floor
#: of the integration, as in the fitted rates)
_FLOOR = 1e-7
Progress = Callable[[int, int, Any], None]


@dataclass(frozen=True, kw_only=True)
class RunStatus:
    """The status fields the command line's progress lines read from any run."""

    status: str
    status_reason: str
    complete: bool
    t_stop: float
    rms_e1_tail: float | None = None


@dataclass(frozen=True, kw_only=True)
class RunSpan:
    """The output times of a run and where it stopped."""

    t: np.ndarray
    t_stop: float


@dataclass(frozen=True, kw_only=True)
class DecentralizedRunResult:
    """One closed-loop run of a decentralized scenario with its measured numbers.

    Attributes
    ----------
    label, group
        The run's label and its design's label.
    status, reason
        ``"OK"``, ``"DIVERGED"`` or ``"FAILED"``, and why.
    values
        The metrics a claim check reads (``docs/decentralized.md``).
    series
        Time series for figures and data files (``t`` first).
    seconds
        Wall time of the design and run.
    """

    label: str
    group: str
    status: str
    reason: str
    values: dict[str, Any]
    series: dict[str, np.ndarray] = field(repr=False)
    seconds: float

    #: no gain guidance (``RunResult.guidance`` of an adaptive plant run): Ch. 8's laws
    #: are not Algorithm I's
    guidance = None

    @property
    def ok(self) -> bool:
        return self.status == "OK"

    @property
    def metrics(self) -> RunStatus:
        t = self.series["t"]
        return RunStatus(
            status=self.status,
            status_reason=self.reason,
            complete=self.ok,
            t_stop=float(t[-1]) if len(t) else 0.0,
            rms_e1_tail=self.values.get("rms_e1_tail"),
        )

    @property
    def trajectory(self) -> RunSpan:
        return RunSpan(t=self.series["t"], t_stop=self.metrics.t_stop)

    def value(self, name: str) -> Any:
        if name == "t_stop":
            return self.metrics.t_stop
        if name not in self.values:
            known = ", ".join(sorted(self.values))
            raise ScenarioError(f"run {self.label!r}: unknown metric {name!r} (known: {known})")
        return self.values[name]

    def signal(self, name: str) -> None:
        return None

    def metrics_record(self) -> dict[str, Any]:
        """The run's record of ``metrics.json``."""
        m = self.metrics
        return {
            "label": self.label,
            "design": self.group,
            "status": m.status,
            "status_reason": m.status_reason,
            "complete": m.complete,
            "t_stop": m.t_stop,
            **self.values,
        }


@dataclass(frozen=True, kw_only=True)
class DecentralizedScenarioResult:
    """Everything a decentralized scenario produced: runs, claim verdicts, timings."""

    scenario: DecentralizedScenario
    runs: tuple[DecentralizedRunResult, ...]
    claims: tuple[ClaimVerdict, ...]
    seconds: float = 0.0
    out_dir: Path | None = None
    sensitivity: tuple[Any, ...] = ()

    def run(self, label: str) -> DecentralizedRunResult:
        for r in self.runs:
            if r.label == label:
                return r
        raise KeyError(label)

    def metrics_json(self) -> dict[str, Any]:
        return {"scenario": self.scenario.name, "runs": [r.metrics_record() for r in self.runs]}

    def claim_records(self) -> list[dict[str, Any]]:
        return [c.record(self.scenario.name) for c in self.claims]


# ------------------------------------------------------------------ expansion
def run_labels(
    problem: str, settings: dict[str, Any], design: DecentralizedDesignSpec
) -> list[str]:
    """The labels of a design's runs: one per structural perturbation for ``connective``.

    Parameters
    ----------
    problem
        The scenario's problem.
    settings
        Its ``[setup]`` table.
    design
        The design.
    """
    if problem != "connective":
        return [design.label]
    from ..decentralized import interconnection_pairs, load_system

    try:
        m = len(interconnection_pairs(load_system(settings["system"])))
    except AdaptrackError as exc:
        raise ScenarioError(f"system: {exc}") from None
    if m <= settings.get("enumerate_up_to", 6):
        vertices = itertools.product((1, 0), repeat=m)
        return [f"{design.label} e={''.join(map(str, v))}" for v in vertices]
    return [f"{design.label} nominal"] + [
        f"{design.label} sample {k + 1}" for k in range(settings.get("samples", 32))
    ]


# ------------------------------------------------------------------ problems
def _stabilization_values(design: Any, run: Any) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The numbers of one run of Theorem 8.2.1 and its series."""
    t, norm = run.t, run.norm
    n0 = float(norm[0]) if len(norm) else 0.0
    live = norm > _FLOOR * n0
    printed_constant = design.delta / design.theta
    printed = printed_constant * n0 * np.exp(-2 * design.alpha * t)
    env = run.envelope
    ratio = float(np.max(norm[live] / env[live])) if live.any() else None
    printed_ratio = float(np.max(norm[live] / printed[live])) if live.any() else None
    first_exceeded = (
        float(t[live][np.argmax(norm[live] > printed[live])])
        if live.any() and np.any(norm[live] > printed[live])
        else None
    )
    values = {
        "alpha": design.alpha,
        "w": design.w,
        "theta": design.theta,
        "delta": design.delta,
        "bound_constant": design.bound_constant,
        "printed_constant": printed_constant,
        "lyapunov_ok": run.lyapunov_ok,
        "lyapunov_max_increase": run.lyapunov_margin,
        "lyapunov_slack": 1e-8,
        "lyapunov_samples": len(t),
        "lyapunov_reason": "V' <= -2 alpha V at every output time",
        "lyapunov_rate": run.lyapunov_rate,
        "fitted_rate": run.fitted_rate,
        "lyapunov_rate_over_alpha": run.lyapunov_rate / design.alpha,
        "fitted_rate_over_alpha": run.fitted_rate / design.alpha,
        "envelope_ratio": ratio,
        "printed_envelope_ratio": printed_ratio,
        "printed_bound_first_exceeded": first_exceeded,
        "x0_norm": n0,
        "final_norm_ratio": float(norm[-1] / n0) if n0 else None,
    }
    series = {"t": t, "norm": norm, "envelope": env, "printed_envelope": printed, "V": run.V}
    return values, series


def _status(run: Any) -> tuple[str, str]:
    return {"ok": "OK", "diverged": "DIVERGED"}.get(run.status, "FAILED"), run.reason


def _result(label: str, group: str, design: Any, run: Any, start: float, **extra: Any):
    values, series = _stabilization_values(design, run)
    status, reason = _status(run)
    return DecentralizedRunResult(
        label=label,
        group=group,
        status=status,
        reason=reason,
        values={**values, **extra},
        series=series,
        seconds=time.perf_counter() - start,
    )


def _system(scenario: DecentralizedScenario) -> Any:
    from ..decentralized import load_system

    return load_system(scenario.settings["system"])


def _x0(scenario: DecentralizedScenario, n: int) -> np.ndarray:
    x0 = np.asarray(scenario.x0, dtype=float)
    if x0.shape != (n,):
        raise ScenarioError(
            f"simulation.x0: the system has {n} states; got {len(x0)} values",
            source=_where(scenario),
        )
    return x0


def _where(scenario: DecentralizedScenario) -> str:
    return Path(scenario.path or f"{scenario.name}.toml").name


def _stabilization(scenario: DecentralizedScenario, connective: bool):
    from ..decentralized import connective_stability, design_decentralized, simulate_decentralized

    system = _system(scenario)
    x0 = _x0(scenario, len(system.states))
    for spec in scenario.designs:
        start = time.perf_counter()
        design = design_decentralized(
            system, alpha=spec.options["alpha"], w=spec.options.get("w"), horizon=scenario.t_final
        )
        if not connective:
            run = simulate_decentralized(
                design, x0, t_end=scenario.t_final, samples=scenario.n_points
            )
            yield _result(spec.label, spec.label, design, run, start)
            continue
        s = scenario.settings
        study = connective_stability(
            design,
            x0,
            t_end=scenario.t_final,
            enumerate_up_to=s.get("enumerate_up_to", 6),
            samples=s.get("samples", 32),
            seed=s.get("seed", 0),
        )
        labels = scenario.run_labels[spec.label]
        for label, run in zip(labels, study.runs, strict=True):
            yield _result(label, spec.label, design, run, start, gains=run.gains.tolist())


def _scale(scenario: DecentralizedScenario):
    from ..decentralized import (
        chain_system,
        closed_loop,
        design_decentralized,
        simulate_decentralized,
    )

    s = scenario.settings
    for spec in scenario.designs:
        start = time.perf_counter()
        n = spec.options["N"]
        system = chain_system(n, link=s["link"], seed=s.get("seed", 0))
        built = time.perf_counter()
        design = design_decentralized(system, alpha=spec.options["alpha"])
        designed = time.perf_counter()
        x0 = np.random.default_rng(s.get("seed", 0) + 1).standard_normal(2 * n)
        x0 /= np.linalg.norm(x0)
        loop = closed_loop(design)
        run = simulate_decentralized(
            design, x0, t_end=scenario.t_final, samples=scenario.n_points, loop=loop
        )
        yield _result(
            spec.label,
            spec.label,
            design,
            run,
            start,
            N=n,
            build_seconds=built - start,
            design_seconds=designed - built,
            simulate_seconds=time.perf_counter() - designed,
        )


def _actuators(scenario: DecentralizedScenario):
    from ..decentralized import ActuatedArm, simulate_actuators
    from ..robots import load_robot

    s = scenario.settings
    robot = load_robot(s["robot"])
    for spec in scenario.designs:
        start = time.perf_counter()
        o = spec.options
        arm = ActuatedArm(
            robot=robot,
            **{k: s[k] for k in ("Jm", "Bm", "Kb", "Km", "R", "r")},
            nominal=tuple(o["nominal"]),
        )
        design = arm.design(alpha=o["alpha"], xi=o["xi"], horizon=scenario.t_final)
        run = simulate_actuators(
            arm, design, o["offset"], t_end=scenario.t_final, samples=scenario.n_points
        )
        live = run.norm > _FLOOR * run.norm[0]
        worst = np.max(run.assumption_ratio[live], axis=0) if live.any() else None
        above = np.flatnonzero(~(np.max(run.assumption_ratio, axis=1) <= 1.0) & live)
        holds_from = (
            float(run.t[above[-1] + 1]) if above.size and above[-1] + 1 < len(run.t) else None
        )
        result = _result(
            spec.label,
            spec.label,
            design,
            run,
            start,
            assumption_ok=run.assumption_ok,
            assumption_ratio=None if worst is None else float(np.max(worst)),
            assumption_ratio_per_joint=None if worst is None else worst.tolist(),
            assumption_holds_from=0.0 if not above.size else holds_from,
            rho=[g.rho for g in design.local],
            max_abs_voltage=float(np.max(np.abs(run.voltage))),
            inertia_range=[
                [float(v) for v in (np.min(j), np.max(j))] for j in _inertia_along(arm, run.t).T
            ],
        )
        ratios = {f"ratio_joint{k + 1}": run.assumption_ratio[:, k] for k in range(arm.n)}
        yield dataclasses.replace(result, series={**result.series, **ratios})


def _inertia_along(arm: Any, t: np.ndarray) -> np.ndarray:
    """``J_k(t)`` (8.3.2) along the nominal trajectory at the times ``t`` (columns k)."""
    import sympy as sp

    f = sp.lambdify(sp.Symbol("t", real=True), list(arm.inertia()), modules="numpy")
    return np.column_stack([np.broadcast_to(np.asarray(v, dtype=float), t.shape) for v in f(t)])


def _adaptive(scenario: DecentralizedScenario):
    from ..decentralized import (
        bundled_subsystem_plants,
        design_decentralized_adaptive,
        load_subsystem_plant,
        simulate_decentralized_adaptive,
    )
    from ..model._expr import parse_expression
    from ..synthesis import TIME

    s = scenario.settings
    plants = [load_subsystem_plant(p) for p in s["plants"]]
    states = {str(x): x for p in plants for x in p.states}
    unknown = sorted(set(s["coupling"]) - set(states))
    if unknown:
        raise ScenarioError(
            f"setup.coupling: {unknown} are not states of the plants (known: {sorted(states)}; "
            f"bundled plants: {bundled_subsystem_plants()})",
            source=_where(scenario),
        )
    coupling = [
        [
            parse_expression(s["coupling"][str(x)], states, field=f"setup.coupling.{x}")
            if str(x) in s["coupling"]
            else 0
            for x in p.states
        ]
        for p in plants
    ]
    for spec in scenario.designs:
        start = time.perf_counter()
        o = spec.options
        refs = [
            parse_expression(r, {"t": TIME}, field=f"design {spec.label!r}: reference")
            for r in o["reference"]
        ]
        design = design_decentralized_adaptive(
            plants,
            coupling,
            gains=o["gains"],
            Gamma=o["Gamma"],
            a0=o["a0"],
            phat0=o["phat0"],
            alpha=o["alpha"],
            xi=o["xi"],
            robust=o["robust"],
        )
        x0 = _x0(scenario, sum(p.n_states for p in plants))
        run = simulate_decentralized_adaptive(
            design, refs, x0, t_end=scenario.t_final, samples=scenario.n_points
        )
        tail = run.t >= run.t[-1] - 0.2 * (run.t[-1] - run.t[0])
        scale = np.maximum(np.abs(run.V), 1e-300)
        live = run.t > 0
        values = {
            "alpha": design.alpha,
            "robust": o["robust"],
            "robust_gains": [k.tolist() for k in design.robust_gains],
            "rho": list(design.rho),
            "unmatched_subsystems": sum(not m for m in design.matched),
            "lyapunov_ok": run.local_lyapunov_ok,
            "lyapunov_max_increase": float(np.max(run.V_dot_local / scale)),
            "lyapunov_slack": 1e-8,
            "lyapunov_samples": len(run.t),
            "lyapunov_reason": "V_i' - dV_i/dx_i H_i <= 0 for every subsystem at every output time",
            "max_abs_e1": float(np.max(np.abs(run.e1))),
            "max_abs_e1_tail": float(np.max(np.abs(run.e1[tail]))),
            "max_abs_e1_tail_per_subsystem": np.max(np.abs(run.e1[tail]), axis=0).tolist(),
            "rms_e1_tail": float(np.sqrt(np.mean(run.e1[tail] ** 2))),
            "max_abs_x": float(np.max(np.abs(run.x))),
            "coupling_ratio": float(np.max(run.coupling_ratio[live])) if live.any() else None,
            "final_phat": run.phat[-1].tolist(),
            "true_p": [v for p in plants for v in p.true_values],
            "V_final_over_initial": (np.sum(run.V[-1]) / np.sum(run.V[0])).item(),
        }
        series = {"t": run.t}
        series |= {f"e1_S{i + 1}": run.e1[:, i] for i in range(len(plants))}
        series |= {f"V_S{i + 1}": run.V[:, i] for i in range(len(plants))}
        yield DecentralizedRunResult(
            label=spec.label,
            group=spec.label,
            status={"ok": "OK", "diverged": "DIVERGED"}.get(run.status, "FAILED"),
            reason=run.reason,
            values=values,
            series=series,
            seconds=time.perf_counter() - start,
        )


_PROBLEMS: dict[str, Callable[[DecentralizedScenario], Any]] = {
    "stabilization": lambda s: _stabilization(s, connective=False),
    "connective": lambda s: _stabilization(s, connective=True),
    "scale": _scale,
    "actuators": _actuators,
    "adaptive": _adaptive,
}


# ------------------------------------------------------------------ running
def run_decentralized_scenario(
    scenario: DecentralizedScenario,
    *,
    out_dir: str | Path | None = None,
    progress: Progress | None = None,
) -> DecentralizedScenarioResult:
    """Run every design of a decentralized scenario and decide every claim.

    Parameters
    ----------
    scenario
        From :func:`adaptrack.scenarios.load_scenario` of a ``kind = "decentralized"`` file.
    out_dir
        When given, ``out_dir/<scenario.name>/`` receives ``config.json``, ``metrics.json``,
        ``claims.json``, ``manifest.json`` and ``data/<label>.csv`` (the series).
    progress
        ``progress(index, total, run)`` after each run.

    Returns
    -------
    DecentralizedScenarioResult

    Raises
    ------
    ScenarioError
        When a design is refused (a failed assumption, a bad option).
    """
    start = time.perf_counter()
    total = sum(len(v) for v in scenario.run_labels.values())
    runs: list[DecentralizedRunResult] = []
    try:
        for run in _PROBLEMS[scenario.problem](scenario):
            runs.append(run)
            if progress is not None:
                progress(len(runs) - 1, total, run)
    except ScenarioError:
        raise
    except AdaptrackError as exc:
        raise ScenarioError(f"{exc}", source=_where(scenario)) from None
    by_label = {r.label: r for r in runs}
    verdicts = tuple(evaluate_claim(c, by_label) for c in scenario.claims)
    result = DecentralizedScenarioResult(
        scenario=scenario,
        runs=tuple(runs),
        claims=verdicts,
        seconds=time.perf_counter() - start,
    )
    if out_dir is not None:
        result = dataclasses.replace(result, out_dir=_write(result, Path(out_dir)))
    return result


def _write(result: DecentralizedScenarioResult, out_dir: Path) -> Path:
    from ._output import _replace, _temporary, dump_json, git_revision

    final = out_dir / result.scenario.name
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = _temporary(final.parent)
    try:
        dump_json(tmp / "config.json", result.scenario.to_dict())
        dump_json(tmp / "metrics.json", result.metrics_json())
        dump_json(tmp / "claims.json", result.claim_records())
        files = {}
        for r in result.runs:
            slug = DecentralizedDesignSpec(label=r.label).slug
            path = tmp / "data" / f"{slug}.csv"
            path.parent.mkdir(parents=True, exist_ok=True)
            names = list(r.series)
            table = np.column_stack([np.asarray(r.series[k], dtype=float) for k in names])
            np.savetxt(path, table, delimiter=",", header=",".join(names), comments="")
            files[r.label] = f"data/{slug}.csv"
        dump_json(
            tmp / "manifest.json",
            {
                "scenario": result.scenario.name,
                "scenario_file": result.scenario.path,
                "quick": result.scenario.quick,
                "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                "git_revision": git_revision(),
                "seeds": {"settings": result.scenario.settings.get("seed")},
                "seconds": {"total": result.seconds, **{r.label: r.seconds for r in result.runs}},
                "data_files": files,
            },
        )
        _replace(tmp, final)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return final
