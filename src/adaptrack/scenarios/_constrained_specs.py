"""Scenario files for constrained robots (§6.4, §7.6): a robot, a constraint, designs, claims.

A scenario file with a top-level ``robot`` and a ``[constrained]`` table is read
here instead of as a plant scenario (``docs/robots.md``, "Constrained motion and
force"; the ``[constrained]`` table decides, so a robot scenario without it is
not taken). The claims, assumptions and run folders are the plant scenarios' own
(:func:`parse_claim`, :class:`RunResult`, ``write_results``); the runs are
:func:`adaptrack.robots.simulate_constrained`. Layout::

    robot = "arm2_ex6_4_1"                   # bundled robot name or robot file path
    [constrained]
    surface = "1 - 4*x**2 - y**2"            # or phi = "..." in q1..qn
    point = ["...", "..."]                   # end-effector position in q1..qn
    constants = { l1 = 0.5 }
    dependent = ["q1"]                       # the joints q_a = Omega(q_b)
    start = [0.25, 0.866]                    # Cartesian start and end points, reached by
    end = [0.433, 0.5]                       # Newton from q_guess (the branch), or
    q_guess = [0.8, 0.9]                     # start_q / end_q in joint space
    lambda_d = [5.0]
    motion_time = 2.0                        # quintic in q_b over [0, motion_time]
    [constrained.parameters]                 # optional: adapt p with theta = A p
    names = ["p1", ...]; true = [...]; theta = { mx1_r = "2*(p1 - p2)", ... }
    [constrained.flexible]                   # optional: K, Jm (7.6.1)-(7.6.3)
    [constrained.simulation]                 # t_final, n_points, Ts, baumgarte, drift_tol, ...
    [[design]]                               # label, method = "constrained", force, adaptation,
                                             # kd, Lambda1, Lambda2, A_f, Gamma, phat0, sigma,
                                             # sigma0, feedback, K2, K (the joint stiffness)
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import AdaptrackError
from ._designs import DesignSpec
from ._schema import Fields, ScenarioError

__all__ = [
    "ConstrainedDesignSpec",
    "ConstrainedScenario",
    "is_constrained",
    "parse_constrained",
    "run_constrained",
]

_TOP = (
    "name",
    "title",
    "description",
    "source",
    "robot",
    "constrained",
    "design",
    "claim",
    "assumption",
)
_CON = (
    "surface",
    "point",
    "phi",
    "constants",
    "dependent",
    "start",
    "end",
    "q_guess",
    "start_q",
    "end_q",
    "lambda_d",
    "motion_time",
    "parameters",
    "flexible",
    "simulation",
)
_SIM = (
    "t_final",
    "n_points",
    "Ts",
    "baumgarte",
    "drift_tol",
    "rtol",
    "atol",
    "state_bound",
    "method",
)
_DESIGN = (
    "label",
    "method",
    "K",
    "force",
    "adaptation",
    "kd",
    "Lambda1",
    "Lambda2",
    "A_f",
    "Gamma",
    "phat0",
    "sigma",
    "sigma0",
    "feedback",
    "K2",
)
METHOD = "constrained"
#: claims read these metrics of a constrained run (besides the plant scenarios' ones)
METRICS = (
    "max_position_error",
    "max_position_error_tail",
    "max_force_error_tail",
    "max_abs_lambda",
    "lambda_sign_changes",
    "max_abs_phi",
    "max_abs_Jqd",
    "lyapunov_identity_residual",
    "max_abs_u",
)
#: V(t) = V(0) - int D must hold to this fraction of V(0) (the solver's tolerance is ~1e-7)
IDENTITY_TOL = 1e-4


def is_constrained(data: Any) -> bool:
    """Whether a parsed scenario file is a constrained-robot scenario."""
    return isinstance(data, dict) and "constrained" in data


@dataclass(frozen=True, kw_only=True)
class ConstrainedDesignSpec(DesignSpec):
    """A ``[[design]]`` of a constrained scenario: adaptive unless ``adaptation = "none"``."""

    @property
    def adaptive(self) -> bool:
        return self.options.get("adaptation", "gradient") != "none"


@dataclass(frozen=True, kw_only=True)
class _Simulation:
    t_final: float
    n_points: int = 301
    Ts: float = 0.0
    baumgarte: tuple[float, float] = (20.0, 20.0)
    drift_tol: float = 1e-4
    rtol: float = 1e-7
    atol: float = 1e-9
    state_bound: float = 1e6
    method: str | None = None
    x0: tuple[float, ...] = ()
    max_step: None = None
    u_min: None = None
    u_max: None = None

    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in self.__dict__.items()}


@dataclass(frozen=True, kw_only=True)
class _RobotInfo:
    """What the report shows of the "plant": the robot on its constraint."""

    name: str
    title: str
    parameter_symbols: tuple[str, ...]
    true_values: tuple[float, ...]


@dataclass(frozen=True, kw_only=True)
class _Reference:
    text: str

    def describe(self) -> str:
        return self.text

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "quintic in the free joints", "text": self.text}


@dataclass(frozen=True, kw_only=True)
class ConstrainedScenario:
    """A constrained-robot scenario (see the module docstring); read like a :class:`Scenario`."""

    name: str
    title: str
    description: str
    source: str
    robot_ref: str
    robot: Any = field(repr=False, compare=False)
    constraint: Any = field(repr=False, compare=False)
    fields: dict[str, Any]
    simulation: _Simulation
    designs: tuple[ConstrainedDesignSpec, ...]
    claims: tuple[Any, ...]
    assumptions: tuple[Any, ...] = ()
    sensitivity: None = None
    path: str | None = None
    quick: bool = False
    plant: _RobotInfo | None = None
    plant_file: str | None = None
    reference: tuple[_Reference, ...] = ()
    constrained: bool = True

    #: the optional capabilities of :class:`~._kind.ScenarioKind`: no [sweep] table, no
    #: source figures matched; compare and export take plant designs
    sweep = None
    thesis_figures = ()
    comparable = False
    exportable = False

    @property
    def kind(self) -> str:
        """``"constrained"`` (:class:`~._kind.ScenarioKind`)."""
        return "constrained"

    def run(self, *, out_dir: Any = None, progress: Any = None) -> Any:
        """Run every design and decide every claim (:func:`run_constrained`)."""
        return run_constrained(self, out_dir=out_dir, progress=progress)

    @property
    def groups(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(d.group for d in self.designs))

    def quick_version(self) -> ConstrainedScenario:
        from ._config import QUICK_N_POINTS, QUICK_T_FINAL

        sim = replace(
            self.simulation,
            t_final=min(self.simulation.t_final, QUICK_T_FINAL),
            n_points=min(self.simulation.n_points, QUICK_N_POINTS),
        )
        return replace(self, simulation=sim, quick=True)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "title": self.title,
            "description": self.description,
            "source": self.source,
            "file": self.path,
            "quick": self.quick,
            "robot": self.robot_ref,
            "constrained": self.fields,
            "simulation": self.simulation.to_dict(),
            "designs": [d.to_dict() for d in self.designs],
            "claims": [c.to_dict() for c in self.claims],
            "assumptions": [a.to_dict() for a in self.assumptions],
        }


def _solve_point(con: Any, target: np.ndarray, guess: np.ndarray) -> np.ndarray:
    """Joint positions with ``p(q) = target`` (Gauss-Newton from guess)."""
    q = np.array(guess, float)
    k = len(target)
    for _ in range(100):
        res = con.end_effector(q)[:k] - target
        jac = con._fns["point_jac"](q)[:k]
        step = np.linalg.lstsq(jac, res, rcond=None)[0]
        q -= step
        if np.max(np.abs(step)) < 1e-14:
            break
    if np.max(np.abs(con.end_effector(q)[:k] - target)) > 1e-9:
        raise ScenarioError(f"constrained: the point {list(target)} is not reached from q_guess")
    return q


def _endpoints(con: Any, f: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    if "start_q" in f:
        q0 = con.joint_position(np.asarray(f["start_q"])[list(con.free)], f["start_q"])
        q1 = con.joint_position(np.asarray(f["end_q"])[list(con.free)], f["end_q"])
        return q0, q1
    q0 = _solve_point(con, np.asarray(f["start"], float), np.asarray(f["q_guess"], float))
    q1 = _solve_point(con, np.asarray(f["end"], float), q0)
    return con.joint_position(q0[list(con.free)], q0), con.joint_position(q1[list(con.free)], q1)


def _lumped(
    robot: Any, spec: dict[str, Any] | None, constants: dict[str, float], problems: list[str]
) -> tuple[Any, Any, Any]:
    """``(A, names, p_true)`` of ``theta = A p`` (identity over the base parameters if no spec)."""
    import sympy as sp

    from ..model._expr import parse_expression

    base = robot.base_parameters
    if spec is None:
        return None, tuple(base.names), tuple(base.values)
    names = [str(x) for x in spec.get("names", [])]
    true = [float(x) for x in spec.get("true", [])]
    syms = {n: sp.Symbol(n, real=True) for n in names}
    theta = spec.get("theta", {})
    missing = [b for b in base.names if b not in theta]
    if missing or len(true) != len(names):
        problems.append(
            "constrained.parameters: give names, true (one value per name) and theta with "
            f"one expression per base parameter ({', '.join(base.names)})"
        )
        return None, (), ()
    A = np.zeros((len(base.names), len(names)))
    for i, b in enumerate(base.names):
        try:
            names_in = {**syms, **{k: sp.nsimplify(v) for k, v in constants.items()}}
            e = parse_expression(str(theta[b]), names_in, field=f"constrained.parameters.theta.{b}")
        except ValueError as exc:
            problems.append(str(exc))
            continue
        poly = sp.Poly(sp.expand(e), *syms.values()) if names else None
        if poly is None or poly.total_degree() > 1 or poly.coeff_monomial(1) != 0:
            problems.append(f"constrained.parameters.theta.{b}: must be linear in {names}")
            continue
        A[i] = [float(sp.expand(e).coeff(syms[n])) for n in names]
    if not problems and not np.allclose(A @ true, base.values, atol=1e-9):
        problems.append(
            f"constrained.parameters: theta(true) = {list(A @ true)} differs from the robot's "
            f"base parameters {list(base.values)}"
        )
    return A, tuple(names), tuple(true)


def parse_constrained(data: dict[str, Any], *, filename: str, base_dir: Path | None) -> Any:
    """Build a :class:`ConstrainedScenario` from a parsed file (raises :class:`ScenarioError`)."""
    from ..robots import holonomic_constraint, load_robot
    from ._claims import parse_claim
    from ._specs import parse_assumption

    problems: list[str] = []
    top = Fields(data, "", problems)
    top.allow(_TOP)
    name = top.string("name", required=True)
    ref = top.string("robot", required=True)
    con_f = top.table("constrained", required=True)
    if problems or con_f is None:
        raise ScenarioError(problems, source=filename)
    con_f.allow(_CON)
    c = dict(con_f.data)
    sim_f = con_f.table("simulation", required=True)
    if sim_f is not None:
        sim_f.allow(_SIM)
    try:
        path = Path(ref)
        looks = ref.endswith(".toml") or "/" in ref
        robot = load_robot(
            (base_dir or Path.cwd()) / path if looks and not path.is_absolute() else ref
        )
        constraint = holonomic_constraint(
            robot,
            surface=c.get("surface"),
            point=c.get("point"),
            phi=c.get("phi"),
            constants=c.get("constants"),
            dependent=c.get("dependent"),
        )
    except (AdaptrackError, OSError) as exc:
        raise ScenarioError([f"robot/constrained: {exc}"], source=filename) from None
    A, pnames, ptrue = _lumped(robot, c.get("parameters"), c.get("constants") or {}, problems)
    designs = []
    for f in top.tables("design", required=True):
        f.allow(_DESIGN)
        label = f.string("label", required=True)
        method = f.string("method", METHOD)
        if method != METHOD:
            f.fail(f"must be {METHOD!r} in a constrained scenario; got {method!r}", key="method")
        opts = {k: v for k, v in f.data.items() if k not in ("label", "method")}
        if isinstance(label, str):
            designs.append(
                ConstrainedDesignSpec(label=label, group=label, method=METHOD, options=opts)
            )
    labels = {d.label for d in designs}
    groups = {d.label: [d.label] for d in designs}
    adaptive = {d.label for d in designs if d.adaptive}
    claims = [parse_claim(x, labels, groups, adaptive) for x in top.tables("claim")]
    assumptions = [parse_assumption(a) for a in top.tables("assumption")]
    sd = dict(sim_f.data) if sim_f is not None else {}
    for key in ("start", "end", "q_guess"):
        if "start_q" not in c and key not in c:
            problems.append(f"constrained.{key}: required (or give start_q and end_q)")
    if problems:
        raise ScenarioError(problems, source=filename)
    try:
        q0, q1 = _endpoints(constraint, c)
    except (AdaptrackError, np.linalg.LinAlgError) as exc:
        raise ScenarioError([f"constrained: {exc}"], source=filename) from None
    sim_kw: dict[str, Any] = {k: (tuple(v) if isinstance(v, list) else v) for k, v in sd.items()}
    sim = _Simulation(**sim_kw, x0=tuple(q0))
    c["_q0"], c["_q1"] = list(q0), list(q1)
    c["_lumped"] = None if A is None else A.tolist()
    text = (
        f"x_2d(t): quintic in {', '.join(f'q{i + 1}' for i in constraint.free)} from "
        f"{[round(float(q0[i]), 6) for i in constraint.free]} to "
        f"{[round(float(q1[i]), 6) for i in constraint.free]} over [0, {c['motion_time']:g}] s; "
        f"lambda_d = {c['lambda_d']} N; constraint {c.get('surface') or c.get('phi')}"
    )
    return ConstrainedScenario(
        name=name,
        title=top.string("title", name),
        description=top.string("description", "").strip(),
        source=top.string("source", ""),
        robot_ref=ref,
        robot=robot,
        constraint=constraint,
        fields=c,
        simulation=sim,
        designs=tuple(designs),
        claims=tuple(x for x in claims if x is not None),
        assumptions=tuple(a for a in assumptions if a is not None),
        plant=_RobotInfo(
            name=robot.name,
            title=robot.title or robot.name,
            parameter_symbols=pnames,
            true_values=ptrue,
        ),
        reference=(_Reference(text=text),),
    )


def _run_one(scenario: ConstrainedScenario, spec: ConstrainedDesignSpec, dyn: Any) -> Any:
    from ..analysis import extra_metrics, metrics
    from ..robots import ConstrainedLaw, ConstrainedPlant, QuinticReference, simulate_constrained
    from ._run import TAIL_FRACTION, RunResult

    t0 = time.perf_counter()
    c, sim, con = scenario.fields, scenario.simulation, scenario.constraint
    o: dict[str, Any] = {
        k: (tuple(v) if k == "phat0" else v)
        for k, v in spec.options.items()
        if k not in ("feedback", "K2", "K")
    }
    free = list(con.free)
    q0, q1 = np.asarray(c["_q0"]), np.asarray(c["_q1"])
    flex = dict(c.get("flexible") or {})
    if "K" in spec.options:  # a design may stiffen the joints of [constrained.flexible]
        flex["K"] = spec.options["K"]
    ptrue = scenario.plant.true_values if scenario.plant else None
    try:
        law = ConstrainedLaw(
            constraint=con,
            dynamics=dyn,
            reference=QuinticReference(
                start=tuple(q0[free]), end=tuple(q1[free]), t1=c["motion_time"]
            ),
            lambda_d=tuple(c["lambda_d"]),
            lumped=c["_lumped"],
            jm=flex.get("Jm", 0.0),
            **o,
        )
        plant = ConstrainedPlant(
            constraint=con,
            dynamics=dyn,
            K=flex.get("K"),
            Jm=flex.get("Jm"),
            feedback=spec.options.get("feedback", "link"),
            K2=spec.options.get("K2"),
        )
    except (AdaptrackError, TypeError) as exc:
        raise ScenarioError(f"design {spec.label!r}: {exc}", source=scenario.path) from None
    traj = simulate_constrained(
        plant,
        law,
        t_final=sim.t_final,
        q0=q0,
        n_points=sim.n_points,
        Ts=sim.Ts,
        baumgarte=tuple(sim.baumgarte),
        drift_tol=sim.drift_tol,
        rtol=sim.rtol,
        atol=sim.atol,
        state_bound=sim.state_bound,
        method=sim.method,
        p_true=ptrue,
        label=spec.label,
    )
    m = metrics(traj, tail_fraction=TAIL_FRACTION)
    extra = extra_metrics(traj, m, tail_fraction=TAIL_FRACTION)
    extra.update(_constrained_metrics(traj, con.point is not None))
    return RunResult(
        spec=spec,
        design=law,
        trajectory=traj,
        metrics=m,
        extra=extra,
        lyapunov=_lyapunov(traj, plant.flexible, sim.Ts),
        seconds=time.perf_counter() - t0,
        kernel_key=dyn.robot.content_hash[:20],
    )


def _constrained_metrics(traj: Any, has_point: bool) -> dict[str, Any]:
    from ._run import TAIL_FRACTION

    t, e, s = traj.t, traj.e, traj.settings
    tail = t >= t[-1] - TAIL_FRACTION * (t[-1] - t[0]) if len(t) else t.astype(bool)
    k = 2 if has_point else e.shape[1] - 1
    pos = np.linalg.norm(e[:, :k], axis=1)
    force = np.abs(e[:, k:])

    def mx(v: np.ndarray) -> float | None:
        v = v[np.isfinite(v)]
        return float(np.max(v)) if v.size else None

    return {
        "max_position_error": mx(pos),
        "max_position_error_tail": mx(pos[tail]),
        "max_force_error_tail": mx(force[tail].ravel()),
        "max_abs_lambda": mx(np.abs(traj.y[:, k : k + force.shape[1]]).ravel()),
        "lambda_sign_changes": float(sum(len(x) for x in s.get("lambda_sign_changes", []))),
        "max_abs_phi": s.get("max_abs_phi"),
        "max_abs_Jqd": s.get("max_abs_Jqd"),
        "lyapunov_identity_residual": s.get("lyapunov_identity_residual"),
        "max_abs_u": mx(np.abs(traj.u).ravel()),
    }


def _lyapunov(traj: Any, flexible: bool, Ts: float) -> Any:
    from ..analysis import LyapunovCheck

    if traj.V is None:
        return LyapunovCheck(checked=False, reason="not adaptive (fixed estimates)")
    V = traj.V[np.isfinite(traj.V)]
    if V.size < 3:
        return LyapunovCheck(checked=False, reason="fewer than 3 samples of V")
    rise = float(np.max(V - np.minimum.accumulate(V)))
    resid = traj.settings.get("lyapunov_identity_residual")
    slack = IDENTITY_TOL * float(V[0])
    if resid is not None and not flexible:
        ok = resid <= IDENTITY_TOL and rise <= slack
        form = (
            f"V' = -D: max |V(t) - V(0) + int D| / V(0) = {resid:.3g} (needs <= {IDENTITY_TOL:g})"
        )
    else:
        ok = rise <= slack
        why = "flexible joints" if flexible else f"zero-order hold, Ts = {Ts:g}"
        form = f"V non-increasing (not implied by the proof: {why})"
    return LyapunovCheck(
        checked=True,
        max_increase=rise,
        ok=bool(ok),
        slack=slack,
        max_abs_V=float(np.max(np.abs(V))),
        slack_rule=f"{IDENTITY_TOL:g} V(0)",
        form=form,
        samples=int(V.size),
        fraction_checked=1.0,
    )


def run_constrained(
    scenario: ConstrainedScenario, *, out_dir: Any = None, progress: Any = None
) -> Any:
    """Run every design of a constrained scenario; the result of :func:`run_scenario`."""
    from ._checks import evaluate_claim
    from ._run import ScenarioResult

    t0 = time.perf_counter()
    dyn = scenario.robot.compile()
    runs = {}
    for i, spec in enumerate(scenario.designs):
        runs[spec.label] = _run_one(scenario, spec, dyn)
        if progress is not None:
            progress(i, len(scenario.designs), runs[spec.label])
    result = ScenarioResult(
        scenario=scenario,  # type: ignore[arg-type]
        runs=tuple(runs.values()),
        claims=tuple(evaluate_claim(c, runs) for c in scenario.claims),
        seconds=time.perf_counter() - t0,
    )
    if out_dir is not None:
        from ._output import write_results

        result = replace(result, out_dir=write_results(result, out_dir))
    return result
