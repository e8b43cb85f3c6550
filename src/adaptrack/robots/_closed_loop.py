"""The closed loop of a rigid robot and a :class:`RobotController`: :func:`simulate_robot`.

A robot's dynamics are not written out symbolically (a 6-joint M^-1 would be
enormous); the loop evaluates them from the model's compiled recursive
Newton-Euler kernels instead: ``q'' = M(q)^-1 (u - tau(q, q', 0))``, one linear
solve per evaluation, the law from the regressor kernels, and a Dormand-Prince
5(4) step loop with RK45's error norm and step factors, all in one numba call
(``_closed_loop_numba``, compiled once per machine and cached; the robot's
kernels are passed to it as first-class functions, so a new robot compiles only
its own kernels). Steps end on the output grid points (no interpolation).
The result is a :class:`~adaptrack.sim.Trajectory` like any run: a run that
diverges (``|X|`` over ``state_bound``), whose Mhat loses definiteness (Craig,
computed torque: ``lambda_min(Mhat) < guard_min``) or whose derivative is not
finite stops with a status and a one-line reason.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from .._errors import ProblemsError
from ._controllers import CONTROLLER_KINDS

if TYPE_CHECKING:
    from ..sim import Trajectory
    from ._controllers import RobotController

__all__ = ["simulate_robot"]

_METHOD = "Dormand-Prince 5(4) with RK45's step control, compiled with the robot's kernels"
_REASONS = {
    "STATE_BOUND": "|X| exceeded state_bound = {bound:g} at t = {t:.6g}: the loop diverged",
    "SINGULAR": (
        "lambda_min(Mhat(q)) fell below guard_min = {guard_min:g} at t = {t:.6g}: the "
        "estimated inertia matrix lost definiteness (give Craig's law bounds)"
    ),
    "NON_FINITE": "a non-finite derivative at t = {t:.6g}",
    "STEP_TOO_SMALL": "the step size fell below its minimum at t = {t:.6g}",
    "MAX_STEPS": "the step budget of {max_steps} steps ran out at t = {t:.6g}",
}


def _reference_vector(reference: Any, n: int) -> sp.ImmutableMatrix:
    """``(q_d1, q_d1', q_d1'', q_d2, ...)`` as a SymPy column in t."""
    from ..codegen import TIME

    vec = reference.vector((2,) * n) if hasattr(reference, "vector") else reference
    try:
        col = sp.ImmutableMatrix(vec)
    except (TypeError, ValueError, sp.SympifyError):
        col = None
    if col is None or col.shape != (3 * n, 1):
        raise ProblemsError(
            f"reference must give q_d, q_d', q_d'' for each of the {n} joints (a column of "
            f"{3 * n} expressions in t, or an object with .vector(orders)); got {reference!r}"
        )
    stray = sorted(str(s) for s in col.free_symbols if s != TIME)
    if stray:
        raise ProblemsError(f"reference may use only t; it uses {', '.join(stray)}")
    return col


def _reference_kernel(col: sp.ImmutableMatrix, cache_dir: Any) -> Any:
    from ..codegen import TIME
    from ._program import Program, compile_program

    key = "reference\x1f" + sp.srepr(col)
    program = Program(inputs=(("tv", (TIME,)),), assignments=(), outputs=col)
    return compile_program(lambda: program, "kernel", key=key, cache_dir=cache_dir).kernel


def _initial(value: Any, default: np.ndarray, name: str, problems: list[str]) -> np.ndarray:
    if value is None:
        return default
    arr = np.array(value, dtype=float).reshape(-1)
    if arr.shape != default.shape or not np.all(np.isfinite(arr)):
        problems.append(f"{name} must be {default.size} finite numbers; got {value!r}")
        return default
    return arr


def simulate_robot(
    controller: RobotController,
    *,
    reference: Any,
    t_final: float,
    t_eval: Sequence[float] | np.ndarray | None = None,
    q0: Sequence[float] | np.ndarray | None = None,
    qd0: Sequence[float] | np.ndarray | None = None,
    theta0: Sequence[float] | np.ndarray | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_step: float = np.inf,
    state_bound: float = 1e6,
    guard_min: float = 1e-9,
    max_steps: int = 1_000_000,
    label: str = "",
    cache_dir: Any = None,
) -> Trajectory:
    """Simulate the robot of ``controller`` under its law, tracking ``reference``.

    Parameters
    ----------
    controller
        From :func:`computed_torque`, :func:`craig` or :func:`slotine_li`.
    reference
        The desired joint motion: an object with ``.vector(orders)`` (a synthesis
        ``Reference``, one output per joint) or a SymPy column ``(q_d1, q_d1',
        q_d1'', q_d2, ...)`` in ``t = sympy.Symbol("t", real=True)``.
    t_final
        End time (s).
    t_eval
        Output grid in ``[0, t_final]`` (default 1001 points).
    q0, qd0
        Initial joint positions and velocities (default: the reference's at t = 0).
    theta0
        Initial estimates (default: the controller's ``theta``).
    rtol, atol, max_step
        Tolerances and largest step of the Dormand-Prince 5(4) integrator.
    state_bound
        A run stops (``STATE_BOUND``) when some ``|X_i|`` exceeds it.
    max_steps
        Step budget (``MAX_STEPS`` when used up).
    guard_min
        Computed torque and Craig stop (``SINGULAR``) when ``lambda_min(Mhat(q))``
        falls below it.
    label
        Free text kept in the trajectory.
    cache_dir
        Kernel cache folder (default: the codegen cache).

    Returns
    -------
    Trajectory
        ``x = (q, q')``, ``c = phat = theta_hat`` (empty for computed torque),
        ``y = q``, ``e = (q - q_d, q' - q_d')``, ``V`` the law's Lyapunov function
        (None for computed torque), ``guard`` ``lambda_min(Mhat(q))`` (1 for
        Slotine-Li).

    Raises
    ------
    ProblemsError
        For a bad reference, initial state or grid.

    Examples
    --------
    >>> import sympy as sp
    >>> from adaptrack.robots import load_robot, slotine_li
    >>> from adaptrack.synthesis import Reference, constant
    >>> arm = load_robot("arm2_ex6_4_1")
    >>> c = slotine_li(arm, Lambda=5, K_D=20, Gamma=1)
    >>> ref = Reference.stack([constant(0.5), constant(-0.5)])
    >>> run = simulate_robot(c, reference=ref, t_final=0.5, q0=[0.5, -0.5], qd0=[0, 0])
    >>> run.status.name, float(abs(run.e).max()) < 1e-6   # starts on the target, stays
    ('OK', True)
    """
    from ..sim import Status
    from . import _closed_loop_numba as nb

    robot = controller.robot
    n, r = robot.n, controller.theta.size
    col = _reference_vector(reference, n)
    problems: list[str] = []
    if not (np.isfinite(t_final) and t_final > 0):
        problems.append(f"t_final must be a positive number; got {t_final!r}")
        t_final = 1.0
    grid = np.linspace(0.0, t_final, 1001) if t_eval is None else np.asarray(t_eval, float)
    if grid.ndim != 1 or grid.size < 2 or np.any(np.diff(grid) <= 0) or grid[0] < 0:
        problems.append("t_eval must be an increasing grid in [0, t_final]")
    ref0 = np.array([float(v) for v in col.subs(sp.Symbol("t", real=True), 0)])
    q_init = _initial(q0, ref0[0::3], "q0", problems)
    qd_init = _initial(qd0, ref0[1::3], "qd0", problems)
    th_init = _initial(theta0, controller.theta, "theta0", problems)
    if problems:
        raise ProblemsError(problems, where=f"simulate_robot ({robot.name})")
    dyn = robot.compile(cache_dir=cache_dir)
    ref = _reference_kernel(col, cache_dir)
    ref(np.zeros(1))
    g = controller.gains
    kind = CONTROLLER_KINDS.index(controller.kind)
    z1, z2 = np.zeros(r), np.zeros((n, 2 * n))
    yreg: Any = nb.no_regressor
    ysl: Any = nb.no_regressor
    if kind == 2:
        ysl = dyn.kernel("Y_slotine_li")
        dyn.slotine_li_regressor(q_init, q_init, q_init, q_init)  # compile before passing it
        yreg = dyn.kernel("tau")  # a stand-in of the right signature, never called
        mats = (g["Lambda"], g["K_D"], g["Gamma"], z2, z1, z1, 0)
    else:
        yreg = dyn.kernel("Y")
        dyn.regressor(q_init, q_init, q_init)
        box = controller.bounds
        lo, hi = box if box is not None else (z1, z1)
        Ginv = np.linalg.inv(g["Gamma"]) if kind == 1 else np.zeros((r, r))
        PB = np.ascontiguousarray(g["P"][n:, :]) if kind == 1 else z2
        mats = (g["K1"], g["K2"], Ginv, PB, lo, hi, int(box is not None))
    dyn.tau(q_init, q_init, q_init), dyn.mass_matrix(q_init)
    X0 = np.concatenate([q_init, qd_init, th_init if controller.adaptive else []])
    X_out = np.full((grid.size, X0.size), np.nan)
    code, t_stop, n_filled, nfev = nb.integrate(
        kind, dyn.kernel("M"), dyn.kernel("tau"), yreg, ysl, ref, controller.theta, *mats,
        X0, grid, float(rtol), float(atol), float(max_step), float(state_bound),
        float(guard_min), int(max_steps), X_out,
    )  # fmt: skip
    status = Status(int(code))
    reason = _REASONS.get(status.name, "").format(
        t=t_stop, bound=state_bound, guard_min=guard_min, max_steps=max_steps
    )
    t = grid[:n_filled].copy()
    X = np.ascontiguousarray(X_out[:n_filled])
    solver = {"rtol": float(rtol), "atol": float(atol), "nfev": int(nfev)}
    return _trajectory(controller, dyn, ref, col, t, X, status, reason, t_stop, label, solver)


def _trajectory(
    controller: RobotController,
    dyn: Any,
    ref: Any,
    col: sp.ImmutableMatrix,
    t: np.ndarray,
    X: np.ndarray,
    status: Any,
    reason: str,
    t_stop: float,
    label: str,
    solver: dict[str, Any],
) -> Trajectory:
    from ..sim import Trajectory
    from . import _closed_loop_numba as nb

    robot = controller.robot
    n, nt = robot.n, t.size
    base = robot.base_parameters
    theta = np.array(base.values, dtype=float)
    g = controller.gains
    R = np.empty((nt, 3 * n))
    tv = np.empty(1)
    for j in range(nt):
        tv[0] = t[j]
        R[j] = ref(tv)[:, 0]
    qdes, qdes_d = R[:, 0::3], R[:, 1::3]
    E = np.hstack([X[:, :n] - qdes, X[:, n : 2 * n] - qdes_d])
    U = np.empty((nt, n))
    G = np.ones(nt)
    V: np.ndarray | None = None
    th = X[:, 2 * n :] if controller.adaptive else np.empty((nt, 0))
    if nt and controller.kind == "slotine_li":
        S, W = np.empty((nt, n)), np.empty(nt)
        nb.slotine_li_signals(
            dyn.kernel("M"), dyn.kernel("Y_slotine_li"), ref, t, X, g["Lambda"], g["K_D"], U, S, W
        )
        tilde = th - theta
        gi = np.linalg.inv(g["Gamma"])
        V = 0.5 * W + 0.5 * np.einsum("ti,ij,tj->t", tilde, gi, tilde)
    elif nt:
        kind = 0 if controller.kind == "computed_torque" else 1
        nb.inverse_dynamics_signals(
            dyn.kernel("Y"), ref, kind, t, X, controller.theta, g["K1"], g["K2"], U, G
        )
        if kind == 1:
            tilde = th - theta
            V = np.einsum("ti,ij,tj->t", E, g["P"], E) + np.einsum(
                "ti,ij,tj->t", tilde, g["Gamma"], tilde
            )
    q_names = tuple(str(s) for s in robot.q)
    names = tuple(str(s) for s in robot.qd)
    key = hashlib.sha256(
        f"{robot.content_hash}\x1f{controller.kind}\x1f{sp.srepr(col)}".encode()
    ).hexdigest()[:20]
    settings = {
        "method": _METHOD,
        "rtol": solver["rtol"],
        "atol": solver["atol"],
        "t_final": float(t[-1]) if nt else 0.0,
        "n_eval": int(nt),
        "x0": tuple(float(v) for v in X[0, : 2 * n]) if nt else (),
        "phat0": tuple(float(v) for v in th[0]) if nt and th.shape[1] else (),
        "p": dict(zip(base.names, map(float, theta), strict=True)),
        "gains": {k: np.asarray(v).tolist() for k, v in g.items()},
        "controller": controller.description,
        "reference": str(list(col[0::3])),
        "backend": "numba",
        "kernel_key": key,
    }
    return Trajectory(
        t=t,
        x=X[:, : 2 * n],
        c=th,
        u=U,
        y=X[:, :n].copy(),
        y_d=qdes.copy(),
        r=R,
        e=E,
        phat=th,
        V=V,
        guard=G,
        status=status,
        reason=reason,
        t_stop=t_stop,
        state_names=(*q_names, *names),
        input_names=tuple(f"u{i + 1}" for i in range(n)),
        output_names=q_names,
        controller_names=tuple(f"{s}_hat" for s in base.names) if th.shape[1] else (),
        parameter_names=tuple(base.names),
        true_parameters=tuple(float(v) for v in theta),
        label=label,
        plant=robot.name,
        design=controller.kind,
        nfev=solver["nfev"],
        settings=settings,
    )
