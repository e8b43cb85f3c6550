r"""A starting adaptation gain from the scale of the update along a nominal run.

Every adaptive law here reads ``phat' = W tau`` (``Design.adaptation``; docs/synthesis.md,
"One keyword for the adaptation gain"). :func:`gain_guidance` measures ``tau`` along a
*nominal* run (the same design and settings with ``W = 0``: the estimates stay at phat(0),
the loop is the certainty-equivalence controller at phat(0)) and suggests a diagonal gain
by the rule written in docs/synthesis.md ("Choosing the adaptation gain")::

    tau_rms_j = sqrt( (1 / T) int_0^T tau_j(t)^2 dt )        (tau read with W = I)
    W_jj      = Delta_j / (T_a tau_rms_j)

the gain at which the estimate j would move by ``Delta_j`` (its expected error: by
default ``|phat0_j|``, or 1 where phat0_j = 0) in the adaptation time ``T_a`` (by
default ten slowest time constants of the error dynamics, ``10 / min |Re eig(A1)|``)
if tau kept its nominal size. It is a starting point for the user's first try, not a
guarantee: tau shrinks as the estimate improves, the closed loop is nonlinear in W, and
results need not be monotone in the gain.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .._errors import AnalysisError
from ._lyapunov import MIN_SAMPLES

if TYPE_CHECKING:
    from ..model import Plant
    from ..sim import SimOptions
    from ..synthesis import Design

__all__ = ["ADAPTATION_TIME_FACTOR", "GainGuidance", "gain_guidance"]

#: default adaptation time T_a in slowest time constants of the error dynamics: the
#: estimate should move slowly against the tracking loop (time-scale separation)
ADAPTATION_TIME_FACTOR = 10.0


def _matrix_text(M: np.ndarray | None) -> str:
    if M is None:
        return "none"
    rows = ["[" + ", ".join(f"{v:.3g}" for v in row) + "]" for row in np.atleast_2d(M)]
    return "[" + ", ".join(rows) + "]"


@dataclass(frozen=True, kw_only=True)
class GainGuidance:
    """The effective adaptation gain of a design and a suggested starting gain.

    Attributes
    ----------
    method : str
        The design's method.
    metric : str
        ``"inverse"`` (W = Gamma^-1) or ``"direct"`` (W = Gamma).
    estimate_names : tuple of str
        The estimates, in the order of the rows of W.
    adaptation_gain : numpy.ndarray
        The effective W of ``phat' = W tau`` (q x q).
    tau_rms : numpy.ndarray
        RMS of each entry of tau along the nominal run (q,).
    uncertainty : numpy.ndarray
        ``Delta_j`` used by the rule (q,).
    adaptation_time : float
        ``T_a`` used by the rule.
    suggested : numpy.ndarray or None
        The suggested diagonal W, None when tau vanished (or the nominal run has fewer
        than ``MIN_SAMPLES`` samples); see ``note``.
    nominal_status, nominal_reason : str
        How the nominal run ended; guidance from a run that stopped early measures the
        part that exists and says so in ``note``.
    samples : int
        Output samples of the nominal run that tau was measured on.
    note : str
        Why there is no suggestion, or what limits it; empty otherwise.
    """

    method: str
    metric: str
    estimate_names: tuple[str, ...]
    adaptation_gain: np.ndarray
    tau_rms: np.ndarray
    uncertainty: np.ndarray
    adaptation_time: float
    suggested: np.ndarray | None
    nominal_status: str
    nominal_reason: str
    samples: int
    note: str = ""

    @property
    def suggested_Gamma(self) -> np.ndarray | None:
        """The suggestion in the method's own ``Gamma`` (``inv(W)`` for the inverse metric)."""
        if self.suggested is None:
            return None
        return np.linalg.inv(self.suggested) if self.metric == "inverse" else self.suggested

    def lines(self) -> list[str]:
        """The guidance as text lines (for ``adaptrack run`` and the reports)."""
        names = ", ".join(self.estimate_names)
        out = [
            f"adaptation gain W (phat' = W tau, estimates {names}) = "
            f"{_matrix_text(self.adaptation_gain)}",
            "RMS of tau along the nominal run (W = 0, phat = phat0) = "
            "[" + ", ".join(f"{v:.3g}" for v in self.tau_rms) + "]",
        ]
        if self.suggested is not None:
            gamma = "Gamma = inv(W)" if self.metric == "inverse" else "Gamma = W"
            out.append(
                f"suggested starting W = {_matrix_text(self.suggested)} ({gamma} = "
                f"{_matrix_text(self.suggested_Gamma)}; rule W_jj = Delta_j / (T_a tau_rms_j), "
                f"Delta = [{', '.join(f'{v:.3g}' for v in self.uncertainty)}], "
                f"T_a = {self.adaptation_time:.3g} s: a starting point, not a guarantee)"
            )
        if self.note:
            out.append(self.note)
        return out


