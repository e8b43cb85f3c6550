r"""The stiff path: an implicit method (``SimOptions(method="Radau")`` or ``"BDF"``).

A full-order loop with a small mu (thesis §7.3) is stiff: its fast eigenvalues are
~ -1/mu, and an explicit method must keep steps below ~ 3 mu for stability alone. Here
SciPy's ``Radau`` (implicit Runge-Kutta, order 5) or ``BDF`` (orders 1-5) is stepped
over the compiled kernels of the loop::

    r = reference(t),  u = sat(control(t, x, c, r, d)),  w = disturbance(t)
    X' = [plant_rhs(t, x, u + w, p), controller_rhs(t, x, c, u, r, d)]

(the composition of ``codegen/_templates/compose.py``, in Python over the compiled
kernels), with the Jacobian ``dX'/dX`` differentiated from the symbolic design and
plant (SymPy ``jacobian``, the control law substituted) and lambdified with common
subexpressions (:func:`jacobian`). Newton's iteration needs only an approximate
Jacobian: under saturation the unsaturated one is used (the residual, and so the
solution, is exact).

The stop tests are those of the explicit engines, at every accepted step: the state
bound (plant state and estimates), the model's domain and the user's events (a sign
change since t = 0), the guard (``|guard| < guard_min`` or a sign change), non-finite
values, and the step budget ``max_steps`` (accepted steps here: the solver's rejected
attempts are internal to SciPy). Output on ``t_eval`` comes from the solver's dense
output. Continuous control only: a ZOH (``Ts > 0``) is refused.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from ..codegen import STATUS_CODES, TIME
from ._options import SimOptions, SimulationOptionsError
from ._setup import RunSetup, cached
from ._trajectory import Trajectory

if TYPE_CHECKING:
    from ..synthesis._design import Design

__all__ = [
    "STIFF_METHODS",
    "STIFF_MU",
    "integrate_stiff",
    "jacobian",
    "stiff_method",
    "stiff_trajectory",
]

#: the implicit methods (``SimOptions(method=...)``)
STIFF_METHODS = ("Radau", "BDF")
#: with ``method="auto"`` a full-order loop with mu below this runs on Radau. On Ex 7.3.1
#: (benchmarks/bench_stiff.py, docs/robustness.md) Radau needs fewer right-hand-side
#: evaluations than the compiled RK45 from mu = 1e-3 on, but each of its steps costs
#: ~1 ms of SciPy's Python machinery against ~0.3 us of compiled work, so it is faster
#: only from mu ~ 1e-5 on, where RK45 also nears its step budget (1e6 steps)
STIFF_MU = 1e-5


def stiff_method(options: SimOptions, mu: float | None) -> str | None:
    """The implicit method a run uses, or None for the explicit engines.

    Parameters
    ----------
    options
        The run's options (``method``: ``"auto"``, ``"RK45"``, ``"Radau"``, ``"BDF"``).
    mu
        The run's mu when the loop is a full-order one, else None.

    Examples
    --------
    >>> stiff_method(SimOptions(), 1e-6), stiff_method(SimOptions(), 0.05)
    ('Radau', None)
    """
    method = getattr(options, "method", "auto")
    if method in STIFF_METHODS:
        return str(method)
    if method == "auto" and mu is not None and mu < STIFF_MU:
        return "Radau"
    return None


def jacobian(design: Design, plant: Any) -> Any:
    """``J(t, x, c, r, d, p, w) = dX'/dX`` of the closed loop (unsaturated), lambdified.

    Parameters
    ----------
    design
        The controller.
    plant
        The simulated plant (without a fast part; a full-order loop is flat).

    Returns
    -------
    callable
        Returning the (n + nc) x (n + nc) Jacobian as nested lists.

    Examples
    --------
    >>> import sympy as sp
    >>> from adaptrack import Plant
    >>> from adaptrack.synthesis._design import Design
    >>> x, u, k = sp.symbols("x u k", real=True)
    >>> plant = Plant(name="int", states=(x,), inputs=(u,), rhs=(x**2 + u,), outputs=(x,))
    >>> design = Design(method="p", plant=plant, controller_states=(), controller_init=(),
    ...     reference_symbols=(), reference_orders=(), gain_symbols=(k,), gain_values=(1.0,),
    ...     control=sp.ImmutableMatrix([-k * x]), controller_rhs=sp.ImmutableMatrix(0, 1, []),
    ...     error=sp.ImmutableMatrix([x]), lyapunov=x**2, guard=sp.Integer(1))
    >>> J = jacobian(design, plant)
    >>> J(0.0, [2.0], [], [], [1.0], [], [0.0])  # d(x^2 - k x)/dx = 2 x - k
    [[3.0]]
    """
    return cached("stiff jacobian", (design, plant), lambda: _jacobian(design, plant))


def _jacobian(design: Design, plant: Any) -> Any:
    x, c = sp.Matrix(plant.states), sp.Matrix(design.controller_states)
    w = sp.Matrix([sp.Dummy(f"w{i}") for i in range(len(design.inputs))])
    law = dict(zip(design.inputs, design.control, strict=True))
    to_plant = {ui: law[ui] + wi for ui, wi in zip(design.inputs, w, strict=True)}
    consts = {
        s: sp.Float(v) for s, v in {**design.plant.constant_values, **plant.constant_values}.items()
    }
    rows = [sp.sympify(e).xreplace(to_plant) for e in plant.rhs]
    rows += [sp.sympify(e).xreplace(law) for e in design.controller_rhs]
    X = sp.Matrix([*x, *c])
    J = sp.Matrix(rows).jacobian(X).xreplace(consts)
    args = (
        TIME,
        list(x),
        list(c),
        list(design.reference_symbols),
        list(design.gain_symbols),
        list(plant.parameter_symbols),
        list(w),
    )
    return sp.lambdify(args, J.tolist(), modules="numpy", cse=True)


def integrate_stiff(
    setup: RunSetup,
    design: Design,
    options: SimOptions,
    method: str,
    X0: np.ndarray,
    p: np.ndarray,
    d: np.ndarray,
    X_out: np.ndarray,
    U_out: np.ndarray,
    X_last: np.ndarray,
    aux: np.ndarray,
) -> tuple[int, float, int, int, int]:
    """One run on the implicit ``method``; the outputs and return value as ``integrate``'s.

    Parameters
    ----------
    setup
        The call's resolved arguments (kernels, grid, tolerances, limits).
    design
        The controller (for the Jacobian).
    options
        The run's options.
    method
        ``"Radau"`` or ``"BDF"``.
    X0, p, d
        Initial closed-loop state, true parameters, gains.
    X_out, U_out, X_last, aux
        Filled as by the explicit engines: the grid rows reached, the state at the
        stop and the reason slots.

    Returns
    -------
    tuple
        ``(status, t_stop, n_filled, nfev, nsteps)``; nfev counts right-hand-side
        evaluations (the Jacobian's in ``aux``-free form are not included).

    Raises
    ------
    SimulationOptionsError
        If ``options.Ts > 0`` (the implicit path has no sampled control).
    """
    from scipy.integrate import BDF, Radau

    if options.Ts > 0:
        raise SimulationOptionsError(
            f"method {method!r} runs continuous control only; got Ts = {options.Ts:g}: use "
            "method='RK45' for a sampled (ZOH) controller"
        )
    k = setup.kernels
    n, nc, m = k.n_states, k.n_controller, k.n_inputs
    lo, hi = design.estimate_slice
    jac_f = jacobian(design, setup.plant)
    r = np.empty(k.n_reference)
    u = np.empty(m)
    w = np.zeros(m)
    out = np.empty(n + nc)

    def inputs(t: float, X: np.ndarray) -> None:
        k.reference(t, r)
        k.control(t, X[:n], X[n:], r, d, u)
        np.clip(u, setup.u_min, setup.u_max, out=u)
        if k.has_disturbance:
            k.disturbance(t, w)

    def rhs(t: float, X: np.ndarray) -> np.ndarray:
        X = np.ascontiguousarray(X, dtype=np.float64)
        inputs(t, X)
        k.plant_rhs(t, X[:n], u + w, p, out[:n])
        if nc:
            k.controller_rhs(t, X[:n], X[n:], u, r, d, out[n:])
        return out.copy()

    def jac(t: float, X: np.ndarray) -> np.ndarray:
        k.reference(t, r)
        if k.has_disturbance:
            k.disturbance(t, w)
        return np.asarray(jac_f(t, X[:n], X[n:], r, d, p, w), dtype=float)

    stops0 = np.empty(k.n_stops)
    stops_now = np.empty(k.n_stops)
    if k.n_stops:
        k.stops(0.0, np.ascontiguousarray(X0[:n]), stops0)

    def guard(t: float, X: np.ndarray) -> float:
        k.reference(t, r)
        return float(k.guard(t, X[:n], X[n:], r, d))

    max_step = options.max_step
    first = None if options.first_step is None else float(options.first_step)
    solver_cls = Radau if method == "Radau" else BDF
    tf = setup.t_final
    grid = setup.t_eval
    codes = STATUS_CODES
    with np.errstate(all="ignore"):
        solver = solver_cls(
            rhs,
            0.0,
            np.array(X0, dtype=float),
            tf,
            rtol=options.rtol,
            atol=setup.atol,
            max_step=max_step,
            first_step=first,
            jac=jac,
        )
        filled = 0
        while filled < grid.size and grid[filled] <= 0.0:
            X_out[filled] = X0
            inputs(0.0, np.ascontiguousarray(X0))
            U_out[filled] = u
            filled += 1
        g_prev = guard(0.0, np.ascontiguousarray(X0))
        status = codes["OK"]
        t_old = 0.0
        steps = 0
        X_last[:] = X0
        while solver.status == "running":
            if steps >= options.max_steps:
                status = codes["MAX_STEPS"]
                break
            message = solver.step()
            steps += 1
            t, X = float(solver.t), np.ascontiguousarray(solver.y)
            if solver.status == "failed" or not np.all(np.isfinite(X)):
                aux[0] = solver.step_size if solver.step_size is not None else math.nan
                aux[1] = 10 * np.spacing(t)
                nonfinite = not np.all(np.isfinite(X)) or "finite" in str(message)
                status = codes["NON_FINITE"] if nonfinite else codes["STEP_TOO_SMALL"]
                if status == codes["NON_FINITE"]:
                    aux[1] = math.nan
                t = t_old
                break
            if solver.t > t_old:
                dense = solver.dense_output()
                while filled < grid.size and grid[filled] <= t:
                    Xi = np.ascontiguousarray(dense(grid[filled]))
                    X_out[filled] = Xi
                    inputs(float(grid[filled]), Xi)
                    U_out[filled] = u
                    filled += 1
            X_last[:] = X
            watched = np.abs(np.concatenate([X[:n], X[n + lo : n + hi]]))
            norm = float(watched.max()) if watched.size else 0.0
            if norm > options.state_bound:
                aux[1] = norm
                status = codes["STATE_BOUND"]
                break
            if k.n_stops:
                k.stops(t, X[:n], stops_now)
                hit = np.flatnonzero(stops_now * stops0 <= 0.0)
                if hit.size:
                    aux[1] = stops_now[hit[0]]
                    aux[2] = hit[0]
                    status = codes["EVENT"]
                    break
            g = guard(t, X)
            if not math.isfinite(g):
                aux[1] = g
                status = codes["NON_FINITE"]
                break
            if abs(g) < options.guard_min or g * g_prev < 0.0:
                aux[1], aux[2], aux[3] = g, g_prev, t_old
                status = codes["SINGULAR"]
                break
            g_prev, t_old = g, t
    aux[0] = solver.step_size if solver.step_size is not None else 0.0
    t_stop = float(solver.t) if status == codes["OK"] else t
    return status, t_stop, filled, int(solver.nfev), steps


def stiff_trajectory(traj: Trajectory, method: str) -> Trajectory:
    """The run's settings name the implicit method that made it."""
    settings = dict(traj.settings)
    settings["method"] = f"{method} (scipy.integrate.{method}, symbolic Jacobian)"
    return dataclasses.replace(traj, settings=settings)
