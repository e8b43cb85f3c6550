"""Does the Lyapunov function V decrease along a simulated run?

A design is correct only if its V(t) does not increase along closed-loop runs
Numerically V is a smooth function of an integrated state
that carries a local error of the order of the solver tolerance, so the check
allows a slack tied to that tolerance (``docs/metrics.md``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .._errors import AnalysisError
from ._signals import check_grid

if TYPE_CHECKING:
    from ..sim._trajectory import Trajectory

__all__ = ["MIN_SAMPLES", "SLACK_FACTOR", "LyapunovCheck", "lyapunov_check"]

#: Safety factor on the tolerance-sized wiggle of V; see :func:`lyapunov_check`.
SLACK_FACTOR = 10.0
#: Fewest samples of V that make a check: V is known on the output grid only, and a
#: "non-increasing" verdict from a handful of samples (a run that stopped after its
#: first output time keeps one) would be a perfect score from an empty window. Ten
#: samples are nine intervals, enough for the running-minimum test to see a trend.
MIN_SAMPLES = 10
# scipy.integrate.solve_ivp's defaults, assumed when neither the arguments nor
# the run's settings name the tolerances
_DEFAULT_RTOL = 1e-3
_DEFAULT_ATOL = 1e-6


@dataclass(frozen=True, kw_only=True)
class LyapunovCheck:
    """Outcome of :func:`lyapunov_check`.

    For a run without a Lyapunov function (``traj.V is None``: a non-adaptive
    design) or with fewer than :data:`MIN_SAMPLES` samples of V to check (a run
    that stopped early) ``checked=False``, ``ok=None`` and ``reason`` says why; the
    numeric fields are None, which serialises to JSON nulls.

    Attributes
    ----------
    checked : bool
        Whether the run had a V to check, over at least :data:`MIN_SAMPLES` samples.
    max_increase : float or None
        ``max_j (V(t_j) - min_{i<j} V(t_i))`` clipped at 0: the largest rise of
        V above the lowest value seen before. ``inf`` when V is not finite.
    t_max_increase : float or None
        The time ``t_j`` of that rise; None when V never rises.
    ok : bool or None
        ``max_increase <= slack``.
    slack : float or None
        ``SLACK_FACTOR * (atol + rtol * max|V|)``.
    rtol, atol : float or None
        The solver tolerances the slack was derived from.
    max_abs_V : float or None
        ``max_j |V(t_j)|`` (finite values only).
    slack_rule : str or None
        The formula with its numbers and where each tolerance came from.
    form : str or None
        What was checked: ``"V non-increasing"`` (unmodified designs, projection),
        ``"V - r t non-increasing"`` (sigma-modification, r the rate bound (R.4) of
        ``docs/robust.md``), either of them "while |e| >= 2 e0" (dead zone: only the
        samples outside the zone and its transition band count), with
        "(not implied by the proof: ...)" when the design's modification voids it.
    rate_bound : float or None
        ``r`` of the sigma form (None otherwise).
    fraction_checked : float or None
        Share of the samples that entered the check (1 without a dead zone).
    samples : int or None
        Number of samples of V that entered the check (None without V).
    reason : str or None
        Why the run was not checked (None when it was).
    """

    checked: bool
    max_increase: float | None = None
    t_max_increase: float | None = None
    ok: bool | None = None
    slack: float | None = None
    rtol: float | None = None
    atol: float | None = None
    max_abs_V: float | None = None
    slack_rule: str | None = None
    form: str | None = None
    rate_bound: float | None = None
    fraction_checked: float | None = None
    samples: int | None = None
    reason: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict (``None`` for what was not checked).

        Returns
        -------
        dict
            One key per attribute, in declaration order.
        """
        return dataclasses.asdict(self)


def _tolerance(
    name: str, given: float | None, settings: Mapping[str, Any], default: float
) -> tuple[float, str]:
    if given is not None:
        value, source = given, "argument"
    elif name in settings:
        value, source = settings[name], "settings"
    elif isinstance(settings.get("solver"), Mapping) and name in settings["solver"]:
        value, source = settings["solver"][name], "settings['solver']"
    else:
        return default, "default of scipy.integrate.solve_ivp"
    # a per-state atol (solve_ivp accepts a vector) is bounded by its largest entry
    arr = np.asarray(value, dtype=float)
    if arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise AnalysisError(
            f"{name} from the {source} must be finite and non-negative; got {value!r}"
        )
    return float(np.max(arr)), source


