"""The step loop's results do not move when its code is reorganised: equal bit for bit.

``data/engine_bits.npz`` holds runs of the zoo's arithmetic-only loops (no libm call
whose last bit could differ between platforms: only +, -, *, / and sqrt, which IEEE
754 rounds exactly) computed by the engine before its fill, error-norm and run-loop
functions were merged and split (RK45 and DOP853; continuous, under a zero-order
hold, stopped by the guard; a grid batch and a final-output batch). The same runs
now must give the same numbers with ``numpy.array_equal``: a reorganisation that
keeps the mathematics keeps every floating-point operation and its order.

Regenerate only on purpose (a change of the method), with
``PYTHONPATH=src python tests/sim/test_engine_bits.py --write``, and say so.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

if __name__ == "__main__":  # the --write path runs from the repository root
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from adaptrack.sim import SimOptions, simulate, simulate_batch
from codegen._zoo import cache_dir, scalar_adaptive, singular

DATA = Path(__file__).with_name("data") / "engine_bits.npz"
METHODS = ("RK45", "DOP853")


def _put(out: dict, tag: str, run) -> None:
    for name in ("t", "x", "c", "u", "e", "V", "guard"):
        value = getattr(run, name)
        if value is not None:
            out[f"{tag}/{name}"] = np.asarray(value)
    out[f"{tag}/counts"] = np.array([run.nfev, run.nsteps, int(run.status)])


def _runs(method: str, cache: str) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    design, ref = scalar_adaptive()
    kw = dict(reference=ref, cache_dir=cache, t_eval=np.linspace(0.0, 2.0, 81))
    options = SimOptions(rtol=1e-8, atol=1e-10, method=method)
    _put(
        out,
        "continuous",
        simulate(design, t_final=2.0, x0=[1.0], phat0=[-0.5], options=options, **kw),
    )
    held = SimOptions(rtol=1e-6, atol=1e-9, method=method, Ts=0.05)
    _put(out, "hold", simulate(design, t_final=2.0, x0=[1.0], phat0=[0.3], options=held, **kw))
    phat0s = np.array([[-1.0], [0.25], [1.5]])
    for i, run in enumerate(
        simulate_batch(design, t_final=2.0, x0=[1.0], phat0=phat0s, options=options, **kw)
    ):
        _put(out, f"batch{i}", run)
    final = SimOptions(rtol=1e-8, atol=1e-10, method=method, output="final")
    for i, s in enumerate(
        simulate_batch(design, t_final=2.0, x0=[1.0], phat0=phat0s, options=final, **kw)
    ):
        out[f"final{i}/x"] = np.concatenate([s.x, s.c])
        out[f"final{i}/metrics"] = np.array(
            [np.nan if v is None else v for v in s.metrics.values()]
        )
        out[f"final{i}/counts"] = np.array([s.nfev, s.nsteps, int(s.status)])
    stop, ref = singular()  # the guard phat = 1 - t reaches zero at t = 1
    _put(
        out,
        "singular",
        simulate(
            stop,
            reference=ref,
            t_final=3.0,
            t_eval=np.linspace(0.0, 3.0, 61),
            x0=[0.0],
            options=SimOptions(method=method),
            cache_dir=cache,
        ),
    )
    return {f"{method}/{k}": v for k, v in out.items()}


@pytest.mark.parametrize("method", METHODS)
def test_runs_equal_those_of_the_engine_before_its_reorganisation(method):
    with np.load(DATA) as data:
        expected = {k: data[k] for k in data.files if k.startswith(f"{method}/")}
    got = _runs(method, cache_dir())
    assert sorted(got) == sorted(expected)
    assert got[f"{method}/continuous/counts"][1] > 10  # a run of many steps, not a trivial one
    for key, value in expected.items():
        assert np.array_equal(got[key], value, equal_nan=True), key


if __name__ == "__main__" and "--write" in sys.argv:
    DATA.parent.mkdir(exist_ok=True)
    cache = os.environ.get("ADAPTRACK_CACHE_DIR") or cache_dir()
    np.savez_compressed(DATA, **{k: v for m in METHODS for k, v in _runs(m, cache).items()})
    print(f"wrote {DATA}")
