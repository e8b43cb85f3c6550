"""What the kernels of one closed loop compute: validated :class:`KernelSpec` records.

Layouts (fixed by the symbol tuples of the Design and the Plant)::

    x  plant.states             u  plant.inputs            p  plant.parameter_symbols
    c  design.controller_states r  design.reference_symbols d  design.gain_symbols
    t  the time symbol ``sympy.Symbol("t", real=True)`` (reference, disturbance, stops)

Kernels (numba njit, fastmath off, write into ``out`` arrays, no allocation)::

    reference(t, out_r)                 r(t)
    disturbance(t, out_w)               w(t), input disturbance (zero by default)
    plant_rhs(t, x, u, p, out)          F(x, u, p) of the simulated plant
    control(t, x, c, r, d, out_u)       u(x, c, r, d)
    controller_rhs(t, x, c, u, r, d, out)   c'(x, c, u, r, d)
    error(t, x, c, r, d, out)           e(x, c, r, d)
    lyapunov(t, x, c, r, d, p) -> float V (0.0 when the design has none)
    guard(t, x, c, r, d) -> float       beta_hat or det S_hat
    output(x, out_y)                    h(x)
    stops(t, x, out_s)                  the stop functions (domain, events); the run
                                        stops when one changes sign
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from ._printer import CodegenError, KernelSpec, symbols_of

if TYPE_CHECKING:
    from ..model import Plant
    from ..synthesis._design import Design

__all__ = ["KERNEL_NAMES", "TIME", "as_column", "dims_of", "kernel_specs", "sizes_of"]

#: the time symbol references and disturbances are written in
TIME = sp.Symbol("t", real=True)

#: the kernels of every design module (the module docstring), as Kernels fields
KERNEL_NAMES = (
    "reference",
    "disturbance",
    "plant_rhs",
    "control",
    "controller_rhs",
    "error",
    "lyapunov",
    "guard",
    "output",
    "stops",
)


def as_column(value: Any, what: str, problems: list[str]) -> sp.ImmutableMatrix | None:
    if value is None:
        return None
    if isinstance(value, sp.MatrixBase):
        return sp.ImmutableMatrix(value).reshape(len(value), 1)
    if isinstance(value, (sp.Expr, int, float)):
        return sp.ImmutableMatrix([sp.sympify(value)])
    if isinstance(value, Sequence) and not isinstance(value, str):
        try:
            return sp.ImmutableMatrix([sp.sympify(v, strict=True) for v in value])
        except (sp.SympifyError, TypeError):
            pass
    problems.append(
        f"{what} must be a SymPy column matrix of expressions in t; got {type(value).__name__}"
    )
    return None


def _time_symbols(exprs: Sequence[sp.Expr], what: str, problems: list[str]) -> tuple:
    free = symbols_of(exprs)
    times = tuple(sorted((s for s in free if s.name == "t"), key=sp.srepr))
    other = free - set(times)
    if other:
        names = ", ".join(sorted(str(s) for s in other))
        problems.append(f"{what} may depend only on the time symbol t; got {names}")
    return times


def _check_free(exprs: Sequence[sp.Expr], allowed: set, what: str, problems: list[str]) -> None:
    extra = symbols_of(exprs) - allowed
    if extra:
        names = ", ".join(sorted(str(s) for s in extra))
        problems.append(f"{what} uses undeclared symbols {names}")


def _numeric_constants(design: Design, plant: Plant) -> dict[sp.Symbol, sp.Float]:
    values = {**design.plant.constant_values, **plant.constant_values}
    return {s: sp.Float(v) for s, v in values.items()}


def kernel_specs(
    design: Design,
    plant: Plant,
    reference: sp.ImmutableMatrix | None,
    disturbance: sp.ImmutableMatrix | None,
    stops: Sequence[sp.Expr] = (),
    *,
    parameter_drift: Mapping[sp.Symbol, sp.Expr] | None = None,
    measurement_noise: Sequence[sp.Expr] | None = None,
) -> list[KernelSpec]:
    """Validated kernel descriptions (see the module docstring).

    Parameters
    ----------
    design, plant
        The controller and the simulated plant (same states and inputs, in order).
    reference, disturbance
        ``r(t)`` and ``w(t)`` as SymPy columns in :data:`TIME`, or None.
    stops
        Stop functions in the plant states and :data:`TIME` (the run stops when one
        changes sign).
    parameter_drift, measurement_noise
        Time-varying true parameters ``{p_j: p_j(t)}`` substituted into the plant's
        right-hand side and the Lyapunov function, and the noise ``n(t)`` (one per state)
        whose ``x + n(t)`` replaces x in the control, the controller's right-hand side and
        the guard (see ``compile_kernels``).

    Raises
    ------
    CodegenError
        With every problem found.
    """
    problems: list[str] = []
    if tuple(plant.states) != tuple(design.states):
        problems.append(
            f"simulated plant states {[str(s) for s in plant.states]} differ from the "
            f"design's {[str(s) for s in design.states]}; they must match in order"
        )
    if tuple(plant.inputs) != tuple(design.inputs):
        problems.append(
            f"simulated plant inputs {[str(s) for s in plant.inputs]} differ from the "
            f"design's {[str(s) for s in design.inputs]}; they must match in order"
        )
    if plant.fast is not None:
        problems.append(
            f"plant {plant.name} has a fast subsystem; simulating unmodelled dynamics is "
            "not supported yet: pass plant.reduce() or a plant without fast states"
        )
    x, u, p = plant.states, plant.inputs, plant.parameter_symbols
    c, r, d = design.controller_states, design.reference_symbols, design.gain_symbols
    groups = {"x": x, "u": u, "p": p, "c": c, "r": r, "d": d}
    seen: dict[sp.Symbol, str] = {}
    for gname, syms in groups.items():
        for s in syms:
            if s in seen and seen[s] != gname:
                problems.append(f"symbol {s} is both in {seen[s]} and in {gname}")
            seen[s] = gname
    if len(design.controller_init) != len(c):
        problems.append(
            f"controller_init has {len(design.controller_init)} entries for {len(c)} states"
        )
    consts = _numeric_constants(design, plant)
    # the design's expressions are DAGs (LDL^T solves): xreplace would walk their trees
    # (minutes for the 2-link flexible arm); one memo per rule shares the work between
    # kernels too
    from ..synthesis._dag import replace_shared  # see _printer.lower_kernel

    memo: dict[int, tuple[sp.Basic, sp.Basic]] = {}

    def const(e: Any) -> sp.Expr:
        return replace_shared(sp.sympify(e), consts, memo)

    def col(m: sp.MatrixBase, rows: int, what: str) -> tuple[sp.Expr, ...]:
        exprs = tuple(const(e) for e in m)
        if len(exprs) != rows:
            problems.append(f"{what} has {len(exprs)} entries, expected {rows}")
        return exprs

    rhs = col(sp.ImmutableMatrix(plant.rhs), len(x), "plant rhs")
    outputs = col(sp.ImmutableMatrix(plant.outputs), len(plant.outputs), "plant outputs")
    control = col(design.control, len(u), "design.control")
    c_rhs = col(design.controller_rhs, len(c), "design.controller_rhs")
    error = col(design.error, len(design.error), "design.error")
    lyap = (const(design.lyapunov),) if design.lyapunov is not None else (sp.Float(0.0),)
    guard = (const(design.guard),)
    # time-varying parameters and measurement noise: substitutions in t (TIME)
    drift_time: tuple[sp.Symbol, ...] = ()
    noise_time: tuple[sp.Symbol, ...] = ()
    if parameter_drift:
        drift = {k: const(v) for k, v in parameter_drift.items()}
        stray = sorted(str(k) for k in drift if k not in set(p))
        if stray:
            problems.append(f"parameter_drift names {stray}, not plant parameters")
        drift_time = _time_symbols(tuple(drift.values()), "parameter_drift", problems)
        drift_memo: dict[int, tuple[sp.Basic, sp.Basic]] = {}
        rhs = tuple(replace_shared(e, drift, drift_memo) for e in rhs)
        lyap = tuple(replace_shared(e, drift, drift_memo) for e in lyap)
    if measurement_noise is not None:
        noise = col(sp.ImmutableMatrix(list(measurement_noise)), len(x), "measurement_noise")
        noise_time = _time_symbols(noise, "measurement_noise", problems)
        measured = {xi: xi + ni for xi, ni in zip(x, noise, strict=False) if ni != 0}
        noise_memo: dict[int, tuple[sp.Basic, sp.Basic]] = {}
        control = tuple(replace_shared(e, measured, noise_memo) for e in control)
        c_rhs = tuple(replace_shared(e, measured, noise_memo) for e in c_rhs)
        guard = tuple(replace_shared(e, measured, noise_memo) for e in guard)
    times = set(drift_time) | set(noise_time)
    _check_free(rhs, set(x) | set(u) | set(p) | times, "plant rhs", problems)
    _check_free(outputs, set(x), "plant outputs", problems)
    xcrd = set(x) | set(c) | set(r) | set(d)
    _check_free(control, xcrd | times, "design.control", problems)
    _check_free(c_rhs, xcrd | set(u) | times, "design.controller_rhs", problems)
    _check_free(error, xcrd, "design.error", problems)
    _check_free(lyap, xcrd | set(p) | times, "design.lyapunov", problems)
    _check_free(guard, xcrd | times, "design.guard", problems)
    ref_exprs: tuple[sp.Expr, ...] = ()
    ref_time: tuple[sp.Symbol, ...] = ()
    if reference is not None:
        ref_exprs = col(reference, len(r), "reference")
        ref_time = _time_symbols(ref_exprs, "reference", problems)
    dist_exprs: tuple[sp.Expr, ...] = (sp.Integer(0),) * len(u)
    dist_time: tuple[sp.Symbol, ...] = ()
    if disturbance is not None:
        dist_exprs = col(disturbance, len(u), "disturbance")
        dist_time = _time_symbols(dist_exprs, "disturbance", problems)
    stop_exprs = tuple(const(e) for e in stops)
    stop_time = tuple(sorted((s for s in symbols_of(stop_exprs) if s.name == "t"), key=sp.srepr))
    _check_free(stop_exprs, set(x) | set(stop_time), "stop events", problems)
    if problems:
        raise CodegenError(
            f"cannot compile design {design.method!r} for plant {plant.name!r}: "
            + "; ".join(problems)
        )
    X, C, R, D, P, U = ("x", x), ("c", c), ("r", r), ("d", d), ("p", p), ("u", u)
    specs = [
        KernelSpec(
            name="plant_rhs",
            args=("t", "x", "u", "p", "out"),
            arrays=(X, U, P),
            exprs=rhs,
            out="out",
            doc=f"x' = F(x, u, p) of plant {plant.name}.",
            time=drift_time,
        ),
        KernelSpec(
            name="control",
            args=("t", "x", "c", "r", "d", "out_u"),
            arrays=(X, C, R, D),
            exprs=control,
            out="out_u",
            doc="u = u(x, c, r, d), before saturation.",
            time=noise_time,
        ),
        KernelSpec(
            name="controller_rhs",
            args=("t", "x", "c", "u", "r", "d", "out"),
            arrays=(X, C, U, R, D),
            exprs=c_rhs,
            out="out",
            doc="c' = c'(x, c, u, r, d) (u: the applied input).",
            time=noise_time,
        ),
        KernelSpec(
            name="error",
            args=("t", "x", "c", "r", "d", "out"),
            arrays=(X, C, R, D),
            exprs=error,
            out="out",
            doc="Tracking error e(x, c, r, d).",
        ),
        KernelSpec(
            name="lyapunov",
            args=("t", "x", "c", "r", "d", "p"),
            arrays=(X, C, R, D, P),
            exprs=lyap,
            out=None,
            doc="Lyapunov function V(x, c, r, d, p) (0 when the design has none).",
            time=drift_time,
        ),
        KernelSpec(
            name="guard",
            args=("t", "x", "c", "r", "d"),
            arrays=(X, C, R, D),
            exprs=guard,
            out=None,
            doc="Guard (beta_hat or det S_hat): the run stops when it nears 0.",
            time=noise_time,
        ),
        KernelSpec(
            name="output",
            args=("x", "out_y"),
            arrays=(X,),
            exprs=outputs,
            out="out_y",
            doc="Outputs y = h(x).",
        ),
        KernelSpec(
            name="disturbance",
            args=("t", "out_w"),
            arrays=(),
            exprs=dist_exprs,
            out="out_w",
            doc="Input disturbance w(t), added to u at the plant.",
            time=dist_time,
        ),
    ]
    specs.append(
        KernelSpec(
            name="stops",
            args=("t", "x", "out_s"),
            arrays=(X,),
            exprs=stop_exprs,
            out="out_s",
            doc="Stop functions s(t, x) (domain, then events): a sign change stops a run.",
            time=stop_time,
        )
    )
    if reference is not None:
        specs.append(
            KernelSpec(
                name="reference",
                args=("t", "out_r"),
                arrays=(),
                exprs=ref_exprs,
                out="out_r",
                doc="Reference vector r(t) = (y_d1, y_d1', ..., y_d2, ...).",
                time=ref_time,
            )
        )
    return specs


def sizes_of(design: Design, plant: Plant, n_stops: int = 0) -> dict[str, int]:
    """The size constants of a generated module (``n_stops``: stop functions)."""
    return {
        "N_X": len(plant.states),
        "N_C": len(design.controller_states),
        "N_U": len(plant.inputs),
        "N_R": len(design.reference_symbols),
        "N_D": len(design.gain_symbols),
        "N_P": len(plant.parameter_symbols),
        "EST_LO": int(design.estimate_slice[0]),
        "EST_HI": int(design.estimate_slice[1]),
        "N_S": int(n_stops),
    }


def dims_of(sizes: dict[str, int]) -> np.ndarray:
    """(N_X, N_U, N_R, EST_LO, EST_HI, N_S): the sizes the step loop reads at run time."""
    return np.array(
        [sizes[k] for k in ("N_X", "N_U", "N_R", "EST_LO", "EST_HI", "N_S")], dtype=np.int64
    )
