"""DOP853 in the compiled step loop: SciPy's DOP853, its order, and RK45 on Ex 3.8.1."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from _tolerances import CLOSED_FORM_FACTOR, SCIPY_RTOL
from adaptrack import load_model
from adaptrack.sim import SimOptions, SimulationOptionsError, simulate, simulate_batch
from adaptrack.synthesis import mrac, sinusoid
from codegen._zoo import (
    cache_dir,
    double_integrator,
    double_integrator_closed_form,
    scalar_adaptive,
    scalar_adaptive_rhs,
    van_der_pol,
    van_der_pol_rhs,
)

D8 = "DOP853"


def _same(a, b):
    assert a.status == b.status and a.nfev == b.nfev and a.nsteps == b.nsteps
    for name in ("t", "x", "c", "u", "e", "guard"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.mark.parametrize("rtol, atol", [(1e-6, 1e-9), (1e-3, 1e-6), (1e-10, 1e-12)])
def test_scalar_adaptive_loop_matches_scipy_dop853(rtol, atol):
    design, ref = scalar_adaptive()
    t_eval = np.linspace(0.0, 10.0, 201)
    options = SimOptions(rtol=rtol, atol=atol, method=D8)
    run = simulate(
        design,
        reference=ref,
        t_final=10.0,
        t_eval=t_eval,
        x0=[1.0],
        phat0=[-0.5],
        options=options,
        cache_dir=cache_dir(),
    )
    rhs = scalar_adaptive_rhs(p=1.5, k=1.0, g=2.0)
    kw = dict(method=D8, rtol=rtol, atol=atol)
    sol = solve_ivp(rhs, (0.0, 10.0), [1.0, -0.5], t_eval=t_eval, **kw)
    # the same step control: the same evaluations (f0, the initial step, 12 per attempt,
    # 3 for the interpolant of each step with grid points) and the same steps
    assert run.nfev == sol.nfev
    assert run.nsteps == solve_ivp(rhs, (0.0, 10.0), [1.0, -0.5], **kw).t.size - 1
    np.testing.assert_allclose(np.hstack([run.x, run.c]), sol.y.T, rtol=SCIPY_RTOL, atol=SCIPY_RTOL)
    assert run.settings["method"].startswith("DOP853")


def test_van_der_pol_tracking_loop_matches_scipy_dop853():
    design, ref = van_der_pol()
    t_eval = np.linspace(0.0, 8.0, 161)
    run = simulate(
        design,
        reference=ref,
        t_final=8.0,
        t_eval=t_eval,
        x0=[0.2, -0.1],
        p=[1.3],
        options=SimOptions(rtol=1e-8, atol=1e-10, method=D8),
        cache_dir=cache_dir(),
    )
    rhs = van_der_pol_rhs(1.3, (4.0, 4.0, 2.0, 1.5))
    kw = dict(method=D8, rtol=1e-8, atol=1e-10)
    sol = solve_ivp(rhs, (0.0, 8.0), [0.2, -0.1, 0.3], t_eval=t_eval, **kw)
    # the reference has a kink at t = 2 (its piecewise y_d): near it a step accepted by
    # one error norm and rejected by the other (the last bits of the sums differ) sends
    # the step sequences apart, so the counts are compared loosely and the states as two
    # solutions of the same ODE, each within its tolerance
    assert run.ok and abs(run.nfev - sol.nfev) <= 0.15 * sol.nfev, (run.nfev, sol.nfev)
    tol = CLOSED_FORM_FACTOR * (1e-8 + 1e-10)
    np.testing.assert_allclose(np.hstack([run.x, run.c]), sol.y.T, rtol=tol, atol=tol)


@pytest.mark.parametrize(
    "method, order, steps", [("DOP853", 8, (0.4, 0.2, 0.1)), ("RK45", 5, (0.1, 0.05, 0.025))]
)
def test_fixed_step_error_falls_with_the_order_of_the_method(method, order, steps):
    # steps forced to h (first_step = max_step = h; loose tolerances accept every step):
    # the global error at t = 2 against the closed form falls as h^order
    design, ref, w = double_integrator()
    t_final, x0 = 2.0, (1.0, 0.0)
    exact = double_integrator_closed_form(np.array([t_final]), x0, 2.0, 3.0)[0]
    errors = []
    for h in steps:
        options = SimOptions(
            method=method, rtol=1.0, atol=1.0, first_step=h, max_step=h, disturbance=w
        )
        run = simulate(
            design,
            reference=ref,
            t_final=t_final,
            t_eval=[0.0, t_final],
            x0=x0,
            options=options,
            cache_dir=cache_dir(),
        )
        assert run.ok and run.nsteps in (round(t_final / h), round(t_final / h) + 1)
        errors.append(np.abs(run.x[-1] - exact).max())
    # log2 of the error ratio of halved steps tends to the order as h -> 0 (the last
    # halving is within half an order of it; a method one order off fails)
    slopes = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert abs(slopes[-1] - order) < 0.5, (errors, slopes)


def test_batch_equals_the_loop_of_single_runs():
    design, ref = scalar_adaptive()
    kw = dict(reference=ref, t_final=3.0, cache_dir=cache_dir(), options=SimOptions(method=D8))
    phat0s = np.linspace(-1.0, 1.0, 4)[:, None]
    batch = simulate_batch(design, x0=[1.0], phat0=phat0s, **kw)
    for i, run in enumerate(batch):
        assert run.ok and run.nsteps > 5
        _same(run, simulate(design, x0=[1.0], phat0=phat0s[i], **kw))


@pytest.mark.slow  # compiles the specialized loop and batches for a design (a few minutes)
def test_engines_agree_bit_for_bit():
    design, ref = scalar_adaptive()
    kw = dict(reference=ref, t_final=3.0, cache_dir=cache_dir())
    phat0s = np.linspace(-1.0, 1.0, 4)[:, None]
    runs = {}
    for engine in ("generic", "specialized"):
        options = SimOptions(engine=engine, method=D8)
        runs[engine] = simulate_batch(design, x0=[1.0], phat0=phat0s, options=options, **kw)
        runs[engine].append(simulate(design, x0=[1.0], phat0=[-0.5], options=options, **kw))
    for a, b in zip(runs["generic"], runs["specialized"], strict=True):
        _same(a, b)
    # and the final-state batches of both methods
    for method in ("RK45", D8):
        finals = [
            simulate_batch(
                design,
                x0=[1.0],
                phat0=phat0s,
                options=SimOptions(engine=engine, method=method, output="final"),
                **kw,
            )
            for engine in ("generic", "specialized")
        ]
        for a, b in zip(*finals, strict=True):
            assert a.nfev == b.nfev and a.metrics == b.metrics
            np.testing.assert_array_equal(a.x, b.x)


def test_numpy_backend_runs_the_same_dop853():
    design, ref = scalar_adaptive()
    kw = dict(reference=ref, t_final=3.0, x0=[1.0], phat0=[-0.5], cache_dir=cache_dir())
    fast = simulate(design, options=SimOptions(method=D8), **kw)
    slow = simulate(design, options=SimOptions(method=D8), backend="numpy", **kw)
    assert fast.nfev == slow.nfev and fast.nsteps == slow.nsteps
    np.testing.assert_allclose(slow.x, fast.x, rtol=SCIPY_RTOL, atol=SCIPY_RTOL)


def test_dop853_and_rk45_agree_on_example_3_8_1():
    # Algorithm I on Ex 3.8.1 (phat(0) = 2): both methods at tight tolerances give the
    # same run to well within the tolerance of a closed-form comparison
    plant = load_model("ex3_8_1")
    design = mrac(plant, gains=(-100.0, -50.0), Gamma=0.1, P0=1.0, a0=1.0, phat0=(2.0,))
    runs = {
        m: simulate(
            design,
            reference=sinusoid(0.25, 2.0),
            t_final=5.0,
            x0=(0.0, 0.0),
            options=SimOptions(rtol=1e-10, atol=1e-12, method=m),
            cache_dir=cache_dir(),
        )
        for m in ("RK45", D8)
    }
    rk, d8 = runs["RK45"], runs[D8]
    assert rk.ok and d8.ok
    tol = CLOSED_FORM_FACTOR * (1e-12 + 1e-10)
    np.testing.assert_allclose(d8.x, rk.x, rtol=tol, atol=tol)
    np.testing.assert_allclose(d8.phat, rk.phat, rtol=tol, atol=tol)
    # the eighth-order method needs fewer evaluations at this tolerance
    assert d8.nfev < rk.nfev


def test_an_unknown_method_is_refused_naming_the_choices():
    with pytest.raises(
        SimulationOptionsError, match="method must be one of auto, RK45, DOP853, Radau, BDF"
    ):
        SimOptions(method="euler")
