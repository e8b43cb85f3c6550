r"""Combined stability robustness rho(mu) of a linear singularly perturbed system (§7.4).

The system (7.4.1) ``x' = A11 x + A12 z``, ``mu z' = A21 x + A22 z`` is written in
the slow-fast coordinates ``(x, eta)``, ``eta = z + A22^{-1} A21 x`` (the distance
from the slow manifold ``z = -A22^{-1} A21 x``), as (7.4.2)-(7.4.4) with the
corrected blocks (``docs/errata.md``, erratum C1)::

    x'       = A0 x + A12 eta
    mu eta'  = A22 eta + mu (A1 x + A2 eta)
    A0 = A11 - A12 A22^{-1} A21,  A1 = A22^{-1} A21 A0,  A2 = A22^{-1} A21 A12
    A(mu) = [[A0, A12], [A1, A2 + A22 / mu]]                               (7.4.4)

and its robustness to an additive perturbation ``Delta A`` of ``A(mu)`` (7.4.3)
is measured two ways on a grid of mu:

- ``rho(mu)``, the Patel-Toda bound (7.4.6) the thesis uses;
- the exact complex stability radius ``r(mu) = min_w sigma_min(j w I - A(mu))``
  (the infimum (7.4.5) over complex Delta A), never below rho(mu).

Characteristics of the rho-mu plane (§7.4.2, Figs. 7.4.3-7.4.4):

- ``rho0 = lim_(mu -> 0) rho(mu)``: as mu -> 0 the solution of
  ``A(mu)^T P + P A(mu) = -2 I`` has ``P12, P22 = O(mu)`` and ``P11 -> P0`` with
  ``A0^T P0 + P0 A0 = -2 I``, so rho0 is the bound (7.4.6) of the reduced system
  ``x' = A0 x``.
- ``mu_b``: the first mu with ``rho(mu) = 0.9 rho0`` (the bandwidth).
- ``mu_c``: the first zero of rho, i.e. the first mu at which A(mu) stops being
  Hurwitz (rho > 0 exactly while it is); infinity if there is none.
- ``J_b``, ``J_c``: the integrals (7.4.10)-(7.4.11) of rho over (0, mu_b) and
  (0, mu_c); infinite where the integral diverges.

How each number is computed (no grid reading):

- ``mu_c``. ``mu A(mu) = M0 + mu M1`` with ``M0 = diag(0, A22)`` and
  ``M1 = [[A0, A12], [A1, A2]]``. An eigenvalue reaches the imaginary axis only
  where two eigenvalues sum to zero (``lambda`` and its conjugate on the axis,
  or ``lambda = 0``), i.e. where the Kronecker sum ``A(mu) (+) A(mu)`` is
  singular: at a real eigenvalue mu of the pencil ``(M0 (+) M0) + mu (M1 (+) M1)``.
  Those finitely many candidates contain every crossing, so "none" certifies
  ``mu_c = inf``; the first candidate at which the spectral abscissa changes
  sign is then refined by ``scipy.optimize.brentq`` on the abscissa.
- ``mu_b``. A log-spaced scan of ``rho(mu) - 0.9 rho0`` over (0, mu_c) (or
  six decades either side of the time-scale ratio when mu_c is infinite)
  brackets the first sign change, refined by ``brentq``.
- ``J_b``, ``J_c``. ``scipy.integrate.quad`` (adaptive Gauss-Kronrod) of rho.
  With ``mu_c = inf``, ``J_c`` converges only if rho decays faster than 1/mu:
  if ``A(inf) = M1`` is Hurwitz, rho tends to ``rho(M1) > 0`` and J_c diverges;
  otherwise the decay exponent is read from rho at three large mu and J_c is
  integrated to infinity only when it exceeds 1 (with margin).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.optimize

from .._errors import AnalysisError
from ._stability_radius import (
    is_hurwitz,
    patel_toda_bound,
    spectral_abscissa,
    stability_radius,
)

__all__ = ["CombinedRobustness", "combined_robustness", "slow_fast_matrix"]

#: The fraction of rho0 that defines mu_b (§7.4.2: "decreases to 90 %").
BANDWIDTH_LEVEL = 0.9
# decades scanned either side of the time-scale ratio when mu_c is infinite
_SCAN_DECADES = 6
_SCAN_POINTS = 481
# a pencil eigenvalue counts as real when its imaginary part is below this fraction of
# it. Loose on purpose: each crossing is a double root ((i, j) and (j, i)), which
# rounding may split off the real axis; a near-real spurious candidate only adds an
# interval to the sign check, it cannot create a crossing
_REAL_TOL = 1e-4
# J_c over (0, inf) converges for rho ~ mu^-k only when k > 1; a measured k below
# 1 + this margin is treated as divergent (rational and Puiseux exponents are
# 1/2, 1, 3/2, 2, ...: the margin separates 1 from 3/2 with room for rounding)
_EXPONENT_MARGIN = 0.25
# below this multiple of the time-scale ratio, A(mu) is Hurwitz by the singular
# perturbation argument (Assumptions 7.4.1-7.4.2; Kokotovic et al. 1986, Ch. 2)
# for any system whose blocks are not 1e10 apart in size: pencil roots there are
# the rounded images of the root mu = 0
_SMALLEST = 1e-10
_QUAD = {"epsabs": 0.0, "epsrel": 1e-10, "limit": 400}

_METHOD = (
    "rho: Patel-Toda bound (7.4.6) of A(mu) (7.4.4) in the slow-fast coordinates (x, eta), "
    "corrected A0, A1, A2 (docs/errata.md C1); stability_radius: exact complex stability radius "
    "min_w sigma_min(jw I - A(mu)) by a Hamiltonian level-set iteration (Byers 1988, midpoint "
    "rule of Boyd-Balakrishnan 1990) with a certificate at relative accuracy 1e-10; mu_c: first "
    "real root of the Kronecker-sum pencil where the spectral abscissa changes sign, refined by "
    "brentq; mu_b: log scan of rho - 0.9 rho0 bracketing the first crossing, brentq; J_b, J_c: "
    "scipy.integrate.quad"
)


def _matrix(value: Any, name: str, problems: list[str]) -> np.ndarray:
    try:
        a = np.atleast_2d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        problems.append(f"{name} must be a real matrix; got {value!r}")
        return np.zeros((0, 0))
    if a.ndim != 2:
        problems.append(f"{name} must be 2-D; got shape {a.shape}")
    elif not np.all(np.isfinite(a)):
        problems.append(f"{name} must be finite; got {a.tolist()}")
    return a


def _blocks(A11: Any, A12: Any, A21: Any, A22: Any) -> tuple[np.ndarray, ...]:
    problems: list[str] = []
    a11, a12, a21, a22 = (
        _matrix(v, k, problems) for v, k in ((A11, "A11"), (A12, "A12"), (A21, "A21"), (A22, "A22"))
    )
    if problems:
        raise AnalysisError("; ".join(problems))
    n, m = a11.shape[0], a22.shape[0]
    want = {"A11": (n, n), "A12": (n, m), "A21": (m, n), "A22": (m, m)}
    for name, a in zip(want, (a11, a12, a21, a22), strict=True):
        if a.shape != want[name]:
            problems.append(f"{name} has shape {a.shape}, expected {want[name]} (n = {n}, m = {m})")
    if problems:
        raise AnalysisError(
            "; ".join(problems) + "; pass A11 (n x n), A12 (n x m), A21 (m x n), A22 (m x m)"
        )
    if not is_hurwitz(a22):
        problems.append(
            "Assumption 7.4.2 fails: A22 must be Hurwitz; got eigenvalues "
            f"{np.round(np.linalg.eigvals(a22), 6).tolist()}"
        )
    else:
        a0 = a11 - a12 @ np.linalg.solve(a22, a21)
        if not is_hurwitz(a0):
            problems.append(
                "Assumption 7.4.1 fails: A0 = A11 - A12 A22^-1 A21 must be Hurwitz; got "
                f"eigenvalues {np.round(np.linalg.eigvals(a0), 6).tolist()}"
            )
    if problems:
        raise AnalysisError("; ".join(problems) + " (stabilize the reduced loop first)")
    return a11, a12, a21, a22


def _slow_fast(a11, a12, a21, a22) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    L = np.linalg.solve(a22, a21)  # A22^{-1} A21
    a0 = a11 - a12 @ L
    return a0, L @ a0, L @ a12


def slow_fast_matrix(A11: Any, A12: Any, A21: Any, A22: Any, mu: float) -> np.ndarray:
    """``A(mu)`` of (7.4.4) in the coordinates ``(x, eta)``, with the corrected blocks.

    Parameters
    ----------
    A11, A12, A21, A22
        The blocks of (7.4.1): n x n, n x m, m x n, m x m.
    mu
        The small parameter, ``mu > 0``.

    Returns
    -------
    numpy.ndarray
        ``[[A0, A12], [A1, A2 + A22 / mu]]`` ((n + m) x (n + m)), with
        ``A0 = A11 - A12 A22^{-1} A21``, ``A1 = A22^{-1} A21 A0``,
        ``A2 = A22^{-1} A21 A12`` (``docs/errata.md`` R3).

    Raises
    ------
    AnalysisError
        Shapes that do not fit, A22 or A0 not Hurwitz, or mu not positive.

    Examples
    --------
    Example 7.4.1 (a = 1, A21 = 0, so eta = z), (7.4.7):

    >>> slow_fast_matrix(-1.0, 1.0, 0.0, -1.0, 0.5).tolist()
    [[-1.0, 1.0], [0.0, -2.0]]
    """
    if not (isinstance(mu, (int, float)) and math.isfinite(mu) and mu > 0):
        raise AnalysisError(f"mu must be a positive finite number; got {mu!r}")
    a0, a1, a2 = _slow_fast(*_blocks(A11, A12, A21, A22))
    a22 = np.atleast_2d(np.asarray(A22, dtype=float))
    return np.block([[a0, np.atleast_2d(np.asarray(A12, dtype=float))], [a1, a2 + a22 / mu]])


@dataclass(frozen=True, kw_only=True)
class CombinedRobustness:
    """Result of :func:`combined_robustness`: the rho-mu plane of one system.

    Attributes
    ----------
    mu, rho, stability_radius : numpy.ndarray
        The grid (from 0) and, on it, the Patel-Toda bound rho(mu) (7.4.6) and
        the exact complex stability radius; at mu = 0 both are their limits,
        the values for the reduced matrix A0.
    rho0 : float
        ``lim_(mu -> 0) rho(mu)``, the bound (7.4.6) of A0.
    radius0 : float
        The stability radius of A0 (the limit of the radius curve).
    mu_b, mu_c : float
        Bandwidth (rho falls to 90 % of rho0) and first zero of rho; ``inf``
        when there is none.
    J_b, J_c : float
        (7.4.10)-(7.4.11); ``inf`` when the integral diverges.
    J_b_error, J_c_error : float
        quad's error estimates (0 when the integral is infinite).
    mu_max : float
        The end of the grid.
    A0, A1, A2 : numpy.ndarray
        The corrected blocks of (7.4.2).
    A11, A12, A21, A22 : numpy.ndarray
        The blocks of (7.4.1) the result was computed from.
    method : str
        How each number was computed.
    """

    mu: np.ndarray = field(compare=False)
    rho: np.ndarray = field(compare=False)
    stability_radius: np.ndarray = field(compare=False)
    rho0: float
    radius0: float
    mu_b: float
    mu_c: float
    J_b: float
    J_c: float
    J_b_error: float
    J_c_error: float
    mu_max: float
    A0: np.ndarray = field(compare=False)
    A1: np.ndarray = field(compare=False)
    A2: np.ndarray = field(compare=False)
    A11: np.ndarray = field(compare=False)
    A12: np.ndarray = field(compare=False)
    A21: np.ndarray = field(compare=False)
    A22: np.ndarray = field(compare=False)
    method: str = _METHOD

    def matrix(self, mu: float) -> np.ndarray:
        """``A(mu)`` of (7.4.4) (see :func:`slow_fast_matrix`)."""
        return slow_fast_matrix(self.A11, self.A12, self.A21, self.A22, mu)

    def rho_at(self, mu: float) -> float:
        """rho(mu) (7.4.6) at one mu >= 0 (rho0 at mu = 0)."""
        return self.rho0 if mu == 0 else patel_toda_bound(self.matrix(mu))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready view: infinite mu_b, mu_c, J_b, J_c become None (null)."""

        def fin(v: float) -> float | None:
            return v if math.isfinite(v) else None

        return {
            "rho0": self.rho0,
            "mu_b": fin(self.mu_b),
            "mu_c": fin(self.mu_c),
            "J_b": fin(self.J_b),
            "J_c": fin(self.J_c),
            "mu": self.mu.tolist(),
            "rho": self.rho.tolist(),
            "stability_radius": self.stability_radius.tolist(),
            "method": self.method,
            "radius0": self.radius0,
            "J_b_error": self.J_b_error,
            "J_c_error": self.J_c_error,
            "A0": self.A0.tolist(),
            "A1": self.A1.tolist(),
            "A2": self.A2.tolist(),
        }

    def to_json(self) -> str:
        """:meth:`to_dict` as JSON text."""
        return json.dumps(self.to_dict(), indent=2)

    def to_text(self) -> str:
        """A short human-readable summary (the characteristics of Figs. 7.4.3-7.4.4)."""

        def num(v: float) -> str:
            return "inf" if math.isinf(v) else f"{v:.6g}"

        i = int(np.argmin(np.abs(self.mu - min(self.mu_b, self.mu_max))))
        lines = [
            f"rho0 = {num(self.rho0)}   (Patel-Toda bound of A0; "
            f"its stability radius {num(self.radius0)})",
            f"mu_b = {num(self.mu_b)}   (rho = 90 % of rho0)",
            f"mu_c = {num(self.mu_c)}   (first zero of rho: A(mu) stops being Hurwitz)",
            f"J_b  = {num(self.J_b)}   (7.4.10)",
            f"J_c  = {num(self.J_c)}   (7.4.11)",
            f"at mu = {self.mu[i]:.4g}: rho = {self.rho[i]:.6g}, "
            f"stability radius = {self.stability_radius[i]:.6g}",
            f"grid: {self.mu.size} points on [0, {self.mu_max:.4g}]",
        ]
        return "\n".join(lines) + "\n"


