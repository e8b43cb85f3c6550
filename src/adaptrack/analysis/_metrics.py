"""Tracking metrics of one closed-loop run (definitions in ``docs/metrics.md``)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .._errors import AnalysisError
from ..sim._trajectory import Status
from ._signals import check_grid, integral, integral_from, right_value

if TYPE_CHECKING:
    from ..sim._trajectory import Trajectory

__all__ = ["Metrics", "metrics"]


@dataclass(frozen=True, kw_only=True)
class Metrics:
    """Scalar summary of one run; see :func:`metrics` for every definition.

    All integrals are trapezoid integrals over the output grid, so they are
    time-weighted and correct on non-uniform grids. ``None`` marks a value
    that the run does not define (an RMS over a zero-length span, a settling
    time that never came, a parameter error without estimates).

    A run that stopped early (``complete`` False) is measured over the part that
    exists, up to ``t_stop``; with fewer than two distinct sample times nothing is
    measured (every error, effort and settling value None), so an empty window never
    reads as a perfect score.

    Attributes
    ----------
    rms_e1, rms_e1_tail : float or None
        RMS of e1 over the whole run and over its last ``tail_fraction`` of time.
    max_abs_e1, max_abs_e1_tail : float or None
        Largest ``|e1|`` over the run and over the tail window.
    iae, ise : float or None
        ``int |e1| dt`` and ``int e1^2 dt`` over the run.
    settling_time : float or None
        First time after which ``|e1| <= settle_band * max_abs_e1`` for good; None for
        a run that did not finish (it did not stay anywhere: it stopped).
    control_effort : float or None
        ``int ||u||_2^2 dt`` (squared Euclidean norm over the input channels).
    max_abs_u : float or None
        Largest ``|u_i|`` over time and channels.
    final_phat, true_p : list of float
        ``phat(T)`` (empty when the design is not adaptive) and the true p.
    final_parameter_error : float or None
        ``||phat(T) - p||_2``; None when phat is empty or not as long as p.
    status, status_reason : str
        The run's :class:`~adaptrack.sim._trajectory.Status` name and its reason.
    duration : float
        ``t_{N-1} - t_0``, the span every metric covers.
    tail_fraction, settle_band : float
        The window and band the tail and settling metrics were computed with.
    complete : bool
        Whether the run reached its final time (status OK).
    t_stop : float
        Where the run ended (its final time when complete).
    samples : int
        Number of stored samples the metrics were computed from.
    """

    rms_e1: float | None
    rms_e1_tail: float | None
    max_abs_e1: float | None
    max_abs_e1_tail: float | None
    iae: float | None
    ise: float | None
    settling_time: float | None
    control_effort: float | None
    max_abs_u: float | None
    final_phat: list[float]
    true_p: list[float]
    final_parameter_error: float | None
    status: str
    status_reason: str
    duration: float
    tail_fraction: float
    settle_band: float
    complete: bool
    t_stop: float
    samples: int

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict (floats, lists, str and None only).

        Returns
        -------
        dict
            One key per attribute, in declaration order.
        """
        return dataclasses.asdict(self)


def _check_fraction(name: str, value: float, *, closed_above: bool) -> float:
    value = float(value)
    upper_ok = value <= 1.0 if closed_above else value < 1.0
    if not (math.isfinite(value) and value > 0.0 and upper_ok):
        interval = "(0, 1]" if closed_above else "(0, 1)"
        raise AnalysisError(f"{name} must be in {interval}; got {value!r}")
    return value


def _settling_time(t: np.ndarray, a: np.ndarray, band: float) -> float | None:
    """Last exit of the piecewise-linear ``|e1|`` from ``[0, band]``, or None."""
    outside = np.flatnonzero(a > band)
    if outside.size == 0:
        return float(t[0])
    k = int(outside[-1])
    if k == t.size - 1:
        return None
    # |e1| falls from a[k] > band to a[k+1] <= band: cross the band linearly
    w = (a[k] - band) / (a[k] - a[k + 1])
    return float(t[k] + w * (t[k + 1] - t[k]))


