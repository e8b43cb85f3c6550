"""Design + simulated plant + reference -> compiled kernels (:func:`compile_kernels`).

Layouts (fixed by the symbol tuples of the Design and the Plant)::

    x  plant.states             u  plant.inputs            p  plant.parameter_symbols
    c  design.controller_states r  design.reference_symbols d  design.gain_symbols
    t  the time symbol ``sympy.Symbol("t", real=True)`` (reference, disturbance)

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

plus the integrator of :mod:`adaptrack.codegen._integrator` (``integrate``,
``integrate_batch``, ``evaluate``, ``loop_rhs``, ``sample_control``, and the
``*_specialized`` variants).

Modules (numba backend), all in the kernel cache folder and named by a hash of
their text: ``adaptrack_k_<hash>.py``, one per design (its kernels, the fused
closed-loop functions compiled for the signatures of the first-class functions,
and the specialized step loop, compiled on first use);
``adaptrack_scaffold_<hash>.py`` and ``adaptrack_batch_<hash>.py``, the generic
step loop and its parallel batch, one per adaptrack version: compiled once per
machine, shared by every design.
"""

from __future__ import annotations

import functools
import math
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from .._version import __version__ as _adaptrack_version
from ._cache import PREFIX, default_cache_dir, import_module_file, module_key, write_atomic
from ._integrator import BATCH, DESIGN_TAIL, GENERIC, SCAFFOLD, SIGNATURES, TEMPLATE
from ._printer import (
    CodegenError,
    KernelSpec,
    NumPyExactPrinter,
    RenderedKernel,
    lower_kernel,
    symbols_of,
)

if TYPE_CHECKING:
    from ..model import Plant
    from ..synthesis._design import Design

__all__ = ["CODEGEN_VERSION", "TIME", "Kernels", "compile_kernels"]

#: bumped whenever the generated code changes meaning (part of the cache key)
CODEGEN_VERSION = "2"

#: the time symbol references and disturbances are written in
TIME = sp.Symbol("t", real=True)

_BACKENDS = ("numba", "numpy")
_MEMO: OrderedDict[tuple[Any, ...], Kernels] = OrderedDict()
_MEMO_SIZE = 32

_KERNEL_NAMES = (
    "reference",
    "disturbance",
    "plant_rhs",
    "control",
    "controller_rhs",
    "error",
    "lyapunov",
    "guard",
    "output",
)


@dataclass(frozen=True, kw_only=True)
class Kernels:
    """Compiled numeric functions of one closed loop (see the module docstring).

    Attributes
    ----------
    backend
        ``"numba"`` or ``"numpy"``.
    key
        Cache key: the hash naming the module file (numba) or of the expressions (numpy).
    path
        The generated module file (numba), or None.
    source
        The generated source text (numba) or a description of the lambdified kernels.
    design_method, plant_name
        For manifests and reports.
    n_states, n_controller, n_inputs, n_reference, n_gains, n_parameters, n_outputs, n_error
        Array sizes (``len(x)``, ``len(c)``, ``len(u)``, ``len(r)``, ``len(d)``,
        ``len(p)``, ``len(y)``, ``len(e)``).
    has_lyapunov, has_disturbance, reference_is_callable
        What the design and the call supplied.
    n_expressions, n_subexpressions
        Expressions compiled and common subexpressions CSE found (numba backend).
    reference, disturbance, plant_rhs, control, controller_rhs, error, lyapunov, guard, output
        The kernels, with the signatures of the module docstring.
    loop_rhs, sample_control, integrate, integrate_batch, evaluate
        The closed-loop integrator (:mod:`adaptrack.codegen._integrator`): the generic
        engine, one compiled step loop for every design, calling this design's
        functions through first-class function pointers.
    integrate_specialized, integrate_batch_specialized, evaluate_specialized
        The same signatures, the specialized engine: a step loop compiled for this
        design with its functions inlined (~5 s more compilation per design, ~10 %
        faster per run; ``SimOptions(engine="specialized")``).
    """

    backend: str
    key: str
    path: Path | None
    source: str = field(repr=False)
    design_method: str
    plant_name: str
    n_states: int
    n_controller: int
    n_inputs: int
    n_reference: int
    n_gains: int
    n_parameters: int
    n_outputs: int
    n_error: int
    has_lyapunov: bool
    has_disturbance: bool
    reference_is_callable: bool
    n_expressions: int
    n_subexpressions: int
    reference: Callable[..., Any] = field(repr=False)
    disturbance: Callable[..., Any] = field(repr=False)
    plant_rhs: Callable[..., Any] = field(repr=False)
    control: Callable[..., Any] = field(repr=False)
    controller_rhs: Callable[..., Any] = field(repr=False)
    error: Callable[..., Any] = field(repr=False)
    lyapunov: Callable[..., Any] = field(repr=False)
    guard: Callable[..., Any] = field(repr=False)
    output: Callable[..., Any] = field(repr=False)
    loop_rhs: Callable[..., Any] = field(repr=False)
    sample_control: Callable[..., Any] = field(repr=False)
    integrate: Callable[..., Any] = field(repr=False)
    integrate_batch: Callable[..., Any] = field(repr=False)
    evaluate: Callable[..., Any] = field(repr=False)
    integrate_specialized: Callable[..., Any] = field(repr=False)
    integrate_batch_specialized: Callable[..., Any] = field(repr=False)
    evaluate_specialized: Callable[..., Any] = field(repr=False)

    @property
    def n_closed_loop(self) -> int:
        """Size of the closed-loop state ``X = [x, c]``."""
        return self.n_states + self.n_controller


