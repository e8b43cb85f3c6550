"""The stiff path (SimOptions(method="Radau" / "BDF")): agreement with the explicit engine,
the automatic choice, stops and refusals."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from adaptrack import load_model
from adaptrack.sim import SimOptions, SimulationOptionsError, Status, simulate, simulate_batch
from adaptrack.synthesis import mrac, nonadaptive

RTOL, ATOL = 1e-8, 1e-10


@pytest.fixture(scope="module")
def full():
    return load_model("ex7_3_1")


@pytest.fixture(scope="module")
def adaptive(full):
    return mrac(full.reduce(), gains=[-20, -10], Gamma=10.0, P0=10.0, a0=1.0, phat0=[1.5])


def _zero(design):
    return sp.ImmutableMatrix([0] * len(design.reference_symbols))


@pytest.mark.parametrize("mu", [1e-2, 1e-3])
@pytest.mark.parametrize("method", ["Radau", "BDF"])
def test_implicit_agrees_with_rk45_where_both_run(full, adaptive, mu, method):
    kw = dict(reference=_zero(adaptive), t_final=4.0, x0=[0.5, 0.0], mu=mu)
    explicit = simulate(adaptive, full, options=SimOptions(rtol=RTOL, atol=ATOL), **kw)
    implicit = simulate(
        adaptive, full, options=SimOptions(rtol=RTOL, atol=ATOL, method=method), **kw
    )
    assert explicit.ok and implicit.ok, (explicit.reason, implicit.reason)
    assert implicit.settings["method"].startswith(method)
    # two solvers at rtol 1e-8 on a well-damped loop: the global errors are ~100 x the
    # local tolerance on the states' scale (0.5), the P1 entries (~10) a little more
    scale = np.abs(explicit.x).max(axis=0) + 1.0
    np.testing.assert_array_less(np.abs(implicit.x - explicit.x).max(axis=0), 1e3 * RTOL * scale)
    np.testing.assert_allclose(implicit.phat, explicit.phat, rtol=0, atol=1e3 * RTOL)
    np.testing.assert_allclose(implicit.eta, explicit.eta, rtol=0, atol=1e4 * RTOL)
    if mu == 1e-3 and method == "Radau":
        assert implicit.nfev < explicit.nfev  # stiffness: fewer evaluations


def test_auto_chooses_radau_below_the_threshold(full, adaptive):
    kw = dict(reference=_zero(adaptive), t_final=0.5, x0=[0.5, 0.0])
    assert simulate(adaptive, full, mu=1e-6, **kw).settings["method"].startswith("Radau")
    assert simulate(adaptive, full, mu=1e-2, **kw).settings["method"].startswith("RK45")
    forced = simulate(
        adaptive, full, mu=1e-6, options=SimOptions(method="RK45", max_steps=50), **kw
    )
    assert forced.status == Status.MAX_STEPS


def test_a_diverging_run_stops_at_the_state_bound_on_both_paths(full):
    design = nonadaptive(full.reduce(), phat=[1.0], gains=[-20.0, -10.0])
    kw = dict(reference=_zero(design), t_final=20.0, x0=[0.1, 0.0], mu=0.3)
    runs = {}
    for method in ("RK45", "Radau"):
        run = simulate(design, full, options=SimOptions(state_bound=10.0, method=method), **kw)
        assert run.status == Status.STATE_BOUND, run.reason
        assert "exceeded bound 10" in run.reason
        runs[method] = run
    # each stops at its first accepted step past the bound (the steps differ); up to the
    # earlier stop the two runs are the same solution
    n = min(len(r.t) for r in runs.values()) - 1
    np.testing.assert_allclose(runs["Radau"].x[:n], runs["RK45"].x[:n], rtol=1e-3, atol=1e-5)
    assert max(abs(r.t_stop - runs["RK45"].t_stop) for r in runs.values()) < 0.1


def test_batch_on_the_implicit_path_equals_single_runs(full, adaptive):
    opts = SimOptions(rtol=RTOL, atol=ATOL, method="Radau")
    kw = dict(reference=_zero(adaptive), t_final=0.5, options=opts)
    runs = simulate_batch(adaptive, full, x0=[[0.5, 0.0], [0.2, 0.1]], mu=[1e-3, 1e-4], **kw)
    for run, x0, mu in zip(runs, ([0.5, 0.0], [0.2, 0.1]), (1e-3, 1e-4), strict=True):
        one = simulate(adaptive, full, x0=x0, mu=mu, **kw)
        assert np.array_equal(run.x, one.x) and run.settings["full_order"]["mu"] == mu


def test_sampled_control_and_unknown_methods_are_refused(full, adaptive):
    with pytest.raises(SimulationOptionsError, match="continuous control only"):
        simulate(
            adaptive,
            full,
            reference=_zero(adaptive),
            t_final=0.1,
            options=SimOptions(method="Radau", Ts=0.01),
        )
    with pytest.raises(SimulationOptionsError, match="method must be one of"):
        SimOptions(method="LSODA")