def _form(design: Any, traj: Trajectory) -> dict[str, Any] | None:
    """The Lyapunov record a robust modification left in ``design.options`` (or None)."""
    if design is None:
        return None
    options = getattr(design, "options", None)
    mods = options.get("modifications") if isinstance(options, Mapping) else None
    if not isinstance(mods, Mapping) or not isinstance(mods.get("lyapunov"), Mapping):
        return None
    rec = dict(mods["lyapunov"])
    if rec.get("form") == "rate_bound" and rec.get("sigma") is not None:
        # (R.4) with the run's true p (a run may simulate other values than the design's)
        p = np.asarray(traj.true_parameters, dtype=float)
        sig = np.asarray(rec["sigma"], dtype=float)
        center = np.asarray(rec["center"], dtype=float)
        if p.shape == sig.shape == center.shape:
            rec["rate_bound"] = float(np.sum(sig * (p - center) ** 2))
    return rec


def _rise(W: np.ndarray, mask: np.ndarray) -> tuple[float, int | None]:
    """Largest rise of W above its running minimum, within each run of True in mask."""
    best, at = 0.0, None
    idx = np.flatnonzero(mask)
    if idx.size < 2:
        return best, at
    breaks = np.flatnonzero(np.diff(idx) > 1) + 1
    for seg in np.split(idx, breaks):
        if seg.size < 2:
            continue
        w = W[seg]
        rise = w[1:] - np.minimum.accumulate(w[:-1])
        j = int(np.argmax(rise))
        if rise[j] > best:
            best, at = float(rise[j]), int(seg[j + 1])
    return best, at


