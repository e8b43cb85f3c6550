"""Closed-loop simulation: :func:`simulate` one run, :func:`simulate_batch` many.

The closed loop (``docs/simulation.md``), state ``X = [x, c]``::

    r = r(t)                                   reference vector
    u = sat(u(x, c, r, d))                     or the sample held since t_k = k Ts
    x' = F(x, u + w(t), p)                     simulated plant, true parameters p
    c' = c'(x, c, u, r, d)                     the controller sees the applied u

integrated by the compiled Dormand-Prince 5(4) of :mod:`adaptrack.codegen`
(``scipy.integrate.RK45``'s step control). A run that diverges, loses its
guard, leaves the model's domain, meets a stop event or fails numerically stops
cleanly with a :class:`Status` and a one-line reason; it never raises.
"""

from __future__ import annotations

import contextlib
import os
import warnings
from collections.abc import Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ._assemble import RunOutput, call_settings, trajectory
from ._final import RunSummary, run_final
from ._fullorder import mu_of
from ._interrupt import (
    AUX_SIZE,
    ProgressHook,
    SimulationInterrupted,
    run_interruptible,
)
from ._options import SimOptions, SimulationError
from ._options import SimulationOptionsError as SimulationOptionsError  # where tests import it
from ._progress import hook_of, with_progress_bar
from ._setup import (
    by_symbol,
    check_initial_states,
    check_memory,
    initial_state,
    kernel_array,
    scalars,
    setup_run,
    vector,
)
from ._stiff import integrate_stiff, stiff_method, stiff_trajectory
from ._trajectory import Status, Trajectory

if TYPE_CHECKING:
    from ..model import Plant
    from ..synthesis._design import Design

__all__ = ["simulate", "simulate_batch"]

#: the earlier keywords of simulate_batch and the names shared with simulate since
_PLURALS = {"x0s": "x0", "phat0s": "phat0", "c0s": "c0", "ps": "p", "gainss": "gains"}


def _checked_options(options: Any) -> SimOptions:
    options = SimOptions() if options is None else options
    if not isinstance(options, SimOptions):
        raise SimulationError(f"options must be a SimOptions; got {type(options).__name__}")
    return options


