"""Signals derived from a run's states and the extra metrics claim checks read.

Beside the :class:`~adaptrack.analysis.Metrics` of e1, a claim may read the tail
metrics of every error component, the largest value of each signal, the augmented
and prediction errors of Algorithm IV, how often e1 changes sign in the tail, and
the parameter error relative to the true values (``docs/metrics.md``). Like the
metrics, nothing is measured from fewer than two sample times: a run that stopped
before its second output time gets None, never a perfect 0.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np

from ._metrics import Metrics, metrics

if TYPE_CHECKING:
    from ..sim._trajectory import Trajectory

__all__ = ["derived_signal", "extra_metrics"]


def derived_signal(traj: Trajectory, name: str) -> tuple[np.ndarray, np.ndarray] | None:
    """``(t, |s(t)|)`` (Euclidean norm over components) of a signal derived from a run.

    Parameters
    ----------
    traj : Trajectory
        The run.
    name : str
        ``"epsilon"`` and ``"xi"``: the augmented error (4.3.12) and the prediction
        error (4.3.17) of an ``augmented_error`` run, ``Sigma phat - w`` and
        ``e - s + eta - epsilon`` from the saved controller states; ``"phat_dot"``: the
        rate of the estimates, by second-order differences on the output grid
        (``numpy.gradient``); ``"e"``: the tracking error vector; ``"c:<name>"``: one
        controller state, by its name in ``traj.controller_names``.

    Returns
    -------
    tuple of numpy.ndarray, or None
        None when the run does not have the signal (epsilon of an mrac run, phat_dot
        of a non-adaptive run or of a single sample).

    Examples
    --------
    >>> from adaptrack.sim._trajectory import Status, Trajectory
    >>> t = np.linspace(0.0, 1.0, 5)
    >>> z = np.zeros((5, 0))
    >>> traj = Trajectory(
    ...     t=t, x=z, c=z, u=z, y=z, y_d=z, r=z, e=np.column_stack([3 * t, 4 * t]), phat=z,
    ...     V=None, guard=np.ones(5), status=Status.OK, reason="", t_stop=1.0,
    ...     state_names=(), input_names=(), output_names=(), controller_names=(),
    ...     parameter_names=(), true_parameters=(),
    ... )
    >>> derived_signal(traj, "e")[1].tolist()  # |(3t, 4t)| = 5t
    [0.0, 1.25, 2.5, 3.75, 5.0]
    >>> derived_signal(traj, "phat_dot") is None
    True
    """
    from ..synthesis import SynthesisError, method

    t = np.asarray(traj.t, dtype=float)
    e = np.asarray(traj.e, dtype=float).reshape(t.size, -1)
    c = np.asarray(traj.c, dtype=float).reshape(t.size, -1)
    phat = np.asarray(traj.phat, dtype=float).reshape(t.size, -1)
    # the signals a method derives from its saved states (registry's Method.signals)
    try:
        derived = method(traj.design).signals.get(name)
    except SynthesisError:  # a Design made by hand, of no registered method
        derived = None
    if derived is not None:
        values = derived(c, e, phat.shape[1])
        return None if values is None else (t, np.linalg.norm(values, axis=1))
    if name in ("epsilon", "xi"):
        return None
    if name == "phat_dot":
        if phat.shape[1] == 0 or t.size < 2:
            return None
        return t, np.linalg.norm(np.gradient(phat, t, axis=0), axis=1)
    if name == "e":
        return t, np.linalg.norm(e, axis=1)
    if name.startswith("c:"):
        names = list(traj.controller_names)
        if name[2:] not in names:
            return None
        return t, np.abs(c[:, names.index(name[2:])])
    return None


def _tail(t: np.ndarray, fraction: float) -> np.ndarray:
    return t >= t[-1] - fraction * (t[-1] - t[0])


def _tail_sign_changes(t: np.ndarray, v: np.ndarray, fraction: float) -> int:
    """How often v changes sign in the tail window (exact zeros skipped): "oscillating"."""
    w = v[_tail(t, fraction)]
    w = w[w != 0]
    return int(np.count_nonzero(np.signbit(w[1:]) != np.signbit(w[:-1])))


def extra_metrics(traj: Trajectory, m: Metrics, *, tail_fraction: float = 0.2) -> dict[str, Any]:
    """The metrics beyond :class:`Metrics` that claim checks may read, by name.

    Parameters
    ----------
    traj : Trajectory
        The run.
    m : Metrics
        ``metrics(traj, tail_fraction=tail_fraction)`` (for the estimates and status).
    tail_fraction : float, default 0.2
        The tail window, as for :func:`metrics`.

    Returns
    -------
    dict
        ``rms_e<i>``, ``rms_e<i>_tail``, ``max_abs_e<i>``, ``max_abs_e<i>_tail`` for the
        error components i >= 2; ``max_abs_<s>`` for s in x, u, phat, e, y;
        ``max_abs_x_tail``; ``e1_tail_sign_changes``; ``max_abs_epsilon(_tail)``,
        ``max_abs_xi(_tail)`` (None unless Algorithm IV); ``max_rel_parameter_error``
        (``max_i |phat_i(T) - p_i| / |p_i|``); ``final_phat``, ``true_p``. Every
        measured value is None when the run has fewer than two sample times.

    Examples
    --------
    >>> from adaptrack.sim._trajectory import Status, Trajectory
    >>> t = np.linspace(0.0, 10.0, 1001)
    >>> z = np.zeros((t.size, 0))
    >>> traj = Trajectory(
    ...     t=t, x=np.column_stack([np.sin(t)]), c=z, u=z, y=z, y_d=z, r=z,
    ...     e=np.column_stack([np.sin(t), 2 * np.cos(t)]), phat=z, V=None,
    ...     guard=np.ones(t.size), status=Status.OK, reason="", t_stop=10.0,
    ...     state_names=("x1",), input_names=(), output_names=(), controller_names=(),
    ...     parameter_names=(), true_parameters=(),
    ... )
    >>> x = extra_metrics(traj, metrics(traj))
    >>> round(x["max_abs_e2"], 6), x["e1_tail_sign_changes"]  # sin crosses 0 at 2 pi in [8, 10]
    (2.0, 1)
    """
    out: dict[str, Any] = {}
    t = np.asarray(traj.t, dtype=float)
    measured = t.size >= 2 and t[-1] > t[0]
    for name in ("epsilon", "xi"):
        sig = derived_signal(traj, name) if measured else None
        out[f"max_abs_{name}"] = float(np.max(sig[1])) if sig else None
        out[f"max_abs_{name}_tail"] = (
            float(np.max(sig[1][_tail(sig[0], tail_fraction)])) if sig else None
        )
    e = np.asarray(traj.e, dtype=float)
    for i in range(1, e.shape[1] if e.ndim == 2 else 0):
        mi = metrics(dataclasses.replace(traj, e=e[:, i : i + 1]), tail_fraction=tail_fraction)
        for key in ("rms_e1", "rms_e1_tail", "max_abs_e1", "max_abs_e1_tail"):
            out[key.replace("e1", f"e{i + 1}")] = getattr(mi, key)
    for name in ("x", "u", "phat", "e", "y"):
        arr = np.asarray(getattr(traj, name), dtype=float)
        out[f"max_abs_{name}"] = float(np.max(np.abs(arr))) if arr.size and measured else None
    x = np.asarray(traj.x, dtype=float)
    if measured and x.size:
        peak = np.max(np.abs(x.reshape(t.size, -1)), axis=1)
        out["max_abs_x_tail"] = float(np.max(peak[_tail(t, tail_fraction)]))
        out["e1_tail_sign_changes"] = _tail_sign_changes(
            t, e[:, 0] if e.ndim == 2 else e, tail_fraction
        )
    else:
        out["max_abs_x_tail"] = out["e1_tail_sign_changes"] = None
    p, ph = np.asarray(m.true_p), np.asarray(m.final_phat)
    if ph.size and ph.size == p.size:
        out["max_rel_parameter_error"] = float(
            np.max(np.abs(ph - p) / np.maximum(np.abs(p), 1e-300))
        )
    else:
        out["max_rel_parameter_error"] = None
    out["final_phat"], out["true_p"] = m.final_phat, m.true_p
    return out
