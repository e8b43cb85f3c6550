"""Closed-loop simulation: :func:`simulate` one run, :func:`simulate_batch` many.

The closed loop (``docs/simulation.md``), state ``X = [x, c]``::

    r = r(t)                                   reference vector
    u = sat(u(x, c, r, d))                     or the sample held since t_k = k Ts
    x' = F(x, u + w(t), p)                     simulated plant, true parameters p
    c' = c'(x, c, u, r, d)                     the controller sees the applied u

integrated by the compiled Dormand-Prince 5(4) of :mod:`adaptrack.codegen`
(``scipy.integrate.RK45``'s step control). A run that diverges, loses its
guard or fails numerically stops cleanly with a :class:`Status` and a one-line
reason; it never raises.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections import OrderedDict
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from .._errors import AdaptrackError
from ..codegen import Kernels, compile_kernels
from ._trajectory import Status, Trajectory

if TYPE_CHECKING:
    from ..model import Plant
    from ..synthesis._design import Design

__all__ = [
    "SimOptions",
    "SimulationError",
    "SimulationOptionsError",
    "simulate",
    "simulate_batch",
]

_N_EVAL = 1001
_EPS = np.finfo(float).eps
_METHOD = "RK45 (Dormand-Prince 5(4), scipy.integrate.RK45 step control)"


class SimulationError(AdaptrackError, ValueError):
    """The arguments of a simulation are invalid (sizes, values, reference)."""


class SimulationOptionsError(SimulationError):
    """A :class:`SimOptions` field is invalid; the message names it, with the value."""


def _bound_tuple(value: Any, name: str, problems: list[str]) -> float | tuple[float, ...] | None:
    if value is None:
        return None
    if np.isscalar(value):
        try:
            return float(value)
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


_ENGINES = ("generic", "specialized")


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
        if self.engine not in _ENGINES:
            problems.append(f"engine must be one of {', '.join(_ENGINES)}; got {self.engine!r}")
        if problems:
            raise SimulationOptionsError("invalid SimOptions: " + "; ".join(problems))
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
        """The options as plain values (the disturbance as text), for manifests."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["disturbance"] = None if self.disturbance is None else str(list(self.disturbance))
        return out


# ----------------------------------------------------------------------------- helpers
# Per-call work that depends only on the design, the plant and the reference object
# (the reference's SymPy derivatives and their text, the names of the symbols): ~1 ms
# of SymPy per call, cached here. Keyed by the identity of those objects, which the
# cache holds (so an id cannot be reused while its entry lives); Designs, Plants and
# References are immutable, a mutable SymPy matrix as the reference is not cached.
_STATIC: OrderedDict[tuple[Any, ...], tuple[tuple[Any, ...], Any]] = OrderedDict()
_STATIC_SIZE = 32


def _static(tag: str, objects: tuple[Any, ...], build: Callable[[], Any]) -> Any:
    key = (tag, *(id(o) for o in objects))
    hit = _STATIC.get(key)
    if hit is not None and all(a is b for a, b in zip(hit[0], objects, strict=True)):
        _STATIC.move_to_end(key)
        return hit[1]
    value = build()
    _STATIC[key] = (objects, value)
    while len(_STATIC) > _STATIC_SIZE:
        _STATIC.popitem(last=False)
    return value


@dataclass(frozen=True)
class _Setup:
    """Everything a run needs, resolved and validated."""

    kernels: Kernels
    plant: Plant
    t_final: float
    t_eval: np.ndarray
    atol: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    first_step: float
    reference_text: str


def _kernel_array(a: Any) -> np.ndarray:
    """A C-contiguous, aligned, writable float64 copy-if-needed of ``a``.

    numba compiles one machine-code version per argument type, and a read-only
    or non-contiguous array is another type: normalising every array handed to
    a kernel keeps the compiled (and cached) versions to one.
    """
    return np.require(a, dtype=np.float64, requirements=["C", "A", "W"])


def _vector(value: Any, size: int, what: str, problems: list[str]) -> np.ndarray | None:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        problems.append(f"{what} must be numbers; got {value!r}")
        return None
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.shape[-1] != size or arr.ndim > 2:
        problems.append(f"{what} must have {size} entries; got shape {arr.shape}")
        return None
    if not np.all(np.isfinite(arr)):
        problems.append(f"{what} must be finite; got {arr.tolist()}")
        return None
    return arr


