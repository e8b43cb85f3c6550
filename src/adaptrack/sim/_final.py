"""Runs that keep only their final state and metrics (``SimOptions(output="final")``).

:class:`RunSummary` is what such a run returns; :func:`run_final` runs a batch of
them. The compiled batch (``adaptrack/codegen/_templates/final.py``) integrates the
runs of each thread into one grid block of that thread's, evaluates the signals
there and reduces them to the metrics in the thread, so N runs need W grids (W
threads), not N, and no per-run arrays cross into Python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ._assemble import METHODS, labels_of
from ._interrupt import AUX_SIZE, ProgressHook, run_interruptible
from ._options import SimOptions
from ._reasons import stop_reason
from ._setup import RunSetup, cached, check_memory, scalars
from ._trajectory import Status

if TYPE_CHECKING:
    from ..synthesis._design import Design

__all__ = ["METRIC_NAMES", "TAIL_FRACTION", "RunSummary", "run_final"]

#: the metrics computed in the loop, in the order of the compiled rows
METRIC_NAMES = (
    "rms_e1",
    "rms_e1_tail",
    "max_abs_e1",
    "max_abs_e1_tail",
    "iae",
    "ise",
    "control_effort",
    "max_abs_u",
    "min_abs_guard",
    "lyapunov_rise",
)
#: the tail window of ``rms_e1_tail`` and ``max_abs_e1_tail``: the last 20 % of the span
#: (``adaptrack.analysis.metrics``'s default and the scenarios' value)
TAIL_FRACTION = 0.2


@dataclass(frozen=True, kw_only=True)
class RunSummary:
    """One run of ``output="final"``: its final state, how it ended, and its metrics.

    Attributes
    ----------
    label : str
        The run's label.
    status, reason, t_stop : Status, str, float
        How and where the run ended (as :class:`Trajectory`).
    x, c, phat : numpy.ndarray
        Plant state, controller state and estimates at ``t_stop``.
    metrics : dict of str to float or None
        On the output grid points reached, with the definitions of
        ``adaptrack.analysis.metrics`` (tail window ``TAIL_FRACTION``): ``rms_e1``,
        ``rms_e1_tail``, ``max_abs_e1``, ``max_abs_e1_tail``, ``iae``, ``ise``,
        ``control_effort``, ``max_abs_u``; ``min_abs_guard`` (the smallest |guard|,
        e.g. |beta_hat|); ``lyapunov_rise``, the Lyapunov check's rise statistic
        ``max_j (V(t_j) - min_{i<j} V(t_i))^+`` (None without a Lyapunov function).
        None where undefined (fewer than two grid times).
    samples : int
        Grid points the metrics cover.
    nfev, nsteps : int
        Solver work.
    settings : dict
        The options, the method and the run's x0, phat0, p and gains.
    state_names, parameter_names : tuple of str
        The names of the entries of ``x`` and of the true parameters (``phat``'s, when
        as many).

    Examples
    --------
    >>> RunSummary.__dataclass_fields__["metrics"].type
    'dict[str, float | None]'
    """

    label: str
    status: Status
    reason: str
    t_stop: float
    x: np.ndarray
    c: np.ndarray
    phat: np.ndarray
    metrics: dict[str, float | None]
    samples: int
    nfev: int
    nsteps: int
    settings: dict[str, Any] = field(repr=False)
    state_names: tuple[str, ...] = ()
    parameter_names: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        """True when the run reached its final time."""
        return self.status == Status.OK


def _threads(n_runs: int) -> int:
    try:
        import numba

        threads = int(numba.get_num_threads())
    except ImportError:  # pragma: no cover - the numpy backend without numba
        threads = 1
    return max(1, min(threads, n_runs))


def run_final(
    setup: RunSetup,
    design: Design,
    options: SimOptions,
    backend: str,
    X0s: np.ndarray,
    Ps: np.ndarray,
    Ds: np.ndarray,
    labels: list[str],
    progress: ProgressHook | None,
) -> tuple[list[RunSummary], bool]:
    """N runs keeping their final states and in-loop metrics: (summaries, interrupted).

    Parameters
    ----------
    setup, design, options, backend
        The call's resolved arguments.
    X0s, Ps, Ds
        (N, .) initial closed-loop states, true parameters, gains.
    labels
        One label per run.
    progress
        The progress hook (see :func:`adaptrack.sim.simulate`).
    """
    k = setup.kernels
    N = X0s.shape[0]
    W = _threads(N) if backend == "numba" else 1
    check_memory(setup, W, options)
    nt = setup.t_eval.size
    # one block per thread, first touched by that thread
    X_outs = np.empty((W, nt, k.n_closed_loop))
    U_outs = np.empty((W, nt, k.n_inputs))
    Rs = np.empty((W, nt, k.n_reference))
    Ys = np.empty((W, nt, k.n_outputs))
    Es = np.empty((W, nt, k.n_error))
    Vs = np.empty((W, nt))
    Gs = np.empty((W, nt))
    scratch = np.empty((W, 2, nt))
    X_lasts = np.empty((N, k.n_closed_loop))
    auxs = np.zeros((N, AUX_SIZE))
    infos = np.zeros((N, 4), dtype=np.int64)
    t_stops = np.zeros(N)
    Ms = np.empty((N, len(METRIC_NAMES)))
    batch = k.integrator(options.engine, options.explicit_method).integrate_batch_final
    args = (0.0, setup.t_final, X0s, Ps, Ds, setup.t_eval, *scalars(setup, options))

    def call() -> None:
        with np.errstate(all="ignore"):
            batch(*args, X_outs, U_outs, X_lasts, auxs, infos, t_stops, Rs, Ys, Es, Vs, Gs,
                  TAIL_FRACTION, scratch, Ms)  # fmt: skip

    _, interrupted = run_interruptible(call, auxs, setup.t_final, progress)
    names = labels_of(design, setup.plant)
    base = cached("options", (options,), options.as_dict)
    n = k.n_states
    lo, hi = design.estimate_slice
    out = []
    for i in range(N):
        status = Status(int(infos[i, 0]))
        nf = int(infos[i, 1])
        t_stop = float(setup.t_eval[nf - 1]) if status == Status.OK and nf else float(t_stops[i])
        values = {
            name: (float(v) if math.isfinite(v) or math.isinf(v) else None)
            for name, v in zip(METRIC_NAMES, Ms[i], strict=True)
        }
        if not k.has_lyapunov:
            values["lyapunov_rise"] = None
        if k.n_inputs == 0:
            values["max_abs_u"] = None
        X_last = X_lasts[i]
        reason = stop_reason(
            status,
            t_stop,
            auxs[i],
            options,
            design=design,
            names=names,
            X_last=X_last,
            stop_names=setup.stop_names,
            n_domain=setup.n_domain,
        )
        settings = {
            **base,
            "method": METHODS[options.explicit_method],
            "t_final": setup.t_final,
            "n_eval": int(nt),
            "x0": tuple(float(v) for v in X0s[i, :n]),
            "phat0": tuple(float(v) for v in X0s[i, n + lo : n + hi]),
            "p": {s: float(v) for s, v in zip(names["parameters"], Ps[i], strict=True)},
            "gains": {s: float(v) for s, v in zip(names["gains"], Ds[i], strict=True)},
            "reference": setup.reference_text,
            "backend": backend,
            "kernel_key": k.key,
        }
        out.append(
            RunSummary(
                label=labels[i],
                status=status,
                reason=reason,
                t_stop=t_stop,
                x=X_last[:n].copy(),
                c=X_last[n:].copy(),
                phat=X_last[n + lo : n + hi].copy(),
                metrics=values,
                samples=nf,
                nfev=int(infos[i, 2]),
                nsteps=int(infos[i, 3]),
                settings=settings,
                state_names=tuple(names["states"]),
                parameter_names=tuple(names["parameters"]),
            )
        )
    return out, interrupted
