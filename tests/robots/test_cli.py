"""``adaptrack robot``: the JSON contract, Y theta = tau = M qdd + Cqd + g, exit codes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from adaptrack.cli import main

DATA = Path(__file__).parent / "data"
KEYS = {"joints", "M", "Cqd", "g", "tau", "Y", "theta"}


@pytest.mark.parametrize(
    ("model", "state"),
    [
        ("arm2_ex6_4_1", "q=0.1,0.2;qd=0.3,-0.4;qdd=1,2"),
        (str(DATA / "rpr.urdf"), "q=0.3 0.1 -1;qd=1,2,3;qdd=-1,0.5,2"),
    ],
)
def test_json_contract(capsys, model, state):
    assert main(["robot", model, "--eval", state, "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d) == KEYS
    m, y, theta = np.array(d["M"]), np.array(d["Y"]), np.array(d["theta"])
    qdd = np.array([float(v) for v in state.split("qdd=")[1].replace(",", " ").split()])
    tau = np.array(d["tau"])
    np.testing.assert_allclose(y @ theta, tau, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(m @ qdd + np.array(d["Cqd"]) + np.array(d["g"]), tau, atol=1e-9)
    assert len(d["joints"]) == len(tau) == y.shape[0]


def test_values_of_the_thesis_arm(capsys):
    """(6.4.46) at q2 = 0.2: d11 = 6.7 + 6 cos 0.2, d12 = 3.4 + 3 cos 0.2, d22 = 3.4;
    (6.4.48) at qd = 0: g = e2 (3 cos(q1 + q2) + 3.3 cos q1, 3 cos(q1 + q2)), e2 = 19.6."""
    assert main(["robot", "arm2_ex6_4_1", "--eval", "q=0.1,0.2"]) == 0
    d = json.loads(capsys.readouterr().out)
    c = np.cos(0.2)
    np.testing.assert_allclose(d["M"], [[6.7 + 6 * c, 3.4 + 3 * c], [3.4 + 3 * c, 3.4]], rtol=1e-14)
    g = 19.6 * np.array([3 * np.cos(0.3) + 3.3 * np.cos(0.1), 3 * np.cos(0.3)])
    np.testing.assert_allclose(d["g"], g, rtol=1e-13)
    np.testing.assert_allclose(d["Cqd"], [0, 0], atol=1e-15)


def test_text_format(capsys):
    assert main(["robot", "arm2_ex6_4_1", "--format", "text", "--eval", "q=pi/2,0"]) == 0
    out = capsys.readouterr().out
    assert "izz1_r" in out and "2 joints (shoulder, elbow)" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["robot", "nothing_like_this"], "no robot file or bundled robot named"),
        (["robot", "/nonexistent/r.urdf"], "no such file"),
        (["robot", "arm2_ex6_4_1", "--eval", "q=1"], "q needs 2 values"),
        (["robot", "arm2_ex6_4_1", "--eval", "x=1,2"], "expected 'q=...;qd=...;qdd=...'"),
        (["robot", "arm2_ex6_4_1", "--eval", "q=__import__('os'),1"], "--eval q"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, args, message):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err
    assert err.count("\n") == 1


def test_bad_urdf_exits_2(tmp_path, capsys):
    path = tmp_path / "bad.urdf"
    path.write_text("<robot name='r'><link name='a'>", encoding="utf-8")
    assert main(["robot", str(path)]) == 2
    assert "not a valid URDF file" in capsys.readouterr().err