def _by_symbol(
    value: Any,
    symbols: Sequence[sp.Symbol],
    default: Sequence[float],
    what: str,
    problems: list[str],
) -> np.ndarray | None:
    """A vector given as a full sequence, or as {symbol or name: value} overriding defaults."""
    if value is None:
        return np.asarray(default, dtype=float).reshape(len(symbols))
    if isinstance(value, Mapping):
        out = np.asarray(default, dtype=float).reshape(len(symbols)).copy()
        index = {s: i for i, s in enumerate(symbols)}
        index.update({str(s): i for i, s in enumerate(symbols)})
        for key, v in value.items():
            if key not in index:
                names = ", ".join(str(s) for s in symbols) or "none"
                problems.append(f"{what}: unknown name {key!s}; expected one of {names}")
                continue
            out[index[key]] = float(v)
        return out
    return _vector(value, len(symbols), what, problems)


def _reference(reference: Any, design: Design, backend: str) -> Any:
    if reference is None and len(design.reference_symbols) == 0:
        return sp.ImmutableMatrix(0, 1, [])
    if isinstance(reference, sp.MatrixBase):
        return sp.ImmutableMatrix(reference)
    vector = getattr(reference, "vector", None)
    if callable(vector):
        if getattr(reference, "symbolic", True) is False and hasattr(reference, "function_of"):
            # a Reference wrapping a Python function: r(t) exists only numerically
            reference = reference.function_of(design.reference_orders)
        else:
            return sp.ImmutableMatrix(vector(design.reference_orders))
    if callable(reference):
        if backend != "numpy":
            raise SimulationError(
                "a Python callable reference runs only with backend='numpy'; for the compiled "
                "path give r(t) as a SymPy matrix in t (or an object with .vector(orders))"
            )
        return reference
    raise SimulationError(
        "reference must be a SymPy column in t, an object with .vector(orders) or (numpy "
        f"backend) a callable t -> r; got {type(reference).__name__}"
    )


def _setup(design, plant, reference, t_final, t_eval, options, backend, cache_dir) -> _Setup:
    plant = design.plant if plant is None else plant
    problems: list[str] = []
    try:
        tf = float(t_final)
    except (TypeError, ValueError):
        raise SimulationError(f"t_final must be a number; got {t_final!r}") from None
    if not (tf > 0 and math.isfinite(tf)):
        raise SimulationError(f"t_final must be finite and > 0; got {t_final!r}")
    if t_eval is None:
        grid = np.linspace(0.0, tf, _N_EVAL)
    else:
        grid = _kernel_array(np.asarray(t_eval, dtype=float).reshape(-1))
        if grid.size == 0:
            problems.append("t_eval must not be empty")
        elif not np.all(np.isfinite(grid)):
            problems.append("t_eval must be finite")
        elif np.any(np.diff(grid) < 0):
            problems.append("t_eval must be sorted in increasing order")
        elif grid[0] < 0 or grid[-1] > tf:
            problems.append(
                f"t_eval must lie in [0, t_final] = [0, {tf:g}]; got [{grid[0]:g}, {grid[-1]:g}]"
            )

    def resolve() -> tuple[Any, str]:
        ref = _reference(reference, design, backend)
        text = "callable" if callable(ref) and not isinstance(ref, sp.Basic) else str(list(ref))
        return ref, text

    if isinstance(reference, sp.MatrixBase) and not isinstance(reference, sp.ImmutableMatrix):
        ref, ref_text = resolve()  # mutable: may change between calls
    else:
        ref, ref_text = _static("reference", (reference, design, backend), resolve)
    n_closed = len(plant.states) + len(design.controller_states)
    atol = np.asarray(options.atol, dtype=float)
    if atol.ndim == 0:
        atol = np.full(n_closed, float(atol))
    elif atol.shape != (n_closed,):
        problems.append(
            f"atol has {atol.size} entries; the closed loop has {n_closed} states (x then c)"
        )
    m = len(plant.inputs)
    bounds = []
    for name, value, default in (
        ("u_min", options.u_min, -np.inf),
        ("u_max", options.u_max, np.inf),
    ):
        arr = np.full(m, default) if value is None else np.asarray(value, dtype=float)
        if arr.ndim == 0:
            arr = np.full(m, float(arr))
        if arr.shape != (m,):
            problems.append(f"{name} has {arr.size} entries; the plant has {m} inputs")
        bounds.append(arr)
    first = 0.0 if options.first_step is None else options.first_step
    if first > tf:
        problems.append(f"first_step {first:g} exceeds the interval [0, {tf:g}]")
    if problems:
        raise SimulationError("; ".join(problems))
    # keyed by identity: comparing SymPy matrices for compile_kernels' memo costs more
    # than a short run
    kernels = _static(
        "kernels",
        (design, plant, ref, options.disturbance, backend, cache_dir),
        lambda: compile_kernels(
            design,
            plant,
            ref,
            disturbance=options.disturbance,
            backend=backend,
            cache_dir=cache_dir,
        ),
    )
    return _Setup(
        kernels=kernels,
        plant=plant,
        t_final=tf,
        t_eval=grid,
        atol=_kernel_array(atol),
        u_min=_kernel_array(bounds[0]),
        u_max=_kernel_array(bounds[1]),
        first_step=float(first),
        reference_text=ref_text,
    )


