"""Closed-loop runs of a decentralized design, each checking its Lyapunov inequality.

Along every run: ``V = sum_i x_i^T P_i(t) x_i`` and ``V' = 2 x^T P x' + x^T P' x`` at every
output time, the check ``V' <= -2 alpha V`` (Theorem 8.2.1), the certified envelope
``sqrt(delta / theta) ||x(0)|| e^{-alpha t}``, and two rates compared with alpha: the worst
Lyapunov rate ``min_t -log(V(t) / V(0)) / (2 t)`` (certified >= alpha) and the least-squares
slope of ``log ||x(t)||`` (the fitted decay rate).
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps
from scipy.integrate import solve_ivp

from .._errors import ModelError
from ._closed_loop import ClosedLoop, closed_loop
from ._design import DecentralizedDesign

__all__ = ["DecentralizedRun", "simulate_decentralized"]

# V' <= -2 alpha V is checked with a relative slack: V' is evaluated from the right-hand side at
# the sampled states (no integration error enters), so only rounding remains (~1e-12 relative
# for the sizes here); 1e-8 leaves four orders of margin.
LYAPUNOV_SLACK = 1e-8
# ||x|| below this fraction of ||x(0)|| nears the noise floor of atol 1e-12 summed over up to
# thousands of states: left out of the fits.
_FLOOR = 1e-7
_DIVERGED = 1e6


@dataclass(frozen=True, kw_only=True)
class DecentralizedRun:
    """One closed-loop run and its checks.

    Attributes
    ----------
    t, x
        Output times and states (``x[k]`` at ``t[k]``).
    norm, V, V_dot, envelope
        ``||x(t)||``, ``V``, ``V'`` and the certified bound at the output times.
    gains
        The interconnection gains ``e_ij`` of the run (order of ``pairs``).
    pairs
        The interconnection pairs ``(i, j)``.
    status
        ``"ok"``, ``"diverged"`` or ``"failed"``; ``reason`` says why.
    lyapunov_ok
        ``V' <= -2 alpha V`` (relative slack ``LYAPUNOV_SLACK``) at every output time.
    lyapunov_margin
        ``max_t (V' + 2 alpha V) / V`` (<= 0 when the inequality holds).
    lyapunov_rate
        ``min_t -log(V(t) / V(0)) / (2 t)`` over ``t > 0``: certified ``>= alpha``.
    fitted_rate
        Least-squares decay rate of ``||x(t)||`` above the noise floor.
    envelope_ok
        ``||x(t)|| <=`` the certified envelope at every output time.
    seconds
        Wall time of the integration.
    """

    t: np.ndarray
    x: np.ndarray
    norm: np.ndarray
    V: np.ndarray
    V_dot: np.ndarray
    envelope: np.ndarray
    gains: np.ndarray
    pairs: tuple[tuple[int, int], ...]
    status: str
    reason: str
    lyapunov_ok: bool
    lyapunov_margin: float
    lyapunov_rate: float
    fitted_rate: float
    envelope_ok: bool
    seconds: float


def simulate_decentralized(
    design: DecentralizedDesign,
    x0: np.ndarray,
    *,
    t_end: float = 10.0,
    gains: np.ndarray | None = None,
    samples: int = 1001,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    loop: ClosedLoop | None = None,
) -> DecentralizedRun:
    """Simulate the closed loop of a design from ``x0`` and check Theorem 8.2.1 along it.

    Parameters
    ----------
    design
        The decentralized design.
    x0
        Initial stacked state (length ``n``).
    t_end
        End time (at most the design's horizon when it is time-varying).
    gains
        Interconnection gains ``e_ij`` in ``[0, 1]``, one per pair of ``loop.pairs``
        (default: all 1, the nominal system).
    samples
        Number of output times (uniform on ``[0, t_end]``).
    rtol, atol
        Tolerances of SciPy's DOP853.
    loop
        A compiled closed loop to reuse (default: compiled here).

    Returns
    -------
    DecentralizedRun
        A diverging or failing run is a result with its status and reason.

    Examples
    --------
    >>> from adaptrack.decentralized import design_decentralized, load_system
    >>> d = design_decentralized(load_system("pair_sine"), alpha=1.0)
    >>> run = simulate_decentralized(d, [0.5, 0.0, -0.5, 0.2], t_end=5.0)
    >>> run.status, run.lyapunov_ok, run.lyapunov_rate >= 1.0
    ('ok', True, True)
    """
    loop = closed_loop(design) if loop is None else loop
    x0 = np.asarray(x0, dtype=float)
    problems = []
    if x0.shape != (loop.n,) or not np.all(np.isfinite(x0)):
        problems.append(f"x0 must be {loop.n} finite numbers; got shape {x0.shape}")
    if not 0 < t_end <= design.horizon:
        problems.append(
            f"t_end must be in (0, {design.horizon:g}] (the certified horizon); got {t_end!r}"
        )
    e = np.ones(len(loop.pairs)) if gains is None else np.asarray(gains, dtype=float)
    if e.shape != (len(loop.pairs),) or np.any(e < 0) or np.any(e > 1):
        problems.append(f"gains must be {len(loop.pairs)} numbers in [0, 1]; got {e.tolist()}")
    if problems:
        raise ModelError(problems, model=design.system.name)
    f = loop.rhs(e)
    limit = _DIVERGED * max(1.0, float(np.linalg.norm(x0)))

    def escape(t, x):
        return limit - np.linalg.norm(x)

    escape.terminal = True  # type: ignore[attr-defined]
    t_eval = np.linspace(0.0, t_end, samples)
    start = _time.perf_counter()
    sol = solve_ivp(
        f, (0.0, t_end), x0, method="DOP853", t_eval=t_eval, rtol=rtol, atol=atol, events=escape
    )
    seconds = _time.perf_counter() - start
    if sol.status == 1:
        status, reason = "diverged", f"||x|| reached {limit:.3g} at t = {sol.t_events[0][0]:.4g}"
    elif sol.status < 0:
        status, reason = "failed", f"integrator: {sol.message}"
    else:
        status, reason = "ok", "reached t_end"
    t, X = sol.t, sol.y.T
    V, V_dot = _lyapunov(design, loop, f, t, X)
    norm = np.linalg.norm(X, axis=1)
    envelope = design.envelope(t, float(norm[0])) if len(t) else np.empty(0)
    live = V > 0
    margin = (
        float(np.max((V_dot[live] + 2 * design.alpha * V[live]) / V[live])) if live.any() else 0.0
    )
    later = (t > 0) & live & (norm > _FLOOR * norm[0])
    lyap_rate = float(np.min(-np.log(V[later] / V[0]) / (2 * t[later]))) if later.any() else np.inf
    fitted = float(-np.polyfit(t[later], np.log(norm[later]), 1)[0]) if later.sum() > 2 else np.nan
    return DecentralizedRun(
        t=t,
        x=X,
        norm=norm,
        V=V,
        V_dot=V_dot,
        envelope=envelope,
        gains=e,
        pairs=loop.pairs,
        status=status,
        reason=reason,
        lyapunov_ok=bool(margin <= LYAPUNOV_SLACK),
        lyapunov_margin=margin,
        lyapunov_rate=lyap_rate,
        fitted_rate=fitted,
        envelope_ok=bool(np.all(norm <= envelope * (1 + LYAPUNOV_SLACK) + 1e-300)),
        seconds=seconds,
    )


def _lyapunov(design, loop, f, t: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``V = x^T P x`` and ``V' = 2 x^T P x' + x^T P' x`` at the output times (8.2.13)."""
    if not len(t):
        return np.empty(0), np.empty(0)
    if not loop.time_varying and not any(g.riccati is not None for g in design.local):
        # constant P: one sparse block-diagonal matrix and one batched right-hand side
        P = sps.block_diag([g.P for g in design.local], format="csr")
        dX = f(t, X.T).T
        PX = (P @ X.T).T
        return np.einsum("ij,ij->i", X, PX), 2 * np.einsum("ij,ij->i", dX, PX)
    off = design.system.offsets
    V, V_dot = np.empty(len(t)), np.empty(len(t))
    for k, (tk, xk) in enumerate(zip(t, X, strict=True)):
        dx = f(tk, xk)
        v = vd = 0.0
        for i, g in enumerate(design.local):
            xi, di = xk[off[i] : off[i + 1]], dx[off[i] : off[i + 1]]
            P = g.P_at(tk)
            v += xi @ P @ xi
            vd += 2 * xi @ P @ di + xi @ g.P_dot(tk) @ xi
        V[k], V_dot[k] = v, vd
    return V, V_dot
