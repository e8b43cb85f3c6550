"""The bundled arm of Example 6.4.1 against (6.4.46)-(6.4.48) and the corrected (6.4.59)."""

from __future__ import annotations

import numpy as np
import sympy as sp

from _tolerances import PIN_ATOL
from adaptrack.robots import load_robot

# p = [alpha, beta, epsilon, gamma] = [6.7, 3.4, 3, 0] (after (6.4.52)), e2 = g / l1 = 9.8 / 0.5
ALPHA, BETA, EPS, GAMMA = sp.Rational(67, 10), sp.Rational(17, 5), sp.Integer(3), sp.Integer(0)
E2 = sp.Rational(98, 5)


def _thesis(robot):
    q1, q2 = robot.q
    d1, d2 = robot.qd
    c2, s2 = sp.cos(q2), sp.sin(q2)  # "c12, s12" of (6.4.46)-(6.4.47), see the errata
    ca, sa, c1 = sp.cos(q1 + q2), sp.sin(q1 + q2), sp.cos(q1)
    d = sp.Matrix(
        [
            [ALPHA + 2 * EPS * c2 + 2 * GAMMA * s2, BETA + EPS * c2 + GAMMA * s2],
            [BETA + EPS * c2 + GAMMA * s2, BETA],
        ]
    )
    h = -EPS * s2 + GAMMA * c2
    c = sp.Matrix([[h * d2, h * (d1 + d2)], [-h * d1, 0]])
    g = sp.Matrix(
        [
            EPS * E2 * ca + GAMMA * E2 * sa + (ALPHA - BETA) * E2 * c1,
            EPS * E2 * ca + GAMMA * E2 * sa,
        ]
    )
    return d, c, g


def _zero(m) -> bool:
    return all(sp.simplify(sp.expand_trig(e)) == 0 for e in m)


def test_inertia_coriolis_gravity_equal_the_thesis_exactly():
    robot = load_robot("arm2_ex6_4_1")
    d, c, g = _thesis(robot)
    assert _zero(robot.mass_matrix() - d)
    assert _zero(robot.coriolis_matrix() - c)
    assert _zero(robot.gravity_torque() - g)


def test_coriolis_is_the_christoffel_matrix():
    robot = load_robot("arm2_ex6_4_1")
    m = robot.mass_matrix()
    q, qd = robot.q, robot.qd
    n = robot.n
    christoffel = sp.Matrix(
        n,
        n,
        lambda i, j: sum(
            (m[i, j].diff(q[k]) + m[i, k].diff(q[j]) - m[j, k].diff(q[i])) / 2 * qd[k]
            for k in range(n)
        ),
    )
    assert _zero(robot.coriolis_matrix() - christoffel)


def _thesis_slotine_li(q, qd, z, zd):
    """(6.4.59) as corrected in docs/errata.md: -s2 q2' z1 in y13, c2 (q1' + q2') z2 in y14."""
    c1 = np.cos(q[0])
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    ca, sa = np.cos(q[0] + q[1]), np.sin(q[0] + q[1])
    e2 = float(E2)
    y = np.zeros((2, 4))
    y[0, 0] = zd[0] + e2 * c1
    y[0, 1] = zd[1] - e2 * c1
    y[0, 2] = (
        2 * c2 * zd[0] + c2 * zd[1] - s2 * qd[1] * z[0] - s2 * (qd[0] + qd[1]) * z[1] + e2 * ca
    )
    y[0, 3] = (
        2 * s2 * zd[0] + s2 * zd[1] + c2 * qd[1] * z[0] + c2 * (qd[0] + qd[1]) * z[1] + e2 * sa
    )
    y[1, 1] = zd[0] + zd[1]
    y[1, 2] = c2 * zd[0] + s2 * qd[0] * z[0] + e2 * ca
    y[1, 3] = s2 * zd[0] - c2 * qd[0] * z[0] + e2 * sa
    return y


def test_slotine_li_regressor_matches_the_corrected_thesis_regressor():
    robot = load_robot("arm2_ex6_4_1")
    dyn = robot.compile(backend="python")
    p = np.array([float(ALPHA), float(BETA), float(EPS), float(GAMMA)])
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, qd, z, zd = rng.standard_normal((4, 2)) * 2
        expected = _thesis_slotine_li(q, qd, z, zd) @ p
        got = dyn.slotine_li_regressor(q, qd, z, zd) @ dyn.theta
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=PIN_ATOL)
        # and the direct form M z' + C(q, qd) z + g
        direct = dyn.mass_matrix(q) @ zd + dyn.coriolis_matrix(q, qd) @ z + dyn.gravity(q)
        np.testing.assert_allclose(got, direct, rtol=1e-12, atol=PIN_ATOL)


def test_base_parameters_are_the_classical_planar_grouping():
    """Planar 2R with gravity in the plane: 6 base parameters, link 2's mass regrouped
    onto link 1 with l1 = 1/2: mx1 + l1 m2 and izz1 + l1^2 m2 (exact)."""
    robot = load_robot("arm2_ex6_4_1")
    base = robot.base_parameters
    assert base.names == ("mx1_r", "my1", "izz1_r", "mx2", "my2", "izz2")
    m2, mx1, izz1 = sp.symbols("m2 mx1 izz1", real=True)
    assert base.expressions[0] == mx1 + m2 / 2
    assert base.expressions[2] == izz1 + m2 / 4
    # values: m1 lc1 + m_e l1, I1 + m1 lc1^2 + m_e l1^2, m_e l_ce, I_e + m_e l_ce^2
    np.testing.assert_allclose(base.values, [6.6, 0.0, 3.3, 6.0, 0.0, 3.4], rtol=1e-14)
