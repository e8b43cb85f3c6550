"""DC-motor actuators (8.3.1): against the hand-eliminated one-link equation and, for the
two-link arm, against the compiled M, C, g solved numerically."""

from __future__ import annotations

import numpy as np
import pytest

from adaptrack import ModelError
from adaptrack.robots import load_robot
from robots._models import PENDULUM, rhs

MOTOR = dict(Jm=0.02, Bm=0.003, Kb=0.4, Km=0.3, R=2.0, r=0.1)


def test_one_link_closed_form():
    """(I + Jm / r^2) q'' = Km / (R r) V - (Bm + Kb Km / R) / r^2 q' - m g l sin q,
    I = m l^2 = 1 about the joint, m g l = 9.8."""
    plant = PENDULUM.with_dc_motors(**MOTOR)
    jm, bm, kb, km, ra, r = MOTOR.values()
    rng = np.random.default_rng(4)
    for _ in range(5):
        q, dq, v = rng.uniform(-2, 2, 3)
        acc = (km / (ra * r) * v - (bm + kb * km / ra) / r**2 * dq - 9.8 * np.sin(q)) / (
            1 + jm / r**2
        )
        np.testing.assert_allclose(rhs(plant, [q, dq], [v]), [dq, acc], rtol=1e-12, atol=1e-12)


def test_two_links_against_the_compiled_dynamics():
    robot = load_robot("arm2_ex6_4_1")
    motor = {**MOTOR, "r": [0.1, 0.05]}
    plant = robot.with_dc_motors(**motor)
    dyn = robot.compile(backend="python")
    jm, bm, kb, km, ra = (MOTOR[k] for k in ("Jm", "Bm", "Kb", "Km", "R"))
    r = np.array(motor["r"])
    rng = np.random.default_rng(5)
    for _ in range(4):
        q, dq, v = rng.uniform(-2, 2, (3, 2))
        m = dyn.mass_matrix(q) + np.diag(jm / r**2)
        f = (
            km / (ra * r) * v
            - (bm + kb * km / ra) / r**2 * dq
            - dyn.coriolis(q, dq)
            - dyn.gravity(q)
        )
        expected = np.concatenate([dq, np.linalg.solve(m, f)])
        np.testing.assert_allclose(rhs(plant, [*q, *dq], v), expected, rtol=1e-10, atol=1e-10)
    assert [str(c) for c, _ in plant.constants][-3:] == ["ra", "r1", "r2"]


def test_bad_motor_constants():
    with pytest.raises(ModelError, match="ra must be positive"):
        PENDULUM.with_dc_motors(**{**MOTOR, "R": 0.0})
