"""Design + simulated plant + reference -> compiled kernels (:func:`compile_kernels`).

The entry point: checks the arguments, memoises, and hands the validated kernel
specs (:mod:`._specs`) to one of the two backends (:mod:`._numba_backend`,
:mod:`._numpy_backend`), which both run the one integrator of :mod:`._engine`.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import sympy as sp

from ._cache import CODEGEN_VERSION, module_key
from ._kernels import Kernels
from ._numba_backend import numba_kernels
from ._numpy_backend import callable_reference, missing_reference, numpy_kernels
from ._printer import CodegenError
from ._specs import as_column, kernel_specs, sizes_of

if TYPE_CHECKING:
    from ..model import Plant
    from ..synthesis._design import Design

__all__ = ["compile_kernels"]

_BACKENDS = ("numba", "numpy")
_MEMO: OrderedDict[tuple[Any, ...], Kernels] = OrderedDict()
_MEMO_SIZE = 32


def compile_kernels(
    design: Design,
    plant: Plant | None = None,
    reference: sp.MatrixBase | Callable[[float], Any] | None = None,
    *,
    disturbance: sp.MatrixBase | None = None,
    stops: Sequence[sp.Expr] = (),
    backend: str = "numba",
    cache_dir: str | Path | None = None,
    parameter_drift: Mapping[sp.Symbol, sp.Expr] | None = None,
    measurement_noise: Sequence[sp.Expr] | None = None,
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
    stops
        Stop functions ``s(t, x)``, SymPy expressions in the plant states and ``t``:
        a run stops with status ``EVENT`` when one changes sign (reaches zero) after
        ``t0`` (``adaptrack.sim`` puts the model's domain and the user's events here).
        Default none.
    backend
        ``"numba"`` (compiled, cached on disk) or ``"numpy"`` (``sympy.lambdify``,
        for debugging and cross-checks; same signatures, same integrator).
    cache_dir
        Folder of the generated module files; default ``$ADAPTRACK_CACHE_DIR`` or
        ``~/.cache/adaptrack/kernels``.
    parameter_drift
        Optional ``{parameter symbol: p(t)}``: the simulated plant's right-hand side (and
        the Lyapunov function's true p) use these expressions in t instead of the run's p.
    measurement_noise
        Optional ``n(t)``, one expression in t per plant state: the control law, the
        controller's right-hand side and the guard read ``x + n(t)``.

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
        reference_fn = callable_reference(reference, len(design.reference_symbols))
    elif reference is None:
        if backend != "numpy":
            raise CodegenError(
                "reference=None (r supplied by a Python function) needs backend='numpy'"
            )
        reference_fn = missing_reference
    else:
        ref_matrix = as_column(reference, "reference", problems)
    dist_matrix = as_column(disturbance, "disturbance", problems)
    if problems:
        raise CodegenError("; ".join(problems))
    has_disturbance = dist_matrix is not None and any(e != 0 for e in dist_matrix)
    try:
        stop_exprs = tuple(sp.sympify(e, strict=True) for e in stops)
    except (sp.SympifyError, TypeError):
        raise CodegenError(
            f"stops must be SymPy expressions in the plant states and t; got {stops!r}"
        ) from None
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
            stop_exprs,
            str(cache_dir),
            None if parameter_drift is None else tuple(sorted(parameter_drift.items(), key=str)),
            None if measurement_noise is None else tuple(measurement_noise),
        )
        try:
            hit = _MEMO.get(memo_key)
        except TypeError:  # an unhashable field somewhere: compile without the memo
            memo_key, hit = None, None
        if hit is not None and memo_key is not None:
            _MEMO.move_to_end(memo_key)
            return hit
    specs = kernel_specs(
        design,
        plant,
        ref_matrix,
        dist_matrix if has_disturbance else None,
        stop_exprs,
        parameter_drift=parameter_drift,
        measurement_noise=measurement_noise,
    )
    if backend == "numba":
        funcs, meta = numba_kernels(design, plant, specs, has_disturbance, cache_dir)
    else:
        sizes = sizes_of(design, plant, len(stop_exprs))
        funcs, meta = numpy_kernels(specs, sizes, has_disturbance, reference_fn)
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
