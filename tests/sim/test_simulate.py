"""simulate(): every Trajectory field, Lyapunov decrease, clean stops, options and errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp

from _tolerances import BACKEND_RTOL
from adaptrack.sim import (
    SimOptions,
    SimulationError,
    SimulationOptionsError,
    Status,
    Trajectory,
    simulate,
)
from codegen._zoo import (
    T,
    cache_dir,
    double_integrator,
    scalar_adaptive,
    singular,
    van_der_pol,
)


@pytest.fixture(scope="module")
def scalar():
    return scalar_adaptive()


@pytest.fixture(scope="module")
def vdp_run():
    design, ref = van_der_pol()
    run = simulate(
        design, reference=ref, t_final=6.0, x0=[0.2, -0.1], label="vdp", cache_dir=cache_dir()
    )
    return design, ref, run


def test_every_field_is_filled(vdp_run):
    _, _, run = vdp_run
    assert isinstance(run, Trajectory) and run.ok and run.reason == ""
    n = run.t.size
    assert n == 1001 and run.t[0] == 0.0 and run.t[-1] == 6.0 and run.t_stop == 6.0
    shapes = dict(
        x=(n, 2),
        c=(n, 1),
        u=(n, 1),
        y=(n, 1),
        y_d=(n, 1),
        r=(n, 3),
        e=(n, 2),
        phat=(n, 1),
        guard=(n,),
        V=(n,),
    )
    for name, shape in shapes.items():
        arr = getattr(run, name)
        assert arr.shape == shape, name
        assert np.all(np.isfinite(arr)), name
    assert run.state_names == ("x1", "x2") and run.input_names == ("u",)
    assert run.output_names == ("y",) and run.controller_names == ("phat",)
    assert run.parameter_names == ("p",) and run.true_parameters == (1.0,)
    assert (run.label, run.plant, run.design) == ("vdp", "van_der_pol", "vdp_adaptive")
    assert run.nfev > 0 and run.nsteps > 0
    # independent recomputation of the derived signals from x, c and t
    tt = run.t
    s = np.minimum(tt / 2.0, 1.0)
    np.testing.assert_allclose(run.y_d[:, 0], 10 * s**3 - 15 * s**4 + 6 * s**5, atol=1e-14)
    np.testing.assert_array_equal(run.y_d[:, 0], run.r[:, 0])
    np.testing.assert_array_equal(run.y[:, 0], run.x[:, 0])
    np.testing.assert_allclose(run.e, run.x - run.r[:, :2], atol=1e-15)
    np.testing.assert_array_equal(run.phat, run.c)
    V = (run.e**2).sum(axis=1) + (1.0 - run.phat[:, 0]) ** 2 / 2.0
    np.testing.assert_allclose(run.V, V, rtol=1e-13)
    np.testing.assert_allclose(run.guard, 1.5 + np.sin(run.x[:, 0]) ** 2 / 10, rtol=1e-14)
    # settings say everything that made the run
    st = run.settings
    assert st["x0"] == (0.2, -0.1) and st["c0"] == (0.3,) and st["phat0"] == (0.3,)
    assert st["p"] == {"p": 1.0} and st["gains"]["bhat"] == 1.5
    assert st["rtol"] == 1e-6 and st["Ts"] == 0.0 and st["backend"] == "numba"
    assert st["kernel_key"] and "RK45" in st["method"]


def test_reference_object_with_vector_method_is_used(vdp_run):
    design, ref, run = vdp_run

    class Ref:
        def vector(self, orders):
            assert orders == (2,)
            return ref

    again = simulate(design, reference=Ref(), t_final=6.0, x0=[0.2, -0.1], cache_dir=cache_dir())
    np.testing.assert_array_equal(again.x, run.x)


def test_numba_and_numpy_backends_agree(vdp_run):
    design, ref, run = vdp_run
    slow = simulate(design, reference=ref, t_final=6.0, x0=[0.2, -0.1], backend="numpy")
    assert slow.nfev == run.nfev
    for name in ("x", "c", "u", "e", "V", "guard"):
        np.testing.assert_allclose(
            getattr(slow, name),
            getattr(run, name),
            rtol=BACKEND_RTOL,
            atol=BACKEND_RTOL,
            err_msg=name,
        )


def test_numpy_backend_takes_a_python_reference(vdp_run):
    design, ref, run = vdp_run
    f = sp.lambdify(T, list(ref), modules="numpy")
    called = simulate(
        design,
        reference=lambda t: np.array(f(t), dtype=float),
        t_final=6.0,
        x0=[0.2, -0.1],
        backend="numpy",
    )
    np.testing.assert_allclose(called.x, run.x, rtol=BACKEND_RTOL, atol=BACKEND_RTOL)
    with pytest.raises(SimulationError, match="callable reference runs only with backend='numpy'"):
        simulate(design, reference=lambda t: f(t), t_final=1.0, x0=[0.0, 0.0])


def test_lyapunov_function_decreases_and_matches_its_derivative(scalar):
    # V' = -2 k x^2 exactly, so V(t) - V(0) = -2 k int_0^t x^2
    design, ref = scalar
    t_eval = np.linspace(0.0, 8.0, 16001)
    run = simulate(
        design,
        reference=ref,
        t_final=8.0,
        t_eval=t_eval,
        x0=[1.0],
        phat0=[-1.0],
        options=SimOptions(rtol=1e-9, atol=1e-12),
        cache_dir=cache_dir(),
    )
    assert run.ok
    # slack: rounding of V on the grid and the solver's 1e-9 relative error on V ~ 7
    assert np.diff(run.V).max() < 1e-8
    k = 1.0
    x2 = run.x[:, 0] ** 2
    integral = np.concatenate([[0.0], np.cumsum(np.diff(run.t) * (x2[1:] + x2[:-1]) / 2)])
    # trapezoid error <= t_f dt^2 / 12 max|(x^2)''| ~ 8 * 2.5e-7 / 12 * 20 = 3e-6, plus
    # the solver's error on V (~1e-8): 1e-5 bounds both
    np.testing.assert_allclose(run.V - run.V[0], -2 * k * integral, atol=1e-5)
    assert run.V[-1] < run.V[0] - 0.5  # and it really moved


def test_p_and_gains_may_be_given_by_name(scalar):
    design, ref = scalar
    a = simulate(
        design,
        reference=ref,
        t_final=2.0,
        x0=[1.0],
        p={"p": 0.5},
        gains={"gamma": 4.0},
        cache_dir=cache_dir(),
    )
    b = simulate(
        design,
        reference=ref,
        t_final=2.0,
        x0=[1.0],
        p=[0.5],
        gains=[1.0, 4.0],
        cache_dir=cache_dir(),
    )
    np.testing.assert_array_equal(a.x, b.x)
    assert a.true_parameters == (0.5,) and a.settings["gains"] == {"k": 1.0, "gamma": 4.0}
    with pytest.raises(SimulationError, match="unknown name q"):
        simulate(design, reference=ref, t_final=2.0, x0=[1.0], gains={"q": 1.0})


# ------------------------------------------------------------------------------ stops
def test_state_bound_stops_a_diverging_loop():
    design, ref, w = double_integrator()
    run = simulate(
        design,
        reference=ref,
        t_final=20.0,
        x0=[1.0, 0.0],
        gains=[-1.0, 0.0],  # x1'' = x1 + w: unstable
        options=SimOptions(state_bound=1e3, disturbance=w),
        cache_dir=cache_dir(),
    )
    assert run.status == Status.STATE_BOUND
    assert "exceeded bound 1000 at t = " in run.reason
    # x1 ~ cosh(t) reaches 1e3 near t = acosh(1e3) = 7.6
    assert 7.0 < run.t_stop < 8.2
    assert run.t[-1] <= run.t_stop and run.t.size < 1001
    assert np.abs(run.x).max() < 2e3


def test_singular_guard_stops_cleanly():
    design, ref = singular()
    run = simulate(design, reference=ref, t_final=3.0, x0=[0.0], cache_dir=cache_dir())
    assert run.status == Status.SINGULAR
    assert "guard" in run.reason and "t = " in run.reason
    assert 0.99 < run.t_stop <= 1.0 + 1e-6  # phat = 1 - t
    assert np.all(np.abs(run.guard) > 0)


def test_non_finite_derivative_stops_cleanly():
    design, ref = singular()
    run = simulate(
        design,
        reference=ref,
        t_final=5.0,
        x0=[1.0],
        phat0=[-1.0],
        gains=[0.0, 0.5],
        cache_dir=cache_dir(),
    )
    assert run.status == Status.NON_FINITE
    assert "NaN/inf" in run.reason
    # x' = -1 + sqrt(x)/2 from x = 1: with s = sqrt(x), dt = 4 s ds / (s - 2), so x reaches
    # 0 (where sqrt turns NaN) at t = 8 ln 2 - 4 = 1.545 (hand integration)
    # (tolerance: an error ~rtol in x moves the crossing by as much, since x' = -1 there)
    np.testing.assert_allclose(run.t_stop, 8 * np.log(2) - 4, atol=1e-5)
    assert np.all(np.isfinite(run.x))


def test_step_budget_stops_cleanly(scalar):
    design, ref = scalar
    run = simulate(
        design,
        reference=ref,
        t_final=10.0,
        x0=[1.0],
        options=SimOptions(max_steps=5),
        cache_dir=cache_dir(),
    )
    assert run.status == Status.MAX_STEPS and "max_steps = 5" in run.reason
    assert run.nsteps <= 5 and run.t_stop < 10.0


def test_step_too_small_near_a_finite_time_blow_up():
    design, ref = singular()
    run = simulate(
        design,
        reference=ref,
        t_final=2.0,
        x0=[0.0],
        options=SimOptions(guard_min=0.0, state_bound=np.inf),
        cache_dir=cache_dir(),
    )
    # x = -ln(1 - t) blows up at t = 1: the solver creeps up to it and cannot pass
    assert run.status == Status.STEP_TOO_SMALL, run.reason
    assert abs(run.t_stop - 1.0) < 1e-12
    assert "fell below the minimum" in run.reason


def test_initial_state_outside_the_bound_stops_at_t0(scalar):
    design, ref = scalar
    run = simulate(
        design,
        reference=ref,
        t_final=1.0,
        x0=[10.0],
        options=SimOptions(state_bound=5.0),
        cache_dir=cache_dir(),
    )
    assert run.status == Status.STATE_BOUND and run.t_stop == 0.0
    assert run.t.size == 1 and run.x[0, 0] == 10.0


# ---------------------------------------------------------------------------- options
def test_options_are_validated_with_one_message():
    with pytest.raises(SimulationOptionsError) as info:
        SimOptions(rtol=0.0, Ts=-1.0, u_min=1.0, u_max=0.0, max_steps=0)
    msg = str(info.value)
    for word in ("rtol", "Ts", "u_min must not exceed u_max", "max_steps"):
        assert word in msg
    assert "\n" not in msg
    with pytest.raises(TypeError):
        SimOptions(tolerance=1e-3)  # unknown keyword
    with pytest.raises(SimulationOptionsError, match="disturbance must be a SymPy"):
        SimOptions(disturbance=lambda t: 0.0)
    opts = SimOptions(u_min=[-1, -2], atol=[1e-9, 1e-8])
    assert opts.u_min == (-1.0, -2.0) and opts.atol == (1e-9, 1e-8)
    assert dataclasses.replace(opts, Ts=0.1).Ts == 0.1


def test_arguments_are_validated(scalar):
    design, ref = scalar
    with pytest.raises(SimulationError, match="x0 must have 1 entries"):
        simulate(design, reference=ref, t_final=1.0, x0=[1.0, 2.0])
    with pytest.raises(SimulationError, match="t_final must be finite and > 0"):
        simulate(design, reference=ref, t_final=0.0, x0=[1.0])
    with pytest.raises(SimulationError, match=r"t_eval must lie in \[0, t_final\]"):
        simulate(design, reference=ref, t_final=1.0, t_eval=[0.0, 2.0], x0=[1.0])
    with pytest.raises(SimulationError, match="phat0 must have 1 entries"):
        simulate(design, reference=ref, t_final=1.0, x0=[1.0], phat0=[1.0, 2.0])
    with pytest.raises(SimulationError, match="atol has 3 entries"):
        simulate(design, reference=ref, t_final=1.0, x0=[1.0], options=SimOptions(atol=[1e-9] * 3))
    with pytest.raises(TypeError):
        simulate(design, reference=ref, t_final=1.0, x0=[1.0], rtol=1e-3)


def test_saturation_clips_the_applied_input(scalar):
    design, ref = scalar
    free = simulate(design, reference=ref, t_final=3.0, x0=[2.0], cache_dir=cache_dir())
    run = simulate(
        design,
        reference=ref,
        t_final=3.0,
        x0=[2.0],
        options=SimOptions(u_min=-1.0, u_max=1.0),
        cache_dir=cache_dir(),
    )
    assert free.u.min() < -1.5  # u(0) = -k x0 = -2 unsaturated
    assert run.u.min() == -1.0 and run.u.max() <= 1.0
    np.testing.assert_array_equal(
        run.u[:, 0], np.clip(-(1.0 + run.c[:, 0]) * run.x[:, 0], -1.0, 1.0)
    )
    # the plant got the clipped input: the state decays more slowly
    assert run.x[50, 0] > free.x[50, 0]
