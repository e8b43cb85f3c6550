"""simulate_batch(): the parallel batch equals the loop of single runs; broadcasting; errors."""

from __future__ import annotations

import numpy as np
import pytest

from _tolerances import BACKEND_RTOL, BATCH_ATOL
from adaptrack.sim import SimOptions, SimulationError, Status, simulate, simulate_batch
from codegen._zoo import cache_dir, scalar_adaptive

SEED = 7


@pytest.fixture(scope="module")
def scalar():
    return scalar_adaptive()


def _same(a, b):
    assert a.status == b.status and a.reason == b.reason and a.t_stop == b.t_stop
    assert (a.nfev, a.nsteps) == (b.nfev, b.nsteps)
    for name in ("t", "x", "c", "u", "y", "e", "phat", "V", "guard"):
        np.testing.assert_allclose(
            getattr(a, name), getattr(b, name), rtol=0, atol=BATCH_ATOL, err_msg=name
        )
    assert a.settings == b.settings


def test_batch_equals_the_loop_of_single_runs(scalar):
    design, ref = scalar
    rng = np.random.default_rng(SEED)
    N = 6
    phat0s = rng.uniform(-2.0, 2.0, (N, 1))
    ps = rng.uniform(0.5, 2.5, (N, 1))
    x0s = rng.uniform(0.5, 1.5, (N, 1))
    gainss = np.column_stack([rng.uniform(0.5, 2.0, N), np.full(N, 2.0)])
    opts = SimOptions(u_min=-3.0, u_max=3.0)
    runs = simulate_batch(
        design,
        reference=ref,
        t_final=5.0,
        x0s=x0s,
        phat0s=phat0s,
        ps=ps,
        gainss=gainss,
        options=opts,
        cache_dir=cache_dir(),
    )
    assert len(runs) == N and [r.label for r in runs] == [f"run {i}" for i in range(N)]
    for i, run in enumerate(runs):
        single = simulate(
            design,
            reference=ref,
            t_final=5.0,
            x0=x0s[i],
            phat0=phat0s[i],
            p=ps[i],
            gains=gainss[i],
            options=opts,
            label=f"run {i}",
            cache_dir=cache_dir(),
        )
        _same(run, single)
    # the runs really differ (own parameters, own steps)
    assert len({r.nfev for r in runs}) > 1


def test_batch_broadcasts_shared_arrays_and_keeps_stopped_runs(scalar):
    design, ref = scalar
    x0s = np.array([[1.0], [50.0], [0.5]])  # the middle one starts outside the bound
    runs = simulate_batch(
        design,
        reference=ref,
        t_final=2.0,
        x0s=x0s,
        phat0s=[0.5],
        options=SimOptions(state_bound=10.0),
        labels=["a", "b", "c"],
        cache_dir=cache_dir(),
    )
    assert [r.status for r in runs] == [Status.OK, Status.STATE_BOUND, Status.OK]
    assert runs[1].t.size == 1 and "exceeded bound 10" in runs[1].reason
    assert all(r.phat[0, 0] == 0.5 for r in runs) and runs[2].label == "c"
    single = simulate(
        design,
        reference=ref,
        t_final=2.0,
        x0=[0.5],
        phat0=[0.5],
        options=SimOptions(state_bound=10.0),
        label="c",
        cache_dir=cache_dir(),
    )
    _same(runs[2], single)


def test_batch_numpy_backend_matches(scalar):
    design, ref = scalar
    kw = dict(reference=ref, t_final=2.0, x0s=[[1.0], [0.7]], ps=[1.0])
    fast = simulate_batch(design, cache_dir=cache_dir(), **kw)
    slow = simulate_batch(design, backend="numpy", **kw)
    for a, b in zip(fast, slow, strict=True):
        assert a.nfev == b.nfev
        np.testing.assert_allclose(a.x, b.x, rtol=BACKEND_RTOL, atol=BACKEND_RTOL)


def test_batch_rejects_disagreeing_run_counts(scalar):
    design, ref = scalar
    with pytest.raises(SimulationError, match="disagree about the number of runs"):
        simulate_batch(design, reference=ref, t_final=1.0, x0s=np.ones((3, 1)), ps=np.ones((2, 1)))
    with pytest.raises(SimulationError, match="labels has 1 entries for 3 runs"):
        simulate_batch(design, reference=ref, t_final=1.0, x0s=np.ones((3, 1)), labels=["x"])
    with pytest.raises(SimulationError, match="x0s must have 1 entries"):
        simulate_batch(design, reference=ref, t_final=1.0, x0s=np.ones((3, 2)))
