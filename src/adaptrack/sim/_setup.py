"""Resolving and checking what a run needs before it starts (:func:`setup_run`).

Per-call work that depends only on the design, the plant, the reference object and
the options (the reference's SymPy derivatives and their text, the compiled kernels,
the checks of the reference and of the stop functions) is cached here, keyed by the
identity of those objects (:func:`cached`).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from ..codegen import TIME, Kernels, compile_kernels
from ._options import SimOptions, SimulationError, SimulationOptionsError
from ._perturb import drift_map, noise_expressions

if TYPE_CHECKING:
    from ..model import Plant
    from ..synthesis._design import Design

__all__ = [
    "MAX_GRID_POINTS",
    "MIN_SPAN",
    "RunSetup",
    "by_symbol",
    "cached",
    "check_initial_states",
    "check_memory",
    "initial_state",
    "kernel_array",
    "output_grid",
    "scalars",
    "setup_run",
    "vector",
]

#: the default output grid: this many equally spaced points on [0, t_final]
N_EVAL = 1001
#: shortest run span accepted: below it the grid spacing nears the integrator's
#: minimum step (10 spacing(t)) and the run cannot be resolved
MIN_SPAN = 1e-9
#: most output grid points accepted (the memory budget usually binds first)
MAX_GRID_POINTS = 10**7
# points of [0, t_final] at which a reference is checked for finite values (and the
# endpoints, where 1/t, sqrt(t)', log(t) fail)
_REFERENCE_PROBES = 257

# Keyed by the identity of the objects, which the cache holds (so an id cannot be
# reused while its entry lives); Designs, Plants, References and SimOptions are
# immutable, a mutable SymPy matrix as the reference is not cached.
_STATIC: OrderedDict[tuple[Any, ...], tuple[tuple[Any, ...], Any]] = OrderedDict()
_STATIC_SIZE = 64  # eight entries per design (reference, stops, perturbations, kernels, check,
# labels, options, the whole setup of a default grid)


def cached(tag: str, objects: tuple[Any, ...], build: Callable[[], Any]) -> Any:
    """``build()``, cached by ``tag`` and the identity of ``objects`` (~1 ms of SymPy saved)."""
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


@dataclass(frozen=True, kw_only=True)
class RunSetup:
    """Everything a run needs, resolved and validated.

    ``stop_names`` names the stop functions of the kernels: the first
    ``n_domain`` are the plant's declared domain (``(label, g)``: ``g > 0``), the
    rest the options' events.
    """

    kernels: Kernels
    plant: Plant
    t_final: float
    t_eval: np.ndarray
    atol: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    first_step: float
    reference_text: str
    stop_names: tuple[str, ...]
    n_domain: int


def kernel_array(a: Any) -> np.ndarray:
    """A C-contiguous, aligned, writable float64 copy-if-needed of ``a``.

    numba compiles one machine-code version per argument type, and a read-only
    or non-contiguous array is another type: normalising every array handed to
    a kernel keeps the compiled (and cached) versions to one.
    """
    if (
        type(a) is np.ndarray
        and a.dtype == np.float64
        and a.flags.c_contiguous
        and a.flags.aligned
        and a.flags.writeable
    ):
        return a  # what numpy.require returns for it, without its ~5 us of checks
    return np.require(a, dtype=np.float64, requirements=["C", "A", "W"])


def vector(value: Any, size: int, what: str, problems: list[str]) -> np.ndarray | None:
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


def by_symbol(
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
    return vector(value, len(symbols), what, problems)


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


def _smoothness_problem(ref: sp.MatrixBase, design: Design) -> str:
    """Why a symbolic reference vector cannot be compiled as a smooth r(t), or ''."""
    names = [str(s) for s in design.reference_symbols]
    for i, entry in enumerate(ref):
        entry = sp.sympify(entry)
        if entry.has(sp.DiracDelta) or entry.has(sp.Derivative) or entry.has(sp.Subs):
            return (
                f"the reference is not smooth enough for this design: entry {names[i]} of r(t) "
                f"(a derivative the design needs) is {entry}; use a reference with continuous "
                f"derivatives up to order {max(design.reference_orders, default=0)} (for "
                "example a smoothstep or a sum of sinusoids instead of steps, abs or max)"
            )
    return ""


def output_grid(t_final: float, n_points: int = N_EVAL) -> np.ndarray:
    """``n_points`` equally spaced output times on ``[0, t_final]``, range-checked.

    Parameters
    ----------
    t_final
        End time, at least :data:`MIN_SPAN` and finite.
    n_points
        Number of grid points, 2 to :data:`MAX_GRID_POINTS`.

    Returns
    -------
    numpy.ndarray
        The grid (``numpy.linspace(0, t_final, n_points)``).

    Raises
    ------
    SimulationError
        If ``t_final`` or ``n_points`` is out of range (checked before allocating).

    Examples
    --------
    >>> output_grid(1.0, 5).tolist()
    [0.0, 0.25, 0.5, 0.75, 1.0]
    """
    tf = _span(t_final)
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)):
        raise SimulationError(f"n_points must be an integer; got {n_points!r}")
    if not 2 <= n_points <= MAX_GRID_POINTS:
        raise SimulationError(
            f"n_points must be between 2 and {MAX_GRID_POINTS:,}; got {n_points:,}: use fewer "
            "output points (the integrator's steps do not depend on them)"
        )
    return np.linspace(0.0, tf, int(n_points))


def _span(t_final: Any) -> float:
    try:
        tf = float(t_final)
    except (TypeError, ValueError, OverflowError):
        raise SimulationError(f"t_final must be a number; got {t_final!r}") from None
    if not (tf > 0 and math.isfinite(tf)):
        raise SimulationError(f"t_final must be finite and > 0; got {t_final!r}")
    if tf < MIN_SPAN:
        raise SimulationError(
            f"t_final = {tf:.3g} is shorter than the shortest span {MIN_SPAN:g}; rescale time "
            "or simulate a longer interval"
        )
    return tf


def _stops(plant: Plant, options: SimOptions) -> tuple[tuple[sp.Expr, ...], tuple[str, ...], int]:
    """The stop functions (domain first, then events), their names, the domain's size."""
    domain = tuple(getattr(plant, "domain", ()) or ())
    problems = []
    exprs: list[sp.Expr] = []
    names: list[str] = []
    for item in domain:
        try:
            label, g = item
        except (TypeError, ValueError):
            label, g = None, None
        if not isinstance(label, str) or not isinstance(g, sp.Expr):
            problems.append(
                f"plant {plant.name} domain entries must be (label, sympy expression) pairs "
                f"meaning expression > 0; got {item!r}"
            )
            continue
        exprs.append(g)
        names.append(f"{label} ({g} > 0)")
    allowed = set(plant.states)
    for event in options.events:
        extra = {s for s in event.expression.free_symbols if s not in allowed and s.name != "t"}
        if extra:
            states = ", ".join(str(s) for s in plant.states)
            problems.append(
                f"event {event.name!r} uses {', '.join(sorted(map(str, extra)))}; an event may "
                f"use only the plant states ({states}) and t"
            )
        time = {s: TIME for s in event.expression.free_symbols if s.name == "t"}
        exprs.append(event.expression.xreplace(time))
        names.append(f"{event.name!r} ({event.expression} crossed zero)")
    if problems:
        raise SimulationOptionsError("; ".join(problems))
    return tuple(exprs), tuple(names), len(names) - len(options.events)


