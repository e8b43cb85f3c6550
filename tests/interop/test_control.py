"""python-control interop: the exported closed loop simulates and linearizes as adaptrack's."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import least_squares

from _tolerances import SCIPY_RTOL
from adaptrack import load_model, mrac, nonadaptive, simulate
from adaptrack.interop import InteropError, from_control, to_control
from adaptrack.sim import SimOptions

control = pytest.importorskip("control")

T_SYM = sp.Symbol("t", real=True)
# python-control's solve_ivp RK45 and adaptrack's integrator share the tableau and
# the step control, so the runs agree to rounding amplified over the run
# (SCIPY_RTOL, relative to the size of each signal)
RTOL, ATOL = 1e-10, 1e-12
# python-control integrates with solve_ivp's default RK45; adaptrack's runs name the same
# method (not "auto", which may change)
SAME_METHOD = "RK45"
# control.linearize takes forward differences with step h = 1e-6: truncation
# h |f''| / 2 and rounding eps |f| / h, both below 1e-6 of the largest entry of
# these Jacobians (|f''| / |f'| is at most O(10) at the equilibria used); a wrong
# sign, factor or connection is O(1) relative
FD_REL = 1e-5


def _sinusoid(amplitude: float, omega: float, order: int) -> sp.ImmutableMatrix:
    y = amplitude * sp.sin(omega * T_SYM)
    return sp.ImmutableMatrix([sp.diff(y, T_SYM, k) for k in range(order + 1)])


def ex3_8_1():
    design = mrac(load_model("ex3_8_1"), gains=[-100.0, -50.0], Gamma=0.1, P0=1.0, a0=1.0)
    return design, _sinusoid(0.25, 2.0, 2), [0.0, 0.0], [5.0]


def ex6_3_1():
    # the scenario's adaptive design: its run loses its guard at t = 0.0448 (SINGULAR),
    # so the comparison stops before that
    design = mrac(load_model("ex6_3_1"), poles=[-10.0] * 4, Gamma=1.0, P0=1.0, a0=1.0)
    return design, _sinusoid(1.0, 8.0, 4), [0.0, 0.0, 0.0, 0.0], [12.0, 2.0]


def ex6_3_1_nonadaptive():
    design = nonadaptive(load_model("ex6_3_1"), poles=[-10.0] * 4, phat=[12.0, 2.0])
    return design, _sinusoid(1.0, 8.0, 4), [0.0, 0.0, 0.0, 0.0], []


@pytest.mark.parametrize(
    ("case", "t_final"), [(ex3_8_1, 1.0), (ex6_3_1, 0.04), (ex6_3_1_nonadaptive, 0.5)]
)
def test_exported_closed_loop_simulates_as_adaptrack(case, t_final):
    design, ref, x0, phat0 = case()
    systems = to_control(design, reference=ref)
    lo, hi = design.estimate_slice
    c0 = np.array(design.controller_init)
    c0[lo:hi] = phat0
    T = np.linspace(0.0, t_final, 51)
    resp = control.input_output_response(
        systems.closed_loop, T, 0.0, [*x0, *c0], solve_ivp_kwargs={"rtol": RTOL, "atol": ATOL}
    )
    run = simulate(
        design,
        reference=ref,
        t_final=t_final,
        t_eval=T,
        x0=x0,
        phat0=phat0 or None,
        options=SimOptions(rtol=RTOL, atol=ATOL, method=SAME_METHOD),
    )
    assert run.status.name == "OK"
    n = len(x0)
    for ours, theirs in (
        (run.x, resp.outputs[:n].T),
        (run.u, resp.outputs[n:].T),
        (run.c, resp.states[n:].T),
    ):
        scale = np.max(np.abs(ours), axis=0) + ATOL
        np.testing.assert_array_less(np.abs(theirs - ours) / scale, SCIPY_RTOL)


def test_signals_are_named_by_the_design():
    design, *_ = ex3_8_1()
    controller, plant, loop = to_control(design)
    assert controller.input_labels == ["x1", "x2", "yd", "yd_1", "yd_2"]
    assert controller.output_labels == ["u"]
    assert controller.state_labels == [str(s) for s in design.controller_states]
    assert plant.input_labels == ["u"] and plant.output_labels == ["x1", "x2"]
    assert plant.params == {"p": 1.0}
    assert loop.input_labels == ["yd", "yd_1", "yd_2"]
    assert loop.output_labels == ["x1", "x2", "u"]
    assert loop.nstates == 2 + design.n_controller_states


def _jacobian(design, point: dict) -> np.ndarray:
    """d[x'; c']/d[x; c] by SymPy at ``point`` (r, d, p included): the independent check."""
    plant = design.plant
    values = {**plant.constant_values, **dict(plant.parameters)}
    values.update(zip(design.gain_symbols, design.gain_values, strict=True))
    u = dict(zip(plant.inputs, design.control, strict=True))
    rhs = sp.Matrix([*sp.Matrix(plant.rhs).xreplace(u), *design.controller_rhs.xreplace(u)])
    z = sp.Matrix([*plant.states, *design.controller_states])
    J = rhs.xreplace(values).jacobian(z)
    return np.array(J.xreplace(point).evalf(), dtype=float)


# Ex 6.3.1 through its static (non-adaptive) loop: the SymPy Jacobian of its adaptive
# loop (P1 inverse in 22 states) alone takes ~5 s; Ex 3.8.1 covers the adaptive block
@pytest.mark.parametrize("case", [ex3_8_1, ex6_3_1_nonadaptive])
def test_linearization_at_an_equilibrium_matches_the_symbolic_jacobian(case):
    design, _, x0, _ = case()
    _, _, loop = to_control(design)
    n, nr = len(x0), len(design.reference_symbols)
    lo, hi = design.estimate_slice
    # regulation at the origin (y_d = 0 with its derivatives): e = 0, so the estimates
    # stay where they are (here the true values); P1 rests where its own equation does
    phat = np.array(design.plant.true_values)[: hi - lo]

    def residual(z):
        X = np.empty(n + design.n_controller_states)
        X[: n + lo] = z[: n + lo]
        X[n + lo : n + hi] = phat
        X[n + hi :] = z[n + lo :]
        return loop._rhs(0.0, X, np.zeros(nr)), X

    c_init = np.array(design.controller_init)
    start = np.concatenate([x0, c_init[:lo], c_init[hi:]])
    sol = least_squares(lambda z: residual(z)[0], start, xtol=1e-15, ftol=1e-15, gtol=1e-15)
    F0, X_eq = residual(sol.x)
    assert np.max(np.abs(F0)) < 1e-9, "not an equilibrium"
    lin = control.linearize(loop, X_eq, np.zeros(nr))
    point = dict(zip([*design.states, *design.controller_states], X_eq, strict=True))
    point.update(dict.fromkeys(design.reference_symbols, 0.0))
    J = _jacobian(design, point)
    np.testing.assert_allclose(lin.A, J, rtol=0, atol=FD_REL * np.max(np.abs(J)))


def _ex3_8_1_system(update):
    return control.nlsys(
        update,
        lambda t, x, u, params: x[0],
        states=["x1", "x2"],
        inputs=["u"],
        outputs=["y"],
        params={"p": 1.0},
        name="ex3_8_1",
    )


def test_from_control_reads_a_numpy_written_system():
    sys = _ex3_8_1_system(
        lambda t, x, u, params: np.array([params["p"] * np.sin(x[1]), -(x[0] ** 2) + u[0]])
    )
    plant = from_control(sys, parameters=["p"])
    assert plant == load_model("ex3_8_1")


def test_from_control_with_known_constants_and_default_labels():
    sys = control.nlsys(
        lambda t, x, u, params: [x[1], -params["k"] * np.cos(x[0]) + 2 * u[0]],
        None,
        states=2,
        inputs=1,
        params={"k": 3.0},
    )
    plant = from_control(sys, name="pendulum")
    x0, x1 = sp.symbols("x_0 x_1", real=True)
    k, u = sp.symbols("k u_0", real=True)
    assert plant.rhs == (x1, -k * sp.cos(x0) + 2 * u)
    assert plant.constant_values == {k: 3.0}
    assert plant.outputs == (x0, x1)


@pytest.mark.parametrize(
    ("update", "words"),
    [
        (lambda t, x, u, params: np.array([x[1], u[0] ** 2]), "not affine"),
        (lambda t, x, u, params: np.array([x[1], __import__("math").sin(x[0]) + u[0]]), "math"),
        (lambda t, x, u, params: np.array([x[1] if x[0] > 0 else 0, u[0]]), "branches"),
        (lambda t, x, u, params: np.array([x[1], np.sin(t) + u[0]]), "time-varying"),
    ],
)
def test_from_control_refuses_with_one_line(update, words):
    with pytest.raises(InteropError, match=words) as info:
        from_control(_ex3_8_1_system(update), parameters=["p"])
    assert "\n" not in str(info.value)


def test_from_control_refuses_other_objects():
    with pytest.raises(InteropError, match="NonlinearIOSystem"):
        from_control(control.tf([1], [1, 1]))
    with pytest.raises(InteropError, match="not in the system's params"):
        from_control(_ex3_8_1_system(lambda t, x, u, params: x), parameters=["q"])


def test_from_control_with_arrays_and_a_state_space_system():
    A = np.array([[0.0, 1.0], [-2.0, -3.0]])
    B = np.array([0.0, 2.0])
    x0, x1, u = sp.symbols("x_0 x_1 u_0", real=True)
    want = (x1, -2 * x0 - 3 * x1 + 2 * u)
    # matrix products and an array times a symbol stay symbolic
    sys = control.nlsys(lambda t, x, u, params: A @ x + B * u[0], None, states=2, inputs=1)
    got = from_control(sys, name="lin").rhs
    assert all(sp.nsimplify(g - w) == 0 for g, w in zip(got, want, strict=True))
    ss = control.ss(A, B.reshape(2, 1), [[1.0, 0.0]], 0.0)
    plant = from_control(ss, name="lin_ss")
    assert all(sp.nsimplify(g - w) == 0 for g, w in zip(plant.rhs, want, strict=True))
    assert sp.nsimplify(plant.outputs[0] - x0) == 0


def test_gains_and_true_parameters_are_python_control_params():
    design, ref, x0, phat0 = ex3_8_1()
    loop = to_control(design, reference=ref).closed_loop
    T = np.linspace(0.0, 0.5, 26)
    c0 = [*phat0, *design.controller_init[1:]]
    resp = control.input_output_response(
        loop,
        T,
        0.0,
        [*x0, *c0],
        params={"p": 1.5, "k_1": -80.0},
        solve_ivp_kwargs={"rtol": RTOL, "atol": ATOL},
    )
    run = simulate(
        design,
        reference=ref,
        t_final=0.5,
        t_eval=T,
        x0=x0,
        phat0=phat0,
        p={"p": 1.5},
        gains={"k_1": -80.0},
        options=SimOptions(rtol=RTOL, atol=ATOL, method=SAME_METHOD),
    )
    scale = np.max(np.abs(run.x), axis=0)
    np.testing.assert_array_less(np.abs(resp.outputs[:2].T - run.x) / scale, SCIPY_RTOL)
    default = simulate(design, reference=ref, t_final=0.5, t_eval=T, x0=x0, phat0=phat0)
    assert np.max(np.abs(default.x - run.x)) > 1e-3  # the params did change the loop
