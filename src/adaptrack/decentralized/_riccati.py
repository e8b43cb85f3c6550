"""The local Riccati equation with a prescribed degree of stability alpha (8.2.8).

Corrected form (docs/errata.md, "Chapter 8")::

    P_i' + (A_i + alpha I)^T P_i + P_i (A_i + alpha I) - P_i B_i B_i^T P_i + w I = 0

with ``w >= N``. For constant ``(A_i, B_i)`` the bounded solution is the stabilising solution
of the algebraic equation (``P_i' = 0``), from SciPy's ``solve_continuous_are``. For
time-varying ones the differential equation is integrated backwards in time from a terminal
time past the horizon (the bounded solution of Lemma 8.2.1 is the limit of such solutions as
the terminal time recedes); the terminal value is the frozen-time algebraic solution.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import solve_continuous_are

from .._errors import ModelError

__all__ = [
    "RiccatiSolution",
    "riccati_residual",
    "solve_algebraic",
    "solve_algebraic_many",
    "solve_differential",
]

# Relative residual above which a batched solution is redone by SciPy's Schur method: far
# above the ~1e-15 the eigenvector method reaches on well-conditioned small blocks.
_BATCH_RESIDUAL = 1e-10


def solve_algebraic(A: np.ndarray, B: np.ndarray, *, alpha: float, w: float) -> np.ndarray:
    """The stabilising solution ``P`` of (8.2.8) with ``P' = 0``.

    Parameters
    ----------
    A, B
        The constant subsystem matrices.
    alpha
        The prescribed degree of stability.
    w
        The weight of the identity (``w >= N``).

    Raises
    ------
    ModelError
        When SciPy finds no stabilising solution (``(A + alpha I, B)`` not stabilisable).

    Examples
    --------
    >>> P = solve_algebraic(np.zeros((1, 1)), np.ones((1, 1)), alpha=1.0, w=3.0)
    >>> round(float(P[0, 0]), 12)  # 2 alpha p - p**2 + w = 0: p = alpha + sqrt(alpha**2 + w)
    3.0
    """
    n, m = B.shape
    try:
        P = solve_continuous_are(A + alpha * np.eye(n), B, w * np.eye(n), np.eye(m))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ModelError(
            f"the Riccati equation (8.2.8) has no stabilising solution for alpha = {alpha}: "
            f"(A + alpha I, B) is not stabilisable ({exc}); check controllability"
        ) from None
    return (P + P.T) / 2


def solve_algebraic_many(
    A: np.ndarray, B: np.ndarray, *, alpha: float, w: float
) -> tuple[np.ndarray, np.ndarray]:
    """The solutions of (8.2.8) with ``P' = 0`` for a stack of same-sized subsystems.

    One batched eigen-decomposition of the Hamiltonians
    ``[[A + alpha I, -B B^T], [-w I, -(A + alpha I)^T]]``: ``P = X2 X1^{-1}`` from the stable
    invariant subspace ``[X1; X2]`` of each. A block whose residual exceeds 1e-10 (relative,
    :func:`riccati_residual`) or whose spectrum does not split n / n is solved again by
    :func:`solve_algebraic` (SciPy's Schur method).

    Parameters
    ----------
    A, B
        Stacks ``(k, n, n)`` and ``(k, n, m)``.
    alpha
        The prescribed degree of stability.
    w
        The weight of the identity.

    Returns
    -------
    tuple
        ``(P, residual)``: the stack ``(k, n, n)`` and each block's relative residual.

    Examples
    --------
    >>> A = np.array([[[0.0]], [[1.0]]]); B = np.ones((2, 1, 1))
    >>> P, _ = solve_algebraic_many(A, B, alpha=1.0, w=3.0)
    >>> np.round(P[:, 0, 0], 12).tolist()   # alpha + a + sqrt((alpha + a)**2 + w)
    [3.0, 4.645751311065]
    """
    k, n, _ = A.shape
    eye = np.eye(n)
    Aa = A + alpha * eye
    H = np.zeros((k, 2 * n, 2 * n))
    H[:, :n, :n] = Aa
    H[:, :n, n:] = -B @ np.swapaxes(B, 1, 2)
    H[:, n:, :n] = -w * eye
    H[:, n:, n:] = -np.swapaxes(Aa, 1, 2)
    values, vectors = np.linalg.eig(H)
    order = np.argsort(values.real, axis=1)
    split = np.take_along_axis(values.real, order, axis=1)
    stable = np.take_along_axis(vectors, order[:, None, :n], axis=2)
    X1, X2 = stable[:, :n, :], stable[:, n:, :]
    with np.errstate(all="ignore"):
        P = np.real(
            np.swapaxes(np.linalg.solve(np.swapaxes(X1, 1, 2), np.swapaxes(X2, 1, 2)), 1, 2)
        )
    P = (P + np.swapaxes(P, 1, 2)) / 2
    residual = np.array(
        [
            riccati_residual(A[i], B[i], P[i], alpha=alpha, w=w)
            if np.all(np.isfinite(P[i]))
            else np.inf
            for i in range(k)
        ]
    )
    redo = ~(residual <= _BATCH_RESIDUAL) | (split[:, n - 1] >= 0) | (split[:, n] <= 0)
    for i in np.flatnonzero(redo):
        P[i] = solve_algebraic(A[i], B[i], alpha=alpha, w=w)
        residual[i] = riccati_residual(A[i], B[i], P[i], alpha=alpha, w=w)
    return P, residual


def riccati_residual(
    A: np.ndarray, B: np.ndarray, P: np.ndarray, *, alpha: float, w: float
) -> float:
    """Largest entry of the left side of (8.2.8) with ``P' = 0``, relative to ``||P||^2 + w``.

    Parameters
    ----------
    A, B
        The subsystem matrices (at one time).
    P
        A candidate solution.
    alpha
        The prescribed degree of stability.
    w
        The weight of the identity.
    """
    Aa = A + alpha * np.eye(A.shape[0])
    R = Aa.T @ P + P @ Aa - P @ B @ B.T @ P + w * np.eye(A.shape[0])
    return float(np.max(np.abs(R)) / (np.linalg.norm(P, 2) ** 2 + w))


@dataclass(frozen=True, kw_only=True)
class RiccatiSolution:
    """A solution ``P(t)`` of the differential Riccati equation (8.2.8) on ``[0, horizon]``.

    Attributes
    ----------
    horizon
        End of the interval on which ``P`` is certified (``theta``, ``delta`` are its bounds).
    terminal
        The terminal time of the backward integration (past ``horizon``).
    theta, delta
        ``min_t lambda_min(P(t))`` and ``max_t lambda_max(P(t))`` on a grid of
        ``[0, horizon]`` (8.2.9).
    """

    horizon: float
    terminal: float
    theta: float
    delta: float
    _solution: Callable[[float], np.ndarray]
    _A: Callable[[float], np.ndarray]
    _B: Callable[[float], np.ndarray]
    _alpha: float
    _w: float

    def __call__(self, t: float) -> np.ndarray:
        """``P(t)``.

        Parameters
        ----------
        t
            A time in ``[0, terminal]``.
        """
        n = self._A(0.0).shape[0]
        P = np.asarray(self._solution(self.terminal - t)).reshape(n, n)
        return (P + P.T) / 2

    def derivative(self, t: float) -> np.ndarray:
        """``P'(t)`` from (8.2.8) itself.

        Parameters
        ----------
        t
            A time in ``[0, terminal]``.
        """
        P, A, B = self(t), self._A(t), self._B(t)
        Aa = A + self._alpha * np.eye(A.shape[0])
        return -(Aa.T @ P + P @ Aa - P @ B @ B.T @ P + self._w * np.eye(A.shape[0]))


def solve_differential(
    A: Callable[[float], np.ndarray],
    B: Callable[[float], np.ndarray],
    *,
    alpha: float,
    w: float,
    horizon: float,
    extension: float,
) -> RiccatiSolution:
    """The bounded solution of (8.2.8) for time-varying ``A(t)``, ``B(t)`` on ``[0, horizon]``.

    Parameters
    ----------
    A, B
        Functions of time giving the subsystem matrices.
    alpha
        The prescribed degree of stability.
    w
        The weight of the identity.
    horizon
        End of the certified interval.
    extension
        How far past ``horizon`` the backward integration starts (the influence of the
        terminal value decays at least like ``exp(-2 alpha extension)``).
    """
    terminal = horizon + extension
    n = A(0.0).shape[0]
    try:
        PT = solve_algebraic(A(terminal), B(terminal), alpha=alpha, w=w)
    except ModelError:  # frozen pair not stabilisable: the zero terminal value also converges
        PT = np.zeros((n, n))
    I = np.eye(n)

    def rhs(s: float, p: np.ndarray) -> np.ndarray:
        t = terminal - s
        P = p.reshape(n, n)
        Aa, Bt = A(t) + alpha * I, B(t)
        return (Aa.T @ P + P @ Aa - P @ Bt @ Bt.T @ P + w * I).ravel()

    sol = solve_ivp(
        rhs, (0.0, terminal), PT.ravel(), method="DOP853", rtol=1e-10, atol=1e-12, dense_output=True
    )
    if not sol.success:
        raise ModelError(f"the differential Riccati equation (8.2.8) failed: {sol.message}")
    grid = np.linspace(0.0, horizon, 2001)
    eig = np.array([np.linalg.eigvalsh(sol.sol(terminal - t).reshape(n, n)) for t in grid])
    theta, delta = float(eig[:, 0].min()), float(eig[:, -1].max())
    if theta <= 0:
        raise ModelError(
            f"the Riccati solution (8.2.8) is not positive definite on "
            f"[0, {horizon}] (smallest eigenvalue {theta:.3g}); check (8.2.2)"
        )
    return RiccatiSolution(
        horizon=horizon,
        terminal=terminal,
        theta=theta,
        delta=delta,
        _solution=sol.sol,
        _A=A,
        _B=B,
        _alpha=alpha,
        _w=w,
    )