@with_progress_bar
def simulate(
    design: Design,
    plant: Plant | None = None,
    *,
    reference: Any,
    t_final: float,
    t_eval: Sequence[float] | np.ndarray | None = None,
    x0: Sequence[float] | np.ndarray | None = None,
    phat0: Sequence[float] | np.ndarray | None = None,
    c0: Sequence[float] | np.ndarray | None = None,
    p: Sequence[float] | Mapping[Any, float] | None = None,
    gains: Sequence[float] | Mapping[Any, float] | None = None,
    options: SimOptions | None = None,
    label: str = "",
    backend: str = "numba",
    cache_dir: str | os.PathLike[str] | None = None,
    z0: Sequence[float] | np.ndarray | None = None,
    mu: float | None = None,
    progress: ProgressHook | bool | None = None,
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
        Initial plant state (default ``plant.operating_point``, as in
        :func:`simulate_batch` and scenario files). It must lie in the plant's
        declared domain (``plant.domain``), if any.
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
        :class:`SimOptions` (tolerances, ZOH period, saturation, stops, stop events,
        disturbance, memory budget).
    label
        Free text kept in the trajectory.
    backend
        ``"numba"`` (compiled, default) or ``"numpy"`` (lambdified, for checks).
    cache_dir
        Folder of the kernel cache (default ``$ADAPTRACK_CACHE_DIR`` or
        ``~/.cache/adaptrack/kernels``).
    z0
        Initial fast state of a full-order plant (``plant.fast``: a design built on
        ``plant.reduce()`` run on the plant with its fast dynamics, ``docs/robustness.md``);
        default the quasi-steady state ``theta(x0, u(0))`` (eta(0) = 0). Only for such a
        plant.
    mu
        The small parameter of a full-order plant's fast subsystem for this run
        (default ``plant.fast.mu``). Only for such a plant.
    progress
        Optional ``progress(fraction)``, called about every 0.1 s while the run is in
        progress with the share of ``[0, t_final]`` covered (never for a run that
        ends sooner). When it returns True the run stops with ``Status.INTERRUPTED``
        and is returned with the data computed so far. ``progress=True`` draws a
        tqdm bar instead (a widget in a notebook, text on stderr when it is a
        terminal, nothing otherwise; ``docs/simulation.md``).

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
        the numba backend, a span shorter than ``MIN_SPAN``, a reference that is
        not finite or not smooth on the span, an initial state outside the
        plant's domain, outputs over ``options.memory_budget``), listing every
        problem found.
    adaptrack.codegen.CodegenError
        If the design's expressions cannot be compiled.
    SimulationInterrupted
        On Ctrl-C (a KeyboardInterrupt): the run stops within a step, and the
        exception's ``trajectories`` holds it with ``Status.INTERRUPTED``.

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
    if plant is not None and plant.fast is not None:
        from ._fullorder import run_full_order

        kwargs = dict(reference=reference, t_final=t_final, t_eval=t_eval, x0=x0, phat0=phat0)
        kwargs.update(c0=c0, p=p, gains=gains, options=options, label=label, backend=backend)
        kwargs.update(cache_dir=cache_dir, progress=progress)
        return run_full_order(simulate, design, plant, z0, mu, kwargs, batch=False)  # type: ignore[no-any-return]
    if z0 is not None or mu is not None:
        raise SimulationError("z0 and mu apply only to a plant with a fast subsystem")
    options = _checked_options(options)
    progress = hook_of(progress)
    if options.output != "grid":
        raise SimulationError(
            f"simulate returns a Trajectory on the grid; SimOptions(output={options.output!r}) "
            "is for simulate_batch (one run: a batch of one)"
        )
    setup = setup_run(design, plant, reference, t_final, t_eval, options, backend, cache_dir)
    plant = setup.plant
    problems: list[str] = []
    X0 = initial_state(design, plant, x0, c0, phat0, problems)
    pv = by_symbol(p, plant.parameter_symbols, plant.true_values, "p", problems)
    dv = by_symbol(gains, design.gain_symbols, design.gain_values, "gains", problems)
    for name, arr in (("p", pv), ("gains", dv)):
        if arr is not None and arr.ndim != 1:
            problems.append(f"{name} must be one vector; got shape {arr.shape}")
    if problems:
        raise SimulationError("; ".join(problems))
    assert X0 is not None and pv is not None and dv is not None
    check_memory(setup, 1, options)
    check_initial_states(setup, X0)
    k = setup.kernels
    nt = setup.t_eval.size
    X_out = np.full((nt, k.n_closed_loop), np.nan)
    U_out = np.full((nt, k.n_inputs), np.nan)
    X_last = np.empty(k.n_closed_loop)
    aux = np.zeros(AUX_SIZE)
    pv = kernel_array(pv)
    dv = kernel_array(dv)
    stiff = stiff_method(options, mu_of(plant, X0))
    interrupted = False
    if stiff is not None:
        status, t_stop, n_filled, nfev, nsteps = integrate_stiff(
            setup, design, options, stiff, X0, pv, dv, X_out, U_out, X_last, aux
        )
    else:
        integrate = k.integrator(options.engine, options.explicit_method).integrate
        args = (0.0, setup.t_final, X0, pv, dv, setup.t_eval, *scalars(setup, options))

        def call() -> Any:
            with np.errstate(all="ignore"):
                return integrate(*args, X_out, U_out, X_last, aux)

        result, interrupted = run_interruptible(
            call, aux, setup.t_final, progress, compiled=backend == "numba"
        )
        status, t_stop, n_filled, nfev, nsteps = result
    run = RunOutput(
        label=label,
        X0=X0,
        p=pv,
        d=dv,
        X_out=X_out,
        U_out=U_out,
        X_last=X_last,
        aux=aux,
        status=status,
        t_stop=t_stop,
        n_filled=n_filled,
        nfev=nfev,
        nsteps=nsteps,
    )
    out = trajectory(setup, design, options, backend, run)
    if stiff is not None:
        out = stiff_trajectory(out, stiff)
    if interrupted:
        raise SimulationInterrupted(f"simulate interrupted: {out.reason}", [out])
    return out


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
        from numpy.core import multiarray as _ma  # type: ignore[no-redef]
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
    arr = vector(value, width, what, problems)
    if arr is None:
        shape = np.shape(value) if not isinstance(value, Mapping) else None
        if shape and len(shape) == 1 and width == 1 and shape[0] > 1:
            problems[-1] += (
                f"; for {shape[0]} runs of a 1-entry vector pass shape ({shape[0]}, 1), "
                "e.g. numpy.asarray(values)[:, None]"
            )
        elif shape and len(shape) == 1 and width > 1 and shape[0] % width == 0:
            problems[-1] += (
                f"; one row per run: shape (N, {width}), e.g. "
                f"numpy.asarray(values).reshape(-1, {width})"
            )
        return None
    return arr.reshape(-1, width) if arr.ndim == 2 else arr.reshape(1, width)


@with_progress_bar
def simulate_batch(
    design: Design,
    plant: Plant | None = None,
    *,
    reference: Any,
    t_final: float,
    t_eval: Sequence[float] | np.ndarray | None = None,
    x0: Sequence[Any] | np.ndarray | None = None,
    phat0: Sequence[Any] | np.ndarray | None = None,
    c0: Sequence[Any] | np.ndarray | None = None,
    p: Sequence[Any] | np.ndarray | None = None,
    gains: Sequence[Any] | np.ndarray | None = None,
    options: SimOptions | None = None,
    labels: Sequence[str] | None = None,
    backend: str = "numba",
    cache_dir: str | os.PathLike[str] | None = None,
    z0: Sequence[Any] | np.ndarray | None = None,
    mu: Sequence[float] | np.ndarray | float | None = None,
    progress: ProgressHook | bool | None = None,
    **legacy: Any,
) -> list[Trajectory] | list[RunSummary]:
    """Simulate N runs of one closed loop in parallel (numba ``prange``), one Trajectory each.

    Each run has its own initial state, true parameters and gains and takes
    its own adaptive steps; the results equal those of N :func:`simulate`
    calls. Per-run arrays have a leading dimension N; a one-dimensional array
    (or None: the default) is shared by all runs.

    Parameters
    ----------
    design, plant, reference, t_final, t_eval, options, backend, cache_dir
        As in :func:`simulate`.
    x0
        (N, n) initial plant states, or one (n,) for all (default
        ``plant.operating_point``, as in :func:`simulate`).
    phat0
        (N, q) initial estimates (the ``design.estimate_slice`` part of c), or one (q,).
    c0
        (N, nc) initial controller states, or one (default ``design.controller_init``).
    p
        (N, len(p)) true parameters, or one (default ``plant.true_values``).
    gains
        (N, len(d)) design constants, or one (default ``design.gain_values``).
    labels
        One label per run (default ``"run <i>"``).
    z0
        (N, r) initial fast states of a full-order plant, or one (r,); default the
        quasi-steady state of each run (as in :func:`simulate`).
    mu
        (N,) values of mu of a full-order plant, one per run, or one for all (default
        ``plant.fast.mu``); one compilation serves every mu.
    progress
        As in :func:`simulate`, with the share of the batch's work done (the mean
        over the runs of the share of the span each has covered); True stops every
        run not yet finished (``Status.INTERRUPTED``). ``progress=True`` draws a bar.
    **legacy
        The earlier spellings ``x0s``, ``phat0s``, ``c0s``, ``ps``, ``gainss`` of the
        keywords above, still accepted with a ``DeprecationWarning``.

    Returns
    -------
    list of Trajectory or list of RunSummary
        In the order of the runs; RunSummary objects (final states and metrics
        computed in the threads, no per-run arrays) with ``SimOptions(output="final")``.

    Raises
    ------
    SimulationError
        If an argument is invalid (with a shape hint for per-run arrays), the
        per-run arrays disagree about N, or as in :func:`simulate`.
    SimulationInterrupted
        On Ctrl-C, with every run in ``trajectories`` (the unfinished ones
        ``Status.INTERRUPTED``).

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
    >>> runs = simulate_batch(design, reference=None, t_final=1.0, x0=[[1.0], [2.0]],
    ...                       backend="numpy")
    >>> [round(float(r.x[-1, 0]), 4) for r in runs]  # x0 exp(-1)
    [0.3679, 0.7358]
    """
    per_run = {"x0": x0, "phat0": phat0, "c0": c0, "p": p, "gains": gains}
    spelled = {name: name for name in per_run}  # as the caller wrote it, for messages
    unknown = sorted(set(legacy) - set(_PLURALS))
    if unknown:
        raise SimulationError(
            f"simulate_batch() got unexpected keyword(s) {', '.join(unknown)}; the per-run "
            "keywords are x0, phat0, c0, p, gains, labels"
        )
    for old, value in legacy.items():
        name = _PLURALS[old]
        warnings.warn(
            f"simulate_batch({old}=...) is now {name}=..., as in simulate",
            DeprecationWarning,
            stacklevel=2,
        )
        if per_run[name] is not None:
            raise SimulationError(f"give {name}= or {old}=, not both")
        per_run[name] = value
        spelled[name] = old
    x0, phat0, c0, p, gains = (per_run[k] for k in ("x0", "phat0", "c0", "p", "gains"))
    if plant is not None and plant.fast is not None:
        from ._fullorder import run_full_order

        kwargs = dict(reference=reference, t_final=t_final, t_eval=t_eval, x0=x0, phat0=phat0)
        kwargs.update(c0=c0, p=p, gains=gains, options=options, labels=labels, backend=backend)
        kwargs.update(cache_dir=cache_dir, progress=progress)
        return run_full_order(simulate_batch, design, plant, z0, mu, kwargs, batch=True)  # type: ignore[no-any-return]
    if z0 is not None or mu is not None:
        raise SimulationError("z0 and mu apply only to a plant with a fast subsystem")
    options = _checked_options(options)
    progress = hook_of(progress)
    setup = setup_run(design, plant, reference, t_final, t_eval, options, backend, cache_dir)
    plant = setup.plant
    k = setup.kernels
    n, nc = k.n_states, k.n_controller
    lo, hi = design.estimate_slice
    problems: list[str] = []
    given = {
        "x0": _rows(plant.operating_point if x0 is None else x0, n, spelled["x0"], problems),
        "c0": _rows(design.controller_init if c0 is None else c0, nc, spelled["c0"], problems),
        "phat0": None if phat0 is None else _rows(phat0, hi - lo, spelled["phat0"], problems),
        "p": _rows(plant.true_values if p is None else p, k.n_parameters, spelled["p"], problems),
        "gains": _rows(
            design.gain_values if gains is None else gains, k.n_gains, spelled["gains"], problems
        ),
    }
    if problems:
        raise SimulationError("; ".join(problems))
    sizes = {name: a.shape[0] for name, a in given.items() if a is not None and a.shape[0] != 1}
    sizes = {spelled[name]: size for name, size in sizes.items()}
    if len(set(sizes.values())) > 1:
        raise SimulationError(f"per-run arrays disagree about the number of runs: {sizes}")
    N = next(iter(sizes.values()), 1)
    x0s, c0s, ps, ds = (given[k] for k in ("x0", "c0", "p", "gains"))
    assert x0s is not None and c0s is not None and ps is not None and ds is not None

    def full(a: np.ndarray) -> np.ndarray:
        return np.broadcast_to(a, (N, a.shape[1])).astype(np.float64, order="C", copy=True)

    C0 = full(c0s).copy()
    phat0s = given["phat0"]
    if phat0s is not None:
        C0[:, lo:hi] = full(phat0s)
    X0s = kernel_array(np.concatenate([full(x0s), C0], axis=1))
    Ps = full(ps)
    Ds = full(ds)
    if labels is not None and len(labels) != N:
        raise SimulationError(f"labels has {len(labels)} entries for {N} runs")
    check_initial_states(setup, X0s)
    stiff = any(stiff_method(options, mu_of(plant, X0)) for X0 in X0s)
    if options.output == "final":
        if stiff:
            raise SimulationError(
                "SimOptions(output='final') runs the compiled explicit engines; this batch "
                "needs the implicit method (method='Radau'/'BDF', or mu below the automatic "
                "switch): use output='grid', or method='RK45'/'DOP853'"
            )
        names = list(labels) if labels is not None else [f"run {i}" for i in range(N)]
        summaries, interrupted = run_final(
            setup, design, options, backend, X0s, Ps, Ds, names, progress
        )
        if interrupted:
            stopped = sum(r.status == Status.INTERRUPTED for r in summaries)
            raise SimulationInterrupted(
                f"simulate_batch interrupted: {stopped} of {N} runs stopped before t_final",
                summaries,
            )
        return summaries
    check_memory(setup, N, options)
    if stiff:
        # the implicit path runs one run at a time (SciPy's solvers)
        return [
            simulate(
                design,
                plant,
                reference=reference,
                t_final=t_final,
                t_eval=setup.t_eval,
                x0=X0s[i, :n],
                c0=X0s[i, n:],
                p=Ps[i],
                gains=Ds[i],
                options=options,
                label=labels[i] if labels is not None else f"run {i}",
                backend=backend,
                cache_dir=cache_dir,
            )
            for i in range(N)
        ]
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
    auxs = np.zeros((N, AUX_SIZE))
    infos = np.zeros((N, 4), dtype=np.int64)
    t_stops = np.zeros(N)
    integrate_batch = k.integrator(options.engine, options.explicit_method).integrate_batch
    args = (0.0, setup.t_final, X0s, Ps, Ds, setup.t_eval, *scalars(setup, options))

    def call() -> None:
        with np.errstate(all="ignore"):
            integrate_batch(
                *args, X_outs, U_outs, X_lasts, auxs, infos, t_stops, Rs, Ys, Es, Vs, Gs
            )

    _, interrupted = run_interruptible(call, auxs, setup.t_final, progress)
    shared = call_settings(setup, options)
    runs = [
        trajectory(
            setup,
            design,
            options,
            backend,
            RunOutput(
                label=labels[i] if labels is not None else f"run {i}",
                X0=X0s[i],
                p=Ps[i],
                d=Ds[i],
                X_out=X_outs[i],
                U_out=U_outs[i],
                X_last=X_lasts[i],
                aux=auxs[i],
                status=infos[i, 0],
                t_stop=t_stops[i],
                n_filled=infos[i, 1],
                nfev=infos[i, 2],
                nsteps=infos[i, 3],
                signals=(Rs[i], Ys[i], Es[i], Vs[i], Gs[i]),
            ),
            shared,
        )
        for i in range(N)
    ]
    if interrupted:
        stopped = sum(r.status == Status.INTERRUPTED for r in runs)
        raise SimulationInterrupted(
            f"simulate_batch interrupted: {stopped} of {N} runs stopped before t_final", runs
        )
    return runs