def _check_reference(kernels: Kernels, design: Design, tf: float) -> None:
    """Refuse a reference that is not finite (values and derivatives) on [0, t_final]."""
    if kernels.n_reference == 0:
        return
    r = np.empty(kernels.n_reference)
    names = [str(s) for s in design.reference_symbols]
    with np.errstate(all="ignore"):
        for t in np.linspace(0.0, tf, _REFERENCE_PROBES):
            try:
                kernels.reference(float(t), r)
            except (ZeroDivisionError, ValueError, OverflowError):
                r[:] = np.nan
            bad = np.flatnonzero(~np.isfinite(r))
            if bad.size:
                what = ", ".join(f"{names[i]} = {r[i]}" for i in bad[:3])
                raise SimulationError(
                    f"the reference is not finite at t = {t:.6g} ({what}; entries of r(t): y_d "
                    "and the derivatives the design needs); use a reference that is smooth on "
                    f"[0, {tf:g}] (1/t, sqrt(t) and log(t) fail at t = 0: shift them, e.g. "
                    "sqrt(t + 1))"
                )


def setup_run(
    design: Design,
    plant: Plant | None,
    reference: Any,
    t_final: Any,
    t_eval: Any,
    options: SimOptions,
    backend: str,
    cache_dir: Any,
) -> RunSetup:
    """Resolve and check the arguments shared by every run of a call (see ``simulate``).

    Raises
    ------
    SimulationError
        Listing every problem found.
    """
    plant = design.plant if plant is None else plant
    tf = _span(t_final)
    mutable = isinstance(reference, sp.MatrixBase) and not isinstance(reference, sp.ImmutableMatrix)
    if t_eval is None and not mutable:
        # everything then follows from these objects (immutable) and the span: ~40 us
        # of checks and small arrays saved per call; the arrays are only read
        return cached(  # type: ignore[no-any-return]
            f"setup {tf!r}",
            (design, plant, reference, options, backend, cache_dir),
            lambda: _resolve(design, plant, reference, tf, None, options, backend, cache_dir),
        )
    return _resolve(design, plant, reference, tf, t_eval, options, backend, cache_dir)


