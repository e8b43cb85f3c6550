"""Robot scenarios: ``robot = "name or path"`` in place of ``plant``.

A scenario file that names a robot (a bundled robot, such as ``arm2_ex6_4_1`` or
the 6-joint URDF arm ``chain6``, a ``.urdf`` file or a robot ``.toml`` file;
:func:`adaptrack.robots.load_robot`, :func:`~adaptrack.robots.from_urdf`) runs
its ``[[design]]`` tables with the robot laws of the method registry
(``computed_torque``, ``craig``, ``slotine_li``) in the robot closed loop
(:func:`adaptrack.robots.simulate_robot`). The reference has one entry per
joint (``q_d``), ``x0`` is ``(q(0), q'(0))`` and an estimate vector has one
entry per base parameter.

The scenario's ``plant`` is then the robot's *layout*: states ``q1..qn,
dq1..dqn``, inputs ``u1..un``, outputs the joint positions, and the base
parameters as its parameters with their true values (what the file's sizes,
the reports and the records read). Its equations are not the robot's (a
6-joint ``M^-1`` is not written out; they read ``q'' = u``) and nothing
simulates or analyses them.
"""

from __future__ import annotations

import time
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from .._errors import AdaptrackError
from ._schema import Fields, ScenarioError

if TYPE_CHECKING:
    from ..model import Plant
    from ..robots import Manipulator
    from ._config import Scenario
    from ._designs import DesignSpec
    from ._run import RunResult

__all__ = ["layout_plant", "robot_plant", "simulate_robot_design"]


def layout_plant(robot: Manipulator) -> Plant:
    """The state layout of a robot scenario as a Plant (see the module docstring).

    Parameters
    ----------
    robot
        The manipulator.

    Returns
    -------
    Plant
    """
    from ..model import Plant

    q, dq = robot.q, robot.qd
    u = tuple(sp.Symbol(f"u{i + 1}", real=True) for i in range(robot.n))
    base = robot.base_parameters
    return Plant(
        name=f"{robot.name}_rigid",
        states=(*q, *dq),
        inputs=u,
        rhs=(*dq, *u),
        outputs=q,
        parameters=tuple(zip(base.symbols, base.values, strict=True)),
        title=f"{robot.title or robot.name} (rigid robot, simulated from its RNEA kernels)",
        description=(
            f"Layout of the robot {robot.name}: M(q) q'' + C q' + g = u over the base "
            f"parameters {', '.join(base.names)}; simulated by adaptrack.robots.simulate_robot."
        ),
    )


def robot_plant(
    top: Fields, base_dir: Path | None, problems: list[str]
) -> tuple[str, Manipulator | None, Plant | None, str | None]:
    """``(ref, robot, layout plant, file)`` of the file's ``robot`` key.

    Parameters
    ----------
    top
        The file's top-level fields.
    base_dir
        Folder of the scenario file (relative robot paths are resolved against it).
    problems
        Collects the problems.
    """
    from ..robots import from_urdf, load_robot

    ref = top.string("robot", required=True)
    if "plant" in top.data:
        top.fail("a robot scenario names its robot, not a plant; remove plant", key="plant")
    if not isinstance(ref, str):
        return "", None, None, None
    path = None
    if ref.endswith((".toml", ".urdf")) or "/" in ref:
        path = Path(ref) if Path(ref).is_absolute() else (base_dir or Path.cwd()) / ref
    else:  # a bundled URDF arm (robots/data/<name>.urdf), else a bundled robot file
        bundled = resources.files("adaptrack.robots").joinpath("data", f"{ref}.urdf")
        if bundled.is_file():
            path = Path(str(bundled))
    try:
        if path is not None and path.suffix == ".urdf":
            robot = from_urdf(path)
        else:
            robot = load_robot(path if path is not None else ref)
        return ref, robot, layout_plant(robot), str(path.resolve()) if path else None
    except AdaptrackError as exc:
        problems.append(f"robot: {exc}")
        return ref, None, None, None


def simulate_robot_design(scenario: Scenario, spec: DesignSpec) -> RunResult:
    """Build the robot law of ``spec``, run it in the robot closed loop and measure it.

    Parameters
    ----------
    scenario
        A robot scenario (``scenario.robot`` set).
    spec
        One of its designs.

    Returns
    -------
    RunResult
    """
    from ..analysis import extra_metrics, lyapunov_check, metrics
    from ..robots import simulate_robot
    from ..synthesis import method
    from ._run import TAIL_FRACTION, RunResult, _references, _where

    sim = scenario.simulation
    t0 = time.perf_counter()
    robot = scenario.robot
    try:
        controller: Any = method(spec.method).synthesize(robot, **spec.options)
        x0 = np.asarray(sim.x0, dtype=float)
        traj = simulate_robot(
            controller,
            reference=_references(scenario),
            t_final=sim.t_final,
            t_eval=np.linspace(0.0, sim.t_final, sim.n_points),
            q0=x0[: robot.n] if x0.size else None,
            qd0=x0[robot.n :] if x0.size else None,
            rtol=sim.rtol,
            atol=sim.atol,
            max_step=sim.max_step if sim.max_step is not None else np.inf,
            state_bound=sim.state_bound,
            guard_min=sim.guard_min,
            label=spec.label,
        )
    except AdaptrackError as exc:
        raise ScenarioError(f"design {spec.label!r}: {exc}", source=_where(scenario)) from None
    m = metrics(traj, tail_fraction=TAIL_FRACTION)
    return RunResult(
        spec=spec,
        design=controller,
        trajectory=traj,
        metrics=m,
        extra=extra_metrics(traj, m, tail_fraction=TAIL_FRACTION),
        lyapunov=lyapunov_check(traj),
        seconds=time.perf_counter() - t0,
        kernel_key=str(traj.settings["kernel_key"]),
    )
