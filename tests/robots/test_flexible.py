"""Flexible joints (6.3.1)-(6.3.3): n = 1 is Example 6.3.1's plant, n = 2 the bundled
flexible_arm_2link; the result is a Plant that the analysis handles."""

from __future__ import annotations

import numpy as np
import pytest

from adaptrack import ModelError, analyze, load_model
from adaptrack.robots import load_robot
from robots._models import PENDULUM, rhs


def _same_dynamics(ours, theirs, seed):
    rng = np.random.default_rng(seed)
    print(f"random points: seed {seed}")
    assert len(ours.states) == len(theirs.states)
    for _ in range(6):
        x = rng.uniform(-2, 2, len(ours.states))
        u = rng.uniform(-5, 5, len(ours.inputs))
        a, b = rhs(ours, x, u), rhs(theirs, x, u)
        # the same expressions in other forms: rounding of a few dozen operations
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10)


def test_one_link_is_example_6_3_1():
    plant = PENDULUM.with_flexible_joints(100, 1)
    _same_dynamics(plant, load_model("ex6_3_1"), seed=1)
    assert [str(s) for s in plant.states] == ["q1", "dq1", "qm1", "dqm1"]


def test_two_links_is_the_bundled_flexible_arm():
    plant = load_robot("arm2_ex6_4_1").with_flexible_joints(100, [1, 1])
    _same_dynamics(plant, load_model("flexible_arm_2link"), seed=2)


def test_analysis_handles_it():
    result = analyze(PENDULUM.with_flexible_joints(100, 1))
    assert result.relative_degree.degrees == (4,)
    assert result.feedback_linearizable


def test_unknown_parameters_become_plant_parameters():
    robot = load_robot("arm2_ex6_4_1")
    plant = robot.with_flexible_joints(100, 1, unknown=["k"])
    assert [str(p) for p in plant.parameter_symbols] == ["k"]
    assert plant.true_values == (100.0,)
    with pytest.raises(ModelError, match="unknown names nope are not constants"):
        robot.with_flexible_joints(100, 1, unknown=["nope"])
    # the inertia enters through M^-1: not affine, and the Plant says so
    with pytest.raises(ModelError, match="not affine in parameters"):
        PENDULUM.with_flexible_joints(100, 1, unknown=[PENDULUM.base_parameters.names[-1]])


def test_bad_stiffness_or_inertia():
    with pytest.raises(ModelError, match="k must be positive"):
        PENDULUM.with_flexible_joints(-1, 1)
    with pytest.raises(ModelError, match="jm must have 1 entries"):
        PENDULUM.with_flexible_joints(1, [1, 2])