# --------------------------------------------------------------------------- inputs
def _as_column(value: Any, what: str, problems: list[str]) -> sp.ImmutableMatrix | None:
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


# ------------------------------------------------------------------------ the source
def _specs(
    design: Design,
    plant: Plant,
    reference: sp.ImmutableMatrix | None,
    disturbance: sp.ImmutableMatrix | None,
) -> list[KernelSpec]:
    """Validated kernel descriptions (raises CodegenError with every problem found)."""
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

    def col(m: sp.MatrixBase, rows: int, what: str) -> tuple[sp.Expr, ...]:
        exprs = tuple(sp.sympify(e).xreplace(consts) for e in m)
        if len(exprs) != rows:
            problems.append(f"{what} has {len(exprs)} entries, expected {rows}")
        return exprs

    rhs = col(sp.ImmutableMatrix(plant.rhs), len(x), "plant rhs")
    outputs = col(sp.ImmutableMatrix(plant.outputs), len(plant.outputs), "plant outputs")
    control = col(design.control, len(u), "design.control")
    c_rhs = col(design.controller_rhs, len(c), "design.controller_rhs")
    error = col(design.error, len(design.error), "design.error")
    lyap = (
        (sp.sympify(design.lyapunov).xreplace(consts),)
        if design.lyapunov is not None
        else (sp.Float(0.0),)
    )
    guard = (sp.sympify(design.guard).xreplace(consts),)
    _check_free(rhs, set(x) | set(u) | set(p), "plant rhs", problems)
    _check_free(outputs, set(x), "plant outputs", problems)
    xcrd = set(x) | set(c) | set(r) | set(d)
    _check_free(control, xcrd, "design.control", problems)
    _check_free(c_rhs, xcrd | set(u), "design.controller_rhs", problems)
    _check_free(error, xcrd, "design.error", problems)
    _check_free(lyap, xcrd | set(p), "design.lyapunov", problems)
    _check_free(guard, xcrd, "design.guard", problems)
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
        ),
        KernelSpec(
            name="control",
            args=("t", "x", "c", "r", "d", "out_u"),
            arrays=(X, C, R, D),
            exprs=control,
            out="out_u",
            doc="u = u(x, c, r, d), before saturation.",
        ),
        KernelSpec(
            name="controller_rhs",
            args=("t", "x", "c", "u", "r", "d", "out"),
            arrays=(X, C, U, R, D),
            exprs=c_rhs,
            out="out",
            doc="c' = c'(x, c, u, r, d) (u: the applied input).",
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
        ),
        KernelSpec(
            name="guard",
            args=("t", "x", "c", "r", "d"),
            arrays=(X, C, R, D),
            exprs=guard,
            out=None,
            doc="Guard (beta_hat or det S_hat): the run stops when it nears 0.",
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


def _fused_source(
    rendered: dict[str, RenderedKernel], sizes: dict[str, int], has_disturbance: bool
) -> str:
    """``_rhs_into``, ``_control_into`` and ``_guard_at`` with the kernel bodies inlined.

    The same statements as the separate kernels composed by
    :data:`adaptrack.codegen._integrator.GENERIC` (hence the same floating-point
    results, bit for bit), but over scalars: the entries of ``X``, ``d`` and ``p``
    the kernels use are read once at the top, ``r``, ``u``, ``w`` and ``u + w``
    are locals (also stored in the scratch ``wk = [r, u, w, u + w]``, as the
    generic composition leaves them), the derivative goes to ``out[io + i]``. No
    array views are created per evaluation (each view costs two atomic
    reference-count updates in numba, which dominated the step loop), and LLVM
    sees the whole right-hand side at once, with no stores in between that might
    alias the inputs (``sin(x1)`` of the control, the plant and the controller is
    computed once).
    """
    nx, nu, nr = sizes["N_X"], sizes["N_U"], sizes["N_R"]

    def read_as(u_name: str):
        def read(array: str, i: int) -> str:
            if array == "x":
                return f"X_{i}"
            if array == "c":
                return f"X_{nx + i}"
            if array in ("r", "d", "p"):
                return f"{array}_{i}"
            if array == "u":
                return f"{u_name}_{i}"
            raise AssertionError(array)  # pragma: no cover - the specs use only these

        return read

    def block(name, read, write, prefix, indent="    "):
        if name not in rendered:  # no reference kernel (never with the numba backend)
            return [], None
        return rendered[name].inline(read, write, prefix, indent)

    def loads(names: Sequence[str]) -> list[str]:
        """X_i = X[i], d_i = d[i], p_i = p[i] for the entries the blocks read."""
        seen: dict[str, str] = {}
        for name in names:
            if name not in rendered:
                continue
            for _, array, i in rendered[name].unpack:
                if array == "x":
                    seen[f"X_{i}"] = f"X[{i}]"
                elif array == "c":
                    seen[f"X_{nx + i}"] = f"X[{nx + i}]"
                elif array in ("d", "p"):
                    seen[f"{array}_{i}"] = f"{array}[{i}]"

        def order(key: str) -> tuple[str, int]:
            head, _, idx = key.rpartition("_")
            return head, int(idx)

        return [f"    {k} = {seen[k]}" for k in sorted(seen, key=order)]

    bounds = [f"    umin_{i} = u_min[{i}]" for i in range(nu)]
    bounds += [f"    umax_{i} = u_max[{i}]" for i in range(nu)]

    def saturate(indent: str) -> list[str]:
        # _saturate of GENERIC: comparisons keep a NaN as NaN. Only scalars inside the
        # branches: an array used in a branch keeps numba's reference counting alive.
        out = []
        for i in range(nu):
            out += [
                f"{indent}if u_{i} < umin_{i}:",
                f"{indent}    u_{i} = umin_{i}",
                f"{indent}elif u_{i} > umax_{i}:",
                f"{indent}    u_{i} = umax_{i}",
            ]
        return out

    ref_lines, _ = block("reference", read_as("u"), lambda i: f"r_{i}", "_r")
    ref_lines += [f"    wk[{i}] = r_{i}" for i in range(nr)]
    # the control is computed even under a hold (then discarded): the branch is then
    # on scalars only, and LLVM shares sin/cos of the state with the plant and controller
    ctrl_lines, _ = block("control", read_as("u"), lambda i: f"u_{i}", "_u")
    lines = [
        "# ---------------------------------------------------------------------------",
        "# The closed-loop composition with the kernel bodies inlined (generated: the",
        "# statements of the kernels above, over scalars; no array views per evaluation).",
        "# ---------------------------------------------------------------------------",
        "@_isjit(RHS_SIG)",
        "def _rhs_into(t, X, p, d, hold, u_held, u_min, u_max, wk, out, io):",
        '    """X\' = [x\', c\'] at (t, X) into out[io:io + N_X + N_C]; wk = [r, u, w, u + w]."""',
        *loads(("control", "plant_rhs", "controller_rhs")),
        *bounds,
        *(f"    uh_{i} = u_held[{i}]" for i in range(nu)),
        *ref_lines,
        *ctrl_lines,
    ]
    if nu:
        lines += [
            "    if hold:",
            *(f"        u_{i} = uh_{i}" for i in range(nu)),
            "    else:",
            *saturate("        "),
            *(f"    wk[{nr + i}] = u_{i}" for i in range(nu)),
        ]
    if has_disturbance:
        dist_lines, _ = block("disturbance", read_as("u"), lambda i: f"w_{i}", "_w")
        lines += dist_lines
        lines += [f"    wk[{nr + nu + i}] = w_{i}" for i in range(nu)]
        lines += [f"    uw_{i} = u_{i} + w_{i}" for i in range(nu)]
    else:
        lines += [f"    uw_{i} = u_{i}" for i in range(nu)]
    lines += [f"    wk[{nr + 2 * nu + i}] = uw_{i}" for i in range(nu)]
    plant_lines, _ = block("plant_rhs", read_as("uw"), lambda i: f"out[io + {i}]", "_f")
    c_lines, _ = block("controller_rhs", read_as("u"), lambda i: f"out[io + {nx + i}]", "_g")
    lines += [*plant_lines, *c_lines, "", ""]
    ctrl_lines, _ = block("control", read_as("u"), lambda i: f"u_{i}", "_u")
    lines += [
        "@_isjit(CONTROL_SIG)",
        "def _control_into(t, X, d, u_min, u_max, wk, u):",
        '    """u = sat(control(t, x, c, r(t), d)); r(t) into wk[:N_R]."""',
        *loads(("control",)),
        *bounds,
        *ref_lines,
        *ctrl_lines,
        *saturate("    "),
        *(f"    u[{i}] = u_{i}" for i in range(nu)),
        "",
        "",
    ]
    guard_lines, value = block("guard", read_as("u"), None, "_q")
    lines += [
        "@_isjit(GUARD_SIG)",
        "def _guard_at(t, X, d, wk):",
        '    """guard(t, x, c, r(t), d); r(t) into wk[:N_R]."""',
        *loads(("guard",)),
        *ref_lines,
        *guard_lines,
        f"    return {value}",
        "",
    ]
    return "\n".join(lines) + "\n"


def _module_source(
    design: Design,
    plant: Plant,
    specs: list[KernelSpec],
    has_disturbance: bool,
    numba_version: str,
    scaffold_name: str,
) -> tuple[str, int, int]:
    bodies = []
    n_expr = n_sub = 0
    counts = []
    rendered: dict[str, RenderedKernel] = {}
    for spec in specs:
        rk = lower_kernel(spec)
        rendered[spec.name] = rk
        bodies.append(rk.text)
        ne, ns = rk.n_expr, rk.n_sub
        n_expr += ne
        n_sub += ns
        counts.append(f"#   {spec.name:<15} {ne:4d} expressions, {ns:4d} common subexpressions")
    sizes = sizes_of(design, plant)
    header = [
        "# Generated by adaptrack.codegen -- do not edit (the file name is a hash of its text).",
        f"# design method : {design.method}",
        f"# design plant  : {design.plant.name}",
        f"# simulated     : {plant.name}",
        f"# expressions   : {n_expr} ({n_sub} common subexpressions after sympy.cse)",
        *counts,
        f"# codegen {CODEGEN_VERSION}, adaptrack {_adaptrack_version}, numba {numba_version}",
        "# states x   : " + ", ".join(str(s) for s in plant.states),
        "# inputs u   : " + ", ".join(str(s) for s in plant.inputs),
        "# params p   : " + ", ".join(str(s) for s in plant.parameter_symbols),
        "# ctrl c     : " + ", ".join(str(s) for s in design.controller_states),
        "# ref r      : " + ", ".join(str(s) for s in design.reference_symbols),
        "# gains d    : " + ", ".join(str(s) for s in design.gain_symbols),
        "import math",
        "",
        "import numpy as np",
        *_NUMBA_HEADER,
        SIGNATURES,
        *(f"{k} = {v}" for k, v in sizes.items()),
        f"HAS_DISTURBANCE = {has_disturbance}",
        "",
    ]
    fused = _fused_source(rendered, sizes, has_disturbance)
    source = (
        "\n".join(header) + "\n\n" + "\n\n".join(bodies) + "\n\n" + fused + DESIGN_TAIL + TEMPLATE
    )
    return source, n_expr, n_sub


# ------------------------------------------------------------------------- backends
def sizes_of(design: Design, plant: Plant) -> dict[str, int]:
    """The size constants of a generated module."""
    return {
        "N_X": len(plant.states),
        "N_C": len(design.controller_states),
        "N_U": len(plant.inputs),
        "N_R": len(design.reference_symbols),
        "N_D": len(design.gain_symbols),
        "N_P": len(plant.parameter_symbols),
        "EST_LO": int(design.estimate_slice[0]),
        "EST_HI": int(design.estimate_slice[1]),
    }


def _numba_kernels(design, plant, specs, has_disturbance, cache_dir) -> tuple[dict, dict]:
    try:
        import numba
    except ImportError as exc:  # pragma: no cover - numba is installed where we test
        raise CodegenError(
            "backend='numba' needs the numba package (pip install numba); or use backend='numpy'"
        ) from exc
    directory = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    scaffold = _scaffold_module(directory)  # imported by the design module
    # Generating the source anew is cheaper than any key of what it is made from
    # (0.08 s against 0.14 s for srepr of the specs, Ex 6.3.1): hash the text itself.
    source, n_expr, n_sub = _module_source(
        design, plant, specs, has_disturbance, numba.__version__, scaffold.__name__
    )
    key = module_key(source, numba.__version__, CODEGEN_VERSION)
    path = directory / f"{PREFIX}{key}.py"
    try:
        write_atomic(path, source)
    except OSError as exc:
        raise CodegenError(
            f"cannot write the kernel cache file {path}: {exc}; pass cache_dir= or set "
            "ADAPTRACK_CACHE_DIR to a writable folder"
        ) from exc
    module = import_module_file(path, f"{PREFIX}{key}")
    funcs = {name: getattr(module, name) for name in (*_KERNEL_NAMES, "loop_rhs", "sample_control")}
    # the specialized engine: this module's own step loop, the kernels inlined (compiled
    # on first use, per design)
    funcs["integrate_specialized"] = module.integrate
    funcs["integrate_batch_specialized"] = module.integrate_batch
    funcs["evaluate_specialized"] = module.evaluate
    fns = (
        _first_class(module._rhs_into, module.RHS_SIG),
        _first_class(module._control_into, module.CONTROL_SIG),
        _first_class(module._guard_at, module.GUARD_SIG),
    )
    signals = _first_class(module._signals_into, module.SIGNALS_SIG)
    dims = _dims(design, plant)
    funcs["integrate"] = functools.partial(scaffold.scaffold_integrate, *fns, dims)
    funcs["evaluate"] = functools.partial(scaffold.scaffold_evaluate, signals)
    funcs["integrate_batch"] = _LazyBatch(scaffold.__name__, directory, (*fns, signals), dims)
    meta = {
        "key": key,
        "path": path,
        "source": source,
        "n_expressions": n_expr,
        "n_subexpressions": n_sub,
    }
    return funcs, meta


_NUMBA_HEADER = (
    "from numba import njit, prange, types",
    "",
    '_jit = njit(cache=True, fastmath=False, error_model="numpy", nogil=True)',
    "# the step loop's helpers allocate nothing: compiled without numba's reference",
    "# counting, a call costs no atomic increments/decrements per array argument (which",
    "# cost more than the integrator's arithmetic and serialise parallel runs)",
    '_ijit = njit(cache=True, fastmath=False, error_model="numpy", nogil=True, _nrt=False)',
    '_pjit = njit(cache=True, fastmath=False, error_model="numpy", parallel=True)',
    "",
    "",
    "def _sjit(sig):",
    '    """Compiled now for one signature (a first-class function or an entry point)."""',
    '    return njit(sig, cache=True, fastmath=False, error_model="numpy", nogil=True)',
    "",
    "",
    "def _isjit(sig):",
    '    """As _sjit, without reference counting (functions that allocate nothing)."""',
    '    return njit(sig, cache=True, fastmath=False, error_model="numpy", nogil=True,',
    "                _nrt=False)",
    "",
    "",
    "def _spjit(sig):",
    '    """As _sjit, with prange loops run in parallel."""',
    '    return njit(sig, cache=True, fastmath=False, error_model="numpy", parallel=True)',
    "",
)


def _dims(design: Design, plant: Plant) -> np.ndarray:
    """(N_X, N_U, N_R, EST_LO, EST_HI): the sizes the scaffold reads at run time."""
    return np.array(
        [
            len(plant.states),
            len(plant.inputs),
            len(design.reference_symbols),
            *design.estimate_slice,
        ],
        dtype=np.int64,
    )


def _support_module(directory: Path, stem: str, text: str, imports: str = "") -> ModuleType:
    """A design-independent module of the integrator, written and imported once per text."""
    import numba

    source = (
        "\n".join(
            [
                "# Generated by adaptrack.codegen -- do not edit (the file name is a hash of its text).",  # noqa: E501
                f"# {stem}: the design-independent closed-loop integrator; the design's kernels",
                "# come in as first-class functions, so this compiles once per machine, not per",
                f"# design. codegen {CODEGEN_VERSION}, adaptrack {_adaptrack_version}, "
                f"numba {numba.__version__}",
                "import math",
                "",
                "import numpy as np",
                *_NUMBA_HEADER,
                imports,
                SIGNATURES,
            ]
        )
        + text
    )
    key = module_key(source, numba.__version__, CODEGEN_VERSION)
    path = directory / f"adaptrack_{stem}_{key}.py"
    try:
        write_atomic(path, source)
    except OSError as exc:
        raise CodegenError(
            f"cannot write the kernel cache file {path}: {exc}; pass cache_dir= or set "
            "ADAPTRACK_CACHE_DIR to a writable folder"
        ) from exc
    return import_module_file(path, f"adaptrack_{stem}_{key}")


def _scaffold_module(directory: Path) -> ModuleType:
    """The step loop, its helpers and ``integrate``/``evaluate`` (compiled on import)."""
    return _support_module(directory, "scaffold", SCAFFOLD)


@functools.cache
def _first_class_type() -> type:
    """The class of :func:`_first_class` objects (numba is imported only when used)."""
    from numba.core.types import WrapperAddressProtocol

    class FirstClass(WrapperAddressProtocol):
        """A compiled kernel as a numba first-class function (wrapper address protocol).

        Passing the dispatcher itself to the scaffold makes numba convert it on every
        call (~40 us); this object is typed by its signature and hands over the address
        of the compiled function (~12 us per call, measured).
        """

        def __init__(self, dispatcher: Any, sig: Any):
            cres = dispatcher.overloads[tuple(sig.args)]  # compiled at import (signature)
            self._address = cres.library.get_pointer_to_function(
                cres.fndesc.llvm_cfunc_wrapper_name
            )
            self._signature = sig
            self.dispatcher = dispatcher

        def __wrapper_address__(self) -> int:
            return self._address

        def signature(self) -> Any:
            return self._signature

    return FirstClass


def _first_class(dispatcher: Any, sig: Any) -> Any:
    return _first_class_type()(dispatcher, sig)


class _LazyBatch:
    """``integrate_batch`` bound to a design; its parallel module is imported on first use.

    One call runs N runs, so passing the design's kernels from Python (numba converts
    each dispatcher to a function pointer per call, ~30 us) costs nothing that matters.
    """

    def __init__(self, scaffold_name: str, directory: Path, fns: tuple, dims: np.ndarray):
        self._scaffold_name, self._directory, self._fns, self._dims = (
            scaffold_name,
            directory,
            fns,
            dims,
        )
        self.signatures: list = []  # numba-like: empty until the batch kernel is loaded

    def __call__(self, *args: Any) -> Any:
        module = _support_module(
            self._directory,
            "batch",
            BATCH,
            f"from {self._scaffold_name} import _evaluate_rows, _integrate",
        )
        self.signatures = module.scaffold_integrate_batch.signatures
        return module.scaffold_integrate_batch(*self._fns, self._dims, *args)


def _no_signature(sig: Any) -> Callable[[Callable], Callable]:
    return _identity


def _identity(func):
    return func


def _numpy_kernels(specs, sizes, has_disturbance, reference_fn) -> tuple[dict, dict]:
    printer = NumPyExactPrinter(
        {
            "fully_qualified_modules": False,
            "inline": True,
            "allow_unknown_functions": True,
            "user_functions": {},
        }
    )
    made: dict[str, Callable] = {}
    lines = []
    n_expr = 0
    for spec in specs:
        args = [*spec.time] if spec.time else []
        flat_arrays = [s for _, syms in spec.arrays for s in syms]
        t_dummy = sp.Dummy("t")
        fn = sp.lambdify(
            [t_dummy, *flat_arrays],
            list(sp.ImmutableMatrix(spec.exprs).xreplace(dict.fromkeys(args, t_dummy))),
            modules="numpy",
            cse=True,
            dummify=True,
            printer=printer,
        )
        n_expr += len(spec.exprs)
        lines.append(f"{spec.name}: lambdify of {len(spec.exprs)} expressions")
        made[spec.name] = _wrap(spec, fn)
    if reference_fn is not None:
        made["reference"] = reference_fn
    namespace: dict[str, Any] = {
        "np": np,
        "math": math,
        "prange": range,
        "_jit": _identity,
        "_ijit": _identity,
        "_pjit": _identity,
        "_sjit": _no_signature,
        "_isjit": _no_signature,
        "_spjit": _no_signature,
        "HAS_DISTURBANCE": has_disturbance,
        **sizes,
        **made,
    }
    for name in (
        "RHS_SIG",
        "CONTROL_SIG",
        "GUARD_SIG",
        "SIGNALS_SIG",
        "INTEGRATE_SIG",
        "EVALUATE_SIG",
        "BATCH_SIG",
    ):
        namespace[name] = None
    text = GENERIC + DESIGN_TAIL + TEMPLATE + SCAFFOLD + BATCH
    exec(compile(text, "<adaptrack integrator template>", "exec"), namespace)
    funcs = {name: namespace[name] for name in (*_KERNEL_NAMES, "loop_rhs", "sample_control")}
    dims = np.array(
        [sizes["N_X"], sizes["N_U"], sizes["N_R"], sizes["EST_LO"], sizes["EST_HI"]], dtype=np.int64
    )
    fns = (namespace["_rhs_into"], namespace["_control_into"], namespace["_guard_at"])
    signals = namespace["_signals_into"]
    funcs["integrate"] = functools.partial(namespace["scaffold_integrate"], *fns, dims)
    funcs["evaluate"] = functools.partial(namespace["scaffold_evaluate"], signals)
    funcs["integrate_batch"] = functools.partial(
        namespace["scaffold_integrate_batch"], *fns, signals, dims
    )
    for name in ("integrate", "integrate_batch", "evaluate"):
        funcs[f"{name}_specialized"] = namespace[name]
    meta = {
        "source": "\n".join(lines) + "\n" + text,
        "n_expressions": n_expr,
        "n_subexpressions": 0,
    }
    return funcs, meta


def _wrap(spec: KernelSpec, fn: Callable) -> Callable:
    """Give a lambdified function the kernel's array signature."""
    n_arrays = len(spec.arrays)
    has_t = spec.args[0] == "t"
    if spec.out is None:

        def scalar(*args):
            arrays = args[1:] if has_t else args
            t = np.float64(args[0]) if has_t else np.float64(0.0)
            flat = [v for a in arrays[:n_arrays] for v in a]
            return float(fn(t, *flat)[0])

        scalar.__name__ = spec.name
        return scalar

    def kernel(*args):
        arrays = args[1:-1] if has_t else args[:-1]
        t = np.float64(args[0]) if has_t else np.float64(0.0)
        flat = [v for a in arrays for v in a]
        out = args[-1]
        out[:] = fn(t, *flat)

    kernel.__name__ = spec.name
    return kernel


def _callable_reference(func: Callable, n_reference: int) -> Callable:
    try:
        probe = np.asarray(func(0.0), dtype=float).reshape(-1)
    except Exception as exc:
        raise CodegenError(f"the reference callable failed at t = 0: {exc}") from exc
    if probe.shape != (n_reference,):
        raise CodegenError(
            f"the reference callable must return {n_reference} values "
            f"(the design's reference vector); got shape {probe.shape}"
        )

    def reference(t, out_r):
        out_r[:] = np.asarray(func(float(t)), dtype=float).reshape(-1)

    return reference


def _missing_reference(t, out_r):
    raise CodegenError("these kernels were compiled with reference=None and no callable")


# ---------------------------------------------------------------------------- entry
def compile_kernels(
    design: Design,
    plant: Plant | None = None,
    reference: sp.MatrixBase | Callable[[float], Any] | None = None,
    *,
    disturbance: sp.MatrixBase | None = None,
    backend: str = "numba",
    cache_dir: str | Path | None = None,
) -> Kernels:
    """Compile a design, a simulated plant and a reference into numeric kernels.

    Parameters
    ----------
    design
        The controller (``adaptrack.synthesis`` Design).
    plant
        The simulated (true) plant; default ``design.plant``. Its states and
        inputs must be the design's, in order. Its parameters stay symbolic
        (the vector p is a run-time argument, so a batch over true parameters
        compiles once); its known constants are substituted as numbers.
    reference
        ``r(t)`` as a SymPy column (nr x 1) in ``t = sympy.Symbol("t", real=True)``,
        in the order of ``design.reference_symbols``. With ``backend="numpy"``
        it may instead be a Python callable ``t -> array (nr,)``.
    disturbance
        Optional input disturbance ``w(t)`` (m x 1 in t), added to the input at
        the plant: ``x' = F(x, u + w, p)``. Default zero.
    backend
        ``"numba"`` (compiled, cached on disk) or ``"numpy"`` (``sympy.lambdify``,
        for debugging and cross-checks; same signatures, same integrator).
    cache_dir
        Folder of the generated module files; default ``$ADAPTRACK_CACHE_DIR`` or
        ``~/.cache/adaptrack/kernels``.

    Returns
    -------
    Kernels
        Compilation is lazy: numba compiles a function on its first call, so
        only the kernels a run uses are compiled (and then loaded from the
        on-disk cache in later processes).

    Raises
    ------
    CodegenError
        With every problem found: mismatched states, undeclared symbols, wrong
        sizes, a function the printer cannot translate, a callable reference
        with the numba backend.

    Examples
    --------
    >>> import numpy as np, sympy as sp
    >>> from adaptrack import Plant
    >>> from adaptrack.synthesis._design import Design
    >>> x, u = sp.symbols("x u", real=True)
    >>> plant = Plant(name="int", states=(x,), inputs=(u,), rhs=(u,), outputs=(x,))
    >>> design = Design(method="p", plant=plant, controller_states=(), controller_init=(),
    ...     reference_symbols=(), reference_orders=(), gain_symbols=(), gain_values=(),
    ...     control=sp.ImmutableMatrix([-2 * x]), controller_rhs=sp.ImmutableMatrix(0, 1, []),
    ...     error=sp.ImmutableMatrix([x]), lyapunov=x**2, guard=sp.Integer(1))
    >>> k = compile_kernels(design, reference=sp.ImmutableMatrix(0, 1, []), backend="numpy")
    >>> out = np.empty(1); k.control(0.0, np.array([1.5]), np.empty(0), np.empty(0),
    ...                              np.empty(0), out); out
    array([-3.])
    """
    if backend not in _BACKENDS:
        raise CodegenError(f"backend must be one of {_BACKENDS}; got {backend!r}")
    plant = design.plant if plant is None else plant
    problems: list[str] = []
    reference_fn = None
    ref_matrix = None
    if callable(reference) and not isinstance(reference, sp.Basic):
        if backend != "numpy":
            raise CodegenError(
                "a Python callable reference needs backend='numpy'; for the numba backend "
                "give r(t) as a SymPy column in t"
            )
        reference_fn = _callable_reference(reference, len(design.reference_symbols))
    elif reference is None:
        if backend != "numpy":
            raise CodegenError(
                "reference=None (r supplied by a Python function) needs backend='numpy'"
            )
        reference_fn = _missing_reference
    else:
        ref_matrix = _as_column(reference, "reference", problems)
    dist_matrix = _as_column(disturbance, "disturbance", problems)
    if problems:
        raise CodegenError("; ".join(problems))
    has_disturbance = dist_matrix is not None and any(e != 0 for e in dist_matrix)
    memo_key = None
    if reference_fn is None:
        # keyed by the objects themselves: hashing a Design or a SymPy matrix is cached by
        # SymPy and equality short-cuts on identity, where srepr of big designs costs ~0.1 s
        memo_key = (
            backend,
            design,
            plant,
            ref_matrix,
            dist_matrix if has_disturbance else None,
            str(cache_dir),
        )
        try:
            hit = _MEMO.get(memo_key)
        except TypeError:  # an unhashable field somewhere: compile without the memo
            memo_key, hit = None, None
        if hit is not None:
            _MEMO.move_to_end(memo_key)
            return hit
    specs = _specs(design, plant, ref_matrix, dist_matrix if has_disturbance else None)
    sizes = sizes_of(design, plant)
    if backend == "numba":
        funcs, meta = _numba_kernels(design, plant, specs, has_disturbance, cache_dir)
    else:
        funcs, meta = _numpy_kernels(specs, sizes, has_disturbance, reference_fn)
        content = "\x1f".join(sp.srepr(e) for spec in specs for e in spec.exprs)
        meta["key"] = module_key(content, "numpy", CODEGEN_VERSION)
        meta["path"] = None
    kernels = Kernels(
        backend=backend,
        design_method=design.method,
        plant_name=plant.name,
        n_states=len(plant.states),
        n_controller=len(design.controller_states),
        n_inputs=len(plant.inputs),
        n_reference=len(design.reference_symbols),
        n_gains=len(design.gain_symbols),
        n_parameters=len(plant.parameter_symbols),
        n_outputs=len(plant.outputs),
        n_error=len(design.error),
        has_lyapunov=design.lyapunov is not None,
        has_disturbance=has_disturbance,
        reference_is_callable=reference_fn is not None,
        **meta,
        **funcs,
    )
    if memo_key is not None:
        _MEMO[memo_key] = kernels
        while len(_MEMO) > _MEMO_SIZE:
            _MEMO.popitem(last=False)
    return kernels
