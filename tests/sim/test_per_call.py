"""The per-call work of simulate cached or skipped: the same runs as without it.

A default grid's whole setup is cached by the identity of the call's objects, a ready
array is handed to the kernels as it is, and a batch builds its shared settings once;
none of this may change a number, a setting or a name. Compared here against the
uncached path (an explicit grid of the same points) and against numpy.require, whose
result ``kernel_array`` returned before the shortcut.
"""

from __future__ import annotations

import numpy as np
import pytest

from _tolerances import CLOSED_FORM_FACTOR
from adaptrack.sim import SimOptions, simulate, simulate_batch
from adaptrack.sim._setup import kernel_array, output_grid
from codegen._zoo import (
    cache_dir,
    double_integrator,
    double_integrator_closed_form,
    scalar_adaptive,
)

RTOL, ATOL = 1e-8, 1e-10
SPAN = 2.0


@pytest.fixture(scope="module")
def loop():
    design, ref, w = double_integrator()
    options = SimOptions(rtol=RTOL, atol=ATOL, disturbance=w)
    return design, dict(reference=ref, options=options, cache_dir=cache_dir())


def test_a_cached_setup_gives_the_run_an_explicit_grid_gives(loop):
    design, kw = loop
    first = simulate(design, x0=[1.0, 0.0], t_final=SPAN, **kw)
    again = simulate(design, x0=[1.0, 0.0], t_final=SPAN, **kw)  # the cached setup
    explicit = simulate(design, x0=[1.0, 0.0], t_final=SPAN, t_eval=output_grid(SPAN), **kw)
    assert first == again == explicit
    assert first.status.name == "OK" and first.nfev == explicit.nfev


def test_a_runs_time_grid_is_its_own(loop):
    # the cached grid is shared by the calls: a caller's edit of one run's t must not
    # reach the next run
    design, kw = loop
    run = simulate(design, x0=[1.0, 0.0], t_final=SPAN, **kw)
    run.t[:] = -1.0
    nxt = simulate(design, x0=[1.0, 0.0], t_final=SPAN, **kw)
    np.testing.assert_array_equal(nxt.t, np.linspace(0.0, SPAN, 1001))


def test_another_span_or_options_is_another_setup(loop):
    design, kw = loop
    short = simulate(design, x0=[1.0, 0.0], t_final=SPAN / 2, **kw)
    assert short.t[-1] == SPAN / 2 and short.settings["t_final"] == SPAN / 2
    loose = {
        **kw,
        "options": SimOptions(rtol=1e-5, atol=1e-7, disturbance=kw["options"].disturbance),
    }
    run = simulate(design, x0=[1.0, 0.0], t_final=SPAN, **loose)
    assert run.settings["rtol"] == 1e-5 and run.settings["atol"] == 1e-7
    # and each still the loop's solution: x1 against the closed form
    tol = CLOSED_FORM_FACTOR * 1e-5
    exact = double_integrator_closed_form(run.t[::50], [1.0, 0.0], *design.gain_values)
    np.testing.assert_allclose(run.x[::50], exact, rtol=0, atol=tol)


@pytest.mark.parametrize(
    "make",
    [
        lambda: np.arange(6.0),  # ready: handed on as it is
        lambda: np.arange(6.0)[::2],  # not contiguous
        lambda: np.arange(6),  # integers
        lambda: np.asfortranarray(np.arange(6.0).reshape(2, 3)),
        lambda: np.broadcast_to(np.arange(3.0), (2, 3)),  # read-only
        lambda: [1.0, 2.0],
    ],
)
def test_kernel_array_is_what_numpy_require_gives(make):
    a = make()
    got = kernel_array(a)
    want = np.require(a, dtype=np.float64, requirements=["C", "A", "W"])
    assert got.dtype == np.float64 and got.flags.c_contiguous and got.flags.writeable
    np.testing.assert_array_equal(got, want)
    assert (got is a) == (want is a)


def test_batch_settings_are_each_runs_own():
    design, ref = scalar_adaptive()
    x0 = np.array([[0.5], [1.5]])
    runs = simulate_batch(design, reference=ref, t_final=1.0, x0=x0, cache_dir=cache_dir())
    singles = [
        simulate(design, reference=ref, t_final=1.0, x0=row, cache_dir=cache_dir()) for row in x0
    ]
    assert [r.settings["x0"] for r in runs] == [(0.5,), (1.5,)]
    assert [r.settings for r in runs] == [s.settings for s in singles]
    assert runs[0].settings is not runs[1].settings
