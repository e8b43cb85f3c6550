"""Model domains, user stop events, checks before a run, reasons, batch tables.

Most tests use x' = 1/phat with phat constant: x(t) = x0 + t / phat0 in closed
form, which fixes when a domain bound or an event is crossed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from adaptrack import ModelError, Plant
from adaptrack.sim import (
    DEFAULT_MEMORY_BUDGET,
    MAX_GRID_POINTS,
    MIN_SPAN,
    SimOptions,
    SimulationError,
    SimulationOptionsError,
    Status,
    StopEvent,
    batch_dataset,
    batch_frame,
    output_grid,
    simulate,
    simulate_batch,
)
from codegen._zoo import EMPTY, cache_dir, singular

T = sp.Symbol("t", real=True)


def _falling():
    """x' = 1/phat, phat' = -d0 (the singular zoo loop without its sqrt term): with
    phat0 = -1 and d0 = 0, x = x0 - t."""
    from adaptrack.synthesis._design import Design

    x, u, ph, d0 = sp.symbols("x u phat d0", real=True)
    plant = Plant(name="integrator", states=(x,), inputs=(u,), rhs=(u,), outputs=(x,))
    design = Design(
        method="falling",
        plant=plant,
        controller_states=(ph,),
        controller_init=(1.0,),
        reference_symbols=(),
        reference_orders=(),
        gain_symbols=(d0,),
        gain_values=(0.0,),
        control=sp.ImmutableMatrix([1 / ph]),
        controller_rhs=sp.ImmutableMatrix([-d0]),
        error=sp.ImmutableMatrix([x]),
        lyapunov=None,
        guard=ph,
        estimate_slice=(0, 1),
    )
    return design, dict(reference=EMPTY, phat0=[-1.0])


# x' is constant, so the error estimate is zero and steps grow tenfold: a step bound
# makes "the first accepted step past the crossing" precise
H = 0.01
STEPS = SimOptions(max_step=H)


def _domain_plant(design, label="x > 0", shift=0.0):
    """The design's plant with the declared domain ``x - shift > 0`` (``Plant.domain``)."""
    p = design.plant
    (x,) = p.states
    return Plant(
        name=p.name,
        states=p.states,
        inputs=p.inputs,
        rhs=p.rhs,
        outputs=p.outputs,
        operating_point=(shift + 1.0,),
        domain=((label, x - shift),),
    )


# ----------------------------------------------------------------------------- domain
def test_a_run_leaving_the_declared_domain_stops_naming_it():
    design, kw = _falling()
    plant = _domain_plant(design)
    run = simulate(design, plant, t_final=3.0, x0=[1.0], options=STEPS, cache_dir=cache_dir(), **kw)
    assert run.status == Status.EVENT
    assert "left the model's domain" in run.reason and "x > 0 (x > 0)" in run.reason
    assert "state at the stop: x = " in run.reason
    # x = 1 - t reaches 0 at t = 1; the stop is the first accepted step past it
    assert 1.0 <= run.t_stop <= 1.0 + H + 1e-12
    np.testing.assert_allclose(run.x[:, 0], 1.0 - run.t, rtol=0, atol=1e-12)
    # without the domain the same run reaches t_final
    free = simulate(design, t_final=3.0, x0=[1.0], cache_dir=cache_dir(), **kw)
    assert free.ok and free.x[-1, 0] == pytest.approx(-2.0, abs=1e-12)


def test_numpy_backend_stops_at_the_same_step():
    design, kw = _falling()
    plant = _domain_plant(design)
    a = simulate(design, plant, t_final=3.0, x0=[1.0], options=STEPS, cache_dir=cache_dir(), **kw)
    b = simulate(design, plant, t_final=3.0, x0=[1.0], options=STEPS, backend="numpy", **kw)
    assert (a.status, a.t_stop, a.nsteps) == (b.status, b.t_stop, b.nsteps)


