"""Stopping a long run: Ctrl-C and the progress hook end it with ``Status.INTERRUPTED``.

The loop is the double integrator with a sinusoidal disturbance (closed form in
``codegen._zoo``); ``max_step`` keeps its steps small, so a span of 1e12 would never
end: a test that hangs here has lost the interruption (the timeouts are generous).
"""

from __future__ import annotations

import _thread
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from _tolerances import CLOSED_FORM_FACTOR
from adaptrack.sim import (
    SimOptions,
    SimulationError,
    SimulationInterrupted,
    Status,
    simulate,
    simulate_batch,
)
from codegen._zoo import (
    cache_dir,
    double_integrator,
    double_integrator_closed_form,
    scalar_adaptive,
)

HUGE = 1e12
RTOL, ATOL = 1e-8, 1e-10


def _loop(engine: str = "generic"):
    design, ref, w = double_integrator()
    options = SimOptions(
        rtol=RTOL, atol=ATOL, disturbance=w, max_step=1e-2, max_steps=10**15, engine=engine
    )
    # grid points early in the span (reached) and one at its end (never reached)
    t_eval = np.array([0.0, 0.25, 0.5, 1.0, HUGE])
    kw = dict(reference=ref, t_final=HUGE, t_eval=t_eval, options=options, cache_dir=cache_dir())
    return design, kw


def _stop_after(calls: list[float], n: int):
    def progress(fraction: float) -> bool:
        calls.append(fraction)
        return len(calls) >= n

    return progress


def test_progress_hook_stops_a_huge_run_and_keeps_its_data():
    design, kw = _loop()
    simulate(design, x0=[1.0, 0.0], **{**kw, "t_final": 1.0, "t_eval": None})  # compiled
    calls: list[float] = []
    run = simulate(design, x0=[1.0, 0.0], progress=_stop_after(calls, 2), **kw)
    assert run.status == Status.INTERRUPTED and "interrupted at t = " in run.reason
    assert 1.0 < run.t_stop < HUGE
    assert len(calls) == 2 and all(0.0 <= f < 1.0 for f in calls) and calls[0] <= calls[1]
    # the points reached are kept and are the loop's solution
    np.testing.assert_array_equal(run.t, [0.0, 0.25, 0.5, 1.0])
    expected = double_integrator_closed_form(run.t, (1.0, 0.0), 2.0, 3.0)
    np.testing.assert_allclose(run.x, expected, atol=CLOSED_FORM_FACTOR * (ATOL + RTOL))


def test_the_specialized_engine_is_interruptible_too():
    # the loop of test_engines (compiled once per session); its steps kept small
    design, ref = scalar_adaptive()
    kw = dict(reference=ref, x0=[1.0], phat0=[-0.5], cache_dir=cache_dir())
    options = SimOptions(engine="specialized", max_step=1e-2, max_steps=10**15)
    simulate(design, t_final=1.0, options=options, **kw)  # compiled
    run = simulate(design, t_final=HUGE, options=options, progress=_stop_after([], 1), **kw)
    assert run.status == Status.INTERRUPTED and 0.0 < run.t_stop < HUGE


def test_ctrl_c_stops_a_huge_run_and_raises_with_the_partial_run():
    design, kw = _loop()
    simulate(design, x0=[1.0, 0.0], **{**kw, "t_final": 1.0, "t_eval": None})  # compiled
    timer = threading.Timer(0.5, _thread.interrupt_main)
    timer.start()
    with pytest.raises(SimulationInterrupted) as caught:
        simulate(design, x0=[1.0, 0.0], **kw)
    timer.join()
    assert isinstance(caught.value, KeyboardInterrupt)
    (run,) = caught.value.trajectories
    assert run.status == Status.INTERRUPTED and 0.0 < run.t_stop < HUGE


def _send(signum: int) -> None:
    if signum == signal.SIGINT:
        _thread.interrupt_main()  # what a Ctrl-C does, without a real signal
    else:
        os.kill(os.getpid(), signum)


@pytest.mark.skipif(not hasattr(signal, "SIGUSR1"), reason="SIGUSR1 is POSIX")
@pytest.mark.parametrize("signum", [signal.SIGINT, getattr(signal, "SIGUSR1", 0)])
def test_a_signal_whose_handler_does_not_raise_leaves_the_run_as_it_was(signum):
    # a single compiled run goes in the main thread: a signal stops it through the
    # watcher; a handler that does not raise must then get the run it would have had
    design, kw = _loop()
    span = 5000.0  # ~10^6 steps: the signal comes while the loop runs
    kw = {**kw, "t_final": span, "t_eval": np.array([0.0, 0.25, 0.5, 1.0, span])}
    plain = simulate(design, x0=[1.0, 0.0], **kw)
    seen: list[int] = []
    previous = signal.signal(signum, lambda number, frame: seen.append(number))
    timer = threading.Timer(0.05, _send, (signum,))
    try:
        timer.start()
        run = simulate(design, x0=[1.0, 0.0], **kw)
        timer.join()
    finally:
        timer.cancel()
        signal.signal(signum, previous)
    assert seen == [signum]
    assert plain.status == Status.OK and run == plain