def _initial(design, plant, x0, c0, phat0, problems) -> np.ndarray | None:
    n, nc = len(plant.states), len(design.controller_states)
    x = _vector(x0, n, "x0", problems)
    c = np.asarray(design.controller_init, dtype=float).reshape(nc).copy()
    if c0 is not None:
        c = _vector(c0, nc, "c0", problems)
    if phat0 is not None:
        lo, hi = design.estimate_slice
        ph = _vector(phat0, hi - lo, "phat0", problems)
        if ph is not None and c is not None:
            c = c.copy()
            c[lo:hi] = ph
    if x is None or c is None or x.ndim != 1 or c.ndim != 1:
        if x is not None and x.ndim != 1:
            problems.append(f"x0 must be one state vector; got shape {x.shape}")
        return None
    return _kernel_array(np.concatenate([x, c]))


def _largest_watched(design: Design, names: dict[str, Any], X_last: np.ndarray) -> str:
    """Which watched entry (plant state or estimate) is largest at the stop, as words."""
    n = len(names["states"])
    lo, hi = design.estimate_slice
    watched = [(abs(float(X_last[i])), names["states"][i]) for i in range(n)]
    watched += [(abs(float(X_last[n + j])), names["controller"][j]) for j in range(lo, hi)]
    if not watched:
        return ""
    value, name = max(watched)
    text = f" (largest: {name} = {value:.3g}"
    z2 = (design.options.get("zero_dynamics") or {}).get("z2", ())
    if name in z2:
        text += ", a zero-dynamics coordinate z2: the zero dynamics diverged"
    return text + ")"


def _reason(
    status: Status, t_stop: float, aux: np.ndarray, options: SimOptions, where: str = ""
) -> str:
    h, value, previous, t_old = (float(v) for v in aux[:4])
    if status == Status.OK:
        return ""
    if status == Status.STATE_BOUND:
        return (
            f"state norm {value:.3g} exceeded bound {options.state_bound:g} at "
            f"t = {t_stop:.9g}{where}"
        )
    if status == Status.SINGULAR:
        if abs(value) < options.guard_min:
            return (
                f"|guard| = {abs(value):.3g} fell below guard_min = {options.guard_min:g} "
                f"at t = {t_stop:.9g}"
            )
        return (
            f"guard changed sign from {previous:.3g} at t = {t_old:.9g} to {value:.3g} at "
            f"t = {t_stop:.9g} (it crossed zero)"
        )
    if status == Status.NON_FINITE:
        if math.isfinite(value) and value > 0:
            return (
                f"a NaN/inf in the closed-loop derivative after t = {t_stop:.9g}: steps "
                f"shrunk to {h:.3g} (minimum {value:.3g}) without avoiding it"
            )
        if not math.isfinite(value) and value != 0:
            return f"the guard evaluated to {value} at t = {t_stop:.9g}"
        return f"a NaN/inf in the closed-loop derivative at t = {t_stop:.9g}"
    if status == Status.STEP_TOO_SMALL:
        return (
            f"step size {h:.3g} fell below the minimum {value:.3g} at t = {t_stop:.9g} "
            f"(rtol = {options.rtol:g}, atol = {options.atol})"
        )
    return f"the step budget max_steps = {options.max_steps} was used up at t = {t_stop:.9g}"


