"""Constraints and reduced coordinates (§6.4), the adaptive motion/force law and its
Lyapunov identities, and the constrained scenario files."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptrack import ModelError
from adaptrack.robots import (
    ConstrainedLaw,
    ConstrainedPlant,
    QuinticReference,
    holonomic_constraint,
    load_robot,
    simulate_constrained,
)
from adaptrack.scenarios import ScenarioError, load_scenario, parse_scenario

from .._tolerances import ROUNDING_RTOL

POINT = ["l*cos(q1) + l*cos(q1 + q2)", "l*sin(q1) + l*sin(q1 + q2)"]
# theta = A p: the base parameters (mx1_r, my1, izz1_r, mx2, my2, izz2) of the bundled arm
# from the lumped p of (6.4.49)-(6.4.52) with l1 = 0.5 (docs/robots.md)
LUMPED = np.array(
    [[2, -2, 0, 0], [0, 0, 0, 0], [1, -1, 0, 0], [0, 0, 2, 0], [0, 0, 0, -2], [0, 1, 0, 0]], float
)
P_TRUE = (6.7, 3.4, 3.0, 0.0)
#: V(t) = V(0) - int D along a run solved at rtol 1e-7: the residual is the solver's error
#: on V (~1e-8 relative observed); 1e-6 is far below any violation of the identity (a wrong
#: sign or a missing term gives residuals of order 1)
IDENTITY_RTOL = 1e-6


@pytest.fixture(scope="module")
def setup():
    robot = load_robot("arm2_ex6_4_1")
    con = holonomic_constraint(
        robot, surface="1 - 4*x**2 - y**2", point=POINT, constants={"l": 0.5}, dependent=["q1"]
    )
    return robot, robot.compile(), con


def test_t_m_is_6_4_56(setup):
    """T_m's entry against the printed (6.4.56): (l/3)(cos(q1+q2)/x_c - 4 sin(q1+q2)/y_c),
    and the defining properties: J T_m has no free column (the force acts on x_1 only) and
    Q(x) lies on the constraint."""
    _, _, con = setup
    for q2 in (0.9, 1.2, 1.5):
        q = con.joint_position([q2], [0.5, q2])
        assert abs(con.residual(q)[0]) < 1e-14
        xc, yc, _ = con.end_effector(q)
        w = 0.5 / 3 * (np.cos(q.sum()) / xc - 4 * np.sin(q.sum()) / yc)
        assert con.t_m(q)[0, 1] == pytest.approx(w, rel=ROUNDING_RTOL)
        assert abs((con.jacobian(q) @ con.t_m(q))[0, 1]) < 1e-14
        x, _ = con.reduced(q, [0.0, 0.0])
        assert abs(x[0]) < 1e-14 and x[1] == q2


def test_t_m_dot_is_the_time_derivative(setup):
    """T_m' along a motion against a central difference of T_m(q(t)) with q(t) = q + t q'."""
    _, _, con = setup
    q, qd, h = np.array([0.6, 1.1]), np.array([0.3, -0.7]), 1e-6
    fd = (con.t_m(q + h * qd) - con.t_m(q - h * qd)) / (2 * h)
    np.testing.assert_allclose(con.t_m_dot(q, qd), fd, rtol=1e-7, atol=1e-8)


def test_bad_constraints_are_refused(setup):
    robot, _, _ = setup
    with pytest.raises(ModelError, match="unknown name"):
        holonomic_constraint(robot, surface="x**2 + w - 1", point=POINT, constants={"l": 0.5})
    with pytest.raises(ModelError, match="exactly one of"):
        holonomic_constraint(robot, phi="q1", surface="x", point=POINT)
    with pytest.raises(ModelError, match="not joints"):
        holonomic_constraint(robot, phi="q1 + q2", dependent=["q7"])
    with pytest.raises(ModelError):
        holonomic_constraint(robot, phi="__import__('os')")


def _run(setup, force, adaptation, t_final=0.6):
    _, dyn, con = setup
    q0 = con.joint_position([0.8957], [0.84, 0.8957])
    law = ConstrainedLaw(
        constraint=con,
        dynamics=dyn,
        reference=QuinticReference(start=(0.8957,), end=(1.2,), t1=1.0),
        lambda_d=(5.0,),
        phat0=(4.3, 1.9, 1.6, 0.5),
        lumped=LUMPED,
        force=force,
        adaptation=adaptation,
    )
    plant = ConstrainedPlant(constraint=con, dynamics=dyn)
    return law, simulate_constrained(plant, law, t_final=t_final, q0=q0, n_points=61, p_true=P_TRUE)


@pytest.mark.parametrize(
    ("force", "adaptation"),
    [("cancel", "gradient"), ("feedforward", "gradient"), ("cancel", "least_squares")],
)
def test_lyapunov_identity_along_runs(setup, force, adaptation):
    """Theorem 6.4.1 (and 6.4.2, and the variant): V(t) = V(0) - int_0^t D, D = r1^T k_d r1
    (+ sigma/2 |eps|^2, - e_f^T Lambda2 A_f e_f), with V from the true M and p; V decreases."""
    _, run = _run(setup, force, adaptation)
    assert run.ok
    assert run.settings["lyapunov_identity_residual"] < IDENTITY_RTOL
    assert np.all(np.diff(run.V) <= IDENTITY_RTOL * run.V[0])
    assert run.V[-1] < run.V[0]


def test_law_cancels_the_measured_force(setup):
    """At one state the corrected law's torque satisfies, with the force the DAE gives,
    T_m^T (u + J^T lambda) = Ybar phat - k_d r1 (the closed loop (6.4.24))."""
    _, dyn, con = setup
    law, _ = _run(setup, "cancel", "gradient", t_final=0.01)
    q = con.joint_position([1.0], [0.6, 1.0])
    qd, c = np.array([0.2, 0.4]), np.array([5.0, 2.0, 2.5, 0.1, 0.3])
    cmd = law.command(0.3, q, qd, c)
    lam = np.array([4.2])  # any measured force: the law is affine in it
    u = cmd.u0 + cmd.B @ lam
    p = cmd.parts
    a_r = p["a_r0"] + p["a_lam"] @ lam
    ybar = p["tm"].T @ dyn.slotine_li_regressor(q, qd, p["w_r"], a_r) @ LUMPED
    lhs = p["tm"].T @ (u + con.jacobian(q).T @ lam)
    np.testing.assert_allclose(lhs, ybar @ c[:4] - 100.0 * p["r1"], rtol=1e-10, atol=1e-10)


def test_scenario_end_points_on_the_ellipse():
    """ex6_4_1 starts at (0.25, 0.8660) and ends at (0.4330, 0.5), both on 4x^2 + y^2 = 1."""
    s = load_scenario("ex6_4_1")
    con = s.constraint
    q0, q1 = np.array(s.fields["_q0"]), np.array(s.fields["_q1"])
    for q, point in ((q0, (0.25, np.sqrt(3) / 2)), (q1, (np.sqrt(3) / 4, 0.5))):
        p = con.end_effector(q)
        np.testing.assert_allclose(p[:2], point, atol=1e-12)
        assert abs(4 * p[0] ** 2 + p[1] ** 2 - 1) < 1e-12


def test_scenario_errors_are_one_line():
    text = """
