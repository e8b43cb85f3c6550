"""The Fig. 7.4.1 sweep at full resolution: local engine against a Dask cluster.

The bundled sweep ``fig7_4_1``: 20 values of phat(0), two designs (adaptive and
non-adaptive Example 7.3.1 on the full-order plant), two failure criteria, critical mu
bisected on a log scale in [0.001, 1] to 1 % (about 830 runs of 20 s each).

Timed, in one process, each on a fresh output folder after a warm-up sweep on the same
engine (so that synthesis, kernel loading and, on Dask, the workers' first builds are
not counted; they are reported apart as ``first_*``):

- ``local``: ``run_sweep`` on this machine's cores (numba threads = ``--threads``);
- ``dask_<n>``: the same sweep on a ``distributed.LocalCluster`` of n worker processes
  with one thread each, for n in ``--workers``;
- ``overhead``: the Dask path with as many workers as the local engine has threads,
  against the local engine: ``t_dask / t_local - 1``.

BLAS is held at one thread. Absolute times drift with machine load (the development
machine is shared); ratios measured in one process drift less.

Run: ``python benchmarks/bench_sweep.py [--workers 1 2] [--threads 2] [--json]``
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"  # tiny matrices: BLAS threads only add overhead

import argparse  # noqa: E402
import json  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402


def _timed(scheduler, folder: Path, name: str) -> tuple[float, int]:
    from adaptrack.sweep import run_sweep

    t0 = time.perf_counter()
    result = run_sweep("fig7_4_1", folder / name, scheduler=scheduler, progress=False)
    return time.perf_counter() - t0, result.computed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--threads", type=int, default=2, help="numba threads of the local engine")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    import numba
    from distributed import LocalCluster

    numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))
    out: dict = {"threads": numba.get_num_threads(), "cpus": os.cpu_count()}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        out["first_local_s"], _ = _timed(None, folder, "warm-local")
        out["local_s"], runs = _timed(None, folder, "local")
        out["runs"] = runs
        out["local_runs_per_s"] = runs / out["local_s"]
        for n in args.workers:
            with LocalCluster(
                n_workers=n, processes=True, threads_per_worker=1, dashboard_address=None
            ) as cluster:
                address = cluster.scheduler_address
                out[f"first_dask_{n}_s"], _ = _timed(address, folder, f"warm-dask-{n}")
                seconds, _ = _timed(address, folder, f"dask-{n}")
            out[f"dask_{n}_s"] = seconds
            out[f"dask_{n}_runs_per_s"] = runs / seconds
        n = out["threads"]
        if f"dask_{n}_s" in out:
            out["overhead"] = out[f"dask_{n}_s"] / out["local_s"] - 1.0
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(f"fig7_4_1 at full resolution: {out['runs']} runs, {out['cpus']} CPUs")
    print(
        f"local engine ({out['threads']} threads): {out['local_s']:.2f} s, "
        f"{out['local_runs_per_s']:.0f} runs/s (first call {out['first_local_s']:.1f} s)"
    )
    for n in args.workers:
        print(
            f"dask, {n} worker(s) x 1 thread: {out[f'dask_{n}_s']:.2f} s, "
            f"{out[f'dask_{n}_runs_per_s']:.0f} runs/s (first {out[f'first_dask_{n}_s']:.1f} s)"
        )
    if "overhead" in out:
        print(
            f"overhead of the Dask path ({out['threads']} workers) against the local "
            f"engine: {100 * out['overhead']:+.0f} %"
        )


if __name__ == "__main__":
    main()