def _names(symbols: Sequence[sp.Symbol]) -> tuple[str, ...]:
    return tuple(str(s) for s in symbols)


def _labels(design: Design, plant: Plant) -> dict[str, Any]:
    """The names a Trajectory carries (str of SymPy symbols: ~0.2 ms), once per design/plant."""

    def build() -> dict[str, Any]:
        return {
            "positions": np.cumsum([0, *(o + 1 for o in design.reference_orders)])[:-1],
            "states": _names(plant.states),
            "inputs": _names(plant.inputs),
            "outputs": tuple(plant.output_names),
            "controller": _names(design.controller_states),
            "parameters": _names(plant.parameter_symbols),
            "gains": _names(design.gain_symbols),
        }

    return _static("labels", (design, plant), build)


def _trajectory(
    setup: _Setup,
    design: Design,
    options: SimOptions,
    label: str,
    backend: str,
    X_out: np.ndarray,
    U_out: np.ndarray,
    aux: np.ndarray,
    X0: np.ndarray,
    p: np.ndarray,
    d: np.ndarray,
    status_code: int,
    t_stop: float,
    n_filled: int,
    nfev: int,
    nsteps: int,
    X_last: np.ndarray,
    signals: tuple[np.ndarray, ...] | None = None,
) -> Trajectory:
    """The Trajectory of one run; ``signals`` = (R, Y, E, V, G) if already evaluated."""
    k = setup.kernels
    plant = setup.plant
    n = k.n_states
    nf = int(n_filled)
    t = setup.t_eval[:nf].copy()
    X = _kernel_array(X_out[:nf])
    if signals is None:
        R = np.empty((nf, k.n_reference))
        Y = np.empty((nf, k.n_outputs))
        E = np.empty((nf, k.n_error))
        V = np.empty(nf)
        G = np.empty(nf)
        evaluate = k.evaluate if options.engine == "generic" else k.evaluate_specialized
        with np.errstate(all="ignore"):
            evaluate(t, X, p, d, R, Y, E, V, G)
    else:
        R, Y, E, V, G = (a[:nf] for a in signals)
    status = Status(int(status_code))
    t_stop = float(t_stop)
    if status == Status.OK and nf:
        t_stop = float(t[-1])
    names = _labels(design, plant)
    positions = names["positions"]
    lo, hi = design.estimate_slice
    c = X[:, n:]  # views of the run's own output block: no copies of a large batch
    settings = {
        **_static("options", (options,), options.as_dict),
        "method": _METHOD,
        "t_final": setup.t_final,
        "n_eval": int(setup.t_eval.size),
        "x0": tuple(float(v) for v in X0[:n]),
        "c0": tuple(float(v) for v in X0[n:]),
        "phat0": tuple(float(v) for v in X0[n + lo : n + hi]),
        "p": {s: float(v) for s, v in zip(names["parameters"], p, strict=True)},
        "gains": {s: float(v) for s, v in zip(names["gains"], d, strict=True)},
        "reference": setup.reference_text,
        "backend": backend,
        "kernel_key": k.key,
    }
    return Trajectory(
        t=t,
        x=X[:, :n],
        c=c,
        u=U_out[:nf],
        y=Y,
        y_d=R[:, positions] if len(positions) else np.empty((nf, 0)),
        r=R,
        e=E,
        phat=c[:, lo:hi],
        V=V if k.has_lyapunov else None,
        guard=G,
        status=status,
        reason=_reason(
            status,
            t_stop,
            aux,
            options,
            _largest_watched(design, names, X_last) if status == Status.STATE_BOUND else "",
        ),
        t_stop=t_stop,
        state_names=names["states"],
        input_names=names["inputs"],
        output_names=names["outputs"],
        controller_names=names["controller"],
        parameter_names=names["parameters"],
        true_parameters=tuple(float(v) for v in p),
        label=label,
        plant=plant.name,
        design=design.method,
        nfev=int(nfev),
        nsteps=int(nsteps),
        settings=settings,
    )