def test_batch_stops_every_unfinished_run():
    design, kw = _loop()
    x0 = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.5]])
    simulate_batch(design, x0=x0, **{**kw, "t_final": 1.0, "t_eval": None})  # compiled
    runs = simulate_batch(design, x0=x0, progress=_stop_after([], 1), **kw)
    assert [r.status for r in runs] == [Status.INTERRUPTED] * 3
    assert all(r.t_stop < HUGE for r in runs)
    timer = threading.Timer(0.5, _thread.interrupt_main)
    timer.start()
    with pytest.raises(SimulationInterrupted) as caught:
        simulate_batch(design, x0=x0, **kw)
    timer.join()
    assert [r.status for r in caught.value.trajectories] == [Status.INTERRUPTED] * 3


def test_a_hook_that_never_stops_changes_nothing():
    design, kw = _loop()
    kw = {**kw, "t_final": 5.0, "t_eval": None}
    a = simulate(design, x0=[1.0, 0.0], **kw)
    b = simulate(design, x0=[1.0, 0.0], progress=lambda fraction: False, **kw)
    assert a.status == b.status == Status.OK and a.nfev == b.nfev
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.u, b.u)


def test_numpy_backend_is_interruptible_too():
    design, kw = _loop()
    run = simulate(design, x0=[1.0, 0.0], backend="numpy", progress=_stop_after([], 1), **kw)
    assert run.status == Status.INTERRUPTED and run.t_stop < HUGE


def test_a_progress_that_is_not_callable_is_refused():
    design, kw = _loop()
    with pytest.raises(SimulationError, match="progress must be a callable"):
        simulate(design, x0=[1.0, 0.0], progress=0.5, **kw)


PLANT = """
name = "first_order"
title = "x' = a x + u"
states = ["x1"]
inputs = ["u"]
[parameters]
a = { value = 1.0 }
[dynamics]
x1 = "a*x1 + u"
[outputs]
y = "x1"
"""
SCENARIO = """
name = "endless"
title = "a run that would not end"
plant = "first.toml"
[reference]
kind = "expression"
expression = "sin(t)"
[simulation]
t_final = 1e12
max_step = 0.01
max_steps = 1000000000000000
backend = "numpy"
x0 = [0.5]
[[design]]
label = "adaptive"
method = "mrac"
gains = [-2.0]
Gamma = 1.0
P0 = 1.0
phat0 = 0.0
"""


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child is POSIX")
def test_cli_run_interrupted_by_sigint_exits_130_with_one_line_and_no_folder(tmp_path):
    (tmp_path / "first.toml").write_text(PLANT)
    (tmp_path / "endless.toml").write_text(SCENARIO)
    out = tmp_path / "out"
    src = Path(__file__).resolve().parents[2] / "src"
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")]),
    }
    # "ready" once the command line is imported: a SIGINT after it reaches adaptrack's handler
    code = (
        "import sys; from adaptrack.cli import main; print('ready', flush=True); "
        f"sys.exit(main(['run', {str(tmp_path / 'endless.toml')!r}, '--out', {str(out)!r}]))"
    )
    child = subprocess.Popen(
        [sys.executable, "-c", code],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "ready"
        time.sleep(3.0)  # loading, synthesis: the endless run is then under way
        child.send_signal(signal.SIGINT)
        _, err = child.communicate(timeout=120)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.returncode == 130, err
    lines = err.strip().splitlines()
    assert lines[-1].startswith("adaptrack: interrupted") and "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())
    assert not list(tmp_path.glob(".adaptrack-partial*")) and not list(out.parent.glob("*partial*"))


@pytest.mark.skipif(not hasattr(os, "fork"), reason="fork is POSIX")
def test_a_forked_child_runs_after_its_parent_did():
    # the parent's worker thread does not exist in a child forked after a run: the child
    # must start its own instead of waiting on the parent's
    import multiprocessing

    design, kw = _loop()
    kw = {**kw, "t_final": 1.0, "t_eval": None}
    parent = simulate(design, x0=[1.0, 0.0], backend="numpy", **kw)
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(1) as pool:
        result = pool.apply_async(_child_final_x, (kw,))
        child_x = result.get(timeout=120)
    np.testing.assert_array_equal(child_x, parent.x[-1])


def _child_final_x(kw):
    design, _ = _loop()
    return simulate(design, x0=[1.0, 0.0], backend="numpy", **kw).x[-1]
