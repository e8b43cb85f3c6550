"""``progress=True``: a tqdm bar on a terminal or in a notebook, silence elsewhere.

The loop is the double integrator of ``codegen._zoo`` (closed form there); the bar
must not change a run, so each run is compared bit for bit with the same run
without one.
"""

from __future__ import annotations

import io

import numpy as np
import pytest

from adaptrack.sim import SimulationError, Status, _progress, simulate, simulate_batch
from codegen._zoo import cache_dir, double_integrator


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _loop():
    from adaptrack.sim import SimOptions

    design, ref, w = double_integrator()
    options = SimOptions(disturbance=w)
    return design, dict(reference=ref, t_final=2.0, options=options, cache_dir=cache_dir())


X0 = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.5]])


def test_the_bar_reaches_the_total_on_a_terminal(monkeypatch):
    design, kw = _loop()
    plain = simulate_batch(design, x0=X0, **kw)
    term = Terminal()
    monkeypatch.setattr(_progress.sys, "stderr", term)
    runs = simulate_batch(design, x0=X0, progress=True, **kw)
    text = term.getvalue()
    assert "simulate_batch" in text and "100%" in text
    for a, b in zip(plain, runs, strict=True):
        assert a.status == b.status == Status.OK
        np.testing.assert_array_equal(a.x, b.x)
    single = simulate(design, x0=X0[0], progress=True, **kw)
    assert "simulate:" in term.getvalue()
    np.testing.assert_array_equal(single.x, plain[0].x)


def test_no_output_when_stderr_is_not_a_terminal(capsys):
    design, kw = _loop()
    run = simulate(design, x0=X0[0], progress=True, **kw)
    simulate_batch(design, x0=X0, progress=True, **kw)
    assert run.status == Status.OK
    assert capsys.readouterr().err == ""


def test_the_bar_follows_the_hook_and_never_goes_back(monkeypatch):
    monkeypatch.setattr(_progress.sys, "stderr", Terminal())
    bar = _progress.ProgressBar("demo")
    assert bar.hook(0.3) is None  # None: the bar never stops a run
    assert bar.bar.n == bar.done == pytest.approx(30.0)
    bar.hook(0.2)
    assert bar.bar.n == bar.done == pytest.approx(30.0)
    bar.hook(1.5)
    assert bar.bar.n == bar.done == pytest.approx(100.0)
    bar.close()


def test_a_notebook_gets_tqdm_auto(monkeypatch):
    import tqdm.auto

    made: list[dict] = []

    class Widget:
        def __init__(self, **kw):
            made.append(kw)
            self.n = 0.0

        def update(self, step):
            self.n += step

        def close(self):
            made.append({"closed": True})

    monkeypatch.setattr(_progress, "_in_notebook", lambda: True)
    monkeypatch.setattr(tqdm.auto, "tqdm", Widget)
    design, kw = _loop()
    run = simulate(design, x0=X0[0], progress=True, **kw)
    assert run.status == Status.OK
    assert made[0]["desc"] == "simulate" and made[0]["total"] == 100.0
    assert made[-1] == {"closed": True}


def test_outside_ipython_there_is_no_notebook():
    # pytest does not run in an IPython kernel, whether or not IPython is importable
    assert _progress._in_notebook() is False


def test_false_is_no_hook_and_a_callable_is_unchanged():
    design, kw = _loop()
    calls: list[float] = []
    a = simulate(design, x0=X0[0], progress=False, **kw)
    b = simulate(design, x0=X0[0], progress=lambda f: calls.append(f), **kw)
    np.testing.assert_array_equal(a.x, b.x)
    with pytest.raises(SimulationError, match="progress must be a callable"):
        simulate(design, x0=X0[0], progress="yes", **kw)
