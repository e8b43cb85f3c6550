"""Robot files (TOML): the origin and DH conventions, exact constants, refused input."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from _tolerances import PIN_ATOL, PIN_RTOL
from adaptrack import ModelFileError
from adaptrack.robots import bundled_robots, load_robot, parse_robot
from robots._pin import dynamics, pin

# A 3-joint arm in DH form (a PUMA-like shoulder: alpha = pi/2, offsets, a prismatic joint)
DH = """
name = "dh3"
convention = "dh"
gravity = [0, 0, "-g"]
[constants]
g = 9.81
a2 = 0.43
[[joints]]
type = "revolute"
dh = { a = 0, alpha = "pi/2", d = 0.67, theta = 0.1 }
[joints.link]
mass = 4.0
com = [0, -0.1, 0.02]
inertia = { ixx = 0.3, ixy = 0.01, iyy = 0.2, izz = 0.25 }
[[joints]]
type = "revolute"
dh = { a = "a2", alpha = 0, d = 0.15, theta = -0.3 }
[joints.link]
mass = 3.0
com = ["-a2/2", 0, 0.03]
inertia = { ixx = 0.02, iyy = 0.15, izz = 0.14, ixz = 0.004 }
[[joints]]
type = "prismatic"
dh = { a = 0.02, alpha = "-pi/2", d = 0.1, theta = 0.4 }
[joints.link]
mass = 1.5
com = [0.01, 0.02, -0.1]
inertia = { ixx = 0.01, iyy = 0.012, izz = 0.005, iyz = -0.001 }
"""


def _dh_matrix(theta, d, a, alpha):
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ]
    )


def _pinocchio_dh():
    """The same arm built in Pinocchio straight from the DH rows: joint i about / along z of
    frame i-1, the body of link i placed at the row's fixed part (data given in frame i)."""
    rows = [(0.1, 0.67, 0.0, np.pi / 2), (-0.3, 0.15, 0.43, 0.0), (0.4, 0.1, 0.02, -np.pi / 2)]
    kinds = ["revolute", "revolute", "prismatic"]
    bodies = [
        (4.0, [0, -0.1, 0.02], [[0.3, 0.01, 0], [0.01, 0.2, 0], [0, 0, 0.25]]),
        (3.0, [-0.215, 0, 0.03], [[0.02, 0, 0.004], [0, 0.15, 0], [0.004, 0, 0.14]]),
        (1.5, [0.01, 0.02, -0.1], [[0.01, 0, 0], [0, 0.012, -0.001], [0, -0.001, 0.005]]),
    ]
    model = pin.Model()
    parent, placement = 0, pin.SE3.Identity()
    for (theta, d, a, alpha), kind, (m, c, inertia) in zip(rows, kinds, bodies, strict=True):
        jm = pin.JointModelRZ() if kind == "revolute" else pin.JointModelPZ()
        jid = model.addJoint(parent, jm, placement, f"j{parent + 1}")
        tail = _dh_matrix(theta, d, a, alpha)
        tail_se3 = pin.SE3(tail[:3, :3], tail[:3, 3])
        model.appendBodyToJoint(jid, pin.Inertia(m, np.array(c), np.array(inertia)), tail_se3)
        parent, placement = jid, tail_se3
    return model, model.createData()


def test_dh_file_matches_pinocchio_built_from_the_dh_rows():
    robot = parse_robot(DH)
    dyn = robot.compile(backend="python")
    model, data = _pinocchio_dh()
    rng = np.random.default_rng(8)
    for _ in range(4):
        q, qd, qdd = rng.standard_normal((3, 3))
        m, cqd, g, tau, _ = dynamics(model, data, q, qd, qdd)
        np.testing.assert_allclose(dyn.mass_matrix(q), m, rtol=PIN_RTOL, atol=PIN_ATOL)
        np.testing.assert_allclose(dyn.coriolis(q, qd), cqd, rtol=PIN_RTOL, atol=PIN_ATOL)
        np.testing.assert_allclose(dyn.gravity(q), g, rtol=PIN_RTOL, atol=PIN_ATOL)
        np.testing.assert_allclose(dyn.tau(q, qd, qdd), tau, rtol=PIN_RTOL, atol=PIN_ATOL)


def test_bundled_arm_is_listed_and_exact():
    assert "arm2_ex6_4_1" in bundled_robots()
    robot = load_robot("arm2_ex6_4_1")
    assert robot.gravity == (0, sp.Rational(-49, 5), 0)  # "-g" with g = 9.8, kept exact


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('name = "x"\n', "joints: at least one [[joints]] table is required"),
        ('name = "x"\nfoo = 1\n[[joints]]\nlink = {}\n', "unknown key 'foo'"),
        (
            'name = "x"\n[[joints]]\ntype = "helical"\nlink = {}\n',
            "type: must be revolute or prismatic",
        ),
        (
            'name = "x"\n[[joints]]\nlink = { mass = "__import__(\'os\')" }\n',
            "joints[0].link.mass",
        ),
        ('name = "x"\n[[joints]]\nlink = { mass = "m" }\n', "joints[0].link.mass"),
        ('name = "x"\n[[joints]]\nlink = { mass = -1 }\n', "mass must be >= 0"),
        ('name = "x"\n[[joints]]\naxis = [0, 0, 0]\nlink = {}\n', "axis must be a non-zero"),
        ('name = "x"\n[[joints]]\ndh = { a = 1 }\nlink = {}\n', "needs convention = 'dh'"),
        ('name = "x"\ngravity = [0, 0]\n[[joints]]\nlink = {}\n', "gravity: must be a list of 3"),
        ("name = ", "not valid TOML"),
    ],
)
def test_bad_files_give_one_line_errors(text, message):
    with pytest.raises(ModelFileError) as info:
        parse_robot(text, filename="bad.toml")
    assert message in str(info.value)
    assert str(info.value).startswith("bad.toml:")
    assert "\n" not in str(info.value)


def test_unknown_bundled_name_lists_the_bundled_robots():
    with pytest.raises(ModelFileError, match="arm2_ex6_4_1"):
        load_robot("no_such_robot")
