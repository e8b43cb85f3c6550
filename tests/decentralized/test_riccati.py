"""The local Riccati equation (8.2.8): residuals, a hand-solved scalar case, the prescribed
rate, and the differential equation against the algebraic one."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _tolerances import DRE_RTOL, RICCATI_RTOL
from adaptrack import ModelError
from adaptrack.decentralized import (
    design_decentralized,
    riccati_residual,
    solve_algebraic,
    solve_algebraic_many,
    solve_differential,
)
from decentralized._systems import scalar_pair, single


def _scalar_p(a: float, b: float, alpha: float, w: float) -> float:
    # 2 (a + alpha) p - b^2 p^2 + w = 0, positive root
    s = a + alpha
    return (s + np.sqrt(s * s + b * b * w)) / (b * b)


@settings(max_examples=40, deadline=None)
@given(a=st.floats(-3, 3), b=st.floats(0.2, 3), alpha=st.floats(0.1, 3), w=st.floats(1, 10))
def test_scalar_riccati_against_the_hand_solution(a, b, alpha, w):
    P = solve_algebraic(np.array([[a]]), np.array([[b]]), alpha=alpha, w=w)
    assert P[0, 0] == pytest.approx(_scalar_p(a, b, alpha, w), rel=RICCATI_RTOL)


@pytest.mark.parametrize("seed", range(5))
def test_residual_and_stabilising_property_on_random_pairs(seed):
    rng = np.random.default_rng(seed)
    A, B = rng.standard_normal((2, 2)), rng.standard_normal((2, 1))
    alpha, w = 1.5, 3.0
    P = solve_algebraic(A, B, alpha=alpha, w=w)
    assert riccati_residual(A, B, P, alpha=alpha, w=w) < RICCATI_RTOL
    assert np.all(np.linalg.eigvalsh(P) > 0)
    # the closed loop of the shifted system is stable: A + alpha I - B B^T P is Hurwitz
    assert np.max(np.linalg.eigvals(A + alpha * np.eye(2) - B @ B.T @ P).real) < 0


def test_prescribed_rate_of_a_one_way_pair_by_hand():
    # x1' = a1 x1 + u1 + c x2, x2' = a2 x2 + u2; N = 2 so w = 2; xi_12 = |c| (exact, linear);
    # rho_1 = 1 + c^2, rho_2 = 1; k_i = -rho_i p_i / 2 with the scalar p_i; the closed loop
    # is triangular: eigenvalues a_i - rho_i p_i / 2.
    a1, a2, c, alpha = 0.5, -0.2, 0.8, 1.0
    d = design_decentralized(scalar_pair(a1, a2, c), alpha=alpha)
    p1, p2 = _scalar_p(a1, 1, alpha, 2.0), _scalar_p(a2, 1, alpha, 2.0)
    lam1, lam2 = a1 - (1 + c * c) * p1 / 2, a2 - p2 / 2
    assert d.w == 2.0
    assert d.bounds.xi[0, 1] == pytest.approx(c, rel=RICCATI_RTOL)
    assert [g.rho for g in d.local] == pytest.approx([1 + c * c, 1.0], rel=RICCATI_RTOL)
    assert d.local[0].K[0, 0] == pytest.approx(-(1 + c * c) * p1 / 2, rel=RICCATI_RTOL)
    closed = np.array([[a1 + d.local[0].K[0, 0], c], [0.0, a2 + d.local[1].K[0, 0]]])
    assert sorted(np.linalg.eigvals(closed).real) == pytest.approx(sorted([lam1, lam2]))
    assert max(lam1, lam2) <= -alpha  # the rate the theorem prescribes
    # the certificate's constants: theta_i = delta_i = p_i for scalars
    assert d.theta == pytest.approx(min(p1, p2)) and d.delta == pytest.approx(max(p1, p2))
    assert d.bound_constant == pytest.approx(np.sqrt(max(p1, p2) / min(p1, p2)))


def test_weight_below_the_number_of_subsystems_is_refused():
    with pytest.raises(ModelError, match=r"w must be a finite number >= N = 2"):
        design_decentralized(scalar_pair(0.5, -0.2, 0.8), alpha=1.0, w=1.5)
    with pytest.raises(ModelError, match="alpha must be a positive"):
        design_decentralized(single(1.0, 1.0), alpha=0.0)


def test_differential_riccati_of_a_constant_pair_is_the_algebraic_solution():
    A = np.array([[0.0, 1.0], [-2.0, 0.3]])
    B = np.array([[0.0], [1.0]])
    sol = solve_differential(
        lambda t: A, lambda t: B, alpha=0.7, w=2.0, horizon=5.0, extension=10.0
    )
    P = solve_algebraic(A, B, alpha=0.7, w=2.0)
    for t in (0.0, 2.5, 5.0):
        assert sol(t) == pytest.approx(P, rel=DRE_RTOL)
        assert np.max(np.abs(sol.derivative(t))) < DRE_RTOL * np.max(np.abs(P)) * 10


def test_differential_riccati_satisfies_its_equation_when_time_varying():
    def A(t):
        return np.array([[0.0, 1.0], [-(1 + 0.5 * np.sin(t)), 0.0]])

    B = np.array([[0.0], [1.0]])
    sol = solve_differential(A, lambda t: B, alpha=1.0, w=3.0, horizon=6.0, extension=10.0)
    h = 1e-4
    for t in (0.5, 2.0, 4.0):
        fd = (sol(t + h) - sol(t - h)) / (2 * h)  # central difference: O(h^2) ~ 1e-8
        assert fd == pytest.approx(sol.derivative(t), rel=1e-5, abs=1e-5)
    grid = np.linspace(0, 6.0, 61)
    eig = np.array([np.linalg.eigvalsh(sol(t)) for t in grid])
    assert sol.theta <= eig.min() + 1e-12 and sol.delta >= eig.max() - 1e-12


@pytest.mark.parametrize("n", [1, 2, 3])
def test_batched_solve_agrees_with_scipy(n):
    rng = np.random.default_rng(n)
    A = rng.standard_normal((20, n, n))
    B = rng.standard_normal((20, n, 1))
    P, residual = solve_algebraic_many(A, B, alpha=0.5, w=4.0)
    assert np.all(residual < RICCATI_RTOL)
    for k in range(20):
        ref = solve_algebraic(A[k], B[k], alpha=0.5, w=4.0)
        assert P[k] == pytest.approx(ref, rel=1e-8, abs=1e-10)
