"""The exact complex stability radius against a dense frequency grid and normal matrices.

Tolerances: ``stability_radius`` certifies its value to a relative 1e-10 (see its
docstring); a dense grid of step h misses the minimum by at most ~h^2 times the
curvature of sigma_min, so the grid value is checked from above only, with the
bounded refinement (scipy minimize_scalar, xatol 1e-12) within 1e-8.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar
from scipy.stats import ortho_group

from adaptrack.analysis import patel_toda_bound, stability_radius


def _sigma_min(A: np.ndarray, w: float) -> float:
    return float(np.linalg.svd(1j * w * np.eye(A.shape[0]) - A, compute_uv=False)[-1])


def _hurwitz(rng: np.random.Generator, n: int) -> np.ndarray:
    A = rng.normal(size=(n, n)) * rng.uniform(0.2, 4.0)
    return A - (np.max(np.linalg.eigvals(A).real) + rng.uniform(0.02, 1.0)) * np.eye(n)


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 6), st.integers(0, 2**32 - 1))
def test_against_a_dense_frequency_grid(n, seed):
    A = _hurwitz(np.random.default_rng(seed), n)
    r = stability_radius(A)
    # every eigenvalue lies in |lambda| <= ||A||; beyond 4 ||A|| sigma_min >= 3 ||A|| > r
    W = np.linspace(0.0, 4.0 * np.linalg.norm(A, 2) + 1.0, 4001)
    values = np.array([_sigma_min(A, w) for w in W])
    assert r <= values.min() * (1 + 1e-10)
    k = int(values.argmin())
    h = W[1] - W[0]
    fine = minimize_scalar(
        lambda w: _sigma_min(A, w),
        bounds=(max(0.0, W[k] - h), W[k] + h),
        method="bounded",
        options={"xatol": 1e-12},
    )
    assert r == pytest.approx(min(fine.fun, values.min()), rel=1e-8)
    # and the Patel-Toda bound (7.4.6) is never above it
    assert patel_toda_bound(A) <= r * (1 + 1e-10)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_normal_matrix_radius_is_the_eigenvalue_distance(seed):
    # A = Q blockdiag(...) Q^T with Q orthogonal is normal: sigma_min(jw I - A) =
    # min_i |jw - lambda_i|, whose minimum over w is min_i |Re lambda_i|
    rng = np.random.default_rng(seed)
    blocks = []
    for _ in range(2):
        a, b = -rng.uniform(0.1, 3.0), rng.uniform(0.5, 5.0)
        blocks.append(np.array([[a, b], [-b, a]]))
    blocks.append(np.array([[-rng.uniform(0.1, 3.0)]]))
    D = np.zeros((5, 5))
    D[:2, :2], D[2:4, 2:4], D[4:, 4:] = blocks
    Q = ortho_group.rvs(5, random_state=seed)
    A = Q @ D @ Q.T
    expected = min(abs(np.linalg.eigvals(A).real))
    assert stability_radius(A) == pytest.approx(expected, rel=1e-9)
    # for a normal matrix P = Q diag(...) Q^T and the Patel-Toda bound is exact too
    assert patel_toda_bound(A) == pytest.approx(expected, rel=1e-9)


def test_not_hurwitz_is_zero():
    assert stability_radius([[0.1, 1.0], [0.0, -1.0]]) == 0.0
    assert patel_toda_bound([[0.0, 1.0], [-1.0, 0.0]]) == 0.0


def test_lightly_damped_minimum_away_from_zero():
    # sigma_min has a sharp minimum (width ~0.01) near w = 10, and the coupling makes
    # A non-normal, so the minimum is not at Im lambda; reference: a grid of step
    # 2e-5 around it, refined by minimize_scalar
    A = np.array([[-0.01, 10.0, 3.0], [-10.0, -0.01, 0.0], [0.0, 0.0, -2.0]])
    lam = np.linalg.eigvals(A)
    w0 = float(np.max(np.abs(lam.imag)))
    W = np.linspace(w0 - 0.2, w0 + 0.2, 20001)
    values = np.array([_sigma_min(A, w) for w in W])
    k = int(values.argmin())
    fine = minimize_scalar(
        lambda w: _sigma_min(A, w),
        bounds=(W[k - 1], W[k + 1]),
        method="bounded",
        options={"xatol": 1e-13},
    )
    assert stability_radius(A) == pytest.approx(fine.fun, rel=1e-8)
