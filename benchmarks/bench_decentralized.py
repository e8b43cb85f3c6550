"""Decentralized design at scale: a chain of N second-order subsystems, N = 10, 100, 1000.

Problem (chosen here; thesis §8.1 motivates the scale, it prints no example): subsystem i is
``q_i'' = -k_i q_i - c_i q_i' + u_i + h_i`` with ``k_i = 1 + 0.2 r_i``, ``c_i = 0.1 + 0.1 s_i``
(``r_i``, ``s_i`` uniform in [-1, 1], seed 0: identical but perturbed), ``y_i = q_i``, and the
chain interconnection ``h_i = a (sin y_{i-1} + sin y_{i+1})`` (ends: one neighbour),
``a = 0.2``, matched (it enters with u_i). The bounds (8.2.10) are given, not estimated:
``|sin y| <= |y|`` gives ``xi_{i,i+-1} = a`` exactly. alpha = 1, w = N. Closed loop simulated
for 10 s from a seeded random x(0) with ||x(0)|| = 1 (DOP853, rtol 1e-9, atol 1e-12), with
the V' <= -2 alpha V check along the run.

Timed, in one process (minimum over ``--repeats``; absolute times drift with machine load):

- ``build``: the InterconnectedSystem from SymPy expressions (not part of the design);
- ``design``: ``design_decentralized`` (matching, controllability, one 2x2 Riccati solve per
  subsystem, rho_i, the certificate);
- ``simulate``: compile the closed loop (sparse block-diagonal local part, one lambdified
  vector of interconnection terms) and integrate 10 s, plus the Lyapunov check;
- ``centralized``: an LQR design of the same system linearised at 0 (``sin y ~ y``), one
  ``solve_continuous_are`` of size 2N with the same alpha shift and weights, and a run of its
  (dense) closed loop; skipped above ``--central-max`` (default 100: the 2N = 2000 solve is
  cubic and does not fit this machine's minutes).

Run: ``python benchmarks/bench_decentralized.py [--sizes 10 100 1000] [--repeats 1]``
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"  # 2x2 matrices: BLAS threads only add overhead

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402
from scipy.linalg import solve_continuous_are  # noqa: E402

from adaptrack.decentralized import (  # noqa: E402
    chain_system,
    closed_loop,
    design_decentralized,
    simulate_decentralized,
)

A_LINK = 0.2


def centralized(design, x0: np.ndarray, alpha: float) -> tuple[float, float, float]:
    """(design s, simulate s, slowest closed-loop rate) of the centralized LQR design."""
    n = len(design.local)
    start = time.perf_counter()
    A = np.zeros((2 * n, 2 * n))
    B = np.zeros((2 * n, n))
    for i, g in enumerate(design.local):
        A[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = g.A
        B[2 * i : 2 * i + 2, i] = g.B[:, 0]
        for j in (i - 1, i + 1):
            if 0 <= j < n:
                A[2 * i + 1, 2 * j] = A_LINK  # d/dq_j of a sin(q_j) at 0
    P = solve_continuous_are(A + alpha * np.eye(2 * n), B, n * np.eye(2 * n), np.eye(n))
    K = -B.T @ P
    t_design = time.perf_counter() - start
    Acl = A + B @ K
    start = time.perf_counter()

    # the exact nonlinear links: a (sin q_{i-1} + sin q_{i+1}) instead of the linear part
    def f_exact(t, x):
        out = Acl @ x
        s = np.sin(x[0::2]) - x[0::2]
        out[1::2][1:] += A_LINK * s[:-1]
        out[1::2][:-1] += A_LINK * s[1:]
        return out

    solve_ivp(f_exact, (0, 10), x0, method="DOP853", rtol=1e-9, atol=1e-12)
    t_sim = time.perf_counter() - start
    return t_design, t_sim, float(-np.max(np.linalg.eigvals(Acl).real))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[10, 100, 1000])
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument("--central-max", type=int, default=100)
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    p.add_argument("--plot", metavar="PNG", help="write a log-log figure of the times against N")
    args = p.parse_args()
    alpha = 1.0
    rows = []
    for n in args.sizes:
        start = time.perf_counter()
        system = chain_system(n, link=A_LINK)
        t_build = time.perf_counter() - start
        t_design = t_sim = np.inf
        for _ in range(args.repeats):
            start = time.perf_counter()
            d = design_decentralized(system, alpha=alpha)
            t_design = min(t_design, time.perf_counter() - start)
            x0 = np.random.default_rng(1).standard_normal(2 * n)
            x0 /= np.linalg.norm(x0)
            start = time.perf_counter()
            run = simulate_decentralized(d, x0, t_end=10.0, loop=closed_loop(d))
            t_sim = min(t_sim, time.perf_counter() - start)
        row = {
            "N": n,
            "build_s": t_build,
            "design_s": t_design,
            "simulate_s": t_sim,
            "status": run.status,
            "lyapunov_ok": run.lyapunov_ok,
            "lyapunov_rate": run.lyapunov_rate,
            "fitted_rate": run.fitted_rate,
            "bound_constant": d.bound_constant,
        }
        if n <= args.central_max:
            cd, cs, rate = centralized(d, x0, alpha)
            row |= {
                "central_design_s": cd,
                "central_simulate_s": cs,
                "central_rate": rate,
                "design_ratio": cd / t_design,
                "simulate_ratio": cs / t_sim,
            }
        rows.append(row)
        print(_line(row), flush=True)
    if args.json:
        print(json.dumps(rows, indent=2))
    if args.plot:
        _plot(rows, args.plot)


def _plot(rows: list[dict], path: str) -> None:
    """Design and simulation time against N (log-log), with the centralized design and a
    line of slope 1 (linear in N) through the first decentralized design time."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 4.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    n = np.array([r["N"] for r in rows], dtype=float)
    ax.loglog(n, [r["design_s"] for r in rows], "o-", label="decentralized design")
    ax.loglog(n, [r["simulate_s"] for r in rows], "s-", label="simulate 10 s")
    central = [(r["N"], r["central_design_s"]) for r in rows if "central_design_s" in r]
    if central:
        ax.loglog(*zip(*central, strict=True), "^--", label="centralized LQR design")
    ax.loglog(n, rows[0]["design_s"] * n / n[0], "k:", lw=0.8, label="linear in N")
    ax.set_xlabel("N (subsystems)")
    ax.set_ylabel("seconds")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)


def _line(r: dict) -> str:
    text = (
        f"N = {r['N']:5d}: build {r['build_s']:.2f} s, design {r['design_s']:.3f} s, simulate "
        f"{r['simulate_s']:.2f} s, {r['status']}, V' <= -2 alpha V: {r['lyapunov_ok']}, "
        f"rates {r['lyapunov_rate']:.3f} (Lyapunov) {r['fitted_rate']:.3f} (fitted)"
    )
    if "central_design_s" in r:
        text += (
            f"; centralized LQR design {r['central_design_s']:.3f} s "
            f"(x{r['design_ratio']:.2f}), simulate {r['central_simulate_s']:.2f} s "
            f"(x{r['simulate_ratio']:.2f}), rate {r['central_rate']:.3f}"
        )
    return text


if __name__ == "__main__":
    main()
