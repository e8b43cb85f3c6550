"""Theorem 7.3.1's constants on a region for Ex 7.3.1, against hand formulas.

Tolerances: the sampled suprema are maxima of the same floating-point numbers
that the hand formulas give at the same grid points (1e-10 relative); the
finite-difference theta' (central, h = 1e-6) is accurate to ~1e-8 relative,
so the inequality (7.3.14) is checked with that slack.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import scipy.linalg

from adaptrack import AnalysisError, load_model
from adaptrack.analysis import combined_robustness, robustness_loop, singular_perturbation_bound
from adaptrack.synthesis import mrac, nonadaptive

K1, K2, GAMMA, A0 = -20.0, -10.0, 10.0, 1.0
RX, RP, POINTS = 0.1, 0.5, 5


def _u(x1, x2, ph):
    # (7.3.23)-(7.3.26) for regulation: u = (k1 y1 + k2 y2 - alpha) / beta
    y1, y2 = math.exp(x1) + x1 - 1, -x2 * (1 + math.exp(x1))
    alpha = x2**2 * math.exp(x1) - ph * (math.exp(x1) + 1) * (1.2 * x1 + 10 * x2 - x2**3)
    return (K1 * y1 + K2 * y2 - alpha) / (-(1 + math.exp(x1)))


@pytest.fixture(scope="module")
def bound():
    plant = load_model("ex7_3_1")
    design = mrac(plant, gains=[K1, K2], Gamma=GAMMA, P0=10.0)
    return singular_perturbation_bound(plant, design, x_radius=RX, p_radius=RP, points=POINTS)


def test_constants_by_hand(bound):
    # F2 = -1: P_f = 1/2 (7.3.11); de/dx F1 = d(y1, y2)/dx2 = (0, -(1 + e^x1)), so
    # c2 = 2 (1 + e^RX) (7.3.17); theta = u (F2 = -1, G2 = 1, f2 = 0) and F1 = (0, 1), so
    # m2 = sup |du/dx2| with du/dx2 = k2 + 2 x2 e^x1 / (1 + e^x1) - phat (10 - 3 x2^2)
    assert bound.P_f_norm == pytest.approx(0.5, rel=1e-14)
    assert bound.c2 == pytest.approx(2 * (1 + math.exp(RX)), rel=1e-12)
    grid = np.linspace(-RX, RX, POINTS)
    phats = 1.0 + np.linspace(-RP, RP, 5)
    m2 = max(
        abs(K2 + 2 * x2 * math.exp(x1) / (1 + math.exp(x1)) - ph * (10 - 3 * x2**2))
        for x1, x2, ph in itertools.product(grid, grid, phats)
    )
    assert bound.m2 == pytest.approx(m2, rel=1e-10)
    assert bound.c3 == pytest.approx(2 * 0.5 * m2, rel=1e-10)  # P_f' = 0
    assert bound.c1 == pytest.approx(2 * 0.5 * bound.m1, rel=1e-14)
    assert bound.mu_bound == pytest.approx(1 / (bound.c1 * bound.c2 + bound.c3), rel=1e-14)
    assert bound.beta == A0  # D = 0 (e does not depend on phat): beta = a0 >= 1 as needed


def test_inequality_7_3_14_at_grid_points(bound):
    # |theta'| <= m1 |P1^-1 e| + m2 |eta| with theta' by central differences of the hand
    # law along x' = f + g u + F1 eta (7.3.3) and phat' = Gamma^-1 Y_x^T P1^-1 e (7.3.27),
    # at P1 = P1(0) = 10 I and at the steady state A1 P + P A1^T = -(a0 + 1) I
    A1 = np.array([[0.0, 1.0], [K1, K2]])
    P_inf = scipy.linalg.solve_continuous_lyapunov(A1, -(A0 + 1) * np.eye(2))
    rng = np.random.default_rng(11)
    grid = np.linspace(-RX, RX, POINTS)
    phats = 1.0 + np.linspace(-RP, RP, 5)
    h = 1e-6
    for _ in range(60):
        x1, x2, ph = rng.choice(grid), rng.choice(grid), rng.choice(phats)
        P1 = 10.0 * np.eye(2) if rng.random() < 0.5 else P_inf
        eta = rng.normal()
        e = np.array([math.exp(x1) + x1 - 1, -x2 * (1 + math.exp(x1))])
        w = np.linalg.solve(P1, e)
        u = _u(x1, x2, ph)
        xdot = np.array([-x2, 1.0 * (1.2 * x1 + 10 * x2 - x2**3) + u + eta])
        Yx = np.array([0.0, -(math.exp(x1) + 1) * (1.2 * x1 + 10 * x2 - x2**3)])
        phdot = Yx @ w / GAMMA
        theta_dot = (
            _u(x1 + h * xdot[0], x2 + h * xdot[1], ph + h * phdot)
            - _u(x1 - h * xdot[0], x2 - h * xdot[1], ph - h * phdot)
        ) / (2 * h)
        rhs = bound.m1 * np.linalg.norm(w) + bound.m2 * abs(eta)
        assert abs(theta_dot) <= rhs * (1 + 1e-6) + 1e-9


def test_theorem_bound_is_below_the_linearized_limit(bound):
    loop = robustness_loop("ex7_3_1")
    mu_c = combined_robustness(loop.A11, loop.A12, loop.A21, loop.A22, n_grid=3).mu_c
    # the Lyapunov argument is sufficient only: its mu must lie below the loss of
    # stability of the linearization
    assert 0 < bound.mu_bound < mu_c


def test_refusals():
    plant = load_model("ex7_3_1")
    with pytest.raises(AnalysisError, match="needs a SISO mrac design"):
        singular_perturbation_bound(
            plant, nonadaptive(plant, phat=[1.0], gains=[K1, K2]), x_radius=0.1, p_radius=0.1
        )
    with pytest.raises(AnalysisError, match="must be positive"):
        singular_perturbation_bound(
            plant, mrac(plant, gains=[K1, K2], Gamma=GAMMA, P0=10.0), x_radius=0.0, p_radius=0.1
        )


def test_m1_is_the_largest_ratio_on_the_grid(bound):
    # m1 = sup |theta'_slow| / |P1^-1 e| (7.3.14) with eta = 0; on this example the
    # supremum over P1(t) is attained at P1(0) = 10 I or at the steady state (P1 moves
    # monotonically between them), so the hand computation over those two and the
    # grid must reproduce m1, not only stay below it
    A1 = np.array([[0.0, 1.0], [K1, K2]])
    P_inf = scipy.linalg.solve_continuous_lyapunov(A1, -(A0 + 1) * np.eye(2))
    grid = np.linspace(-RX, RX, POINTS)
    phats = 1.0 + np.linspace(-RP, RP, 5)
    h = 1e-6
    best = 0.0
    for x1, x2, ph in itertools.product(grid, grid, phats):
        for P1 in (10.0 * np.eye(2), P_inf):
            e = np.array([math.exp(x1) + x1 - 1, -x2 * (1 + math.exp(x1))])
            w = np.linalg.solve(P1, e)
            if np.linalg.norm(w) < 1e-12:
                continue
            xdot = np.array([-x2, (1.2 * x1 + 10 * x2 - x2**3) + _u(x1, x2, ph)])
            Yx = np.array([0.0, -(math.exp(x1) + 1) * (1.2 * x1 + 10 * x2 - x2**3)])
            phdot = Yx @ w / GAMMA
            theta_dot = (
                _u(x1 + h * xdot[0], x2 + h * xdot[1], ph + h * phdot)
                - _u(x1 - h * xdot[0], x2 - h * xdot[1], ph - h * phdot)
            ) / (2 * h)
            best = max(best, abs(theta_dot) / np.linalg.norm(w))
    assert bound.m1 == pytest.approx(best, rel=1e-6)