def metrics(traj: Trajectory, *, tail_fraction: float = 0.2, settle_band: float = 0.02) -> Metrics:
    r"""Tracking, effort and estimation metrics of one run.

    Everything is computed on the stored grid ``t_0 <= ... <= t_{N-1} = T``
    (up to ``t_stop`` for a run that stopped early), with ``D = T - t_0``.
    Integrals are trapezoid rules (the integrand interpolated linearly between
    samples), so non-uniform grids and repeated time points (jumps) are handled.

    - ``rms_e1 = sqrt(int_{t_0}^{T} e1^2 dt / D)``.
    - ``rms_e1_tail``: the same over the **last tail_fraction of the time span**,
      ``[T - tail_fraction * D, T]`` (the last 20 % by default), divided by the
      window's length; the integrand is interpolated at the window start.
    - ``max_abs_e1`` (all samples); ``max_abs_e1_tail``: the largest ``|e1|`` of
      the piecewise-linear e1 on the window (samples inside it and the right
      limit at its start).
    - ``iae = int |e1| dt``, ``ise = int e1^2 dt``.
    - ``settling_time``: with ``b = settle_band * max_abs_e1``, the smallest
      time ``t_s`` such that the piecewise-linear ``|e1|`` stays ``<= b`` on
      ``[t_s, T]``: the last sample above ``b`` is found and the crossing to the
      next sample is interpolated linearly. It is ``t_0`` when no sample is above
      ``b`` and None when the last sample is (the run never settled). It is a
      time on the run's clock, not a duration since ``t_0``.
    - ``control_effort = int ||u(t)||_2^2 dt = int sum_i u_i(t)^2 dt``;
      ``max_abs_u = max_{t, i} |u_i(t)|``.
    - ``final_parameter_error = ||phat(T) - p||_2`` with p the true parameters.

    Parameters
    ----------
    traj : Trajectory
        The run; e1 is ``traj.e[:, 0]``.
    tail_fraction : float, default 0.2
        Fraction of the time span, in (0, 1], that forms the tail window.
    settle_band : float, default 0.02
        Band, relative to ``max_abs_e1``, in (0, 1), for the settling time.

    Returns
    -------
    Metrics
        ``None`` where undefined: every error, effort and settling value when
        ``D = 0`` (a single sample: a run that stopped before its second output
        time); the settling time of a run that did not finish; ``max_abs_u`` when the
        plant has no inputs; the parameter error when phat is empty (a non-adaptive
        design) or differs in length from p. ``complete``, ``t_stop`` and ``samples``
        say how much of the run the values cover.

    Raises
    ------
    AnalysisError
        When ``tail_fraction`` or ``settle_band`` is out of range, the run has no
        samples or no error signal, or its time grid decreases.

    Examples
    --------
    >>> import numpy as np
    >>> from adaptrack.sim._trajectory import Status, Trajectory
    >>> t = np.linspace(0.0, 2 * np.pi, 2001)
    >>> z = np.zeros((t.size, 0))
    >>> traj = Trajectory(
    ...     t=t, x=z, c=z, u=np.ones((t.size, 1)), y=z, y_d=z, r=z,
    ...     e=np.sin(t)[:, None], phat=z, V=None, guard=np.ones_like(t),
    ...     status=Status.OK, reason="", t_stop=t[-1], state_names=(), input_names=("u",),
    ...     output_names=(), controller_names=(), parameter_names=(), true_parameters=(),
    ... )
    >>> m = metrics(traj)
    >>> round(m.rms_e1 ** 2, 12), round(m.control_effort / (2 * np.pi), 12)
    (0.5, 1.0)
    """
    tail_fraction = _check_fraction("tail_fraction", tail_fraction, closed_above=True)
    settle_band = _check_fraction("settle_band", settle_band, closed_above=False)
    t = check_grid(traj.t)
    if t.size == 0:
        raise AnalysisError("the run has no samples (t is empty); nothing to measure")
    e = np.asarray(traj.e, dtype=float)
    if e.ndim != 2 or e.shape[1] == 0 or e.shape[0] != t.size:
        raise AnalysisError(
            f"the run has no tracking error e1: e has shape {e.shape} for {t.size} time "
            "points; expected (N, ne) with ne >= 1"
        )
    e1 = e[:, 0]
    n = t.size
    duration = float(t[-1] - t[0])
    complete = Status(traj.status) == Status.OK
    phat = np.asarray(traj.phat, dtype=float).reshape(n, -1)
    final_phat = [float(v) for v in phat[-1]]
    true_p = [float(v) for v in traj.true_parameters]
    if final_phat and len(final_phat) == len(true_p):
        p_error: float | None = float(np.linalg.norm(np.subtract(final_phat, true_p)))
    else:
        p_error = None
    common: dict[str, Any] = dict(
        final_phat=final_phat,
        true_p=true_p,
        final_parameter_error=p_error,
        status=Status(traj.status).name,
        status_reason=str(traj.reason),
        duration=duration,
        tail_fraction=tail_fraction,
        settle_band=settle_band,
        complete=complete,
        t_stop=float(traj.t_stop),
        samples=int(n),
    )
    if not duration > 0:
        # one sample (or one time): no window, no integral, no settling: nothing measured
        return Metrics(
            rms_e1=None,
            rms_e1_tail=None,
            max_abs_e1=None,
            max_abs_e1_tail=None,
            iae=None,
            ise=None,
            settling_time=None,
            control_effort=None,
            max_abs_u=None,
            **common,
        )
    a = np.abs(e1)
    e1_sq = e1 * e1

    ise = integral(t, e1_sq)
    rms = math.sqrt(ise / duration)
    max_abs = float(np.max(a))

    t_a = float(t[-1]) - tail_fraction * duration
    window = float(t[-1]) - t_a
    rms_tail = math.sqrt(integral_from(t, e1_sq, t_a) / window)
    inside = a[t > t_a]
    at_start = abs(right_value(t, e1, t_a))
    max_tail = float(max(at_start, np.max(inside))) if inside.size else at_start

    settling = _settling_time(t, a, settle_band * max_abs) if complete else None

    u = np.asarray(traj.u, dtype=float).reshape(n, -1)
    effort = integral(t, np.sum(u * u, axis=1))
    max_u = float(np.max(np.abs(u))) if u.size else None

    return Metrics(
        rms_e1=rms,
        rms_e1_tail=rms_tail,
        max_abs_e1=max_abs,
        max_abs_e1_tail=max_tail,
        iae=integral(t, a),
        ise=ise,
        settling_time=settling,
        control_effort=effort,
        max_abs_u=max_u,
        **common,
    )