def test_initial_state_outside_the_domain_is_refused():
    design, kw = _falling()
    plant = _domain_plant(design, label="x above 2", shift=2.0)
    with pytest.raises(SimulationError, match=r"x0 = \[x = 1\] is outside the model's domain"):
        simulate(design, plant, t_final=1.0, x0=[1.0], backend="numpy", **kw)
    with pytest.raises(SimulationError, match=r"\(run 1\) is outside"):
        simulate_batch(design, plant, t_final=1.0, x0=[[3.0], [1.0]], backend="numpy", **kw)


def test_a_malformed_domain_is_refused():
    design, _ = _falling()
    p = design.plant
    with pytest.raises(ModelError, match="domain entries must be"):
        Plant(
            name=p.name,
            states=p.states,
            inputs=p.inputs,
            rhs=p.rhs,
            outputs=p.outputs,
            domain=("x",),
        )


# ----------------------------------------------------------------------------- events
def test_user_events_stop_the_run_and_are_named():
    design, kw = _falling()
    (x,) = design.plant.states
    events = (StopEvent(name="half way", expression=x - 0.5),)
    run = simulate(
        design,
        t_final=3.0,
        x0=[1.0],
        options=SimOptions(events=events, max_step=H),
        cache_dir=cache_dir(),
        **kw,
    )
    assert run.status == Status.EVENT and "stop event 'half way'" in run.reason
    assert 0.5 <= run.t_stop <= 0.5 + H + 1e-12  # x = 1 - t crosses 0.5 at t = 0.5
    timed = simulate(
        design,
        t_final=3.0,
        x0=[1.0],
        options=SimOptions(events=(StopEvent(name="clock", expression=T - 0.3),), max_step=H),
        backend="numpy",
        **kw,
    )
    assert timed.status == Status.EVENT and 0.3 <= timed.t_stop <= 0.3 + H + 1e-12


def test_bad_events_are_refused():
    design, kw = _falling()
    (x,) = design.plant.states
    q = sp.Symbol("q")
    with pytest.raises(SimulationOptionsError, match="event 'e' uses q"):
        simulate(
            design,
            t_final=1.0,
            x0=[1.0],
            options=SimOptions(events=(StopEvent(name="e", expression=x - q),)),
            backend="numpy",
            **kw,
        )
    with pytest.raises(SimulationError, match=r"event 'zero' .* is 0 at t = 0"):
        simulate(
            design,
            t_final=1.0,
            x0=[1.0],
            options=SimOptions(events=(StopEvent(name="zero", expression=x - 1),)),
            backend="numpy",
            **kw,
        )
    with pytest.raises(SimulationOptionsError, match="event names must be unique"):
        SimOptions(events=(StopEvent(name="a", expression=x), StopEvent(name="a", expression=x)))
    with pytest.raises(SimulationOptionsError, match="StopEvent objects"):
        SimOptions(events=(("a", x),))
    with pytest.raises(SimulationOptionsError, match="non-empty string"):
        StopEvent(name="", expression=x)


# ------------------------------------------------------------------- defaults, statuses
def test_x0_defaults_to_the_operating_point_in_both_entry_points():
    design, kw = _falling()
    p = design.plant
    plant = Plant(
        name=p.name,
        states=p.states,
        inputs=p.inputs,
        rhs=p.rhs,
        outputs=p.outputs,
        operating_point=(0.25,),
    )
    one = simulate(design, plant, t_final=1.0, backend="numpy", **kw)
    (batch,) = simulate_batch(design, plant, t_final=1.0, backend="numpy", **kw)
    assert one.x[0, 0] == batch.x[0, 0] == 0.25
    np.testing.assert_allclose(one.x[:, 0], 0.25 - one.t, atol=1e-12)


def test_str_of_a_status_is_its_name():
    for status in Status:
        assert str(status) == status.name and f"{status}" == status.name


