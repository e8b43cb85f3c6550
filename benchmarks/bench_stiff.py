"""Explicit against implicit on the full-order loop of Ex 7.3.1, mu = 1e-1 ... 1e-5.

Problem: Algorithm I of Ex 7.3.1 (k1 = -20, k2 = -10, Gamma = 10 read as the law's
Gamma^-1 = 0.1 as in the scenario ex7_3_1, P1(0) = 10 I, a0 = 1, phat(0) = 1.5) built on
the reduced model (7.3.22) and run on the full-order plant (7.3.21) for 10 s from
x(0) = (0.5, 0), z(0) on the slow manifold (the default), rtol 1e-8, atol 1e-10, with
``SimOptions(method=...)`` = ``RK45`` (the compiled Dormand-Prince engine), ``Radau`` and
``BDF`` (SciPy's implicit solvers over the compiled kernels, symbolic Jacobian).

Reported per (mu, method): status, right-hand-side evaluations (nfev), accepted steps,
wall time of a warm call (minimum over ``--repeats``, after one untimed call that compiles
and builds the Jacobian), and the largest difference of x from the Radau run.

Run: ``python benchmarks/bench_stiff.py [--mu 1e-1 1e-2 1e-3 1e-4 1e-5] [--repeats 3]``
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import sympy as sp

from adaptrack import load_model
from adaptrack.sim import SimOptions, simulate
from adaptrack.synthesis import mrac

METHODS = ("RK45", "Radau", "BDF")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mu", type=float, nargs="+", default=[1e-1, 1e-2, 1e-3, 1e-4, 1e-5])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--t-final", type=float, default=10.0)
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = parser.parse_args()
    full = load_model("ex7_3_1")
    design = mrac(full.reduce(), gains=[-20, -10], Gamma=10.0, P0=10.0, a0=1.0, phat0=[1.5])
    reference = sp.ImmutableMatrix([0] * len(design.reference_symbols))
    rows = []
    for mu in args.mu:
        runs = {}
        for method in METHODS:
            options = SimOptions(rtol=1e-8, atol=1e-10, method=method)
            kw = dict(reference=reference, t_final=args.t_final, x0=[0.5, 0.0], mu=mu)
            simulate(design, full, options=options, **kw)  # compile, Jacobian
            best = np.inf
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                run = simulate(design, full, options=options, **kw)
                best = min(best, time.perf_counter() - t0)
            runs[method] = (run, best)
        ref = runs["Radau"][0]
        for method, (run, seconds) in runs.items():
            n = min(len(run.t), len(ref.t))
            rows.append(
                {
                    "mu": mu,
                    "method": method,
                    "status": str(run.status),
                    "nfev": run.nfev,
                    "nsteps": run.nsteps,
                    "seconds": round(seconds, 4),
                    "max_dx_vs_radau": float(np.abs(run.x[:n, :2] - ref.x[:n, :2]).max()),
                }
            )
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    print(f"{'mu':>8} {'method':>6} {'status':>10} {'nfev':>9} {'steps':>8} {'s':>8} {'dx':>9}")
    for r in rows:
        print(
            f"{r['mu']:8.0e} {r['method']:>6} {r['status']:>10} {r['nfev']:9d} "
            f"{r['nsteps']:8d} {r['seconds']:8.3f} {r['max_dx_vs_radau']:9.2e}"
        )


if __name__ == "__main__":
    main()
