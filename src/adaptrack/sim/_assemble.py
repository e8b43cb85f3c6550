"""From the integrator's output arrays to a :class:`Trajectory` (:func:`trajectory`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from ._options import SimOptions
from ._reasons import step_limiter, stop_reason
from ._setup import RunSetup, cached, kernel_array
from ._trajectory import Status, Trajectory

if TYPE_CHECKING:
    from ..model import Plant
    from ..synthesis._design import Design

__all__ = ["METHODS", "RunOutput", "call_settings", "labels_of", "trajectory"]

#: the settings' description of each integration method (``SimOptions.method``)
METHODS = {
    "RK45": "RK45 (Dormand-Prince 5(4), scipy.integrate.RK45 step control)",
    "DOP853": "DOP853 (Dormand-Prince 8(5,3), scipy.integrate.DOP853 step control)",
}


@dataclass(frozen=True, kw_only=True)
class RunOutput:
    """What the integrator returned for one run (arrays may be rows of a batch's blocks).

    ``X0``, ``p``, ``d``: its initial closed-loop state, true parameters and gains;
    ``X_out``, ``U_out``: the grid rows it filled (the first ``n_filled``);
    ``X_last``: the state at the stop; ``aux``: the reason slots; ``signals``:
    (R, Y, E, V, G) when already evaluated (a batch), else None.
    """

    label: str
    X0: np.ndarray
    p: np.ndarray
    d: np.ndarray
    X_out: np.ndarray
    U_out: np.ndarray
    X_last: np.ndarray
    aux: np.ndarray
    status: int
    t_stop: float
    n_filled: int
    nfev: int
    nsteps: int
    signals: tuple[np.ndarray, ...] | None = None


def _names(symbols: Sequence[sp.Symbol]) -> tuple[str, ...]:
    return tuple(str(s) for s in symbols)


def labels_of(design: Design, plant: Plant) -> dict[str, Any]:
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

    return cached("labels", (design, plant), build)


def call_settings(setup: RunSetup, options: SimOptions) -> dict[str, Any]:
    """The settings every run of one call shares (the options, the method, the span, ...).

    Parameters
    ----------
    setup
        The call's resolved arguments.
    options
        The call's options.
    """
    return {
        **cached("options", (options,), options.as_dict),
        "method": METHODS[options.explicit_method],
        "t_final": setup.t_final,
        "n_eval": int(setup.t_eval.size),
    }


def trajectory(
    setup: RunSetup,
    design: Design,
    options: SimOptions,
    backend: str,
    run: RunOutput,
    shared: dict[str, Any] | None = None,
) -> Trajectory:
    """The Trajectory of one run (its signals evaluated here unless ``run.signals``).

    Parameters
    ----------
    setup
        The call's resolved arguments.
    design
        The controller.
    options
        The run's options.
    backend
        ``"numba"`` or ``"numpy"`` (recorded in the settings).
    run
        The integrator's output for this run.
    shared
        :func:`call_settings` of the call, when it has several runs (built once for
        all); None builds it here.
    """
    k = setup.kernels
    plant = setup.plant
    n = k.n_states
    nf = int(run.n_filled)
    t = setup.t_eval[:nf].copy()
    X = kernel_array(run.X_out[:nf])
    p, d, X0 = run.p, run.d, run.X0
    if run.signals is None:
        R = np.empty((nf, k.n_reference))
        Y = np.empty((nf, k.n_outputs))
        E = np.empty((nf, k.n_error))
        V = np.empty(nf)
        G = np.empty(nf)
        with np.errstate(all="ignore"):
            k.integrator(options.engine, options.explicit_method).evaluate(
                t, X, p, d, R, Y, E, V, G
            )
    else:
        R, Y, E, V, G = (a[:nf] for a in run.signals)
    status = Status(int(run.status))
    t_stop = float(run.t_stop)
    if status == Status.OK and nf:
        t_stop = float(t[-1])
    names = labels_of(design, plant)
    positions = names["positions"]
    lo, hi = design.estimate_slice
    c = X[:, n:]  # views of the run's own output block: no copies of a large batch
    # tolist(): the same Python floats as float() of each entry, in one call
    start = X0.tolist()
    true_parameters = p.tolist()
    settings = {
        **(call_settings(setup, options) if shared is None else shared),
        "x0": tuple(start[:n]),
        "c0": tuple(start[n:]),
        "phat0": tuple(start[n + lo : n + hi]),
        "p": dict(zip(names["parameters"], true_parameters, strict=True)),
        "gains": dict(zip(names["gains"], d.tolist(), strict=True)),
        "reference": setup.reference_text,
        "backend": backend,
        "kernel_key": k.key,
    }
    reason = stop_reason(
        status,
        t_stop,
        run.aux,
        options,
        design=design,
        names=names,
        X_last=run.X_last,
        stop_names=setup.stop_names,
        n_domain=setup.n_domain,
    )
    if status == Status.MAX_STEPS:
        reason += step_limiter(setup, options, names, run.X_last, p, d, t_stop, float(run.aux[0]))
    return Trajectory(
        t=t,
        x=X[:, :n],
        c=c,
        u=run.U_out[:nf],
        y=Y,
        y_d=R[:, positions] if len(positions) else np.empty((nf, 0)),
        r=R,
        e=E,
        phat=c[:, lo:hi],
        V=V if k.has_lyapunov else None,
        guard=G,
        status=status,
        reason=reason,
        t_stop=t_stop,
        state_names=names["states"],
        input_names=names["inputs"],
        output_names=names["outputs"],
        controller_names=names["controller"],
        parameter_names=names["parameters"],
        true_parameters=tuple(true_parameters),
        label=run.label,
        plant=plant.name,
        design=design.method,
        nfev=int(run.nfev),
        nsteps=int(run.nsteps),
        settings=settings,
    )