def test_reasons_name_the_state_and_explain_a_stiff_stop():
    design, ref = singular()
    run = simulate(design, reference=ref, t_final=3.0, x0=[0.0], cache_dir=cache_dir())
    assert run.status == Status.SINGULAR and "(state at the stop: x = " in run.reason
    stiff = simulate(
        design,
        reference=ref,
        t_final=2.0,
        x0=[0.0],
        options=SimOptions(guard_min=0.0, state_bound=np.inf),
        cache_dir=cache_dir(),
    )
    assert stiff.status == Status.STEP_TOO_SMALL
    assert "probably stiff (high gain" in stiff.reason and "Ts=" in stiff.reason


# ---------------------------------------------------------------------- checks, limits
def test_spans_and_grids_out_of_range_are_refused_up_front():
    design, kw = _falling()
    with pytest.raises(SimulationError, match="shorter than the shortest span"):
        simulate(design, t_final=5e-324, x0=[1.0], backend="numpy", **kw)
    assert MIN_SPAN == 1e-9
    with pytest.raises(SimulationError, match="n_points must be between 2 and 10,000,000"):
        output_grid(1.0, 10**10)
    with pytest.raises(SimulationError, match="n_points must be between"):
        output_grid(1.0, 10**30)
    with pytest.raises(SimulationError, match="finite and > 0"):
        output_grid(math.inf, 10)
    assert output_grid(2.0, 3).tolist() == [0.0, 1.0, 2.0]
    assert MAX_GRID_POINTS == 10**7


def test_the_memory_estimate_is_checked_against_the_budget():
    design, kw = _falling()
    # per grid point: X = (x, phat) (2) + u (1) + r (0) + y (1) + e (1) + V, guard, t (3)
    need = 8 * 8 * 1001
    ok = simulate(
        design, t_final=1.0, x0=[1.0], options=SimOptions(memory_budget=need), backend="numpy", **kw
    )
    assert ok.ok
    with pytest.raises(SimulationError, match=r"over memory_budget"):
        simulate(
            design,
            t_final=1.0,
            x0=[1.0],
            options=SimOptions(memory_budget=need - 1),
            backend="numpy",
            **kw,
        )
    with pytest.raises(SimulationError, match=r"3 run\(s\) x 1,001 grid points x 8 values"):
        simulate_batch(
            design,
            t_final=1.0,
            x0=[[1.0], [2.0], [3.0]],
            options=SimOptions(memory_budget=3 * need - 1),
            backend="numpy",
            **kw,
        )
    assert SimOptions().memory_budget == DEFAULT_MEMORY_BUDGET == 2 * 1024**3
    with pytest.raises(SimulationOptionsError, match="memory_budget must be > 0"):
        SimOptions(memory_budget=0)


def _tracking_design():
    """x' = u, u = yd' - (x - yd): the reference vector is r = (yd, yd')."""
    from adaptrack.synthesis._design import Design

    x, u, yd, yd1 = sp.symbols("x u yd yd1", real=True)
    plant = Plant(name="int", states=(x,), inputs=(u,), rhs=(u,), outputs=(x,))
    return Design(
        method="track",
        plant=plant,
        controller_states=(),
        controller_init=(),
        reference_symbols=(yd, yd1),
        reference_orders=(1,),
        gain_symbols=(),
        gain_values=(),
        control=sp.ImmutableMatrix([yd1 - (x - yd)]),
        controller_rhs=EMPTY,
        error=sp.ImmutableMatrix([x - yd]),
        lyapunov=None,
        guard=sp.Integer(1),
    )


