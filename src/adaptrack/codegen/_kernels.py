"""The compiled functions of one closed loop: :class:`Kernels` and its two engines."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ._engine import METHODS
from ._printer import CodegenError

__all__ = ["ENGINES", "Integrator", "Kernels"]

#: the step-loop engines (``SimOptions(engine=...)``)
ENGINES = ("generic", "specialized")


@dataclass(frozen=True, kw_only=True)
class Integrator:
    """One engine's closed-loop integrator (the signatures of ``_templates/specialized.py``).

    Parameters
    ----------
    integrate
        ``integrate(t0, t_final, X0, p, d, t_eval, rtol, atol, max_step, first_step,
        Ts, u_min, u_max, state_bound, guard_min, max_steps, X_out, U_out, X_last,
        aux) -> (status, t_stop, n_filled, nfev, nsteps)``: one run.
    integrate_batch
        The same with per-run leading dimensions, plus ``infos, t_stops, Rs, Ys, Es,
        Vs, Gs`` (N runs in parallel, their signals evaluated in the threads).
    integrate_batch_final
        The final-state batch: as ``integrate_batch`` with one grid block per thread,
        plus ``tail_fraction, scratch, Ms`` (the runs' metrics).
    evaluate
        ``evaluate(t, X, p, d, R, Y, E, V, G)``: the signals on a grid.

    Examples
    --------
    >>> import numpy as np, sympy as sp
    >>> from adaptrack import Plant
    >>> from adaptrack.codegen import compile_kernels
    >>> from adaptrack.synthesis._design import Design
    >>> x, u = sp.symbols("x u", real=True)
    >>> plant = Plant(name="int", states=(x,), inputs=(u,), rhs=(u,), outputs=(x,))
    >>> design = Design(method="p", plant=plant, controller_states=(), controller_init=(),
    ...     reference_symbols=(), reference_orders=(), gain_symbols=(), gain_values=(),
    ...     control=sp.ImmutableMatrix([-x]), controller_rhs=sp.ImmutableMatrix(0, 1, []),
    ...     error=sp.ImmutableMatrix([x]), lyapunov=x**2, guard=sp.Integer(1))
    >>> k = compile_kernels(design, reference=sp.ImmutableMatrix(0, 1, []), backend="numpy")
    >>> t = np.array([0.0, 1.0]); X = np.array([[1.0], [0.5]]); V = np.empty(2)
    >>> k.integrator("generic").evaluate(t, X, np.empty(0), np.empty(0), np.empty((2, 0)),
    ...     np.empty((2, 1)), np.empty((2, 1)), V, np.empty(2)); V.tolist()
    [1.0, 0.25]
    """

    integrate: Callable[..., Any] = field(repr=False)
    integrate_batch: Callable[..., Any] = field(repr=False)
    evaluate: Callable[..., Any] = field(repr=False)
    integrate_batch_final: Callable[..., Any] = field(repr=False)


@dataclass(frozen=True, kw_only=True)
class Kernels:
    """Compiled numeric functions of one closed loop (``adaptrack.codegen._specs``).

    Parameters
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
    n_stops
        Number of stop functions (model domain, then user events).
    has_lyapunov, has_disturbance, reference_is_callable
        What the design and the call supplied.
    n_expressions, n_subexpressions
        Expressions compiled and common subexpressions CSE found (numba backend).
    reference, disturbance, plant_rhs, control, controller_rhs, error, lyapunov, guard, output
        The kernels, with the signatures of ``adaptrack.codegen._specs``.
    stops
        ``stops(t, x, out_s)``: the stop functions.
    integrate, integrate_batch, evaluate
        The generic engine (:class:`Integrator`): one compiled step loop for every
        design, calling this design's functions through first-class function pointers.
    integrate_specialized, integrate_batch_specialized, evaluate_specialized
        The same signatures, the specialized engine: the step loop compiled for this
        design with its functions inlined (~4 s more compilation per design, ~10 %
        faster per run; ``SimOptions(engine="specialized")``).
    integrate_dop853, integrate_batch_dop853
        The generic engine's DOP853 step loop (``SimOptions(method="DOP853")``), the
        signatures of ``integrate`` and ``integrate_batch``; compiled on first use.
    integrate_dop853_specialized, integrate_batch_dop853_specialized
        The same, the specialized engine.
    integrate_batch_final, integrate_batch_final_dop853
    integrate_batch_final_specialized, integrate_batch_final_dop853_specialized
        The batches of final states and metrics (``SimOptions(output="final")``), per
        method and engine: ``integrate_batch``'s arguments with one grid block per
        thread, plus ``tail_fraction, scratch, Ms`` (``_templates/final.py``).

    Examples
    --------
    >>> from adaptrack.codegen import Kernels
    >>> Kernels.integrator.__doc__.splitlines()[0]
    'The integrator of one engine: ``"generic"`` or ``"specialized"``.'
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
    n_stops: int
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
    stops: Callable[..., Any] = field(repr=False)
    integrate: Callable[..., Any] = field(repr=False)
    integrate_batch: Callable[..., Any] = field(repr=False)
    evaluate: Callable[..., Any] = field(repr=False)
    integrate_specialized: Callable[..., Any] = field(repr=False)
    integrate_batch_specialized: Callable[..., Any] = field(repr=False)
    evaluate_specialized: Callable[..., Any] = field(repr=False)
    integrate_dop853: Callable[..., Any] = field(repr=False)
    integrate_batch_dop853: Callable[..., Any] = field(repr=False)
    integrate_dop853_specialized: Callable[..., Any] = field(repr=False)
    integrate_batch_dop853_specialized: Callable[..., Any] = field(repr=False)
    integrate_batch_final: Callable[..., Any] = field(repr=False)
    integrate_batch_final_dop853: Callable[..., Any] = field(repr=False)
    integrate_batch_final_specialized: Callable[..., Any] = field(repr=False)
    integrate_batch_final_dop853_specialized: Callable[..., Any] = field(repr=False)

    @property
    def n_closed_loop(self) -> int:
        """Size of the closed-loop state ``X = [x, c]``."""
        return self.n_states + self.n_controller

    def integrator(self, engine: str, method: str = "RK45") -> Integrator:
        """The integrator of one engine: ``"generic"`` or ``"specialized"``.

        Parameters
        ----------
        engine
            One of :data:`ENGINES`.
        method
            One of ``METHODS``: ``"RK45"`` (default) or ``"DOP853"``.

        Raises
        ------
        CodegenError
            For another engine or method name.
        """
        if method not in METHODS:
            raise CodegenError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
        d8 = method == "DOP853"
        if engine == "generic":
            return Integrator(
                integrate=self.integrate_dop853 if d8 else self.integrate,
                integrate_batch=self.integrate_batch_dop853 if d8 else self.integrate_batch,
                evaluate=self.evaluate,
                integrate_batch_final=(
                    self.integrate_batch_final_dop853 if d8 else self.integrate_batch_final
                ),
            )
        if engine == "specialized":
            return Integrator(
                integrate=self.integrate_dop853_specialized if d8 else self.integrate_specialized,
                integrate_batch=(
                    self.integrate_batch_dop853_specialized
                    if d8
                    else self.integrate_batch_specialized
                ),
                evaluate=self.evaluate_specialized,
                integrate_batch_final=(
                    self.integrate_batch_final_dop853_specialized
                    if d8
                    else self.integrate_batch_final_specialized
                ),
            )
        raise CodegenError(f"engine must be one of {', '.join(ENGINES)}; got {engine!r}")
