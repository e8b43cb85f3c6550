"""Trim points and linear models: a pendulum against its closed form, the Jacobians
against central finite differences and against python-control's own linearize."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from tests._tolerances import FD_ATOL, FD_STEP, ROUNDING_ATOL, ROUNDING_RTOL

from adaptrack import Plant
from adaptrack.analysis import TRIM_ATOL, LinearModel, TrimPoint, linearize, trim
from adaptrack.synthesis import exact, mrac

x1, x2, u, a, b = sp.symbols("x1 x2 u a b", real=True)
# pendulum with viscous friction and an unknown gravity term a:
#   x1' = x2,  x2' = -a sin(x1) - b x2 + (1 + x1^2 / 10) u,  y = x1
PEND = Plant(
    name="pend",
    states=(x1, x2),
    inputs=(u,),
    rhs=(x2, -a * sp.sin(x1) - b * x2 + (1 + x1**2 / 10) * u),
    outputs=(x1,),
    parameters={a: 2.0},
    constants={b: 0.5},
)


def _F(x: np.ndarray, uu: np.ndarray, a_value: float = 2.0) -> np.ndarray:
    """The pendulum's right-hand side written by hand, for finite differences."""
    return np.array([x[1], -a_value * math.sin(x[0]) - 0.5 * x[1] + (1 + x[0] ** 2 / 10) * uu[0]])


@pytest.mark.parametrize("theta", [0.0, 0.3, -1.2, 2.5])
def test_pendulum_trim_matches_closed_form(theta):
    point = trim(PEND, y=theta)
    # closed form: x* = (theta, 0), u* = a sin(theta) / (1 + theta^2 / 10)
    expected_u = 2.0 * math.sin(theta) / (1 + theta**2 / 10)
    np.testing.assert_allclose(point.x, [theta, 0.0], rtol=ROUNDING_RTOL, atol=TRIM_ATOL)
    np.testing.assert_allclose(point.u, [expected_u], rtol=1e-10, atol=TRIM_ATOL)
    assert point.residual <= TRIM_ATOL and point.y == (theta,)
    assert isinstance(point, TrimPoint) and point.p == (2.0,)


def test_trim_with_other_parameters():
    point = trim(PEND, y=0.7, p={"a": 5.0})
    np.testing.assert_allclose(point.u, [5.0 * math.sin(0.7) / 1.049], rtol=1e-10)


def test_plant_linearization_against_finite_differences():
    point = trim(PEND, y=0.8)
    lin = linearize(PEND, point)
    x, uu = np.array(point.x), np.array(point.u)
    A = np.column_stack(
        [(_F(x + FD_STEP * e, uu) - _F(x - FD_STEP * e, uu)) / (2 * FD_STEP) for e in np.eye(2)]
    )
    B = ((_F(x, uu + FD_STEP) - _F(x, uu - FD_STEP)) / (2 * FD_STEP)).reshape(2, 1)
    np.testing.assert_allclose(lin.A, A, atol=FD_ATOL)
    np.testing.assert_allclose(lin.B, B, atol=FD_ATOL)
    np.testing.assert_array_equal(lin.C, [[1.0, 0.0]])
    np.testing.assert_array_equal(lin.D, [[0.0]])
    # and the closed form of the Jacobians
    np.testing.assert_allclose(
        lin.A,
        [[0.0, 1.0], [-2.0 * math.cos(0.8) + 2 * 0.8 / 10 * uu[0], -0.5]],
        rtol=ROUNDING_RTOL,
        atol=ROUNDING_ATOL,
    )


def test_closed_loop_of_exact_linearization_has_the_design_poles():
    point = trim(PEND, y=0.4)
    lin = linearize(exact(PEND, poles=[-2.0, -3.0]), point)
    # the exact linearizing law puts the error dynamics at the chosen poles
    np.testing.assert_allclose(np.sort(lin.poles.real), [-3.0, -2.0], atol=1e-12)
    np.testing.assert_allclose(lin.u, point.u, rtol=1e-12)
    assert "closed loop" in lin.description


def test_closed_loop_against_finite_differences_of_the_law():
    design = mrac(PEND, poles=[-2.0, -3.0], Gamma=1.0, P0=1.0)
    point = trim(PEND, y=0.4)
    lin = linearize(design, point)
    # feedback linearization with the true estimate: v = y_d'' + k1 e1 + k2 e2 with the
    # companion gains of (s + 2)(s + 3), u = (v + a sin x1 + b x2) / (1 + x1^2 / 10)

    def closed(x):
        e = np.array([x[0] - 0.4, x[1]])
        v = -6.0 * e[0] - 5.0 * e[1]
        uu = (v + 2.0 * math.sin(x[0]) + 0.5 * x[1]) / (1 + x[0] ** 2 / 10)
        return _F(x, np.array([uu]))

    x = np.array(point.x)
    A = np.column_stack(
        [(closed(x + FD_STEP * e) - closed(x - FD_STEP * e)) / (2 * FD_STEP) for e in np.eye(2)]
    )
    np.testing.assert_allclose(lin.A, A, atol=FD_ATOL)


def test_against_python_control_linearize():
    control = pytest.importorskip("control")
    point = trim(PEND, y=-0.6)
    lin = linearize(PEND, point)
    sys = control.nlsys(
        lambda t, x, u, params: _F(x, u), lambda t, x, u, params: x[:1], states=2, inputs=1,
        outputs=1,
    )  # fmt: skip
    ref = control.linearize(sys, list(point.x), list(point.u))
    np.testing.assert_allclose(lin.A, ref.A, atol=FD_ATOL)
    np.testing.assert_allclose(lin.B, ref.B, atol=FD_ATOL)
    ss = lin.to_control()
    np.testing.assert_array_equal(ss.A, lin.A)
    assert list(ss.state_labels) == ["x1", "x2"] and list(ss.input_labels) == ["u"]


def test_no_trim_point_is_a_clear_error():
    z = sp.Symbol("z", real=True)
    never = Plant(name="never", states=(z,), inputs=(u,), rhs=(1 + z**2 + 0 * u,), outputs=(z,))
    with pytest.raises(ValueError, match=r"no trim point of plant 'never' with y = \[0.5\]"):
        trim(never, y=0.5)
    with pytest.raises(ValueError, match="y must be 1 finite number"):
        trim(PEND, y=[1.0, 2.0])


def test_design_point_must_be_an_equilibrium():
    design = exact(PEND, poles=[-2.0, -3.0])
    with pytest.raises(ValueError, match="not an equilibrium of the closed loop"):
        linearize(design, [0.4, 1.0])
    assert isinstance(linearize(PEND, [0.0, 0.0], [0.0]), LinearModel)
