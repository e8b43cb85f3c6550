"""Speed of one closed-loop run: SciPy + lambdified NumPy RHS vs the compiled loop, and batches.

The loop is the 22-state closed loop of the speed measurements: the Ex 6.3.1 flexible
joint (4 states) under an Algorithm-I-style adaptive feedback-linearizing
controller built here by hand (2 parameter estimates, the full 4 x 4 matrix P1
with P1' = P1 A1^T + A1 P1 + (a0 + 1) I + D D^T, phat' = Gamma^-1 Y_x^T P1^-1 e),
t in [0, 10], rtol 1e-6, atol 1e-9, y_d = sin(8 t), phat(0) = (12, 2), P1(0) = I,
Gamma^-1 = 1e-4 I, x(0) = 0.

Run: ``PYTHONPATH=src python benchmarks/bench_integrator.py [--repeats 5] [--batch 1000]``.
Times are minima over repeats, all measured in this process; absolute times
drift with machine load, the printed ratios much less. BLAS/OpenMP are held at
one thread (the kernels use no BLAS; SciPy's small dot products do) and numba
at two threads (the batch's prange).
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "2")
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"

import time  # noqa: E402

_T_IMPORT = time.perf_counter()
import argparse  # noqa: E402
import shutil  # noqa: E402
import tempfile  # noqa: E402

import numpy as np  # noqa: E402
import sympy as sp  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from adaptrack import load_model  # noqa: E402
from adaptrack.codegen import TIME, compile_kernels  # noqa: E402
from adaptrack.sim import SimOptions, simulate, simulate_batch  # noqa: E402
from adaptrack.synthesis._design import Design  # noqa: E402

IMPORT_S = time.perf_counter() - _T_IMPORT
T_FINAL = 10.0
RTOL, ATOL = 1e-6, 1e-9


def flexible_joint_design() -> tuple[Design, sp.ImmutableMatrix]:
    """A 22-state adaptive loop for Ex 6.3.1 (see the module docstring)."""
    plant = load_model("ex6_3_1")
    x = sp.Matrix(plant.states)
    (u,) = plant.inputs
    p = sp.Matrix(plant.parameter_symbols)
    phat = sp.Matrix(sp.symbols("phat1 phat2", real=True))
    P1 = sp.Matrix(4, 4, lambda i, j: sp.Symbol(f"P1_{i}{j}", real=True))
    g1, g2, q0 = sp.symbols("gamma1_inv gamma2_inv a0", real=True)
    r = sp.Matrix(sp.symbols("yd yd1 yd2 yd3 yd4", real=True))
    const = plant.constant_values
    F = sp.Matrix(plant.rhs).subs(const)
    f = F.subs(u, 0)
    g = F.diff(u)
    f_hat = f.subs(dict(zip(p, phat, strict=True)))
    # estimated normal-form coordinates yhat = (h, L_fhat h, L_fhat^2 h, L_fhat^3 h)
    yhat = [x[0]]
    for _ in range(3):
        yhat.append((sp.Matrix([yhat[-1]]).jacobian(x) * f_hat)[0])
    yhat = sp.Matrix(yhat)
    dz = yhat.jacobian(x)
    alpha = (sp.Matrix([yhat[3]]).jacobian(x) * f_hat)[0]
    beta = (sp.Matrix([yhat[3]]).jacobian(x) * g)[0]
    e = yhat - r[:4, 0]
    poles = np.poly([-10.0] * 4)  # (s + 10)^4
    a = [sp.Float(c) for c in poles[1:][::-1]]  # a0 .. a3
    v = r[4] - sum(a[i] * e[i] for i in range(4))
    control = (v - alpha) / beta
    A1 = sp.zeros(4, 4)
    for i in range(3):
        A1[i, i + 1] = 1
    for i in range(4):
        A1[3, i] = -a[i]
    Y_x = dz * f.jacobian(p)
    Y_p = yhat.jacobian(phat)
    Gamma_inv = sp.diag(g1, g2)
    D = Y_p * Gamma_inv * Y_x.T
    P1_dot = P1 * A1.T + A1 * P1 + (q0 + 1) * sp.eye(4) + D * D.T
    w = P1.LUsolve(e)  # P1^-1 e, symbolically (CSE keeps it small)
    phat_dot = Gamma_inv * Y_x.T * w
    ptilde = p - phat
    V = (e.T * w)[0] + (ptilde.T * Gamma_inv.inv() * ptilde)[0]
    c = [*phat, *P1]
    design = Design(
        method="mrac_by_hand",
        plant=plant,
        controller_states=tuple(c),
        controller_init=(12.0, 2.0, *np.eye(4).ravel()),
        reference_symbols=tuple(r),
        reference_orders=(4,),
        gain_symbols=(g1, g2, q0),
        gain_values=(1e-4, 1e-4, 1.0),  # Gamma^-1 small: D D^T (~k^2) would blow P1 up
        control=sp.ImmutableMatrix([control]),
        controller_rhs=sp.ImmutableMatrix([*phat_dot, *P1_dot]),
        error=sp.ImmutableMatrix(e),
        lyapunov=V,
        guard=beta,
        estimate_slice=(0, 2),
    )
    yd = sp.sin(8 * TIME)
    ref = sp.ImmutableMatrix([sp.diff(yd, TIME, k) for k in range(5)])
    return design, ref


def numpy_rhs(design: Design, ref: sp.ImmutableMatrix):
    """The closed loop as one lambdified NumPy function f(t, X) (the SciPy baseline)."""
    plant = design.plant
    sub = dict(zip(design.reference_symbols, ref, strict=True))
    sub.update(dict(zip(design.gain_symbols, design.gain_values, strict=True)))
    sub.update(dict(zip(plant.parameter_symbols, plant.true_values, strict=True)))
    u_expr = design.control[0].xreplace(sub)
    F = sp.Matrix(plant.rhs).subs(plant.constant_values)
    xdot = F.xreplace({plant.inputs[0]: u_expr, **sub})
    cdot = design.controller_rhs.xreplace({plant.inputs[0]: u_expr, **sub})
    X = [*plant.states, *design.controller_states]
    f = sp.lambdify((TIME, X), list(xdot) + list(cdot), modules="numpy", cse=True)
    return lambda t, y: np.asarray(f(t, y), dtype=float)


def best(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def _warm_start(cache: str) -> str:
    import subprocess
    import sys
    from pathlib import Path

    here = str(Path(__file__).resolve().parent)
    code = f"""
