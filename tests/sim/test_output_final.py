"""``SimOptions(output="final")``: final states and in-loop metrics equal the grid's."""

from __future__ import annotations

import math

import numpy as np
import pytest

from _tolerances import ROUNDING_ATOL, ROUNDING_RTOL
from adaptrack.analysis import metrics
from adaptrack.sim import (
    RunSummary,
    SimOptions,
    SimulationError,
    Status,
    simulate,
    simulate_batch,
)
from codegen._zoo import cache_dir, scalar_adaptive, singular

SHARED = ("rms_e1", "rms_e1_tail", "max_abs_e1", "max_abs_e1_tail", "iae", "ise")
SHARED += ("control_effort", "max_abs_u")


def _compare(summary, run):
    """The summary's numbers against the same run on the grid, recomputed from its arrays."""
    assert isinstance(summary, RunSummary)
    assert summary.status == run.status and summary.reason == run.reason
    assert summary.t_stop == run.t_stop and summary.samples == run.t.size
    assert summary.nfev == run.nfev and summary.nsteps == run.nsteps
    grid = metrics(run, tail_fraction=0.2).to_dict()
    for name in SHARED:
        a, b = summary.metrics[name], grid[name]
        assert (a is None) == (b is None), name
        if b is not None:
            assert math.isclose(a, b, rel_tol=ROUNDING_RTOL, abs_tol=ROUNDING_ATOL), (name, a, b)
    assert summary.metrics["min_abs_guard"] == np.abs(run.guard).min()
    if run.V is None:
        assert summary.metrics["lyapunov_rise"] is None
    else:  # the Lyapunov check's statistic: max_j (V_j - min_{i<j} V_i)^+
        rise = run.V[1:] - np.minimum.accumulate(run.V[:-1])
        assert summary.metrics["lyapunov_rise"] == max(float(rise.max()), 0.0)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_final_metrics_equal_the_grid_metrics_of_the_same_runs(backend):
    design, ref = scalar_adaptive()
    phat0 = np.linspace(-1.0, 1.0, 5)[:, None]
    kw = dict(reference=ref, t_final=3.0, x0=[1.0], phat0=phat0, backend=backend)
    kw["cache_dir"] = cache_dir()
    grid = simulate_batch(design, **kw)
    final = simulate_batch(design, options=SimOptions(output="final"), **kw)
    for summary, run in zip(final, grid, strict=True):
        _compare(summary, run)
        # the final state is the last grid point's state, bit for bit (same steps)
        np.testing.assert_array_equal(summary.x, run.x[-1])
        np.testing.assert_array_equal(summary.phat, run.phat[-1])
        assert summary.ok and summary.settings["phat0"] == tuple(run.phat[0])


def test_a_run_that_stops_early_is_summarised_up_to_its_stop():
    # the guard phat = 1 - t reaches zero at t = 1 (SINGULAR): min |guard| is the last value
    design, ref = singular()
    kw = dict(reference=ref, t_final=3.0, x0=[0.0], backend="numpy")
    (run,) = simulate_batch(design, **kw)
    (summary,) = simulate_batch(design, options=SimOptions(output="final"), **kw)
    assert run.status == Status.SINGULAR and summary.status == Status.SINGULAR
    _compare(summary, run)
    assert summary.metrics["min_abs_guard"] < 1.0 and summary.t_stop < 3.0


def test_final_runs_can_be_interrupted_by_the_progress_hook():
    design, ref = scalar_adaptive()
    options = SimOptions(output="final", max_step=1e-2, max_steps=10**15)
    runs = simulate_batch(
        design,
        reference=ref,
        t_final=1e12,
        x0=[1.0],
        phat0=[[0.0], [0.5]],
        options=options,
        backend="numpy",
        progress=lambda fraction: True,
    )
    assert [r.status for r in runs] == [Status.INTERRUPTED] * 2
    assert all(r.t_stop < 1e12 for r in runs)


def test_simulate_refuses_final_output_and_names_the_batch():
    design, ref = scalar_adaptive()
    with pytest.raises(SimulationError, match="is for simulate_batch"):
        simulate(design, reference=ref, t_final=1.0, options=SimOptions(output="final"))


def test_an_unknown_output_is_refused():
    with pytest.raises(SimulationError, match="output must be one of grid, final"):
        SimOptions(output="stride")


def test_batch_frame_tabulates_summaries_with_their_metrics():
    from adaptrack.sim import batch_frame

    design, ref = scalar_adaptive()
    kw = dict(reference=ref, t_final=2.0, x0=[1.0], phat0=[[0.0], [0.5]], backend="numpy")
    final = simulate_batch(design, options=SimOptions(output="final"), **kw)
    frame = batch_frame(final)
    assert list(frame["label"]) == ["run 0", "run 1"] and list(frame["status"]) == ["OK"] * 2
    for i, summary in enumerate(final):
        assert frame.loc[i, "x (final)"] == summary.x[0]
        assert frame.loc[i, "phat:p (final)"] == summary.phat[0]
        assert frame.loc[i, "rms_e1"] == summary.metrics["rms_e1"]