def _pencil_candidates(m0: np.ndarray, m1: np.ndarray, smallest: float) -> np.ndarray:
    """Real mu > ``smallest`` at which ``(M0 + mu M1) (+) (M0 + mu M1)`` is singular.

    ``M0 (+) M0`` is singular (the zero block of M0), so mu = 0 is always an
    eigenvalue of the pencil; rounding puts it at ~1e-19, hence ``smallest``.
    """
    eye = np.eye(m0.shape[0])
    k0 = np.kron(m0, eye) + np.kron(eye, m0)
    k1 = np.kron(m1, eye) + np.kron(eye, m1)
    alpha, beta = scipy.linalg.eig(k0, -k1, right=False, homogeneous_eigvals=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = alpha / beta
    ok = np.isfinite(lam) & (np.abs(lam.imag) <= _REAL_TOL * np.abs(lam)) & (lam.real > smallest)
    return np.unique(lam[ok].real)


def _first_crossing(abscissa, candidates: np.ndarray) -> float:
    """mu_c from the pencil candidates (see the module docstring).

    ``abscissa(mu)`` has the sign of the spectral abscissa of A(mu); consecutive
    candidates bound intervals on which that sign cannot change.
    """
    for i, c in enumerate(candidates):
        lo = 0.5 * (candidates[i - 1] + c) if i > 0 else 0.5 * c
        hi = 0.5 * (c + candidates[i + 1]) if i + 1 < candidates.size else 2.0 * c
        if abscissa(hi) >= 0.0:
            if abscissa(lo) >= 0.0:  # unstable on both sides: the crossing is at c itself
                return float(c)
            return float(scipy.optimize.brentq(abscissa, lo, hi, xtol=1e-15 * c, rtol=1e-14))
        if abscissa(c) >= 0.0:
            return float(c)  # touches the axis without crossing: rho(c) = 0 all the same
    return math.inf


def combined_robustness(
    A11: Any,
    A12: Any,
    A21: Any,
    A22: Any,
    *,
    mu_max: float | None = None,
    n_grid: int = 201,
) -> CombinedRobustness:
    r"""The rho-mu plane of ``x' = A11 x + A12 z``, ``mu z' = A21 x + A22 z`` (7.4.1)-(7.4.11).

    See the module docstring for the coordinates (7.4.2)-(7.4.4), the
    definitions of rho0, mu_b, mu_c, J_b, J_c (§7.4.2, (7.4.10)-(7.4.11)) and how
    each is computed.

    Parameters
    ----------
    A11, A12, A21, A22
        The blocks of (7.4.1) (n x n, n x m, m x n, m x m; scalars for n = m = 1).
        Assumptions 7.4.1-7.4.2: A22 and ``A0 = A11 - A12 A22^{-1} A21`` Hurwitz.
    mu_max
        End of the grid (default: 1.25 mu_c when mu_c is finite, else 10 mu_b,
        else 10 times the time-scale ratio ``min|lambda(A22)| / max|lambda(A0)|``).
        The characteristics do not depend on it.
    n_grid
        Number of grid points on ``[0, mu_max]`` (at least 2).

    Returns
    -------
    CombinedRobustness
        rho(mu) and the stability radius on the grid, rho0, mu_b, mu_c, J_b, J_c.

    Raises
    ------
    AnalysisError
        Blocks of the wrong shape or not finite, A22 or A0 not Hurwitz,
        ``mu_max`` not positive, ``n_grid < 2``.

    Examples
    --------
    Example 7.4.1 with a = 1, (7.4.7): rho0 = 1, mu_c infinite (rho ~ 1/(2 mu)),
    so J_c diverges:

    >>> r = combined_robustness(-1.0, 1.0, 0.0, -1.0)
    >>> round(r.rho0, 12), r.mu_c, r.J_c
    (1.0, inf, inf)
    >>> round(r.mu_b, 6)
    0.366233
    """
    a11, a12, a21, a22 = _blocks(A11, A12, A21, A22)
    problems = []
    if mu_max is not None and not (
        isinstance(mu_max, (int, float)) and math.isfinite(mu_max) and mu_max > 0
    ):
        problems.append(f"mu_max must be a positive finite number; got {mu_max!r}")
    if not (isinstance(n_grid, int) and n_grid >= 2):
        problems.append(f"n_grid must be an integer >= 2; got {n_grid!r}")
    if problems:
        raise AnalysisError("; ".join(problems))
    n, m = a11.shape[0], a22.shape[0]
    a0, a1, a2 = _slow_fast(a11, a12, a21, a22)
    m1 = np.block([[a0, a12], [a1, a2]])
    m0 = np.block([[np.zeros((n, n)), np.zeros((n, m))], [np.zeros((m, n)), a22]])

    def A(mu: float) -> np.ndarray:
        return m1 + m0 / mu

    scale = float(np.min(np.abs(np.linalg.eigvals(a22))) / np.max(np.abs(np.linalg.eigvals(a0))))
    # mu A(mu) = M0 + mu M1 has the eigenvalues mu lambda(A(mu)): the same signs of the
    # real parts, without the 1/mu entries that swamp the slow eigenvalues at small mu
    mu_c = _first_crossing(
        lambda mu: spectral_abscissa(m0 + mu * m1),
        _pencil_candidates(m0, m1, _SMALLEST * scale),
    )

    def rho(mu: float) -> float:
        return patel_toda_bound(A(mu)) if mu < mu_c else 0.0

    rho0 = patel_toda_bound(a0)
    radius0 = stability_radius(a0)

    # mu_b: first crossing of 0.9 rho0 (rho(mu_c) = 0 < 0.9 rho0 closes the bracket)
    level = BANDWIDTH_LEVEL * rho0
    hi = mu_c if math.isfinite(mu_c) else scale * 10.0**_SCAN_DECADES
    lo = min(scale, hi) * 10.0**-_SCAN_DECADES
    # mu = 0 heads the scan with its limit rho0 > level, so any crossing is bracketed
    scan = np.concatenate(([0.0], np.geomspace(lo, hi, _SCAN_POINTS)))

    def gap(mu: float) -> float:
        return (rho(mu) if mu > 0 else rho0) - level

    below = np.flatnonzero(np.array([gap(mu) for mu in scan]) <= 0.0)
    if below.size == 0:
        mu_b = math.inf
    else:
        k = int(below[0])
        mu_b = float(scipy.optimize.brentq(gap, scan[k - 1], scan[k], xtol=1e-15, rtol=1e-13))

    def integral(upper: float) -> tuple[float, float]:
        value, err = scipy.integrate.quad(
            lambda mu: rho(mu) if mu > 0 else rho0, 0.0, upper, **_QUAD
        )
        return float(value), float(err)

    J_b, J_b_error = integral(mu_b) if math.isfinite(mu_b) else (math.inf, 0.0)
    if math.isfinite(mu_c):
        J_c, J_c_error = integral(mu_c)
    elif _decays_faster_than_inverse(rho, m1, scale):
        J_c, J_c_error = integral(math.inf)
    else:
        J_c, J_c_error = math.inf, 0.0

    if mu_max is None:
        if math.isfinite(mu_c):
            mu_max = 1.25 * mu_c
        elif math.isfinite(mu_b):
            mu_max = 10.0 * mu_b
        else:
            mu_max = 10.0 * scale
    grid = np.linspace(0.0, float(mu_max), n_grid)
    rho_grid = np.array([rho0] + [rho(mu) for mu in grid[1:]])
    radius_grid = np.array(
        [radius0] + [stability_radius(A(mu)) if mu < mu_c else 0.0 for mu in grid[1:]]
    )
    return CombinedRobustness(
        mu=grid,
        rho=rho_grid,
        stability_radius=radius_grid,
        rho0=rho0,
        radius0=radius0,
        mu_b=mu_b,
        mu_c=mu_c,
        J_b=J_b,
        J_c=J_c,
        J_b_error=J_b_error,
        J_c_error=J_c_error,
        mu_max=float(mu_max),
        A0=a0,
        A1=a1,
        A2=a2,
        A11=a11,
        A12=a12,
        A21=a21,
        A22=a22,
    )


def _decays_faster_than_inverse(rho, m1: np.ndarray, scale: float) -> bool:
    """Whether rho(mu) -> 0 faster than 1/mu as mu -> inf (so J_c over (0, inf) is finite).

    ``A(mu) -> M1`` as mu -> inf. If M1 is Hurwitz, rho tends to ``rho(M1) > 0``.
    Otherwise the exponent k of ``rho ~ mu^-k`` is measured over the decades
    ``10^3 .. 10^5`` of the time-scale ratio (well inside the asymptotic regime
    for the examples: the correction terms are ``O(1/mu)`` relative).
    """
    if is_hurwitz(m1):
        return False
    mus = scale * 10.0 ** np.array([3.0, 4.0, 5.0])
    values = np.array([rho(mu) for mu in mus])
    if np.any(values <= 0.0):
        return True  # unreachable when mu_c is infinite; integrand vanishes there
    k = -np.diff(np.log10(values))
    return bool(np.all(k > 1.0 + _EXPONENT_MARGIN))