import sys, time
t0 = time.perf_counter()
sys.path.insert(0, {here!r})
import bench_integrator as b
design, ref = b.flexible_joint_design()
run = b.simulate(design, reference=ref, t_final=b.T_FINAL, x0=[0.0] * 4,
                 options=b.SimOptions(rtol=b.RTOL, atol=b.ATOL), cache_dir={cache!r})
t1 = time.perf_counter()
print(f"{{t1 - t0:.2f}} s to the first result (imports {{b.IMPORT_S:.2f}} s), {{run.status.name}}")
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    lines = proc.stdout.strip().splitlines()
    return lines[-1] if proc.returncode == 0 and lines else f"failed: {proc.stderr[-300:]}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--batch", type=int, default=1000)
    args = parser.parse_args()
    cache = tempfile.mkdtemp(prefix="adaptrack-bench-")
    try:
        _bench(args, cache)
    finally:
        shutil.rmtree(cache, ignore_errors=True)


def _bench(args: argparse.Namespace, cache: str) -> None:
    t0 = time.perf_counter()
    design, ref = flexible_joint_design()
    t_sym = time.perf_counter() - t0
    x0 = [0.0, 0.0, 0.0, 0.0]
    t_eval = np.linspace(0.0, T_FINAL, 1001)
    opts = SimOptions(rtol=RTOL, atol=ATOL)

    t0 = time.perf_counter()
    kernels = compile_kernels(design, reference=ref, cache_dir=cache)
    t_gen = time.perf_counter() - t0
    t0 = time.perf_counter()
    run = simulate(design, reference=ref, t_final=T_FINAL, x0=x0, options=opts, cache_dir=cache)
    t_first = time.perf_counter() - t0
    print(
        f"design: {design.method}, {kernels.n_closed_loop} closed-loop states, "
        f"{kernels.n_expressions} expressions ({kernels.n_subexpressions} CSE temporaries)"
    )
    print(
        f"symbolic design {t_sym:.2f} s, code generation {t_gen:.2f} s, "
        f"first run incl. numba compile {t_first:.1f} s"
    )
    print(
        f"run: {run.status.name}, nfev {run.nfev}, steps {run.nsteps}, "
        f"max |e1| over t in [5, 10]: {np.abs(run.e[run.t >= 5, 0]).max():.2e}"
    )

    # (i) SciPy solve_ivp RK45 with a lambdified NumPy right-hand side
    rhs = numpy_rhs(design, ref)
    X0 = np.concatenate([x0, design.controller_init])
    sol = solve_ivp(rhs, (0.0, T_FINAL), X0, method="RK45", t_eval=t_eval, rtol=RTOL, atol=ATOL)
    diff = np.abs(sol.y.T - np.hstack([run.x, run.c])).max()
    print(f"scipy: nfev {sol.nfev} (ours {run.nfev}); max |difference| {diff:.1e}")
    t_scipy = best(
        lambda: solve_ivp(
            rhs, (0.0, T_FINAL), X0, method="RK45", t_eval=t_eval, rtol=RTOL, atol=ATOL
        ),
        max(1, min(args.repeats, 3)),
    )

    # (ii) the compiled loop: the raw kernel call, and simulate() with its post-processing
    nt, nX = t_eval.size, kernels.n_closed_loop
    X_out, U_out = np.empty((nt, nX)), np.empty((nt, 1))
    X_last, aux = np.empty(nX), np.zeros(4)
    pv = np.array(design.plant.true_values)
    dv = np.array(design.gain_values)
    atol = np.full(nX, ATOL)
    lo, hi = np.array([-np.inf]), np.array([np.inf])

    def kernel_run():
        kernels.integrate(
            0.0,
            T_FINAL,
            X0,
            pv,
            dv,
            t_eval,
            RTOL,
            atol,
            np.inf,
            0.0,
            0.0,
            lo,
            hi,
            1e6,
            1e-6,
            1_000_000,
            X_out,
            U_out,
            X_last,
            aux,
        )

    t_kernel = best(kernel_run, args.repeats * 4)
    t_sim = best(
        lambda: simulate(
            design, reference=ref, t_final=T_FINAL, x0=x0, options=opts, cache_dir=cache
        ),
        args.repeats * 4,
    )

    # (iii) a batch of runs with random initial estimates (prange over runs)
    rng = np.random.default_rng(1)
    N = args.batch
    phat0s = np.column_stack([rng.uniform(8.0, 14.0, N), rng.uniform(1.0, 3.0, N)])
    grid = np.linspace(0.0, T_FINAL, 101)
    kw = dict(
        reference=ref,
        t_final=T_FINAL,
        t_eval=grid,
        x0=x0,
        phat0=phat0s,
        options=opts,
        cache_dir=cache,
    )
    t0 = time.perf_counter()
    runs = simulate_batch(design, **kw)
    t_batch_first = time.perf_counter() - t0
    statuses = {r.status.name for r in runs}
    t_batch = best(lambda: simulate_batch(design, **kw), max(1, args.repeats // 2))
    # the parallel kernel alone (no Trajectory objects): the prange speed-up itself
    X0s = np.tile(X0, (N, 1))
    X0s[:, 4:6] = phat0s  # X = [x (4 states), phat (2), P1 (16)]
    Ps, Ds = np.tile(pv, (N, 1)), np.tile(dv, (N, 1))
    outs = (
        np.empty((N, grid.size, nX)),
        np.empty((N, grid.size, 1)),
        np.empty((N, nX)),
        np.zeros((N, 4)),
        np.zeros((N, 4), dtype=np.int64),
        np.zeros(N),
    )

    def kernel_batch():
        kernels.integrate_batch(
            0.0,
            T_FINAL,
            X0s,
            Ps,
            Ds,
            grid,
            RTOL,
            atol,
            np.inf,
            0.0,
            0.0,
            lo,
            hi,
            1e6,
            1e-6,
            1_000_000,
            *outs,
        )

    t_kbatch = best(kernel_batch, max(1, args.repeats // 2))
    kernel_grid = lambda: kernels.integrate(  # noqa: E731
        0.0,
        T_FINAL,
        X0s[0],
        pv,
        dv,
        grid,
        RTOL,
        atol,
        np.inf,
        0.0,
        0.0,
        lo,
        hi,
        1e6,
        1e-6,
        1_000_000,
        outs[0][0],
        outs[1][0],
        outs[2][0],
        outs[3][0],
    )
    t_kgrid = best(kernel_grid, args.repeats * 4)

    # a second process: warm kernel cache, time to the first result
    warm = _warm_start(cache)

    print()
    print(f"{'engine':58s} {'time per run':>14s} {'relative':>9s}")
    rows = [
        ("SciPy solve_ivp RK45 + lambdified NumPy RHS", t_scipy),
        ("compiled loop, raw integrate kernel", t_kernel),
        ("compiled loop through simulate() (incl. evaluate)", t_sim),
        (f"simulate_batch of {N} (2 threads), per run", t_batch / N),
        (f"raw integrate_batch of {N} (2 threads), per run", t_kbatch / N),
    ]
    for name, tt in rows:
        print(f"{name:58s} {tt * 1e3:11.3f} ms {tt / t_kernel:8.1f}x")
    print()
    print(f"ratio SciPy / compiled kernel      : {t_scipy / t_kernel:.0f}x")
    print(f"ratio SciPy / simulate()           : {t_scipy / t_sim:.0f}x")
    print(
        f"batch throughput                   : {N / t_batch:.0f} runs/s with Trajectory objects "
        f"({t_sim * N / t_batch:.2f}x the rate of simulate() in a loop), {N / t_kbatch:.0f} runs/s "
        f"raw ({t_kgrid * N / t_kbatch:.2f}x the raw single-run kernel on the same grid); "
        f"first batch incl. compile {t_batch_first:.1f} s; statuses {sorted(statuses)}"
    )
    print(f"new process, warm kernel cache     : {warm}")


if __name__ == "__main__":
    main()
