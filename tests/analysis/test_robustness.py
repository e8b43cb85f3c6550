"""combined_robustness against closed forms derived by hand (thesis §7.4.1-7.4.2).

Tolerances (why each value):

- ``CLOSED_RTOL = 1e-10``: rho(mu) is one 2x2 Lyapunov solve and a symmetric
  eigenvalue (backward stable, ~1e-15 relative for these well-scaled matrices);
  the roots mu_b, mu_c are refined by brentq to ~1e-13 relative; 1e-10 leaves
  room for the conditioning of the roots without hiding a wrong formula.
- ``QUAD_RTOL = 1e-8``: quad runs at epsrel = 1e-10 on an integrand with kinks
  (where the two eigenvalues of P cross), the reference integrals are exact or
  Gauss-Legendre with 4000 nodes.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptrack import AnalysisError
from adaptrack.analysis import (
    combined_robustness,
    patel_toda_bound,
    slow_fast_matrix,
    stability_radius,
)

CLOSED_RTOL = 1e-10
QUAD_RTOL = 1e-8


def _lyap2_rho(a: float, b: float, c: float, d: float) -> float:
    """Patel-Toda bound of [[a, b], [c, d]] from the Lyapunov equation written out by hand.

    ``A^T P + P A = -2 I`` with ``P = [[p1, p2], [p2, p3]]`` reads
    ``2 a p1 + 2 c p2 = -2``, ``b p1 + (a + d) p2 + c p3 = 0``, ``2 b p2 + 2 d p3 = -2``
    (solved as that 3 x 3 linear system: eliminating p1, p3 by hand divides by a and d,
    and d = 0 occurs on the grids below). The larger eigenvalue of P is
    ``(p1 + p3 + sqrt((p1 - p3)^2 + 4 p2^2)) / 2``.
    """
    p1, p2, p3 = np.linalg.solve(
        [[2 * a, 2 * c, 0.0], [b, a + d, c], [0.0, 2 * b, 2 * d]], [-2.0, 0.0, -2.0]
    )
    return 2.0 / (p1 + p3 + math.sqrt((p1 - p3) ** 2 + 4 * p2**2))


# ---------------------------------------------------------------- Example 7.4.1
# A11 = -a, A12 = 1, A21 = 0, A22 = -1: A0 = -a, A1 = A2 = 0, A(mu) = [[-a, 1], [0, -m]],
# m = 1/mu (7.4.7). By hand: p1 = 1/a, p2 = 1/(a (a + m)), p3 = (1 + p2)/m, and
# rho(mu) = 2 / (p1 + p3 + sqrt((p1 - p3)^2 + 4 p2^2)). For a = 1 this is (7.4.8):
# p1 + p3 = (1 + 2mu + 2mu^2)/(1 + mu), (p1 - p3)^2 + 4 p2^2 = (1 + 4mu^4)/(1 + mu)^2, so
# rho = 2 (1 + mu) / (1 + 2mu + 2mu^2 + sqrt(1 + 4mu^4)): the printed closed form is right.
def _rho_ex741(a: float, mu: float) -> float:
    m = 1.0 / mu
    p1, p2 = 1.0 / a, 1.0 / (a * (a + m))
    p3 = (1.0 + p2) / m
    return 2.0 / (p1 + p3 + math.sqrt((p1 - p3) ** 2 + 4 * p2**2))


def _rho_748(mu: float) -> float:
    return (2 + 2 * mu) / (1 + 2 * mu + 2 * mu**2 + math.sqrt(1 + 4 * mu**4))


# Stability radius of [[-a, 1], [0, -m]] by hand: for M = jw I - A, sigma_min^2 =
# (F - sqrt(F^2 - 4 |det M|^2)) / 2 with F = ||M||_F^2 = a^2 + m^2 + 1 + 2 s, s = w^2,
# |det M|^2 = (a m - s)^2 + s (a + m)^2. Then F^2 - 4 |det M|^2 = K + 4 s with
# K = ((a - m)^2 + 1)((a + m)^2 + 1) >= 1, so d sigma_min^2 / ds = 1 - 1/sqrt(K + 4 s) >= 0:
# the minimum is at w = 0, r = sqrt((a^2 + m^2 + 1 - sqrt(K)) / 2).
def _radius_ex741(a: float, mu: float) -> float:
    m = 1.0 / mu
    K = ((a - m) ** 2 + 1) * ((a + m) ** 2 + 1)
    return math.sqrt((a * a + m * m + 1 - math.sqrt(K)) / 2)


@pytest.mark.parametrize("a", [0.5, 1.0, 3.0])
def test_ex741_rho_and_radius_closed_forms(a):
    r = combined_robustness(-a, 1.0, 0.0, -1.0, n_grid=41)
    # rho0 = lim rho = 1/p1 = a (p2, p3 -> 0 as m -> inf); the radius of A0 = -a is a
    assert r.rho0 == pytest.approx(a, rel=CLOSED_RTOL)
    assert r.radius0 == pytest.approx(a, rel=CLOSED_RTOL)
    for mu, rho, rad in zip(r.mu[1:], r.rho[1:], r.stability_radius[1:], strict=True):
        assert rho == pytest.approx(_rho_ex741(a, mu), rel=CLOSED_RTOL)
        assert rad == pytest.approx(_radius_ex741(a, mu), rel=1e-9)
    # eigenvalues -a and -1/mu for every mu > 0: no zero of rho, and for large mu
    # rho ~ 1 / ((1 + 1/a^2) mu) (lambda_max(P) ~ p3), whose integral diverges
    assert r.mu_c == math.inf
    assert r.J_c == math.inf


def test_ex741_matches_printed_748():
    r = combined_robustness(-1.0, 1.0, 0.0, -1.0, mu_max=10.0, n_grid=101)
    expected = np.array([_rho_748(mu) for mu in r.mu])
    np.testing.assert_allclose(r.rho, expected, rtol=CLOSED_RTOL, atol=0)


def test_ex741_mu_b_from_the_cubic():
    # rho = 0.9 with (7.4.8): with c = 2/0.9, (c - 1) + (c - 2) mu - 2 mu^2 = sqrt(1 + 4 mu^4);
    # squaring cancels the mu^4 terms and leaves the cubic
    # -4 (c - 2) mu^3 + ((c - 2)^2 - 4 (c - 1)) mu^2 + 2 (c - 1)(c - 2) mu + (c - 1)^2 - 1 = 0,
    # whose positive root with a positive left-hand side is mu_b.
    c = 2 / 0.9
    roots = np.roots(
        [-4 * (c - 2), (c - 2) ** 2 - 4 * (c - 1), 2 * (c - 1) * (c - 2), (c - 1) ** 2 - 1]
    )
    real = [x.real for x in roots if abs(x.imag) < 1e-12 and x.real > 0]
    mu_b = min(x for x in real if (c - 1) + (c - 2) * x - 2 * x * x > 0)
    r = combined_robustness(-1.0, 1.0, 0.0, -1.0)
    assert r.mu_b == pytest.approx(mu_b, rel=CLOSED_RTOL)
    assert r.rho_at(r.mu_b) == pytest.approx(0.9, rel=CLOSED_RTOL)


# ------------------------------------------------- decoupled: J_b, J_c in closed form
# A12 = A21 = 0, A11 = -a, A22 = -b: A(mu) = diag(-a, -b/mu) is normal, P = diag(1/a, mu/b),
# rho(mu) = min(a, b/mu) = the stability radius. rho0 = a, mu_b = b / (0.9 a),
# J_b = int_0^(b/a) a dmu + int_(b/a)^(mu_b) b/mu dmu = b (1 + ln(1/0.9)), and
# J_c = int_0^inf rho = inf (b/mu is not integrable at infinity); mu_c = inf.
@pytest.mark.parametrize(("a", "b"), [(1.0, 1.0), (2.0, 0.5), (0.3, 7.0)])
def test_decoupled_integrals(a, b):
    r = combined_robustness(-a, 0.0, 0.0, -b, n_grid=31)
    assert r.rho0 == pytest.approx(a, rel=CLOSED_RTOL)
    assert r.mu_b == pytest.approx(b / (0.9 * a), rel=CLOSED_RTOL)
    assert r.J_b == pytest.approx(b * (1 + math.log(1 / 0.9)), rel=QUAD_RTOL)
    assert r.mu_c == math.inf and r.J_c == math.inf
    expected = np.minimum(a, b / np.maximum(r.mu, 1e-300))
    np.testing.assert_allclose(r.rho, expected, rtol=CLOSED_RTOL)
    np.testing.assert_allclose(r.stability_radius, expected, rtol=1e-9)


# ------------------------------------------------------ a finite mu_c, by Routh-Hurwitz
# x' = alpha x + beta z, mu z' = gamma x - delta z with alpha > 0 (unstable alone),
# beta gamma < -alpha delta (so A0 = alpha + beta gamma / delta < 0). In (x, z) the matrix
# is [[alpha, beta], [gamma/mu, -delta/mu]] with det = -(alpha delta + beta gamma)/mu > 0 and
# trace alpha - delta/mu: Hurwitz exactly for mu < delta / alpha, so mu_c = delta / alpha
# (A(mu) in (x, eta) is similar, the same eigenvalues).
@pytest.mark.parametrize(
    ("alpha", "beta", "gamma", "delta"), [(1.0, 1.0, -3.0, 1.0), (0.5, 2.0, -1.0, 3.0)]
)
def test_finite_mu_c_and_J_c(alpha, beta, gamma, delta):
    r = combined_robustness(alpha, beta, gamma, -delta, n_grid=61)
    mu_c = delta / alpha
    assert r.mu_c == pytest.approx(mu_c, rel=CLOSED_RTOL)
    # the corrected blocks (7.4.2), by hand for scalars
    A0 = alpha - beta * gamma / (-delta)
    A1 = gamma / (-delta) * A0
    A2 = gamma / (-delta) * beta
    assert r.A0[0, 0] == pytest.approx(A0, rel=1e-14)
    assert r.A1[0, 0] == pytest.approx(A1, rel=1e-14)
    assert r.A2[0, 0] == pytest.approx(A2, rel=1e-14)

    def rho(mu: float) -> float:
        return _lyap2_rho(A0, beta, A1, A2 - delta / mu)

    assert r.rho0 == pytest.approx(-A0, rel=CLOSED_RTOL)  # 2 A0 P0 = -2: P0 = -1/A0
    for mu, value in zip(r.mu[1:], r.rho[1:], strict=True):
        assert value == pytest.approx(rho(mu) if mu < mu_c else 0.0, rel=CLOSED_RTOL, abs=1e-12)
    assert rho(r.mu_b) == pytest.approx(0.9 * r.rho0, rel=CLOSED_RTOL)
    assert all(rho(mu) > 0.9 * r.rho0 for mu in np.linspace(1e-6, r.mu_b, 200)[:-1])
    # J_c and J_b by composite Gauss-Legendre (4000 nodes) of the hand formula
    x, w = np.polynomial.legendre.leggauss(40)

    def gauss(upper: float) -> float:
        edges = np.linspace(0.0, upper, 101)
        total = 0.0
        for lo, hi in itertools.pairwise(edges):
            nodes = 0.5 * (hi - lo) * x + 0.5 * (hi + lo)
            total += 0.5 * (hi - lo) * sum(wi * rho(ni) for wi, ni in zip(w, nodes, strict=True))
        return total

    assert r.J_c == pytest.approx(gauss(mu_c), rel=QUAD_RTOL)
    assert r.J_b == pytest.approx(gauss(r.mu_b), rel=QUAD_RTOL)
    # beyond mu_c nothing is tolerated
    assert r.rho_at(1.01 * mu_c) == 0.0


# --------------------------------------------------------------- structural properties
@st.composite
def _blocks(draw):
    n = draw(st.integers(1, 3))
    m = draw(st.integers(1, 2))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    a22 = rng.normal(size=(m, m))
    a22 -= (np.max(np.linalg.eigvals(a22).real) + rng.uniform(0.2, 2.0)) * np.eye(m)
    a12, a21 = rng.normal(size=(n, m)), rng.normal(size=(m, n))
    a0 = rng.normal(size=(n, n))
    a0 -= (np.max(np.linalg.eigvals(a0).real) + rng.uniform(0.2, 2.0)) * np.eye(n)
    # choose A11 so that A0 = A11 - A12 A22^-1 A21 is the Hurwitz a0
    a11 = a0 + a12 @ np.linalg.solve(a22, a21)
    return a11, a12, a21, a22


@settings(max_examples=15, deadline=None)
@given(_blocks())
def test_radius_never_below_rho_and_mu_c_is_the_first_loss(blocks):
    r = combined_robustness(*blocks, n_grid=25)
    assert np.all(r.stability_radius >= r.rho * (1 - 1e-9))
    # rho > 0 exactly where the full-order (x, z) matrix is Hurwitz (similar to A(mu))
    a11, a12, a21, a22 = blocks
    for mu, value in zip(r.mu[1:], r.rho[1:], strict=True):
        full = np.block([[a11, a12], [a21 / mu, a22 / mu]])
        abscissa = np.max(np.linalg.eigvals(full).real)
        if abs(abscissa) > 1e-7:
            assert (value > 0) == (abscissa < 0)
    if math.isfinite(r.mu_c):
        for f, sign in ((1 - 1e-6, -1), (1 + 1e-6, 1)):
            mu = f * r.mu_c
            full = np.block([[a11, a12], [a21 / mu, a22 / mu]])
            assert sign * np.max(np.linalg.eigvals(full).real) > 0


def test_slow_fast_matrix_is_similar_to_the_full_order_matrix():
    rng = np.random.default_rng(7)
    a11, a12, a21 = rng.normal(size=(2, 2)), rng.normal(size=(2, 1)), rng.normal(size=(1, 2))
    a22 = np.array([[-2.0]])
    mu = 0.3
    A = slow_fast_matrix(a11, a12, a21, a22, mu)
    # (x, eta) = T (x, z) with T = [[I, 0], [A22^-1 A21, I]]: A = T F T^-1
    T = np.block([[np.eye(2), np.zeros((2, 1))], [np.linalg.solve(a22, a21), np.eye(1)]])
    F = np.block([[a11, a12], [a21 / mu, a22 / mu]])
    np.testing.assert_allclose(A, T @ F @ np.linalg.inv(T), rtol=0, atol=1e-12)


def test_rho0_is_the_limit_of_rho():
    rng = np.random.default_rng(3)
    a22 = np.array([[-1.5, 0.3], [0.0, -0.8]])
    a12, a21 = rng.normal(size=(2, 2)), rng.normal(size=(2, 2))
    a11 = np.array([[-1.0, 2.0], [0.0, -3.0]]) + a12 @ np.linalg.solve(a22, a21)
    r = combined_robustness(a11, a12, a21, a22)
    # rho(mu) - rho0 = O(mu): a decade of mu is a decade of the gap
    gaps = [abs(r.rho_at(mu) - r.rho0) for mu in (1e-5, 1e-6)]
    assert gaps[1] < 0.2 * gaps[0] + 1e-12
    assert patel_toda_bound(r.A0) == r.rho0
    assert stability_radius(r.A0) == r.radius0
    # the radius curve starts at the radius of A0 too (the Schur complement
    # jw - A0 - A12 (jw - A2 - A22/mu)^-1 A1 -> jw - A0), again at rate O(mu)
    gaps = [abs(stability_radius(r.matrix(mu)) - r.radius0) for mu in (1e-4, 1e-5)]
    assert gaps[1] < 0.2 * gaps[0] + 1e-12


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((1.0, 1.0, 0.0, -1.0), "Assumption 7.4.1 fails"),
        ((-1.0, 1.0, 0.0, 1.0), "Assumption 7.4.2 fails"),
        (([[-1.0, 0.0]], 1.0, 0.0, -1.0), "A11 has shape"),
        ((-1.0, float("nan"), 0.0, -1.0), "A12 must be finite"),
    ],
)
def test_bad_blocks_are_one_line_errors(args, match):
    with pytest.raises(AnalysisError, match=match) as info:
        combined_robustness(*args)
    assert "\n" not in str(info.value)


def test_bad_options():
    with pytest.raises(AnalysisError, match="mu_max must be a positive"):
        combined_robustness(-1.0, 1.0, 0.0, -1.0, mu_max=-2.0)
    with pytest.raises(AnalysisError, match="n_grid must be an integer >= 2"):
        combined_robustness(-1.0, 1.0, 0.0, -1.0, n_grid=1)
    with pytest.raises(AnalysisError, match="mu must be a positive"):
        slow_fast_matrix(-1.0, 1.0, 0.0, -1.0, 0.0)


def test_json_view_nulls_the_infinite_values():
    d = combined_robustness(-1.0, 1.0, 0.0, -1.0, n_grid=5).to_dict()
    assert {"rho0", "mu_b", "mu_c", "J_b", "J_c", "mu", "rho", "stability_radius", "method"} <= set(
        d
    )
    assert d["mu_c"] is None and d["J_c"] is None
    assert len(d["mu"]) == len(d["rho"]) == len(d["stability_radius"]) == 5
