"""Structural checks of an interconnected system: matching (Assumption 8.2.1) and uniform
complete controllability (Assumption 8.2.2), each with a verdict and a reason."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from ._system import InterconnectedSystem, Subsystem

__all__ = ["Check", "check_controllability", "check_matching", "matched_interconnections"]

# Relative size below which a singular value counts as zero (rank decisions on data that is
# exact up to rounding: a few hundred ulps).
_RANK_TOL = 1e-10


@dataclass(frozen=True, kw_only=True)
class Check:
    """The verdict of one check on one subsystem.

    ``verdict`` is ``"holds"``, ``"fails"``, ``"estimate"`` (holds on the stated region, by
    numerical maximisation) or ``"not applicable"``; ``reason`` says why, with the numbers.
    """

    name: str
    subsystem: str
    verdict: str
    reason: str

    @property
    def ok(self) -> bool:
        """True unless the verdict is ``"fails"``."""
        return self.verdict != "fails"


def _is_zero(expr: sp.Expr) -> bool:
    # cheap first: most residuals of (8.2.7) vanish before any simplification
    return expr == 0 or sp.simplify(expr) == 0


def matched_interconnections(
    system: InterconnectedSystem,
) -> tuple[tuple[sp.ImmutableMatrix | None, ...], tuple[Check, ...]]:
    """``h_i`` with ``H_i = B_i h_i`` (8.2.7), and the matching verdicts (Assumption 8.2.1).

    ``h_i = (B_i^T B_i)^{-1} B_i^T H_i`` is the only candidate when ``B_i`` has full column
    rank; the condition holds when ``H_i - B_i h_i`` vanishes identically. ``h_i`` keeps the
    output names the interconnection was written in (the bounds (8.2.10) are in them).

    Parameters
    ----------
    system
        The interconnected system.

    Returns
    -------
    tuple
        ``(h, checks)``: ``h[i]`` is ``None`` where the condition fails.
    """
    hs, checks = [], []
    for s in system.subsystems:
        H = sp.Matrix(s.coupling)
        if all(e == 0 for e in H):
            hs.append(sp.ImmutableMatrix.zeros(s.n_inputs, 1))
            checks.append(
                Check(
                    name="matching",
                    subsystem=s.name,
                    verdict="holds",
                    reason="no interconnection (H_i = 0)",
                )
            )
            continue
        B = sp.Matrix(s.g)
        if B.cols == 1:  # one input: plain sums, much cheaper than SymPy's matrix algebra
            gram = sp.Matrix([[sp.Add(*(b * b for b in B))]])
        else:
            gram = B.T * B
        if _is_zero(gram.det()):
            hs.append(None)
            checks.append(
                Check(
                    name="matching",
                    subsystem=s.name,
                    verdict="fails",
                    reason=f"B_i = {B.tolist()} has no full column rank",
                )
            )
            continue
        nonzero = [k for k, b in enumerate(B) if b != 0]
        if B.cols == 1 and len(nonzero) == 1:
            # one input entering one state (the usual case): h_i = H_ik / b_k, and the row k of
            # H_i - B_i h_i is identically zero, so only the other rows need a test (this
            # skips a SymPy subtraction per subsystem, which dominates designs of thousands)
            k = nonzero[0]
            h = sp.ImmutableMatrix([H[k] / B[k]])
            residual = sp.Matrix([0 if j == k else e for j, e in enumerate(H)])
        elif B.cols == 1:
            h = sp.ImmutableMatrix(
                [sp.Add(*(b * e for b, e in zip(B, H, strict=True))) / gram[0, 0]]
            )
            residual = sp.Matrix([e if b == 0 else e - b * h[0] for b, e in zip(B, H, strict=True)])
        else:
            h = sp.ImmutableMatrix(gram.inv() * B.T * H)
            residual = H - B * h
        bad = [k for k in range(residual.rows) if not _is_zero(residual[k])]
        if bad:
            hs.append(None)
            rows = ", ".join(str(s.states[k]) for k in bad)
            checks.append(
                Check(
                    name="matching",
                    subsystem=s.name,
                    verdict="fails",
                    reason=f"H_i is not in the range of B_i: rows {rows} of H_i - B_i h_i do not "
                    f"vanish (H_i = {list(H)}, B_i = {B.tolist()})",
                )
            )
            continue
        hs.append(h)
        checks.append(
            Check(
                name="matching",
                subsystem=s.name,
                verdict="holds",
                reason="H_i lies in the range of B_i (h_i = (B_i^T B_i)^-1 B_i^T H_i)",
            )
        )
    return tuple(hs), tuple(checks)


def check_matching(system: InterconnectedSystem) -> tuple[Check, ...]:
    """The matching condition ``H_i = B_i h_i`` (Assumption 8.2.1) for every subsystem.

    Parameters
    ----------
    system
        The interconnected system.
    """
    return matched_interconnections(system)[1]


def _numeric(expr: sp.ImmutableMatrix, time: sp.Symbol):
    f = sp.lambdify(time, expr, modules="numpy")
    return lambda t: np.asarray(f(t), dtype=float).reshape(expr.shape)


def check_controllability(
    system: InterconnectedSystem, *, horizon: float = 10.0, window: float = 1.0
) -> tuple[Check, ...]:
    """Uniform complete controllability of every subsystem (Assumption 8.2.2).

    Constant ``(A_i, B_i)``: the rank of ``[B, AB, ..., A^{n-1} B]``. Time-varying: the
    Gramian ``W(t0, t0 + window) = int Phi(t0 + window, s) B B^T Phi^T ds`` must stay
    positive definite uniformly; checked numerically for ``t0`` on a grid of ``[0, horizon]``
    (verdict ``"estimate"``, with the smallest eigenvalue found).

    Parameters
    ----------
    system
        The interconnected system.
    horizon
        End of the time interval on which a time-varying subsystem is checked.
    window
        Length of the Gramian window of a time-varying subsystem.
    """
    return tuple(_controllability(s, system.time, horizon, window) for s in system.subsystems)


def _controllability(s: Subsystem, time: sp.Symbol, horizon: float, window: float) -> Check:
    if not s.is_linear:
        return Check(
            name="controllability",
            subsystem=s.name,
            verdict="not applicable",
            reason="nonlinear subsystem (8.4.1): (8.2.2) is stated for (8.2.1)",
        )
    n = s.n_states
    if time not in (s.A.free_symbols | s.g.free_symbols):
        A = np.array(s.A.tolist(), dtype=float)
        B = np.array(s.g.tolist(), dtype=float)
        ctrb = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(n)])
        sv = np.linalg.svd(ctrb, compute_uv=False)
        rank = int(np.sum(sv > _RANK_TOL * max(sv[0], 1.0)))
        if rank == n:
            return Check(
                name="controllability",
                subsystem=s.name,
                verdict="holds",
                reason=f"rank [B, AB, ...] = {n} (smallest singular value {sv[-1]:.3g})",
            )
        return Check(
            name="controllability",
            subsystem=s.name,
            verdict="fails",
            reason=f"rank [B, AB, ...] = {rank} < n = {n}: the pair (A_i, B_i) is not "
            "controllable; change B_i or remove the uncontrollable mode",
        )
    A_t, B_t = _numeric(s.A, time), _numeric(s.g, time)

    def rhs(t, m):
        M = m.reshape(n, n)
        A, B = A_t(t), B_t(t)
        return (A @ M + M @ A.T + B @ B.T).ravel()

    worst = np.inf
    for t0 in np.linspace(0.0, horizon, 21):
        sol = solve_ivp(rhs, (t0, t0 + window), np.zeros(n * n), rtol=1e-8, atol=1e-12)
        W = sol.y[:, -1].reshape(n, n)
        worst = min(worst, float(np.linalg.eigvalsh((W + W.T) / 2)[0]))
    if worst > _RANK_TOL:
        return Check(
            name="controllability",
            subsystem=s.name,
            verdict="estimate",
            reason=f"Gramian over windows of {window:g} s on [0, {horizon:g}]: smallest "
            f"eigenvalue {worst:.3g} > 0 (checked at 21 start times)",
        )
    return Check(
        name="controllability",
        subsystem=s.name,
        verdict="fails",
        reason=f"Gramian over a window of {window:g} s is singular (smallest eigenvalue "
        f"{worst:.3g}) on [0, {horizon:g}]",
    )