def lyapunov_check(
    traj: Trajectory,
    *,
    rtol: float | None = None,
    atol: float | None = None,
    design: Any = None,
) -> LyapunovCheck:
    r"""Check that the run's Lyapunov function does not rise beyond solver noise.

    The rise statistic is

    .. math:: \Delta = \max_{j \ge 1} \Big( V(t_j) - \min_{i < j} V(t_i) \Big)^+ ,

    the largest amount by which V climbs above the lowest value it had
    reached before (0 for a non-increasing V). Comparing with the running
    minimum, not with the previous sample, also catches a slow creep made of
    many small rises. The run passes when ``Delta <= slack`` with

    .. math:: \mathrm{slack} = 10\,(\mathrm{atol} + \mathrm{rtol}\,\max_j |V(t_j)|).

    Why this slack: an accepted step of an adaptive Runge-Kutta solver has a
    local error of about ``atol + rtol * |z|`` in each state component z, and V
    is a smooth function of the state, so the computed V can wiggle at that
    scale (relative to V's own size) even when the exact V decreases; the
    factor 10 covers the accumulation over a few steps and the dense-output
    interpolation onto the output grid. A design error (a wrong sign in an
    adaptive law, a missing cross term) makes V rise by orders of magnitude
    more. The tolerances come from ``rtol``/``atol`` when given, else from
    ``traj.settings["rtol"]`` / ``["atol"]`` (or ``settings["solver"]``), else
    from solve_ivp's defaults (1e-3, 1e-6); a vector atol counts by its largest
    entry.

    The theory (V' <= 0) holds for continuous-time designs on the design
    model; with a sampled (zero-order-hold) controller, saturation or
    unmodelled dynamics a rise may be genuine and not a bug.

    Parameters
    ----------
    traj : Trajectory
        The run; ``traj.V`` is None for non-adaptive designs.
    rtol, atol : float, optional
        Solver tolerances to derive the slack from, overriding the settings.
    design : Design, optional
        The run's design. When it carries robust modifications
        (``design.options["modifications"]``, ``adaptrack.synthesis.modify``), the
        check uses what their proof gives (``docs/robust.md``): for sigma-modification
        ``V(t) - r t`` must not rise (r from (R.4) at the run's true p); with a dead zone
        only the samples with ``|e| >= 2 e0`` count, and rises are measured within each
        stretch of such samples; projection keeps the plain form. Without
        modifications (or without ``design``) the check is the plain one above.

    Returns
    -------
    LyapunovCheck
        ``checked=False``, ``ok=None`` and a ``reason`` when ``traj.V`` is None or
        fewer than :data:`MIN_SAMPLES` samples enter the check (a run that stopped
        early is checked on the part that exists, when that part is long enough).
        When V has NaN or inf, ``max_increase`` is inf at the first non-finite sample
        and ``ok`` is False.

    Raises
    ------
    AnalysisError
        When a tolerance is negative or not finite, or V does not match t.

    Examples
    --------
    >>> import numpy as np
    >>> from adaptrack.sim._trajectory import Status, Trajectory
    >>> t = np.linspace(0.0, 5.0, 501)
    >>> z = np.zeros((t.size, 0))
    >>> traj = Trajectory(
    ...     t=t, x=z, c=z, u=z, y=z, y_d=z, r=z, e=z, phat=z, V=np.exp(-t),
    ...     guard=np.ones_like(t), status=Status.OK, reason="", t_stop=5.0,
    ...     state_names=(), input_names=(), output_names=(), controller_names=(),
    ...     parameter_names=(), true_parameters=(), settings={"rtol": 1e-8, "atol": 1e-10},
    ... )
    >>> check = lyapunov_check(traj)
    >>> check.ok, check.max_increase, round(check.slack, 15)  # 10 * (1e-10 + 1e-8 * V(0))
    (True, 0.0, 1.01e-07)
    """
    if traj.V is None:
        return LyapunovCheck(
            checked=False, reason="no Lyapunov function (the design is not adaptive)"
        )
    t = check_grid(traj.t)
    V = np.asarray(traj.V, dtype=float)
    if V.shape != t.shape:
        raise AnalysisError(f"V has shape {V.shape}; expected {t.shape}, one value per time")
    settings = traj.settings if isinstance(traj.settings, Mapping) else {}
    rtol_v, rtol_src = _tolerance("rtol", rtol, settings, _DEFAULT_RTOL)
    atol_v, atol_src = _tolerance("atol", atol, settings, _DEFAULT_ATOL)

    finite = np.isfinite(V)
    max_abs = float(np.max(np.abs(V[finite]))) if np.any(finite) else 0.0
    slack = SLACK_FACTOR * (atol_v + rtol_v * max_abs)
    rule = (
        f"slack = {SLACK_FACTOR:g} * (atol + rtol * max|V|) = {SLACK_FACTOR:g} * "
        f"({atol_v:g} + {rtol_v:g} * {max_abs:g}) = {slack:g}; "
        f"rtol from the {rtol_src}, atol from the {atol_src}"
    )
    rec = _form(design, traj)
    rate = float(rec["rate_bound"]) if rec and rec.get("rate_bound") is not None else 0.0
    form = "V non-increasing" if not rate else f"V - r t non-increasing, r = {rate:.6g}"
    mask = np.ones(V.shape, dtype=bool)
    e_min = rec.get("check_where_error_norm_at_least") if rec else None
    if e_min is not None:
        e = np.asarray(traj.e, dtype=float).reshape(V.size, -1)
        mask = np.linalg.norm(e, axis=1) >= float(e_min)
        form += f" while |e| >= {float(e_min):.6g} (outside the dead zone)"
    if rec and not rec.get("guaranteed", True):
        form += f" (not implied by the proof: {rec.get('reason', '')})"
    common: dict[str, Any] = dict(
        checked=True,
        slack=slack,
        rtol=rtol_v,
        atol=atol_v,
        max_abs_V=max_abs,
        form=form,
        rate_bound=rate if rec and rate else None,
        fraction_checked=float(np.mean(mask)) if V.size else 1.0,
    )

    n_checked = int(np.count_nonzero(mask))
    common["samples"] = n_checked
    if np.all(finite) and n_checked < MIN_SAMPLES:
        stop = f" (the run stopped at t = {float(traj.t_stop):.4g})" if not traj.ok else ""
        return LyapunovCheck(
            checked=False,
            samples=n_checked,
            reason=f"only {n_checked} samples of V to check{stop}; needs >= {MIN_SAMPLES}",
        )
    if not np.all(finite):
        j = int(np.argmin(finite))
        return LyapunovCheck(
            max_increase=math.inf,
            t_max_increase=float(t[j]),
            ok=False,
            slack_rule=rule + f"; V is not finite from t = {t[j]:g}",
            **common,
        )
    if rec is None:
        rise = V[1:] - np.minimum.accumulate(V[:-1])
        j = int(np.argmax(rise))
        if rise[j] > 0:
            max_increase, t_max = float(rise[j]), float(t[j + 1])
        else:
            max_increase, t_max = 0.0, None
    else:
        max_increase, at = _rise(V - rate * t, mask)
        t_max = None if at is None else float(t[at])
    return LyapunovCheck(
        max_increase=max_increase,
        t_max_increase=t_max,
        ok=max_increase <= slack,
        slack_rule=rule,
        **common,
    )