def _resolve(
    design: Design,
    plant: Plant,
    reference: Any,
    tf: float,
    t_eval: Any,
    options: SimOptions,
    backend: str,
    cache_dir: Any,
) -> RunSetup:
    """:func:`setup_run` for the resolved plant and span, without the cache of the whole."""
    problems: list[str] = []
    if t_eval is None:
        grid = np.linspace(0.0, tf, N_EVAL)
    else:
        size = np.size(t_eval)
        if size > MAX_GRID_POINTS:
            raise SimulationError(
                f"t_eval has {size:,} points, more than {MAX_GRID_POINTS:,}; use fewer output "
                "points (the integrator's steps do not depend on them)"
            )
        grid = kernel_array(np.asarray(t_eval, dtype=float).reshape(-1))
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

    def resolve() -> tuple[Any, str, str]:
        ref = _reference(reference, design, backend)
        if callable(ref) and not isinstance(ref, sp.Basic):
            return ref, "callable", ""
        return ref, str(list(ref)), _smoothness_problem(ref, design)

    if isinstance(reference, sp.MatrixBase) and not isinstance(reference, sp.ImmutableMatrix):
        ref, ref_text, rough = resolve()  # mutable: may change between calls
    else:
        ref, ref_text, rough = cached("reference", (reference, design, backend), resolve)
    if rough:
        raise SimulationOptionsError(rough)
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
    stops, stop_names, n_domain = cached("stops", (plant, options), lambda: _stops(plant, options))
    drift, noise = cached(
        "perturbations",
        (plant, options),
        lambda: (
            drift_map(plant, options.parameter_drift),
            noise_expressions(plant, options.noise),
        ),
    )
    # keyed by identity: comparing SymPy matrices for compile_kernels' memo costs more
    # than a short run
    kernels = cached(
        "kernels",
        (design, plant, ref, options.disturbance, stops, backend, cache_dir, drift, noise),
        lambda: compile_kernels(
            design,
            plant,
            ref,
            disturbance=options.disturbance,
            stops=stops,
            backend=backend,
            cache_dir=cache_dir,
            **({"parameter_drift": drift} if drift else {}),
            **({"measurement_noise": noise} if noise else {}),
        ),
    )
    # once per reference, design and span (a few hundred kernel calls, ~0.3 ms)
    cached(
        f"reference check {tf!r}", (kernels, design), lambda: _check_reference(kernels, design, tf)
    )
    return RunSetup(
        kernels=kernels,
        plant=plant,
        t_final=tf,
        t_eval=grid,
        atol=kernel_array(atol),
        u_min=kernel_array(bounds[0]),
        u_max=kernel_array(bounds[1]),
        first_step=float(first),
        reference_text=ref_text,
        stop_names=stop_names,
        n_domain=n_domain,
    )