def _scalars(setup: _Setup, options: SimOptions) -> tuple:
    return (
        float(options.rtol),
        setup.atol,
        float(options.max_step),
        setup.first_step,
        float(options.Ts),
        setup.u_min,
        setup.u_max,
        float(options.state_bound),
        float(options.guard_min),
        int(options.max_steps),
    )


# ------------------------------------------------------------------------------ public
def simulate(
    design: Design,
    plant: Plant | None = None,
    *,
    reference: Any,
    t_final: float,
    t_eval: Sequence[float] | np.ndarray | None = None,
    x0: Sequence[float] | np.ndarray,
    phat0: Sequence[float] | np.ndarray | None = None,
    c0: Sequence[float] | np.ndarray | None = None,
    p: Sequence[float] | Mapping[Any, float] | None = None,
    gains: Sequence[float] | Mapping[Any, float] | None = None,
    options: SimOptions | None = None,
    label: str = "",
    backend: str = "numba",
    cache_dir: str | os.PathLike[str] | None = None,
) -> Trajectory:
    """Simulate one closed-loop run of ``design`` on ``plant``.

    Parameters
    ----------
    design
        The controller (``adaptrack.synthesis`` Design).
    plant
        The simulated (true) plant; default ``design.plant``. Same states and
        inputs as the design's, in order.
    reference
        ``r(t)``: a SymPy column (nr x 1) in ``t = sympy.Symbol("t", real=True)``
        ordered as ``design.reference_symbols``; or an object with
        ``.vector(orders)`` returning one (called with ``design.reference_orders``);
        or, with ``backend="numpy"`` only, a callable ``t -> r``. May be None
        when the design has no reference symbols.
    t_final
        End time; the run covers ``[0, t_final]``.
    t_eval
        Output grid in ``[0, t_final]``, sorted (default 1001 equally spaced points).
    x0
        Initial plant state.
    phat0
        Initial parameter estimate; overrides the estimate part
        (``design.estimate_slice``) of the controller's initial state.
    c0
        Full initial controller state (default ``design.controller_init``);
        ``phat0`` is applied on top of it.
    p
        True parameters of the simulated plant, as a sequence in the order of
        ``plant.parameter_symbols`` or a mapping ``{symbol or name: value}``
        (default ``plant.true_values``).
    gains
        Design constants d, as a full sequence or a mapping overriding
        ``design.gain_values`` by symbol or name.
    options
        :class:`SimOptions` (tolerances, ZOH period, saturation, stops, disturbance).
    label
        Free text kept in the trajectory.
    backend
        ``"numba"`` (compiled, default) or ``"numpy"`` (lambdified, for checks).
    cache_dir
        Folder of the kernel cache (default ``$ADAPTRACK_CACHE_DIR`` or
        ``~/.cache/adaptrack/kernels``).

    Returns
    -------
    Trajectory
        On the grid points reached. ``u`` is the applied input (saturated and
        held, before the disturbance); ``V`` is None when the design has no
        Lyapunov function. A run that stops early has a non-OK ``status``, a
        one-line ``reason`` and ``t_stop``.

    Raises
    ------
    SimulationError
        If an argument is invalid (sizes, values, a callable reference with
        the numba backend), listing every problem found.
    adaptrack.codegen.CodegenError
        If the design's expressions cannot be compiled.

    Examples
    --------
    >>> import sympy as sp
    >>> from adaptrack import Plant
    >>> from adaptrack.synthesis._design import Design
    >>> x, u, k = sp.symbols("x u k", real=True)
    >>> plant = Plant(name="int", states=(x,), inputs=(u,), rhs=(u,), outputs=(x,))
    >>> design = Design(method="p", plant=plant, controller_states=(), controller_init=(),
    ...     reference_symbols=(), reference_orders=(), gain_symbols=(k,), gain_values=(1.0,),
    ...     control=sp.ImmutableMatrix([-k * x]), controller_rhs=sp.ImmutableMatrix(0, 1, []),
    ...     error=sp.ImmutableMatrix([x]), lyapunov=x**2, guard=sp.Integer(1))
    >>> run = simulate(design, reference=None, t_final=1.0, x0=[1.0], backend="numpy")
    >>> run.status.name, round(float(run.x[-1, 0]), 4)  # exp(-1) = 0.36788
    ('OK', 0.3679)
    """
    options = SimOptions() if options is None else options
    if not isinstance(options, SimOptions):
        raise SimulationError(f"options must be a SimOptions; got {type(options).__name__}")
    setup = _setup(design, plant, reference, t_final, t_eval, options, backend, cache_dir)
    plant = setup.plant
    problems: list[str] = []
    X0 = _initial(design, plant, x0, c0, phat0, problems)
    pv = _by_symbol(p, plant.parameter_symbols, plant.true_values, "p", problems)
    dv = _by_symbol(gains, design.gain_symbols, design.gain_values, "gains", problems)
    for name, arr in (("p", pv), ("gains", dv)):
        if arr is not None and arr.ndim != 1:
            problems.append(f"{name} must be one vector; got shape {arr.shape}")
    if problems:
        raise SimulationError("; ".join(problems))
    k = setup.kernels
    nt = setup.t_eval.size
    X_out = np.full((nt, k.n_closed_loop), np.nan)
    U_out = np.full((nt, k.n_inputs), np.nan)
    X_last = np.empty(k.n_closed_loop)
    aux = np.zeros(4)
    pv = _kernel_array(pv)
    dv = _kernel_array(dv)
    with np.errstate(all="ignore"):
        integrate = k.integrate if options.engine == "generic" else k.integrate_specialized
        status, t_stop, n_filled, nfev, nsteps = integrate(
            0.0,
            setup.t_final,
            X0,
            pv,
            dv,
            setup.t_eval,
            *_scalars(setup, options),
            X_out,
            U_out,
            X_last,
            aux,
        )
    return _trajectory(
        setup,
        design,
        options,
        label,
        backend,
        X_out,
        U_out,
        aux,
        X0,
        pv,
        dv,
        status,
        t_stop,
        n_filled,
        nfev,
        nsteps,
        X_last,
    )