name = "bad"
robot = "arm2_ex6_4_1"
[constrained]
surface = "1 - 4*x**2 - yy**2"
point = ["0.5*cos(q1)", "0.5*sin(q1)"]
start = [0.25, 0.866]
end = [0.43, 0.5]
q_guess = [0.8, 0.9]
lambda_d = [5.0]
motion_time = 2.0
[constrained.simulation]
t_final = 1.0
[[design]]
label = "a"
"""
    with pytest.raises(ScenarioError, match="unknown name") as exc:
        parse_scenario(text, filename="bad.toml")
    assert "\n" not in str(exc.value)
    with pytest.raises(ScenarioError, match="differs from the robot's base parameters"):
        parse_scenario(
            text.replace("yy", "y")
            + '[constrained.parameters]\nnames = ["a"]\ntrue = [1.0]\n'
            + 'theta = { mx1_r = "a", my1 = "0", izz1_r = "a", mx2 = "a", my2 = "0", '
            + 'izz2 = "a" }\n',
            filename="bad.toml",
        )


def test_cli_bad_constrained_file_exits_2(tmp_path, capsys):
    from adaptrack.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "bad"\nrobot = "arm2_ex6_4_1"\n[constrained]\nsurface = "x"\n'
        'point = ["cos(q1)"]\n[[design]]\nlabel = "a"\n',
        encoding="utf-8",
    )
    assert main(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and "point" in err


@settings(max_examples=25, deadline=None)
@given(q2=st.floats(0.6, 1.9), rate=st.floats(-2.0, 2.0))
def test_reduced_coordinates_properties(setup, q2, rate):
    """Anywhere on the arc of Example 6.4.1 (x, y > 0, away from dphi/dq1 = 0): Q(X(q)) = q,
    the constraint force has no free component (J T_m e_2 = 0), and a velocity tangent to
    the constraint has x_1' = 0 and J q' = 0."""
    _, _, con = setup
    q = con.joint_position([q2], [0.5, q2])
    p = con.end_effector(q)
    if not (p[0] > 0.05 and p[1] > 0.05):
        return
    qd = con.t_m(q) @ np.array([0.0, rate])
    x, xd = con.reduced(q, qd)
    assert abs(x[0]) < 1e-12 and abs(xd[0]) < 1e-12 and xd[1] == pytest.approx(rate)
    np.testing.assert_allclose(con.joint_position([x[1]], q), q, atol=1e-12)
    assert abs(con.jacobian(q) @ con.t_m(q)[:, 1]) < 1e-12
    assert abs(con.jacobian(q) @ qd) < 1e-12
