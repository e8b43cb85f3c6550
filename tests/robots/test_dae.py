"""The constrained DAE: contact force and acceleration against hand derivations, drift with
and without Baumgarte stabilisation, a reduced-coordinate ODE as a second method, stops."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from adaptrack.robots import (
    ConstrainedPlant,
    QuinticReference,
    holonomic_constraint,
    load_robot,
    simulate_constrained,
)
from adaptrack.robots._constrained_control import Command
from adaptrack.sim import Status

from .._tolerances import CLOSED_FORM_FACTOR, ROUNDING_RTOL

# the thesis's lumped parameters (6.4.49)-(6.4.52) and e2 = g / l1 of the bundled arm
ALPHA, BETA, EPS, GAMMA, E2 = 6.7, 3.4, 3.0, 0.0, 19.6
POINT = ["l*cos(q1) + l*cos(q1 + q2)", "l*sin(q1) + l*sin(q1 + q2)"]


@dataclass(frozen=True, kw_only=True)
class OpenLoop:
    """A constant torque: the law interface of ``simulate_constrained`` with no states."""

    torque: tuple[float, ...]
    lambda_d: tuple[float, ...] = (0.0,)
    reference: QuinticReference = field(
        default_factory=lambda: QuinticReference(start=(0.0,), end=(0.0,), t1=1.0)
    )
    adaptation: str = "none"
    force: str = "open loop"
    state_names: tuple[str, ...] = ()
    n_parameters: int = 0
    _A: np.ndarray = field(default_factory=lambda: np.zeros((6, 0)))

    def initial_state(self) -> np.ndarray:
        return np.zeros(0)

    def command(self, t, q, qd, c) -> Command:
        return Command(u0=np.asarray(self.torque, float), B=np.zeros((2, 1)), parts={})

    def derivative(self, cmd, lam, qdd) -> np.ndarray:
        return np.zeros(0)


@pytest.fixture(scope="module")
def arm():
    robot = load_robot("arm2_ex6_4_1")
    return robot, robot.compile()


def test_locked_elbow_is_a_pendulum(arm):
    """phi = q2 locks the elbow: the arm is one rigid pendulum. By (6.4.46)-(6.4.48) at q2 = 0,
    q1'' = -(eps + alpha - beta) e2 cos q1 / (alpha + 2 eps), and the elbow torque the
    constraint supplies is lambda = (beta + eps) q1'' + eps e2 cos q1; from rest at q1 = 0.3
    the simulated q1(t) is the pendulum ODE's solution (a second method)."""
    robot, dyn = arm
    con = holonomic_constraint(robot, phi="q2", dependent=["q2"])
    plant = ConstrainedPlant(constraint=con, dynamics=dyn)
    q0 = 0.3
    run = simulate_constrained(
        plant,
        OpenLoop(torque=(0.0, 0.0)),
        t_final=1.0,
        q0=[q0, 0.0],
        n_points=101,
        rtol=1e-10,
        atol=1e-12,
    )
    assert run.ok
    inertia, moment = ALPHA + 2 * EPS, (EPS + ALPHA - BETA) * E2
    qdd0 = -moment * np.cos(q0) / inertia
    lam0 = (BETA + EPS) * qdd0 + EPS * E2 * np.cos(q0)
    lam = run.y[:, run.output_names.index("lambda1")]
    assert lam[0] == pytest.approx(lam0, rel=1e-9)
    ref = solve_ivp(
        lambda t, s: [s[1], -moment * np.cos(s[0]) / inertia],
        (0, 1),
        [q0, 0.0],
        t_eval=run.t,
        rtol=1e-12,
        atol=1e-12,
    )
    np.testing.assert_allclose(run.x[:, 0], ref.y[0], atol=CLOSED_FORM_FACTOR * 1e-10)
    # and lambda along the run from the same closed form
    qdd = -moment * np.cos(ref.y[0]) / inertia
    np.testing.assert_allclose(lam, (BETA + EPS) * qdd + EPS * E2 * np.cos(ref.y[0]), rtol=1e-6)


def _ellipse(robot):
    con = holonomic_constraint(
        robot, surface="1 - 4*x**2 - y**2", point=POINT, constants={"l": 0.5}, dependent=["q1"]
    )
    return con, con.joint_position([0.9], [0.84, 0.9])


def test_baumgarte_bounds_the_drift(arm):
    """The unactuated arm sliding on the ellipse for 4 s at a loose tolerance: with
    Baumgarte's terms the drift stays at the solver's level, with plain index reduction
    it grows (the drift of the position is the double integral of the acceleration
    constraint's error)."""
    robot, dyn = arm
    con, q0 = _ellipse(robot)
    plant = ConstrainedPlant(constraint=con, dynamics=dyn)
    kw = dict(t_final=4.0, q0=q0, n_points=81, rtol=1e-5, atol=1e-7, method="RK45", drift_tol=1.0)
    law = OpenLoop(torque=(0.0, 0.0))
    phi = {}
    for name, b in (("stab", (20.0, 20.0)), ("plain", (0.0, 0.0))):
        run = simulate_constrained(plant, law, baumgarte=b, **kw)
        assert run.ok
        phi[name] = np.abs(run.y[:, run.output_names.index("phi1")])
        assert run.settings["max_abs_phi"] == pytest.approx(phi[name].max(), rel=ROUNDING_RTOL)
    assert phi["stab"].max() < 1e-5
    assert phi["plain"][-20:].max() > 100 * phi["stab"][-20:].max()
    assert phi["plain"][-20:].max() > 10 * phi["plain"][:20].max()