@contextlib.contextmanager
def _small_pages() -> Iterator[None]:
    """Allocate the batch's output blocks without NumPy's transparent-huge-page advice.

    NumPy advises huge pages for arrays over 4 MB; where the kernel then compacts
    memory synchronously on the first touch (the 2-core VM of benchmarks/run.py),
    faulting in a 1000-run block (~270 MB) cost ~0.3 s of a ~1 s batch, against
    ~0.05 s with ordinary pages. The switch is NumPy-private: without it, nothing
    changes.
    """
    try:
        from numpy._core import multiarray as _ma  # NumPy >= 2
    except ImportError:  # pragma: no cover - NumPy 1.x
        from numpy.core import multiarray as _ma
    switch = getattr(_ma, "_set_madvise_hugepage", None)
    if switch is None:  # pragma: no cover
        yield
        return
    previous = switch(False)
    try:
        yield
    finally:
        switch(previous)


def _rows(value: Any, width: int, what: str, problems: list[str]) -> np.ndarray | None:
    arr = _vector(value, width, what, problems)
    if arr is None:
        return None
    return arr.reshape(-1, width) if arr.ndim == 2 else arr.reshape(1, width)


def simulate_batch(
    design: Design,
    plant: Plant | None = None,
    *,
    reference: Any,
    t_final: float,
    t_eval: Sequence[float] | np.ndarray | None = None,
    x0s: Sequence[Any] | np.ndarray | None = None,
    phat0s: Sequence[Any] | np.ndarray | None = None,
    c0s: Sequence[Any] | np.ndarray | None = None,
    ps: Sequence[Any] | np.ndarray | None = None,
    gainss: Sequence[Any] | np.ndarray | None = None,
    options: SimOptions | None = None,
    labels: Sequence[str] | None = None,
    backend: str = "numba",
    cache_dir: str | os.PathLike[str] | None = None,
) -> list[Trajectory]:
    """Simulate N runs of one closed loop in parallel (numba ``prange``), one Trajectory each.

    Each run has its own initial state, true parameters and gains and takes
    its own adaptive steps; the results equal those of N :func:`simulate`
    calls. Per-run arrays have a leading dimension N; a one-dimensional array
    (or None: the default) is shared by all runs.

    Parameters
    ----------
    design, plant, reference, t_final, t_eval, options, backend, cache_dir
        As in :func:`simulate`.
    x0s
        (N, n) initial plant states, or one (n,) for all (default ``plant.operating_point``).
    phat0s
        (N, q) initial estimates (the ``design.estimate_slice`` part of c), or one (q,).
    c0s
        (N, nc) initial controller states, or one (default ``design.controller_init``).
    ps
        (N, len(p)) true parameters, or one (default ``plant.true_values``).
    gainss
        (N, len(d)) design constants, or one (default ``design.gain_values``).
    labels
        One label per run (default ``"run <i>"``).

    Returns
    -------
    list of Trajectory
        In the order of the runs.

    Raises
    ------
    SimulationError
        If an argument is invalid or the per-run arrays disagree about N.
    """
    options = SimOptions() if options is None else options
    if not isinstance(options, SimOptions):
        raise SimulationError(f"options must be a SimOptions; got {type(options).__name__}")
    setup = _setup(design, plant, reference, t_final, t_eval, options, backend, cache_dir)
    plant = setup.plant
    k = setup.kernels
    n, nc = k.n_states, k.n_controller
    lo, hi = design.estimate_slice
    problems: list[str] = []
    given = {
        "x0s": _rows(plant.operating_point if x0s is None else x0s, n, "x0s", problems),
        "c0s": _rows(design.controller_init if c0s is None else c0s, nc, "c0s", problems),
        "phat0s": None if phat0s is None else _rows(phat0s, hi - lo, "phat0s", problems),
        "ps": _rows(plant.true_values if ps is None else ps, k.n_parameters, "ps", problems),
        "gainss": _rows(
            design.gain_values if gainss is None else gainss, k.n_gains, "gainss", problems
        ),
    }
    if problems:
        raise SimulationError("; ".join(problems))
    sizes = {name: a.shape[0] for name, a in given.items() if a is not None and a.shape[0] != 1}
    if len(set(sizes.values())) > 1:
        raise SimulationError(f"per-run arrays disagree about the number of runs: {sizes}")
    N = next(iter(sizes.values()), 1)

    def full(a: np.ndarray) -> np.ndarray:
        return np.broadcast_to(a, (N, a.shape[1])).astype(np.float64, order="C", copy=True)

    C0 = full(given["c0s"]).copy()
    if given["phat0s"] is not None:
        C0[:, lo:hi] = full(given["phat0s"])
    X0s = _kernel_array(np.concatenate([full(given["x0s"]), C0], axis=1))
    Ps = full(given["ps"])
    Ds = full(given["gainss"])
    if labels is not None and len(labels) != N:
        raise SimulationError(f"labels has {len(labels)} entries for {N} runs")
    nt = setup.t_eval.size
    # np.empty: the kernel writes every row a run reaches (only those are read), and
    # the pages are first touched by the worker threads, not here
    with _small_pages():
        X_outs = np.empty((N, nt, k.n_closed_loop))
        U_outs = np.empty((N, nt, k.n_inputs))
        Rs = np.empty((N, nt, k.n_reference))
        Ys = np.empty((N, nt, k.n_outputs))
        Es = np.empty((N, nt, k.n_error))
        Vs = np.empty((N, nt))
        Gs = np.empty((N, nt))
    X_lasts = np.empty((N, k.n_closed_loop))
    auxs = np.zeros((N, 4))
    infos = np.zeros((N, 4), dtype=np.int64)
    t_stops = np.zeros(N)
    with np.errstate(all="ignore"):
        batch = k.integrate_batch if options.engine == "generic" else k.integrate_batch_specialized
        batch(
            0.0,
            setup.t_final,
            X0s,
            Ps,
            Ds,
            setup.t_eval,
            *_scalars(setup, options),
            X_outs,
            U_outs,
            X_lasts,
            auxs,
            infos,
            t_stops,
            Rs,
            Ys,
            Es,
            Vs,
            Gs,
        )
    return [
        _trajectory(
            setup,
            design,
            options,
            labels[i] if labels is not None else f"run {i}",
            backend,
            X_outs[i],
            U_outs[i],
            auxs[i],
            X0s[i],
            Ps[i],
            Ds[i],
            infos[i, 0],
            t_stops[i],
            infos[i, 1],
            infos[i, 2],
            infos[i, 3],
            X_lasts[i],
            (Rs[i], Ys[i], Es[i], Vs[i], Gs[i]),
        )
        for i in range(N)
    ]