def scalars(setup: RunSetup, options: SimOptions) -> tuple:
    """The step loop's scalar arguments after ``t_eval``: rtol ... max_steps."""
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


def check_memory(setup: RunSetup, n_runs: int, options: SimOptions) -> None:
    """Refuse a call whose output arrays would exceed ``options.memory_budget``.

    The estimate counts the arrays a run fills and a Trajectory keeps: per grid
    point the closed-loop state, the input, r, y, e, V and the guard, in float64.
    """
    k = setup.kernels
    per_point = k.n_closed_loop + k.n_inputs + k.n_reference + k.n_outputs + k.n_error + 3
    estimate = 8.0 * per_point * setup.t_eval.size * n_runs
    if estimate > options.memory_budget:
        raise SimulationError(
            f"this call would need about {_size(estimate)} for its output "
            f"({n_runs:,} run(s) x {setup.t_eval.size:,} grid points x {per_point} values), "
            f"over memory_budget = {_size(options.memory_budget)}; use fewer output "
            "points or runs, or raise SimOptions(memory_budget=...)"
        )


def _size(n_bytes: float) -> str:
    """``123 B``, ``61.5 KiB``, ``2.0 GiB``."""
    for unit, scale in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:,.1f} {unit}"
    return f"{n_bytes:,.0f} B"


def initial_state(
    design: Design, plant: Plant, x0: Any, c0: Any, phat0: Any, problems: list[str]
) -> np.ndarray | None:
    """X0 = [x0, c0] with phat0 over the estimate slice (x0 default: the operating point)."""
    n, nc = len(plant.states), len(design.controller_states)
    x = vector(plant.operating_point if x0 is None else x0, n, "x0", problems)
    c: np.ndarray | None = np.asarray(design.controller_init, dtype=float).reshape(nc).copy()
    if c0 is not None:
        c = vector(c0, nc, "c0", problems)
    if phat0 is not None:
        lo, hi = design.estimate_slice
        ph = vector(phat0, hi - lo, "phat0", problems)
        if ph is not None and c is not None:
            c = c.copy()
            c[lo:hi] = ph
    if x is None or c is None or x.ndim != 1 or c.ndim != 1:
        if x is not None and x.ndim != 1:
            problems.append(f"x0 must be one state vector; got shape {x.shape}")
        return None
    return kernel_array(np.concatenate([x, c]))


def check_initial_states(setup: RunSetup, X0s: np.ndarray) -> None:
    """Refuse initial states outside the plant's domain or on a stop event (rows of X0s)."""
    k = setup.kernels
    if k.n_stops == 0:
        return
    values = np.empty(k.n_stops)
    names = [str(s) for s in setup.plant.states]
    for row, X0 in enumerate(np.atleast_2d(X0s)):
        x = kernel_array(X0[: k.n_states])
        with np.errstate(all="ignore"):
            k.stops(0.0, x, values)
        where = f"x0 = [{', '.join(f'{n} = {v:.6g}' for n, v in zip(names, x, strict=True))}]"
        run = f" (run {row})" if X0s.ndim == 2 and len(X0s) > 1 else ""
        for i, v in enumerate(values):
            if i < setup.n_domain and not v > 0:
                raise SimulationError(
                    f"{where}{run} is outside the model's domain: {setup.stop_names[i]} does "
                    f"not hold (the expression is {v:.6g}); choose an initial state inside it"
                )
            if i >= setup.n_domain and not (v != 0 and math.isfinite(v)):
                raise SimulationError(
                    f"event {setup.stop_names[i]} is {v:.6g} at t = 0 for {where}{run}; an "
                    "event must start away from zero (it stops the run when it changes sign)"
                )
