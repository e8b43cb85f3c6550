r"""Two measures of how far a Hurwitz matrix is from instability (thesis §7.4.1).

- :func:`patel_toda_bound`: the bound (7.4.6) of Patel and Toda (1980) that the
  thesis uses for the combined stability robustness rho(mu),
  ``rho = 1 / lambda_max(P)`` with ``A^T P + P A = -2 I``.
- :func:`stability_radius`: the exact unstructured complex stability radius
  (the distance to instability) ``r(A) = min_w sigma_min(j w I - A)``, the
  infimum (7.4.5) over complex perturbations.

Why ``rho <= r``: with ``V = x^H P x`` and any complex ``Delta`` with
``||Delta||_2 < 1 / lambda_max(P)``, along ``x' = (A + Delta) x``
``V' = -2 |x|^2 + 2 Re(x^H P Delta x) <= -2 (1 - lambda_max(P) ||Delta||) |x|^2 < 0``,
so ``A + Delta`` stays Hurwitz and the infimum (7.4.5) is at least the bound.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg

__all__ = ["is_hurwitz", "patel_toda_bound", "spectral_abscissa", "stability_radius"]

# A Hamiltonian eigenvalue counts as imaginary when its real part is below this
# fraction of ||H||: the eigenvalues on the axis that the level-set step needs are
# perturbed by rounding to ~eps ||H|| / separation, which stays far below 1e-8 ||H||
# until the level is within ~1e-12 of the minimum (where the step has converged).
_IMAG_TOL = 1e-8


def _square(A: np.ndarray) -> np.ndarray:
    A = np.atleast_2d(np.asarray(A, dtype=float))
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"expected a square matrix; got shape {A.shape}")
    return A


def spectral_abscissa(A: np.ndarray) -> float:
    """``max Re lambda(A)``: negative exactly when A is Hurwitz.

    Parameters
    ----------
    A
        A real square matrix.

    Returns
    -------
    float
        The largest real part of the eigenvalues.

    Examples
    --------
    >>> spectral_abscissa([[-1.0, 5.0], [0.0, -2.0]])
    -1.0
    """
    return float(np.max(np.linalg.eigvals(_square(A)).real))


def is_hurwitz(A: np.ndarray) -> bool:
    """Whether every eigenvalue of A has a negative real part.

    Parameters
    ----------
    A
        A real square matrix.

    Returns
    -------
    bool
        ``spectral_abscissa(A) < 0``.

    Examples
    --------
    >>> is_hurwitz([[0.0, 1.0], [-1.0, 0.0]])
    False
    """
    return spectral_abscissa(A) < 0.0


def patel_toda_bound(A: np.ndarray) -> float:
    """The Patel-Toda robustness bound (7.4.6): ``1 / lambda_max(P)``, ``A^T P + P A = -2 I``.

    Parameters
    ----------
    A
        A real square matrix.

    Returns
    -------
    float
        The bound; 0 when A is not Hurwitz (no perturbation is tolerated then,
        and the Lyapunov equation has no positive definite solution), or so
        close to the boundary that the computed P is not positive definite.

    Examples
    --------
    For a symmetric Hurwitz A, ``P = -A^{-1}`` and the bound is the distance of
    the spectrum to the imaginary axis:

    >>> round(patel_toda_bound([[-2.0, 0.0], [0.0, -3.0]]), 12)
    2.0
    """
    A = _square(A)
    if not is_hurwitz(A):
        return 0.0
    n = A.shape[0]
    with warnings.catch_warnings():
        # near the stability boundary scipy warns that the equation is nearly
        # singular; P is then huge and the bound correctly near 0
        warnings.filterwarnings(
            "ignore", message=".*eigenvalue pair whose sum", category=RuntimeWarning
        )
        # scipy solves a X + X a^H = q; with a = A^T this is A^T P + P A = -2 I
        P = scipy.linalg.solve_continuous_lyapunov(A.T, -2.0 * np.eye(n))
    lam = np.linalg.eigvalsh(0.5 * (P + P.T))
    # for a Hurwitz A the solution is positive definite; an indefinite one means A
    # is on the stability boundary to working precision (the solve perturbed it)
    return 1.0 / float(lam[-1]) if lam[0] > 0.0 else 0.0


def _sigma_min(A: np.ndarray, w: float) -> float:
    n = A.shape[0]
    return float(np.linalg.svd(1j * w * np.eye(n) - A, compute_uv=False)[-1])


def _axis_frequencies(A: np.ndarray, level: float) -> np.ndarray:
    """The w >= 0 at which some singular value of ``j w I - A`` equals ``level``.

    They are the imaginary eigenvalues ``j w`` of the Hamiltonian
    ``H = [[A, -level I], [level I, -A^T]]`` (Byers 1988): ``(A - j w I) v = level u``
    and ``(A - j w I)^H u = level v`` stack to ``H (v, u) = j w (v, u)``.
    """
    n = A.shape[0]
    eye = np.eye(n)
    H = np.block([[A, -level * eye], [level * eye, -A.T]])
    lam = np.linalg.eigvals(H)
    tol = _IMAG_TOL * max(1.0, float(np.linalg.norm(H, 1)))
    w = np.abs(lam[np.abs(lam.real) <= tol].imag)
    return np.unique(w)


def stability_radius(A: np.ndarray, *, rtol: float = 1e-10, max_iter: int = 60) -> float:
    r"""The complex stability radius ``r(A) = min_(w >= 0) sigma_min(j w I - A)`` of a real A.

    The exact value of the infimum (7.4.5) over complex perturbations (the
    distance to instability); it is never below :func:`patel_toda_bound`.

    Method: a level-set iteration on the Hamiltonian test of Byers (1988). A
    coarse frequency grid (w = 0, the eigenvalues' imaginary parts, a log grid
    over the spectrum's range) gives an attained value ``gamma``. At the level
    ``gamma (1 - rtol)`` the imaginary eigenvalues of the Hamiltonian (see
    ``_axis_frequencies``) are the frequencies where a singular value crosses
    that level; ``sigma_min`` at the midpoints between consecutive crossings
    (where it dips below the level) gives the next, lower ``gamma`` (the
    midpoint rule of Boyd and Balakrishnan (1990) applied to ``sigma_min``;
    it converges quadratically). The iteration stops when the Hamiltonian has
    no imaginary eigenvalue at ``gamma (1 - rtol)``, which certifies
    ``gamma (1 - rtol) <= r(A) <= gamma``, or when ``gamma`` stops decreasing.

    Parameters
    ----------
    A
        A real square matrix.
    rtol
        Relative accuracy of the certificate.
    max_iter
        Most level-set steps (each is one 2n x 2n eigenvalue problem).

    Returns
    -------
    float
        ``r(A)`` (an attained value of ``sigma_min``, so an upper bound within
        ``rtol`` of the minimum); 0 when A is not Hurwitz.

    Examples
    --------
    The Jordan block of Example 7.4.1 at a = mu = 1: the minimum is at w = 0,
    ``sigma_min(A) = (sqrt(5) - 1) / 2``:

    >>> round(stability_radius([[-1.0, 1.0], [0.0, -1.0]]), 10)
    0.6180339887
    """
    A = _square(A)
    if not is_hurwitz(A):
        return 0.0
    lam = np.linalg.eigvals(A)
    mags = np.abs(lam)
    lo, hi = max(float(mags.min()), 1e-12), max(float(mags.max()), 1e-12)
    grid = np.concatenate(([0.0], np.abs(lam.imag), np.geomspace(lo / 10, hi * 10, 64)))
    values = [_sigma_min(A, w) for w in grid]
    gamma = float(min(values))
    for _ in range(max_iter):
        w = _axis_frequencies(A, gamma * (1.0 - rtol))
        if w.size == 0:
            break
        # w = 0 closes the interval (-w_1, w_1) that the symmetry w -> -w folds onto
        trial = np.concatenate(([0.0], w, 0.5 * (w[1:] + w[:-1])))
        best = min(_sigma_min(A, wk) for wk in trial)
        if best >= gamma * (1.0 - 0.1 * rtol):
            break
        gamma = best
    return gamma
