"""Small models shared by the robot tests."""

from __future__ import annotations

import numpy as np

from adaptrack.robots import Joint, Link, Manipulator

# Example 6.3.1: m = 1, l = 1, g = 9.8, I = 1 (about the joint), k = 100, J = 1
PENDULUM = Manipulator(
    name="link1",
    # about x with the mass 1 m below the joint: potential -m g l cos q, torque m g l sin q
    joints=(Joint(name="j1", kind="revolute", axis=(1, 0, 0)),),
    links=(Link(name="link", mass=1, com=(0, 0, -1)),),
    gravity=(0, 0, -9.8),
)


def rhs(plant, x, u):
    """The plant's right-hand side at state x and input u, all values substituted."""
    subs = {
        **dict(zip(plant.states, x, strict=True)),
        **dict(zip(plant.inputs, u, strict=True)),
        **plant.constant_values,
        **dict(plant.parameters),
    }
    return np.array([float(e.xreplace(subs)) for e in plant.rhs])