def test_ellipse_reduced_ode(arm):
    """The unactuated arm sliding on the ellipse 4x^2 + y^2 = 1: the DAE's q2(t) equals the
    reduced-coordinate ODE Mbar x2'' + Cbar x2' + gbar = 0 (T_m of (6.4.56), solved by
    scipy), a second method."""
    robot, dyn = arm
    con, q0 = _ellipse(robot)
    plant = ConstrainedPlant(constraint=con, dynamics=dyn)
    law = OpenLoop(torque=(0.0, 0.0))
    # (up to 0.4 s: near 0.48 s the tool reaches y = 0, where dphi/dq1 = -6 x y vanishes and
    # the reduced coordinates end; the DAE goes on)
    fine = simulate_constrained(plant, law, t_final=0.4, q0=q0, n_points=41, rtol=1e-10, atol=1e-12)

    def reduced(t, s):
        q = con.joint_position([s[0]], guess)
        tm = con.t_m(q)
        qd = tm @ np.array([0.0, s[1]])
        tmd = con.t_m_dot(q, qd)
        # T_m^T (M (T_m x'' + T_m' x') + C q' + g) = 0, only the free row is an equation
        m = tm.T @ dyn.mass_matrix(q) @ tm
        rhs = -tm.T @ (
            dyn.mass_matrix(q) @ tmd @ np.array([0.0, s[1]]) + dyn.coriolis(q, qd) + dyn.gravity(q)
        )
        guess[:] = q
        return [s[1], rhs[1] / m[1, 1]]

    guess = q0.copy()
    ref = solve_ivp(reduced, (0, 0.4), [q0[1], 0.0], t_eval=fine.t, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(fine.x[:, 1], ref.y[0], atol=CLOSED_FORM_FACTOR * 1e-10)


def test_contact_force_is_the_normal_force(arm):
    """For a surface constraint lambda is in newtons: J^T lambda = J_p^T (lambda n), n the unit
    normal grad S / |grad S| at the contact point."""
    robot, _ = arm
    con = holonomic_constraint(
        robot, surface="1 - 4*x**2 - y**2", point=POINT, constants={"l": 0.5}
    )
    q = con.joint_position([1.2], [0.5, 1.2])
    p = con.end_effector(q)
    n = np.array([-8 * p[0], -2 * p[1]]) / np.hypot(8 * p[0], 2 * p[1])
    l = 0.5
    jp = np.array(
        [
            [-l * np.sin(q[0]) - l * np.sin(q.sum()), -l * np.sin(q.sum())],
            [l * np.cos(q[0]) + l * np.cos(q.sum()), l * np.cos(q.sum())],
        ]
    )
    np.testing.assert_allclose(con.jacobian(q)[0], jp.T @ n, rtol=ROUNDING_RTOL, atol=1e-14)


def test_drift_past_tolerance_stops_the_run(arm):
    robot, dyn = arm
    con = holonomic_constraint(
        robot, surface="1 - 4*x**2 - y**2", point=POINT, constants={"l": 0.5}
    )
    q0 = con.joint_position([0.9], [0.84, 0.9])
    run = simulate_constrained(
        ConstrainedPlant(constraint=con, dynamics=dyn),
        OpenLoop(torque=(0.0, 0.0)),
        t_final=0.5,
        q0=q0,
        baumgarte=(0.0, 0.0),
        drift_tol=1e-12,
        rtol=1e-4,
        atol=1e-6,
    )
    assert run.status is Status.EVENT
    assert "drift" in run.reason and run.t_stop < 0.5


def test_diverging_run_is_a_result(arm):
    """A huge constant torque drives the arm past the state bound: a status, not an error."""
    robot, dyn = arm
    con = holonomic_constraint(robot, phi="q2", dependent=["q2"])
    run = simulate_constrained(
        ConstrainedPlant(constraint=con, dynamics=dyn),
        OpenLoop(torque=(1e6, 0.0)),
        t_final=1.0,
        q0=[0.0, 0.0],
        state_bound=100.0,
    )
    assert run.status is Status.STATE_BOUND and run.t_stop < 1.0


def test_zero_order_hold_converges_to_the_continuous_law(arm):
    """The law of §6.4 held over Ts: the joint trajectory approaches the continuous law's at
    first order in Ts (halving Ts about halves the largest difference)."""
    from adaptrack.robots import ConstrainedLaw

    robot, dyn = arm
    con, q0 = _ellipse(robot)
    law = ConstrainedLaw(
        constraint=con,
        dynamics=dyn,
        reference=QuinticReference(start=(q0[1],), end=(q0[1] + 0.3,), t1=0.3),
        lambda_d=(5.0,),
        phat0=tuple(dyn.theta),
        force="feedforward",
    )
    plant = ConstrainedPlant(constraint=con, dynamics=dyn)
    kw = dict(t_final=0.3, q0=q0, n_points=31, rtol=1e-9, atol=1e-11)
    cont = simulate_constrained(plant, law, **kw)
    gaps = []
    for ts in (2e-3, 1e-3):
        held = simulate_constrained(plant, law, Ts=ts, **kw)
        assert held.ok
        gaps.append(np.max(np.abs(held.x[:, :2] - cont.x[:, :2])))
    assert 1.5 < gaps[0] / gaps[1] < 3.0