@pytest.mark.parametrize(
    ("reference", "where"),
    [
        (lambda t: (sp.sqrt(t), 1 / (2 * sp.sqrt(t))), "t = 0"),
        (lambda t: (sp.log(t), 1 / t), "t = 0"),
        (lambda t: (1 / (t - 1), -1 / (t - 1) ** 2), "t = 1"),
    ],
)
def test_a_reference_singular_on_the_span_is_refused(reference, where):
    design = _tracking_design()
    ref = sp.ImmutableMatrix(reference(T))
    with pytest.raises(SimulationError, match=f"reference is not finite at {where}"):
        simulate(design, reference=ref, t_final=2.0, x0=[1.0], backend="numpy")


def test_a_reference_that_is_not_smooth_enough_is_refused():
    design = _tracking_design()
    step = 2 * sp.Heaviside(T - 1)
    ref = sp.ImmutableMatrix([step, sp.diff(step, T)])  # 2 DiracDelta(t - 1)
    with pytest.raises(SimulationOptionsError, match=r"not smooth enough .*DiracDelta"):
        simulate(design, reference=ref, t_final=2.0, x0=[1.0], cache_dir=cache_dir())
    # a smooth one runs: y_d = sin t tracked from x0 = y_d(0) exactly (e' = -e, e(0) = 0)
    smooth = sp.ImmutableMatrix([sp.sin(T), sp.cos(T)])
    run = simulate(design, reference=smooth, t_final=2.0, x0=[0.0], backend="numpy")
    np.testing.assert_allclose(run.x[:, 0], np.sin(run.t), atol=1e-6)


# ----------------------------------------------------------------------------- batches
def test_batch_keywords_are_those_of_simulate_and_plurals_warn():
    design, kw = _falling()
    runs = simulate_batch(design, t_final=1.0, x0=[[1.0], [2.0]], backend="numpy", **kw)
    with pytest.warns(DeprecationWarning, match=r"x0s=\.\.\.\) is now x0="):
        old = simulate_batch(design, t_final=1.0, x0s=[[1.0], [2.0]], backend="numpy", **kw)
    for a, b in zip(runs, old, strict=True):
        np.testing.assert_array_equal(a.x, b.x)
    with pytest.raises(SimulationError, match="give x0= or x0s=, not both"):
        with pytest.warns(DeprecationWarning):
            simulate_batch(design, t_final=1.0, x0=[1.0], x0s=[1.0], backend="numpy", **kw)
    with pytest.raises(SimulationError, match="unexpected keyword"):
        simulate_batch(design, t_final=1.0, x0z=[1.0], backend="numpy", **kw)


def test_a_wrong_per_run_shape_gets_a_hint():
    design, kw = _falling()
    kw.pop("phat0")
    with pytest.raises(SimulationError, match=r"pass shape \(5, 1\)"):
        simulate_batch(
            design, t_final=1.0, x0=[1.0], phat0=np.linspace(-2, -1, 5), backend="numpy", **kw
        )


def test_batch_tables_hold_status_reason_and_final_values():
    design, kw = _falling()
    plant = _domain_plant(design)
    runs = simulate_batch(
        design, plant, t_final=2.0, x0=[[1.0], [3.0]], labels=["a", "b"], backend="numpy", **kw
    )
    frame = batch_frame(runs)
    assert frame["label"].tolist() == ["a", "b"]
    assert frame["status"].tolist() == ["EVENT", "OK"]
    assert frame["complete"].tolist() == [False, True]
    assert "left the model's domain" in frame.loc[0, "reason"]
    # run b: x = 3 - t, at t = 2 the final value is 1 (closed form)
    assert frame.loc[1, "x (final)"] == pytest.approx(1.0, abs=1e-12)
    assert frame["phat0 (final)"].tolist() == [-1.0, -1.0]  # phat' = 0 (d0 = 0)
    ds = batch_dataset(runs)
    assert list(ds["run"].values) == ["a", "b"]
    assert float(ds["x_final"].sel(run="b", state="x")) == pytest.approx(1.0, abs=1e-12)
    assert str(ds["status"].sel(run="a").values) == "EVENT"
    assert float(ds["t_stop"].sel(run="b")) == 2.0
