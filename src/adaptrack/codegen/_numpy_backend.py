"""The NumPy backend: lambdified kernels and the same integrator text, run by Python.

For debugging and cross-checks: the template text is executed with identity
decorators and ``prange = range``, so every backend shares one integrator.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import sympy as sp

from . import _engine
from ._printer import CodegenError, KernelSpec, NumPyExactPrinter
from ._specs import KERNEL_NAMES, dims_of

__all__ = ["callable_reference", "missing_reference", "numpy_kernels"]

_SIGNATURE_NAMES = (
    "RHS_SIG",
    "CONTROL_SIG",
    "GUARD_SIG",
    "STOPS_SIG",
    "SIGNALS_SIG",
    "INTEGRATE_SIG",
    "EVALUATE_SIG",
    "BATCH_SIG",
    "BATCH_FINAL_SIG",
)
# the template files of the generic engine (over the closed loop of compose and signals)
_GENERIC = ("compose", "signals", "steps", "generic", "batch", "generic_batch")


def _no_signature(sig: Any) -> Callable[[Callable], Callable]:
    return _identity


def _identity(func: Any) -> Any:
    return func


def numpy_kernels(
    specs: list[KernelSpec],
    sizes: dict[str, int],
    has_disturbance: bool,
    reference_fn: Callable | None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The kernels (``sympy.lambdify``) and both engines: (functions, metadata).

    Parameters
    ----------
    specs
        The validated kernel specs (``adaptrack.codegen._specs.kernel_specs``).
    sizes
        The size constants (``sizes_of``).
    has_disturbance
        Whether the disturbance kernel is added to the input.
    reference_fn
        A Python ``reference(t, out_r)`` replacing the symbolic one, or None.
    """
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
    dims = dims_of(sizes)
    namespace: dict[str, Any] = {
        "np": np,
        "math": math,
        "prange": range,
        "_jit": _identity,
        "_ijit": _identity,
        "_pjit": _identity,
        "_sjit": _no_signature,
        "_isjit": _no_signature,
        "_compiled": lambda func, sig: func,
        "HAS_DISTURBANCE": has_disturbance,
        "_DIMS": tuple(dims.tolist()),
        **dict.fromkeys(_SIGNATURE_NAMES),
        **sizes,
        **made,
    }
    text = "".join(_engine.text(name) for name in _GENERIC)
    text += _engine.text("final") + _engine.text("generic_final")
    text += _engine.dop853_loop() + _engine.dop853(
        _engine.functions("generic", "scaffold_integrate")
        + _engine.text("batch")
        + _engine.text("generic_batch")
        + _engine.functions("final", "_run_batch_final")
        + _engine.text("generic_final")
    )
    specialized = dict(namespace)  # its own namespace: the bound loop reuses the names
    exec(compile(text, "<adaptrack integrator template>", "exec"), namespace)
    bound = _engine.bind(
        "".join(_engine.text(n) for n in ("steps", "batch", "final", "specialized"))
    )
    bound += _engine.bind(_engine.dop853_specialized())
    for name in ("compose", "signals"):
        exec(compile(_engine.text(name), f"<adaptrack {name}>", "exec"), specialized)
    exec(compile(bound, "<adaptrack specialized integrator>", "exec"), specialized)
    funcs = {name: namespace[name] for name in KERNEL_NAMES}
    fns = tuple(
        namespace[name] for name in ("_rhs_into", "_control_into", "_guard_at", "_stops_at")
    )
    signals = namespace["_signals_into"]
    funcs["integrate"] = functools.partial(namespace["scaffold_integrate"], *fns, dims)
    funcs["evaluate"] = functools.partial(namespace["scaffold_evaluate"], signals)
    funcs["integrate_batch"] = functools.partial(
        namespace["scaffold_integrate_batch"], *fns, signals, dims
    )
    funcs["integrate_dop853"] = functools.partial(namespace["scaffold_integrate_d8"], *fns, dims)
    funcs["integrate_batch_dop853"] = functools.partial(
        namespace["scaffold_integrate_batch_d8"], *fns, signals, dims
    )
    for name in ("integrate", "integrate_batch", "evaluate"):
        funcs[f"{name}_specialized"] = specialized[name]
    funcs["integrate_dop853_specialized"] = specialized["integrate_d8"]
    funcs["integrate_batch_dop853_specialized"] = specialized["integrate_batch_d8"]
    funcs["integrate_batch_final"] = functools.partial(
        namespace["scaffold_integrate_batch_final"], *fns, signals, dims
    )
    funcs["integrate_batch_final_dop853"] = functools.partial(
        namespace["scaffold_integrate_batch_final_d8"], *fns, signals, dims
    )
    funcs["integrate_batch_final_specialized"] = specialized["integrate_batch_final"]
    funcs["integrate_batch_final_dop853_specialized"] = specialized["integrate_batch_final_d8"]
    meta = {
        "source": "\n".join(lines) + "\n" + text + bound,
        "n_expressions": n_expr,
        "n_subexpressions": 0,
        "n_stops": sizes["N_S"],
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


def callable_reference(func: Callable, n_reference: int) -> Callable:
    """A Python ``t -> r`` as a ``reference(t, out_r)`` kernel (probed at t = 0).

    Parameters
    ----------
    func
        The callable.
    n_reference
        The length of the design's reference vector.

    Raises
    ------
    CodegenError
        If the callable fails at t = 0 or returns another number of values.
    """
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


def missing_reference(t: float, out_r: np.ndarray) -> None:
    """The reference kernel of kernels compiled with ``reference=None``: refuses."""
    raise CodegenError("these kernels were compiled with reference=None and no callable")
