"""The generic engine (one compiled step loop, the design's functions by pointer) and the
specialized one (a loop compiled per design, functions inlined) give the same numbers."""

from __future__ import annotations

import numpy as np
import pytest

from adaptrack.sim import SimOptions, simulate, simulate_batch
from adaptrack.sim._simulate import SimulationOptionsError
from codegen._zoo import cache_dir, scalar_adaptive


def _same(a, b):
    # the same floating-point operations in the same order: equal bit for bit
    assert a.status == b.status and a.nfev == b.nfev and a.nsteps == b.nsteps
    for name in ("t", "x", "c", "u", "e", "V", "guard", "r"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_engines_agree_bit_for_bit_on_single_runs_and_batches():
    design, ref = scalar_adaptive()
    kw = dict(reference=ref, t_final=3.0, cache_dir=cache_dir())
    runs = {
        e: simulate(design, x0=[1.0], phat0=[-0.5], options=SimOptions(engine=e), **kw)
        for e in ("generic", "specialized")
    }
    assert runs["generic"].ok and runs["generic"].nsteps > 10
    _same(runs["generic"], runs["specialized"])
    phat0s = np.linspace(-1.0, 1.0, 5)[:, None]
    batches = {
        e: simulate_batch(design, x0s=[1.0], phat0s=phat0s, options=SimOptions(engine=e), **kw)
        for e in ("generic", "specialized")
    }
    for a, b in zip(batches["generic"], batches["specialized"], strict=True):
        _same(a, b)
    _same(batches["generic"][1], simulate(design, x0=[1.0], phat0=phat0s[1], **kw))


def test_unknown_engine_is_refused():
    with pytest.raises(SimulationOptionsError, match="engine must be one of generic, specialized"):
        SimOptions(engine="fast")
