"""Settings of a run: :class:`SimOptions`, :class:`StopEvent` and the errors they raise."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import sympy as sp

from .._errors import AdaptrackError
from ..codegen._engine import METHODS as _METHODS
from ..codegen._kernels import ENGINES as _ENGINES

__all__ = ["SimOptions", "SimulationError", "SimulationOptionsError", "StopEvent"]

_EPS = np.finfo(float).eps

#: the values of ``SimOptions.method``: automatic, the compiled explicit methods
#: (``adaptrack.codegen``), the implicit methods (SciPy, ``_stiff.py``)
METHODS = ("auto", *_METHODS, "Radau", "BDF")
#: what a run returns (``SimOptions.output``): its Trajectory on the grid, or its final
#: state and in-loop metrics (a ``RunSummary``)
OUTPUTS = ("grid", "final")

#: default of ``SimOptions.memory_budget``: the output arrays of one call (2 GiB)
DEFAULT_MEMORY_BUDGET = 2 * 1024**3


class SimulationError(AdaptrackError, ValueError):
    """The arguments of a simulation are invalid (sizes, values, reference)."""


class SimulationOptionsError(SimulationError):
    """A :class:`SimOptions` field is invalid; the message names it, with the value."""


@dataclass(frozen=True, kw_only=True)
class StopEvent:
    """A user stop event: the run stops when ``expression`` crosses zero.

    Parameters
    ----------
    name
        Named in the stop reason (non-empty, unique among a run's events).
    expression
        A SymPy expression in the plant states and ``t = sympy.Symbol("t",
        real=True)``. It must be non-zero at the start; the run stops with
        ``Status.EVENT`` at the first accepted step where its sign has changed
        (or it is zero). A state bound ``x1 < 5`` is ``5 - x1``.

    Raises
    ------
    SimulationOptionsError
        If the name is empty or the expression is not a SymPy expression.

    Examples
    --------
    >>> import sympy as sp
    >>> x1 = sp.Symbol("x1", real=True)
    >>> StopEvent(name="x1 reaches 5", expression=5 - x1).name
    'x1 reaches 5'
    """

    name: str
    expression: sp.Expr

    def __post_init__(self) -> None:
        problems = []
        if not isinstance(self.name, str) or not self.name.strip():
            problems.append(f"name must be a non-empty string; got {self.name!r}")
        if not isinstance(self.expression, sp.Expr):
            problems.append(
                "expression must be a SymPy expression in the states and t; "
                f"got {type(self.expression).__name__}"
            )
        if problems:
            raise SimulationOptionsError("invalid StopEvent: " + "; ".join(problems))


def _bound_tuple(value: Any, name: str, problems: list[str]) -> float | tuple[float, ...] | None:
    if value is None:
        return None
    if np.isscalar(value):
        try:
            return float(value)  # type: ignore[arg-type]  # a NumPy scalar or a number
        except (TypeError, ValueError):
            problems.append(f"{name} must be a number or a sequence of numbers; got {value!r}")
            return None
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        problems.append(f"{name} must be a number or a sequence of numbers; got {value!r}")
        return None
    if any(math.isnan(v) for v in out):
        problems.append(f"{name} must not contain NaN; got {out}")
    return out


@dataclass(frozen=True, kw_only=True)
class SimOptions:
    """Solver, sampling, saturation and stop settings of a run.

    Parameters
    ----------
    rtol, atol
        Tolerances of the error control (as ``solve_ivp``): the local error of
        each closed-loop state is kept below ``atol + rtol |X|``; ``atol`` may be
        one value per closed-loop state.
    max_step
        Largest step size (default unbounded).
    first_step
        Initial step size; None selects it as SciPy's ``select_initial_step``.
    Ts
        Zero-order-hold period of the controller; 0 means continuous control.
    u_min, u_max
        Actuator saturation limits (a number for all inputs or one per input);
        None means unbounded.
    state_bound
        A run stops with ``STATE_BOUND`` when the largest ``|x_i|`` or ``|phat_j|``
        (plant state and estimates; not controller internals such as P1) exceeds it.
    guard_min
        A run stops with ``SINGULAR`` when ``|guard|`` falls below it or the guard
        changes sign between two steps.
    max_steps
        Budget of step attempts (accepted plus rejected) before ``MAX_STEPS``.
    disturbance
        Optional input disturbance ``w(t)``, a SymPy m x 1 matrix in
        ``t = sympy.Symbol("t", real=True)``, added to u at the plant.
    engine
        ``"generic"`` (default): one compiled step loop for every design, which calls
        the design's functions through function pointers: a new design compiles in
        ~2 s once the loop itself is compiled (once per machine). ``"specialized"``:
        a step loop compiled for this design with its functions inlined: ~5 s more
        compilation per design, ~10 % faster per run, for designs run very often.
        Both take the same steps and give the same numbers.
    events
        User stop events (:class:`StopEvent`): the run stops with ``Status.EVENT``
        and a reason naming the event when one's expression crosses zero. The
        plant's declared domain (``plant.domain``: ``(label, g)`` pairs meaning
        ``g(x) > 0``) is watched the same way, without being listed here.
    memory_budget
        Largest estimated size in bytes of the output arrays of one call (all runs
        of a batch together; default :data:`DEFAULT_MEMORY_BUDGET`, 2 GiB); a
        larger request is refused before it starts, with the estimate. ``math.inf``
        switches the check off.
    noise
        Optional :class:`~adaptrack.sim.MeasurementNoise`: the controller (its law, its
        update and its guard) sees ``x + n(t)``, a seeded band-limited sum of sinusoids;
        the plant, the recorded x, e and V use the true state.
    parameter_drift
        Optional time-varying true parameters: ``{parameter name: p(t)}``, each a SymPy
        expression in ``t = sympy.Symbol("t", real=True)`` or the text of one (read by the
        model files' safe parser), for example ``{"p1": "2 + 0.5*sin(t)"}``. The simulated
        plant (and the Lyapunov function's true p) use p(t); the run's ``p`` still gives
        the parameters that do not drift.
    method
        The integration method: ``"auto"`` (default: the compiled ``"RK45"``, or
        ``"Radau"`` for a full-order loop whose mu is below ``STIFF_MU`` = 1e-5,
        ``docs/robustness.md``); ``"RK45"`` (Dormand-Prince 5(4),
        ``scipy.integrate.RK45``'s step control and quartic dense output) or
        ``"DOP853"`` (Dormand-Prince 8(5,3), ``scipy.integrate.DOP853``'s step control
        and 7th-order dense output: fewer steps at tight tolerances), both compiled in
        both engines (``docs/design-decisions.md`` has the measurements); or the
        implicit ``"Radau"`` / ``"BDF"`` (SciPy's solvers over the compiled kernels,
        for stiff loops; not with ``Ts > 0``).
    output
        What a run returns: ``"grid"`` (default), a :class:`Trajectory` on the output
        grid; ``"final"``, a ``RunSummary``: the final state, status and reason, and
        the metrics of the run on the same grid (RMS and max of e1 over the run and
        the tail window, IAE, ISE, control effort, max |u|, min |guard|, the Lyapunov
        rise) computed inside the compiled loop, with no per-run arrays (for sweeps:
        ``simulate_batch`` only: N runs then hold one grid per thread, not N).

    Raises
    ------
    SimulationOptionsError
        Listing every invalid field with its value.

    Examples
    --------
    >>> SimOptions(rtol=1e-8, Ts=0.01).Ts
    0.01
    """

    rtol: float = 1e-6
    atol: float | tuple[float, ...] = 1e-9
    max_step: float = math.inf
    first_step: float | None = None
    Ts: float = 0.0
    u_min: float | tuple[float, ...] | None = None
    u_max: float | tuple[float, ...] | None = None
    state_bound: float = 1e6
    guard_min: float = 1e-6
    max_steps: int = 1_000_000
    disturbance: sp.MatrixBase | None = None
    engine: str = "generic"
    events: tuple[StopEvent, ...] = ()
    memory_budget: float = DEFAULT_MEMORY_BUDGET
    noise: Any = None
    parameter_drift: Any = None
    method: str = "auto"
    output: str = "grid"

    @property
    def explicit_method(self) -> str:
        """The compiled method of the explicit engines for this run: ``method`` when it
        is one of theirs, else RK45 (``"auto"``; the implicit paths use the compiled
        kernels only to evaluate signals, which do not depend on the method)."""
        return self.method if self.method in _METHODS else "RK45"

    def __post_init__(self) -> None:
        problems: list[str] = []
        setv = object.__setattr__

        def number(name: str) -> float:
            value = getattr(self, name)
            try:
                return float(value)
            except (TypeError, ValueError):
                problems.append(f"{name} must be a number; got {value!r}")
                return math.nan

        rtol = number("rtol")
        if not rtol >= 100 * _EPS:
            problems.append(f"rtol must be at least 100*eps = {100 * _EPS:.3g}; got {self.rtol!r}")
        atol = _bound_tuple(self.atol, "atol", problems)
        if atol is not None:
            vals = atol if isinstance(atol, tuple) else (atol,)
            if any(not (v >= 0 and math.isfinite(v)) for v in vals):
                problems.append(f"atol must be finite and >= 0; got {self.atol!r}")
        max_step = number("max_step")
        if not max_step > 0:
            problems.append(f"max_step must be > 0; got {self.max_step!r}")
        first = None
        if self.first_step is not None:
            first = number("first_step")
            if not (first > 0 and math.isfinite(first)):
                problems.append(f"first_step must be finite and > 0 (or None); got {first!r}")
        ts = number("Ts")
        if not (ts >= 0 and math.isfinite(ts)):
            problems.append(f"Ts must be finite and >= 0 (0 = continuous); got {self.Ts!r}")
        u_min = _bound_tuple(self.u_min, "u_min", problems)
        u_max = _bound_tuple(self.u_max, "u_max", problems)
        if u_min is not None and u_max is not None:
            try:
                lo, hi = np.broadcast_arrays(np.asarray(u_min), np.asarray(u_max))
            except ValueError:
                problems.append(f"u_min and u_max have different lengths: {u_min}, {u_max}")
            else:
                if np.any(lo > hi):
                    problems.append(f"u_min must not exceed u_max; got {u_min} > {u_max}")
        bound = number("state_bound")
        if not bound > 0:
            problems.append(f"state_bound must be > 0; got {self.state_bound!r}")
        gmin = number("guard_min")
        if not gmin >= 0:
            problems.append(f"guard_min must be >= 0; got {self.guard_min!r}")
        if isinstance(self.max_steps, bool) or not isinstance(self.max_steps, (int, np.integer)):
            problems.append(f"max_steps must be an integer; got {self.max_steps!r}")
        elif self.max_steps < 1:
            problems.append(f"max_steps must be >= 1; got {self.max_steps!r}")
        dist = self.disturbance
        if dist is not None:
            if isinstance(dist, sp.MatrixBase):
                dist = sp.ImmutableMatrix(dist).reshape(len(dist), 1)
            else:
                problems.append(
                    "disturbance must be a SymPy m x 1 matrix in t; "
                    f"got {type(self.disturbance).__name__}"
                )
        if self.output not in OUTPUTS:
            problems.append(f"output must be one of {', '.join(OUTPUTS)}; got {self.output!r}")
        if self.engine not in _ENGINES:
            problems.append(f"engine must be one of {', '.join(_ENGINES)}; got {self.engine!r}")
        events = self.events
        if isinstance(events, StopEvent):
            events = (events,)
        try:
            events = tuple(events)
        except TypeError:
            events = ()
            problems.append(f"events must be a sequence of StopEvent; got {self.events!r}")
        if any(not isinstance(e, StopEvent) for e in events):
            kinds = sorted({type(e).__name__ for e in events if not isinstance(e, StopEvent)})
            problems.append(f"events must be StopEvent objects; got {', '.join(kinds)}")
        else:
            names = [e.name for e in events]
            twice = sorted({n for n in names if names.count(n) > 1})
            if twice:
                problems.append(f"event names must be unique; repeated: {', '.join(twice)}")
        budget = number("memory_budget")
        if not budget > 0:
            problems.append(
                f"memory_budget must be > 0 bytes (math.inf: no limit); got {self.memory_budget!r}"
            )
        from ._perturb import check_drift, check_noise

        check_noise(self.noise, problems)
        drift = check_drift(self.parameter_drift, problems)
        if not isinstance(self.method, str) or self.method not in METHODS:
            problems.append(f"method must be one of {', '.join(METHODS)}; got {self.method!r}")
        if problems:
            raise SimulationOptionsError("invalid SimOptions: " + "; ".join(problems))
        setv(self, "parameter_drift", drift)
        setv(self, "events", events)
        setv(self, "memory_budget", budget)
        setv(self, "rtol", rtol)
        setv(self, "atol", atol)
        setv(self, "max_step", max_step)
        setv(self, "first_step", first)
        setv(self, "Ts", ts)
        setv(self, "u_min", u_min)
        setv(self, "u_max", u_max)
        setv(self, "state_bound", bound)
        setv(self, "guard_min", gmin)
        setv(self, "max_steps", int(self.max_steps))
        setv(self, "disturbance", dist)

    def as_dict(self) -> dict[str, Any]:
        """The options as plain values (the disturbance and events as text), for manifests."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["disturbance"] = None if self.disturbance is None else str(list(self.disturbance))
        # the newer fields only where set, so that manifests of earlier runs stay the same
        if self.events:
            out["events"] = [(e.name, str(e.expression)) for e in self.events]
        else:
            del out["events"]
        if self.memory_budget == DEFAULT_MEMORY_BUDGET:
            del out["memory_budget"]
        for name in ("noise", "parameter_drift"):
            if getattr(self, name) is None:
                del out[name]
        if self.noise is not None:
            out["noise"] = self.noise.as_dict()
        if self.parameter_drift is not None:
            out["parameter_drift"] = {k: str(v) for k, v in self.parameter_drift}
        if self.method == "auto":
            del out["method"]
        if self.output == "grid":
            del out["output"]
        return out