def _rms(t: np.ndarray, values: np.ndarray) -> np.ndarray:
    span = float(t[-1] - t[0])
    sq = values**2
    # trapezoid rule over the samples (time-weighted, so a non-uniform grid is fine)
    integral = np.sum((sq[1:] + sq[:-1]) * np.diff(t)[:, None], axis=0) / 2.0
    return np.sqrt(integral / span)


def _weights(design: Design) -> tuple[np.ndarray, dict[Any, float]]:
    a = design.adaptation
    assert a is not None
    values = dict(zip(design.gain_symbols, design.gain_values, strict=True))
    W = np.array([[float(values[s]) for s in a.matrix.row(i)] for i in range(a.matrix.rows)])
    return W, values


def gain_guidance(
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
    options: SimOptions | None = None,
    uncertainty: float | Sequence[float] | None = None,
    adaptation_time: float | None = None,
    backend: str = "numba",
) -> GainGuidance:
    """The effective gain W of ``design`` and a suggested starting W (module docstring).

    Parameters
    ----------
    design
        An adaptive Design (``design.adaptation`` set).
    plant, reference, t_final, t_eval, x0, phat0, c0, p, options, backend
        As in :func:`adaptrack.simulate`: the run whose nominal version (W = 0) is
        measured.
    uncertainty
        ``Delta``: the expected error of each estimate (one number for all, or one
        each); default ``|phat0_j|``, or 1 where that is 0.
    adaptation_time
        ``T_a`` in seconds; default ``10 / min |Re eig(A1)|`` (the design's error
        dynamics), or ``t_final / 10`` when the design has no A1.

    Returns
    -------
    GainGuidance

    Raises
    ------
    AnalysisError
        If the design is not adaptive or an argument is out of range.

    Examples
    --------
    The scalar plant ``x' = p x + u`` under Algorithm II, pole at -2 (so ``T_a = 10 / 2``):

    >>> import sympy as sp
    >>> from adaptrack import Plant
    >>> from adaptrack.synthesis import constant, pole_placement
    >>> x, u, p = sp.symbols("x u p", real=True)
    >>> plant = Plant(name="scalar", states=(x,), inputs=(u,), rhs=(p * x + u,),
    ...               outputs=(x,), parameters={p: 1.0})
    >>> d = pole_placement(plant, poles=[-2.0], Gamma=0.5, phat0=[3.0])
    >>> g = gain_guidance(d, reference=constant(1.0), t_final=4.0, x0=[0.0], backend="numpy")
    >>> g.adaptation_gain.tolist(), g.adaptation_time, g.suggested is not None
    ([[2.0]], 5.0, True)
    """
    from ..sim import SimOptions, simulate
    from ..sim._setup import kernel_array, setup_run

    if design.adaptation is None:
        raise AnalysisError(
            f"design {design.method!r} has no adaptive law (phat' = W tau); gain guidance "
            "is for adaptive designs"
        )
    W, values = _weights(design)
    q = W.shape[0]
    lo, hi = design.estimate_slice
    options = SimOptions() if options is None else options
    nominal = simulate(
        design,
        plant,
        reference=reference,
        t_final=t_final,
        t_eval=t_eval,
        x0=x0,
        phat0=phat0,
        c0=c0,
        p=p,
        gains={s: 0.0 for s in design.adaptation.matrix},
        options=options,
        backend=backend,
        label="nominal (W = 0)",
    )
    setup = setup_run(design, plant, reference, t_final, t_eval, options, backend, None)
    k = setup.kernels
    d_unit = dict(values)
    d_unit.update(
        {s: float(i == j) for (i, j), s in np.ndenumerate(np.array(design.adaptation.matrix))}
    )
    d = kernel_array([d_unit[s] for s in design.gain_symbols])
    n_t = nominal.t.size
    tau = np.full((n_t, q), np.nan)
    out = np.empty(k.n_controller)
    with np.errstate(all="ignore"):
        for i in range(n_t):
            k.controller_rhs(
                float(nominal.t[i]),
                kernel_array(nominal.x[i]),
                kernel_array(nominal.c[i]),
                kernel_array(nominal.u[i]),
                kernel_array(nominal.r[i]),
                d,
                out,
            )
            tau[i] = out[lo:hi]
    phat_start = nominal.c[0, lo:hi] if n_t else np.zeros(q)
    if uncertainty is None:
        delta = np.where(np.abs(phat_start) > 0, np.abs(phat_start), 1.0)
    else:
        delta = np.broadcast_to(np.asarray(uncertainty, dtype=float), (q,)).copy()
        if not np.all(np.isfinite(delta) & (delta > 0)):
            raise AnalysisError(f"uncertainty must be > 0 and finite; got {uncertainty!r}")
    if adaptation_time is None:
        A1 = design.A1
        slowest = float(np.min(np.abs(np.linalg.eigvals(A1).real))) if A1 is not None else 0.0
        T_a = ADAPTATION_TIME_FACTOR / slowest if slowest > 0 else float(t_final) / 10.0
    else:
        T_a = float(adaptation_time)
        if not (math.isfinite(T_a) and T_a > 0):
            raise AnalysisError(f"adaptation_time must be > 0 and finite; got {adaptation_time!r}")
    finite = np.all(np.isfinite(tau), axis=1)
    n_ok = int(np.argmin(finite)) if not finite.all() else n_t
    note = ""
    rms = np.full(q, np.nan)
    suggested = None
    if n_ok < MIN_SAMPLES:
        note = (
            f"no suggestion: the nominal run has {n_ok} usable sample(s) (fewer than "
            f"{MIN_SAMPLES}; {nominal.status}: {nominal.reason})"
        )
    else:
        rms = _rms(nominal.t[:n_ok], tau[:n_ok])
        if not nominal.ok:
            note = (
                f"the nominal run stopped at t = {nominal.t_stop:.4g} ({nominal.status}: "
                f"{nominal.reason}); tau measured up to there"
            )
        if np.all(rms > 0):
            suggested = np.diag(delta / (T_a * rms))
        else:
            zero = [str(design.controller_states[lo + j]) for j in np.flatnonzero(rms <= 0)]
            note = (
                f"no suggestion: tau of {', '.join(zero)} vanished along the nominal run (the "
                "estimate is not excited: change phat0 or the reference)"
            )
    return GainGuidance(
        method=design.method,
        metric=design.adaptation.metric,
        estimate_names=tuple(str(s) for s in design.controller_states[lo:hi]),
        adaptation_gain=W,
        tau_rms=rms,
        uncertainty=delta,
        adaptation_time=T_a,
        suggested=suggested,
        nominal_status=str(nominal.status),
        nominal_reason=nominal.reason,
        samples=n_ok,
        note=note,
    )
