r"""The mu at which a simulated full-order run loses stability (bracketing and bisection).

A design built on the reduced model is run on the full-order plant (thesis §7.3,
``simulate(design, plant=full, mu=...)``) for one mu after another; a run *fails* by
the stated criterion:

- ``"bounded"``: the run does not finish (it crosses ``state_bound``, stalls, or meets
  a singular law), the "trajectory of the system become unbounded" of §7.4;
- ``"regulated"``: it fails as above, or the largest ``|e1|`` over the last
  ``tail_fraction`` of the run is not below ``tail_below`` (regulation not achieved
  within ``t_final``).

From ``mu_low`` (which must pass) and ``mu_high`` (doubled until a run fails, at most
``max_doublings`` times; mu_critical is infinite if none fails) the bracket
``[mu_pass, mu_fail]`` is halved geometrically until ``mu_fail / mu_pass - 1 <= rel_tol``.
The answer is the bracket: simulation of one mu at a time cannot certify that every mu
below ``mu_pass`` passes (a run's failure need not be monotone in mu), and the result
depends on the initial state, ``t_final`` and the criterion, all recorded. Every run
after the first reuses the compiled loop (mu is a run-time value).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .._errors import AnalysisError

if TYPE_CHECKING:
    from ..model import Plant
    from ..synthesis import Design

__all__ = ["CRITERIA", "CriticalMu", "critical_mu"]

#: the failure criteria of :func:`critical_mu`
CRITERIA = ("bounded", "regulated")


@dataclass(frozen=True, kw_only=True)
class CriticalMu:
    """The simulated stability limit in mu: the last passing and first failing mu.

    Attributes
    ----------
    mu_pass, mu_fail : float
        The bracket: a run at ``mu_pass`` passes, one at ``mu_fail`` fails
        (``mu_fail`` infinite when no run up to the largest mu tried failed).
    mu_critical : float
        ``sqrt(mu_pass mu_fail)`` (geometric midpoint), or infinity.
    criterion : str
        ``"bounded"`` or ``"regulated"`` (module docstring).
    reason : str
        Why the run at ``mu_fail`` failed (its stop reason or the tail error).
    n_runs : int
        Simulations made.
    settings : dict
        x0, z0, t_final, state_bound, tail_below, tail_fraction, rel_tol.
    """

    mu_pass: float
    mu_fail: float
    mu_critical: float
    criterion: str
    reason: str
    n_runs: int
    settings: dict[str, Any]


def critical_mu(
    design: Design,
    plant: Plant,
    *,
    reference: Any,
    t_final: float,
    mu_low: float,
    mu_high: float,
    x0: Any = None,
    z0: Any = None,
    criterion: str = "bounded",
    rel_tol: float = 0.01,
    state_bound: float = 1e3,
    tail_below: float = 1e-3,
    tail_fraction: float = 0.2,
    max_doublings: int = 8,
    options: Any = None,
) -> CriticalMu:
    """Bracket, by simulation, the mu above which ``design`` fails on the full-order plant.

    Parameters
    ----------
    design
        A design built on ``plant.reduce()``.
    plant
        The full-order plant (with a fast subsystem).
    reference
        As for :func:`adaptrack.sim.simulate`.
    t_final
        Length of each run.
    mu_low, mu_high
        The initial bracket: ``mu_low`` must pass; ``mu_high`` is doubled until a run fails.
    x0, z0
        Initial slow and fast states (defaults as in ``simulate``: the operating point
        and the quasi-steady state).
    criterion
        ``"bounded"`` or ``"regulated"`` (module docstring).
    rel_tol
        Relative width of the final bracket.
    state_bound
        A run whose plant state or estimate exceeds it in magnitude has diverged.
    tail_below, tail_fraction
        The regulation test of ``"regulated"``.
    max_doublings
        Doublings of ``mu_high`` before mu_critical is declared infinite.
    options
        A :class:`~adaptrack.sim.SimOptions` (its ``state_bound`` is replaced).

    Returns
    -------
    CriticalMu

    Raises
    ------
    AnalysisError
        For an unknown criterion, a bad bracket or tolerance, or a run at ``mu_low``
        that already fails.

    Examples
    --------
    >>> import sympy as sp
    >>> from adaptrack import load_model
    >>> from adaptrack.synthesis import nonadaptive
    >>> full = load_model("ex7_3_1")
    >>> design = nonadaptive(full.reduce(), phat=[1.0], gains=[-20, -10])
    >>> c = critical_mu(design, full, reference=sp.ImmutableMatrix([0, 0, 0]), t_final=20.0,
    ...                 x0=[0.01, 0.0], mu_low=0.05, mu_high=0.1, rel_tol=0.2,
    ...                 criterion="regulated", tail_below=1e-4)
    >>> 0.05 <= c.mu_pass < c.mu_fail <= 0.1  # linearized limit 0.0835 (docs/robustness.md)
    True
    """
    import dataclasses

    from ..sim import SimOptions, simulate

    if criterion not in CRITERIA:
        raise AnalysisError(f"criterion must be one of {', '.join(CRITERIA)}; got {criterion!r}")
    if not (0 < mu_low < mu_high and math.isfinite(mu_high)):
        raise AnalysisError(
            f"need 0 < mu_low < mu_high < inf; got mu_low = {mu_low!r}, mu_high = {mu_high!r}"
        )
    if not (0 < rel_tol < 1) or not (0 < tail_fraction <= 1) or not tail_below > 0:
        raise AnalysisError(
            "rel_tol and tail_fraction must lie in (0, 1) and tail_below be > 0; got "
            f"{rel_tol!r}, {tail_fraction!r}, {tail_below!r}"
        )
    base = SimOptions() if options is None else options
    opts = dataclasses.replace(base, state_bound=float(state_bound))
    count = [0]

    def fails(mu: float) -> str:
        count[0] += 1
        run = simulate(
            design, plant, reference=reference, t_final=t_final, x0=x0, z0=z0, mu=mu, options=opts
        )
        if not run.ok:
            return f"{run.status}: {run.reason}"
        if criterion == "regulated":
            tail = run.t >= run.t[-1] - tail_fraction * (run.t[-1] - run.t[0])
            worst = float(np.max(np.abs(run.e[tail, 0])))
            if not worst < tail_below:
                return f"not regulated: max |e1| over the tail = {worst:.3g} >= {tail_below:g}"
        return ""

    first = fails(mu_low)
    if first:
        raise AnalysisError(
            f"the run at mu_low = {mu_low:g} already fails ({first}); give a smaller mu_low"
        )
    lo, hi = float(mu_low), float(mu_high)
    why = fails(hi)
    doublings = 0
    while not why:
        if doublings == max_doublings:
            return CriticalMu(
                mu_pass=hi,
                mu_fail=math.inf,
                mu_critical=math.inf,
                criterion=criterion,
                reason=f"no run failed up to mu = {hi:g}",
                n_runs=count[0],
                settings=_settings(
                    x0, z0, t_final, state_bound, tail_below, tail_fraction, rel_tol
                ),
            )
        lo, hi = hi, 2 * hi
        doublings += 1
        why = fails(hi)
    while hi / lo - 1 > rel_tol:
        mid = math.sqrt(lo * hi)
        mid_why = fails(mid)
        if mid_why:
            hi, why = mid, mid_why
        else:
            lo = mid
    return CriticalMu(
        mu_pass=lo,
        mu_fail=hi,
        mu_critical=math.sqrt(lo * hi),
        criterion=criterion,
        reason=why,
        n_runs=count[0],
        settings=_settings(x0, z0, t_final, state_bound, tail_below, tail_fraction, rel_tol),
    )


def _settings(*values: Any) -> dict[str, Any]:
    keys = ("x0", "z0", "t_final", "state_bound", "tail_below", "tail_fraction", "rel_tol")
    out = dict(zip(keys, values, strict=True))
    for k in ("x0", "z0"):
        out[k] = None if out[k] is None else [float(v) for v in np.ravel(out[k])]
    return out
