"""URDF reading: what is refused (one-line errors), branches and ``tip``, harmless meshes."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from adaptrack import ModelFileError
from adaptrack.robots import from_urdf

DATA = Path(__file__).parent / "data"


def _link(name, mass=1.0):
    return (
        f'<link name="{name}"><inertial><mass value="{mass}"/>'
        '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>'
    )


def _joint(name, parent, child, kind="revolute", extra=""):
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 0.5"/><axis xyz="0 1 0"/>{extra}</joint>'
    )


def _write(tmp_path, body: str) -> Path:
    path = tmp_path / "robot.urdf"
    path.write_text(f'<?xml version="1.0"?><robot name="r">{body}</robot>', encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (
            _link("a") + _link("b") + _joint("j", "a", "b", kind="floating"),
            "joint 'j' is floating: floating bases are not supported",
        ),
        (
            _link("a") + _link("b") + _joint("j", "a", "b", kind="planar"),
            "joint 'j' is planar",
        ),
        (
            _link("a")
            + _link("b")
            + _link("c")
            + _joint("j1", "a", "b")
            + _joint("j2", "b", "c")
            + _joint("j3", "a", "c"),
            "link 'c' has two parent joints ('j2', 'j3'): closed chains are not supported",
        ),
        (
            _link("a") + _link("b") + _link("c") + _joint("j1", "a", "b") + _joint("j2", "a", "c"),
            "2 branches with movable joints (ending at b, c); choose one chain with tip=LINK",
        ),
        (_link("a") + _link("b") + _joint("j", "a", "b", kind="fixed"), "no revolute"),
        (
            _link("a") + _link("b") + _joint("j", "a", "b", extra='<mimic joint="x"/>'),
            "mimic joint",
        ),
        ("<link name='a'><inertial><mass value='1'/></link>", "not a valid URDF file"),
    ],
)
def test_refused_with_one_line_error(tmp_path, body, message):
    path = _write(tmp_path, body)
    with pytest.raises(ModelFileError, match=re.escape(message)) as info:
        from_urdf(path)
    assert "\n" not in str(info.value)
    assert str(path) in str(info.value)


def test_missing_file():
    with pytest.raises(ModelFileError, match="no such file"):
        from_urdf("/nonexistent/robot.urdf")


def test_tip_chooses_a_chain_and_locks_the_other_branch(tmp_path):
    """With tip=b the branch j2 -> c is welded at q = 0: its mass moves with the base
    (no effect here) and the chain a -> b is a single pendulum about y."""
    body = (
        _link("a")
        + _link("b", mass=2.0)
        + _link("c", mass=5.0)
        + _joint("j1", "a", "b")
        + _joint("j2", "a", "c")
    )
    robot = from_urdf(_write(tmp_path, body), tip="b")
    assert robot.joint_names == ("j1",)
    dyn = robot.compile(backend="python")
    # link b: 2 kg at its frame origin on the axis: no gravity torque; inertia izz about y = 0.1
    np.testing.assert_allclose(dyn.mass_matrix([0.3]), [[0.1]], rtol=1e-14)
    np.testing.assert_allclose(dyn.gravity([0.3]), [0.0], atol=1e-14)
    with pytest.raises(ModelFileError, match="tip link 'z' is not in the file"):
        from_urdf(_write(tmp_path, body), tip="z")


def test_meshes_and_unknown_tags_are_ignored(capsys):
    robot = from_urdf(DATA / "chain6.urdf")  # meshes that do not exist, gazebo, transmission
    assert robot.n == 6
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == ""


def test_fixed_links_are_merged_into_their_parent():
    robot = from_urdf(DATA / "chain6.urdf")
    # link3 carries the 0.4 kg sensor, link6 the 0.6 kg tool (masses from the file)
    masses = [float(link.mass) for link in robot.links]
    np.testing.assert_allclose(masses, [3.7, 8.4, 2.3 + 0.4, 1.22, 1.09, 0.25 + 0.6], rtol=1e-14)


def test_gravity_is_an_option():
    """g(q) is linear in the gravity vector: reversing it flips g and leaves M alone."""
    down = from_urdf(DATA / "rpr.urdf").compile(backend="python")
    up = from_urdf(DATA / "rpr.urdf", gravity=(0, 0, 9.81)).compile(backend="python")
    q = np.array([0.3, 0.1, -0.7])
    np.testing.assert_allclose(up.gravity(q), -down.gravity(q), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(up.mass_matrix(q), down.mass_matrix(q), rtol=1e-13)
    assert np.abs(down.gravity(q)).max() > 1.0
