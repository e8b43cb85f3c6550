"""The one-line reason of a run that stopped early (:func:`stop_reason`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ._options import SimOptions
from ._trajectory import Status

if TYPE_CHECKING:
    from ..synthesis._design import Design

__all__ = ["step_limiter", "stop_reason", "zero_dynamics_states"]

# plant states listed in a reason; more are summarised by the largest
_STATES_SHOWN = 6
#: steps of each probe of :func:`step_limiter` (compiled: microseconds each)
_PROBE_STEPS = 64
#: a probe's mean step must grow this much, and this much more than any other entry's,
#: for its entry to be named the limiter (in a stiff coupled loop the fast entry, left
#: out, soon disturbs the others: its gain is modest, ~1.15 on the test loop, the others' 1)
_PROBE_GAIN, _PROBE_LEAD = 1.1, 1.05


def zero_dynamics_states(design: Design) -> tuple[str, ...]:
    """Names of the design's zero-dynamics coordinates z2 (empty for most methods).

    From ``Design.zero_dynamics`` (the complementary coordinates a method with
    zero dynamics records), so the simulator reads no method-specific option.
    """
    return tuple(str(z) for z in design.zero_dynamics)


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
    if name in zero_dynamics_states(design):
        text += ", a zero-dynamics coordinate z2: the zero dynamics diverged"
    return text + ")"


def _state_at_stop(states: Sequence[str], X_last: np.ndarray) -> str:
    """`` (state at the stop: x1 = ..., x2 = ...)``, the plant states by name."""
    n = len(states)
    if n == 0:
        return ""
    shown = [f"{states[i]} = {float(X_last[i]):.4g}" for i in range(min(n, _STATES_SHOWN))]
    if n > _STATES_SHOWN:
        i = int(np.nanargmax(np.abs(X_last[:n]))) if np.any(np.isfinite(X_last[:n])) else 0
        shown.append(f"...; largest {states[i]} = {float(X_last[i]):.4g}")
    return " (state at the stop: " + ", ".join(shown) + ")"


def step_limiter(
    setup: Any, options: SimOptions, names: dict[str, Any], X_last: np.ndarray, p: Any, d: Any,
    t_stop: float, h: float,
) -> str:  # fmt: skip
    """``; the steps were held small by <entry> ...``: which entry limited the step size.

    The compiled loop does not export its error estimate per component, so this asks
    the loop itself: from the state at the stop it takes ``_PROBE_STEPS`` steps once as
    the run did and once per closed-loop entry with only that entry's ``atol`` made
    huge (its error then no longer counts). The entry without which the mean step
    grows most (at least ``_PROBE_GAIN`` times, and ``_PROBE_LEAD`` times more than
    without any other) is the one whose error, or whose stability in a stiff loop,
    kept the steps small. Empty when no single entry stands out, or for the implicit
    methods (SciPy's, not probed).

    Parameters
    ----------
    setup
        The run's ``RunSetup`` (kernels, span, tolerances).
    options
        The run's options.
    names
        The run's names (``states``, ``controller``).
    X_last, p, d
        The closed-loop state at the stop, the true parameters and the gains.
    t_stop, h
        The time of the stop and the step size there (the probes' first step).
    """
    from ._interrupt import AUX_SIZE
    from ._setup import kernel_array, scalars
    from ._stiff import STIFF_METHODS

    entries = [*names["states"], *names["controller"]]
    if options.method in STIFF_METHODS or len(entries) != X_last.size or not t_stop < setup.t_final:
        return ""
    integrate = setup.kernels.integrator(options.engine, options.explicit_method).integrate
    rtol, atol, max_step, _, *rest = scalars(setup, options)
    first = h if math.isfinite(h) and h > 0 else 0.0
    X0 = kernel_array(X_last)
    t_eval = np.array([t_stop])

    def mean_step(tol: np.ndarray) -> float:
        X_out = np.empty((1, X0.size))
        U_out = np.empty((1, setup.kernels.n_inputs))
        aux = np.zeros(AUX_SIZE)
        with np.errstate(all="ignore"):
            _, t_end, _, _, steps = integrate(
                t_stop, setup.t_final, X0, p, d, t_eval, rtol, tol, max_step, first,
                *rest[:-1], _PROBE_STEPS, X_out, U_out, np.empty(X0.size), aux,
            )  # fmt: skip
        return (float(t_end) - t_stop) / steps if steps else 0.0

    base = mean_step(kernel_array(atol))
    if not base > 0:
        return ""
    gains = []
    for i in range(X0.size):
        loose = np.array(atol, dtype=float)
        loose[i] = 1e300
        gains.append(mean_step(kernel_array(loose)) / base)
    order = np.argsort(gains)[::-1]
    i = int(order[0])
    runner_up = gains[int(order[1])] if len(gains) > 1 else 1.0
    if not (gains[i] >= _PROBE_GAIN and gains[i] >= _PROBE_LEAD * runner_up):
        return ""
    return (
        f"; the steps were held small mostly by {entries[i]} (with its error left out, the "
        f"mean step from the stop grows {gains[i]:.3g} times): raise max_steps, loosen "
        f"{entries[i]}'s atol, or, where {entries[i]} is fast (high gain), lower that gain"
    )


def stop_reason(
    status: Status,
    t_stop: float,
    aux: np.ndarray,
    options: SimOptions,
    *,
    design: Design,
    names: dict[str, Any],
    X_last: np.ndarray,
    stop_names: Sequence[str],
    n_domain: int,
) -> str:
    """One line: what stopped the run, when, the values involved and the state there.

    Parameters
    ----------
    status
        How the run ended (empty reason for OK).
    t_stop
        Time of the stop.
    aux
        The integrator's aux slots: last step, offending value, previous guard (or
        the stop function's index), time of the previous step.
    options
        The run's options (bounds and tolerances quoted in the reason).
    design, names, X_last
        The design, the run's names (``states``, ``controller``) and the closed-loop
        state at the stop, to name the state.
    stop_names, n_domain
        The stop functions' names, the first ``n_domain`` of them the model's domain.
    """
    h, value, previous, t_old = (float(v) for v in aux[:4])
    if status == Status.OK:
        return ""
    state = _state_at_stop(names["states"], X_last)
    if status == Status.STATE_BOUND:
        return (
            f"state norm {value:.3g} exceeded bound {options.state_bound:g} at "
            f"t = {t_stop:.9g}{_largest_watched(design, names, X_last)}"
        )
    if status == Status.EVENT:
        k = int(previous)
        if k < n_domain:
            return (
                f"the state left the model's domain at t = {t_stop:.9g}: {stop_names[k]} no "
                f"longer holds (the expression is {value:.3g}){state}"
            )
        return f"stop event {stop_names[k]} at t = {t_stop:.9g} (value {value:.3g}){state}"
    if status == Status.SINGULAR:
        if abs(value) < options.guard_min:
            return (
                f"|guard| = {abs(value):.3g} fell below guard_min = {options.guard_min:g} "
                f"at t = {t_stop:.9g}{state}"
            )
        return (
            f"guard changed sign from {previous:.3g} at t = {t_old:.9g} to {value:.3g} at "
            f"t = {t_stop:.9g} (it crossed zero){state}"
        )
    if status == Status.NON_FINITE:
        if math.isfinite(value) and value > 0:
            return (
                f"a NaN/inf in the closed-loop derivative after t = {t_stop:.9g}: steps "
                f"shrunk to {h:.3g} (minimum {value:.3g}) without avoiding it{state}"
            )
        if not math.isfinite(value) and value != 0:
            return f"the guard evaluated to {value} at t = {t_stop:.9g}{state}"
        return f"a NaN/inf in the closed-loop derivative at t = {t_stop:.9g}{state}"
    if status == Status.STEP_TOO_SMALL:
        return (
            f"step size {h:.3g} fell below the minimum {value:.3g} at t = {t_stop:.9g} "
            f"(rtol = {options.rtol:g}, atol = {options.atol}){state}: the closed loop is "
            "probably stiff (high gain: large poles, adaptation gain or P1); lower the gains, "
            "loosen rtol/atol, or sample the control (SimOptions(Ts=...))"
        )
    if status == Status.INTERRUPTED:
        return f"interrupted at t = {t_stop:.9g} (Ctrl-C or a progress hook asked the run to stop)"
    return f"the step budget max_steps = {options.max_steps} was used up at t = {t_stop:.9g}"
