"""The compiled Dormand-Prince loop against SciPy's RK45, closed forms and ZOH limits."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from _tolerances import CLOSED_FORM_FACTOR, SCIPY_KINK_RTOL, SCIPY_NFEV_SLACK, SCIPY_RTOL
from adaptrack.sim import SimOptions, simulate
from codegen._zoo import (
    cache_dir,
    double_integrator,
    double_integrator_closed_form,
    scalar_adaptive,
    scalar_adaptive_rhs,
    van_der_pol,
    van_der_pol_rhs,
)


def _scipy(rhs, X0, t_final, t_eval, rtol, atol):
    return solve_ivp(rhs, (0.0, t_final), X0, method="RK45", t_eval=t_eval, rtol=rtol, atol=atol)


def _compare(run, sol, tol=SCIPY_RTOL):
    # nfev counts rhs evaluations exactly as SciPy does (f0, initial step, 6 per attempt)
    assert abs(run.nfev - sol.nfev) <= SCIPY_NFEV_SLACK, (run.nfev, sol.nfev)
    ours = np.hstack([run.x, run.c])
    np.testing.assert_allclose(ours, sol.y.T, rtol=tol, atol=tol)


@pytest.mark.parametrize("rtol, atol", [(1e-6, 1e-9), (1e-3, 1e-6), (1e-9, 1e-12)])
def test_scalar_adaptive_loop_matches_scipy_rk45(rtol, atol):
    design, ref = scalar_adaptive()
    t_eval = np.linspace(0.0, 10.0, 201)
    run = simulate(
        design,
        reference=ref,
        t_final=10.0,
        t_eval=t_eval,
        x0=[1.0],
        phat0=[-0.5],
        options=SimOptions(rtol=rtol, atol=atol, method="RK45"),  # SciPy's steps
        cache_dir=cache_dir(),
    )
    rhs = scalar_adaptive_rhs(p=1.5, k=1.0, g=2.0)
    sol = _scipy(rhs, [1.0, -0.5], 10.0, t_eval, rtol, atol)
    _compare(run, sol)
    # without t_eval SciPy returns every accepted step: the same count as ours
    steps = _scipy(rhs, [1.0, -0.5], 10.0, None, rtol, atol)
    assert run.nsteps == steps.t.size - 1


def test_van_der_pol_tracking_loop_matches_scipy_rk45():
    design, ref = van_der_pol()
    t_eval = np.linspace(0.0, 8.0, 161)
    gains = (4.0, 4.0, 2.0, 1.5)
    run = simulate(
        design,
        reference=ref,
        t_final=8.0,
        t_eval=t_eval,
        x0=[0.2, -0.1],
        p=[1.3],
        cache_dir=cache_dir(),
    )
    sol = _scipy(van_der_pol_rhs(1.3, gains), [0.2, -0.1, 0.3], 8.0, t_eval, 1e-6, 1e-9)
    _compare(run, sol)


def test_saturated_disturbed_double_integrator_matches_scipy_rk45():
    design, ref, w = double_integrator()
    opts = SimOptions(u_min=-0.4, u_max=0.4, disturbance=w, max_step=0.5)
    t_eval = np.linspace(0.0, 6.0, 121)
    run = simulate(
        design,
        reference=ref,
        t_final=6.0,
        t_eval=t_eval,
        x0=[1.0, 0.0],
        options=opts,
        cache_dir=cache_dir(),
    )

    def rhs(t, X):
        u = np.clip(-2.0 * X[0] - 3.0 * X[1], -0.4, 0.4)
        return [X[1], u + 0.5 * np.sin(2.0 * t)]

    sol = solve_ivp(rhs, (0.0, 6.0), [1.0, 0.0], t_eval=t_eval, rtol=1e-6, atol=1e-9, max_step=0.5)
    _compare(run, sol, SCIPY_KINK_RTOL)
    assert run.u.min() >= -0.4 and run.u.max() <= 0.4
    assert np.any(run.u == -0.4)  # the limit is active at the start (u = -2 unsaturated)
    np.testing.assert_array_equal(
        run.u[:, 0], np.clip(-2.0 * run.x[:, 0] - 3.0 * run.x[:, 1], -0.4, 0.4)
    )


def test_linear_feedback_matches_its_closed_form():
    design, ref, w = double_integrator()
    rtol, atol = 1e-8, 1e-10
    t_eval = np.linspace(0.0, 10.0, 51)
    for k1, k2 in [(2.0, 3.0), (5.0, 0.5)]:  # real poles; lightly damped complex poles
        run = simulate(
            design,
            reference=ref,
            t_final=10.0,
            t_eval=t_eval,
            x0=[1.0, -0.5],
            gains={"k1": k1, "k2": k2},
            options=SimOptions(rtol=rtol, atol=atol, disturbance=w),
            cache_dir=cache_dir(),
        )
        exact = double_integrator_closed_form(t_eval, [1.0, -0.5], k1, k2)
        bound = CLOSED_FORM_FACTOR * (atol + rtol * np.abs(exact))
        assert np.all(np.abs(run.x - exact) <= bound), np.abs(run.x - exact).max()


def test_zero_order_hold_converges_linearly_to_the_continuous_loop():
    design, ref = scalar_adaptive()
    kw = dict(reference=ref, t_final=5.0, x0=[1.0], phat0=[-0.5], cache_dir=cache_dir())
    opts = dict(rtol=1e-9, atol=1e-12)
    cont = simulate(design, options=SimOptions(**opts), **kw)
    errs = []
    steps = (0.04, 0.02, 0.01, 0.005)
    for Ts in steps:
        run = simulate(design, options=SimOptions(Ts=Ts, **opts), **kw)
        assert run.ok
        errs.append(np.abs(run.x - cont.x).max())
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    # a hold delays the control by Ts/2 on average: the error is O(Ts), ratio ~2 per halving
    assert np.all(np.diff(errs) < 0), errs
    assert np.all((ratios > 1.7) & (ratios < 2.3)), ratios


def test_zero_order_hold_holds_the_sample_and_keeps_integrating_c():
    design, ref = scalar_adaptive()
    Ts = 0.25
    t_eval = np.arange(65) / 32  # 8 grid points per interval, all binary-exact
    run = simulate(
        design,
        reference=ref,
        t_final=2.0,
        t_eval=t_eval,
        x0=[1.0],
        phat0=[0.0],
        options=SimOptions(Ts=Ts),
        cache_dir=cache_dir(),
    )
    # u is piecewise constant: the value at t_k = -(k + phat(t_k)) x(t_k) over [t_k, t_k+1)
    for kk in range(8):
        i0 = 8 * kk
        want = -(1.0 + run.c[i0, 0]) * run.x[i0, 0]
        assert np.all(run.u[i0 : i0 + 8, 0] == run.u[i0, 0])
        np.testing.assert_allclose(run.u[i0, 0], want, rtol=1e-14, atol=1e-15)
    want_end = -(1.0 + run.c[-1, 0]) * run.x[-1, 0]  # t_final is a sample instant
    np.testing.assert_allclose(run.u[-1, 0], want_end, rtol=1e-14, atol=1e-15)
    # the controller state moves inside an interval (c' = gamma x^2, x keeps changing)
    assert run.c[5, 0] != run.c[0, 0]


def test_first_step_and_max_step_are_honoured():
    design, ref = scalar_adaptive()
    kw = dict(reference=ref, t_final=2.0, x0=[1.0], cache_dir=cache_dir())
    run = simulate(design, options=SimOptions(max_step=0.01), **kw)
    assert run.nsteps >= 200
    rhs = scalar_adaptive_rhs(p=1.5, k=1.0, g=2.0)
    for first in (1e-3, 0.3):
        run = simulate(design, options=SimOptions(first_step=first), **kw)
        sol = solve_ivp(
            rhs, (0, 2.0), [1.0, 0.0], first_step=first, rtol=1e-6, atol=1e-9, t_eval=run.t
        )
        _compare(run, sol)
