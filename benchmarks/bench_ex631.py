"""Ex 6.3.1 closed loop under Algorithm I: adaptrack against two baselines, in one process.

Problem (issue "Speed"): the flexible joint of Example 6.3.1 with the real
``adaptrack.synthesis.mrac`` design (22 states: x (4), phat (2), P1^{-1} (16)),
t in [0, 10], rtol 1e-6, atol 1e-9, y_d = sin 8t, four poles at -10,
phat(0) = (12, 2). Settings for which the run reaches t = 10 (the scenario's
Gamma = I stops SINGULAR at t = 0.045, which would flatter every engine):
Gamma = 10 I, P1(0) = 0.1 I, a0 = 1, x(0) = 0.

Engines, each timed as the minimum over repeats (absolute times drift with
machine load; the ratios, measured in the same process, much less):

1. python-control ``nlsys`` + ``input_output_response`` (RK45) with the closed
   loop written by hand in NumPy (the thesis's form: P1 integrated, P1^{-1} e by
   ``numpy.linalg.solve``) — the baseline;
2. SciPy ``solve_ivp`` (RK45) with the same hand-written RHS;
3. adaptrack ``simulate`` (compiled Dormand-Prince + generated kernels);
4. adaptrack ``simulate_batch`` of N runs with random phat(0) (uniform +-20 %
   around (12, 2)), runs per second on the cores numba is given.

Run: ``python benchmarks/bench_ex631.py [--repeats 3] [--batch 1000]``
(needs ``pip install control``; skips engine 1 with a note if it is missing).
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "2")
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"  # small matrices: BLAS threads only add overhead

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from adaptrack import load_model  # noqa: E402
from adaptrack.sim import SimOptions, simulate, simulate_batch  # noqa: E402
from adaptrack.synthesis import companion_gains, companion_matrix, mrac, sinusoid  # noqa: E402

T_FINAL, RTOL, ATOL = 10.0, 1e-6, 1e-9
GAMMA, P0, A0 = 10.0, 0.1, 1.0
PHAT0 = np.array([12.0, 2.0])
T_EVAL = np.linspace(0.0, T_FINAL, 1001)


def hand_rhs():
    """The closed loop typed in from (6.3.39)-(6.3.47) (adaptrack's signs), P1 as the state."""
    ks, J, p_true = 100.0, 1.0, (9.8, 1.0)
    kg = companion_gains(poles=(-10.0,) * 4)
    A1 = companion_matrix(kg)
    Gi = np.eye(2) / GAMMA
    I4 = np.eye(4)

    def rhs(t, z):
        x1, x2, x3, x4, p1, p2 = z[:6]
        P1 = z[6:].reshape(4, 4)
        s8, c8 = np.sin(8 * t), np.cos(8 * t)
        Yd = np.array([s8, 8 * c8, -64 * s8, -512 * c8])
        s1, c1 = np.sin(x1), np.cos(x1)
        yhat = np.array(
            [x1, x2, -p1 * s1 - p2 * ks * (x1 - x3), -p1 * x2 * c1 - p2 * ks * (x2 - x4)]
        )
        e = yhat - Yd
        cc = p1 * c1 + p2 * ks
        alpha = (
            p1 * x2 * x2 * s1 + cc * (p1 * s1 + ks * p2 * (x1 - x3)) + p2 * ks * ks * (x1 - x3) / J
        )
        u = (4096 * s8 + kg @ e - alpha) / (p2 * ks / J)
        Yx = np.array([[0, 0], [-s1, -ks * (x1 - x3)], [0, 0], [s1 * cc, ks * (x1 - x3) * cc]])
        Yp = np.array([[0, 0], [0, 0], [s1, ks * (x1 - x3)], [x2 * c1, ks * (x2 - x4)]])
        D = Yp @ Gi @ Yx.T
        dph = Gi @ Yx.T @ np.linalg.solve(P1, e)
        dP1 = P1 @ A1.T + A1 @ P1 + (A0 + 1) * I4 + D @ D.T
        dx = (x2, -p_true[0] * s1 - ks * p_true[1] * (x1 - x3), x4, (ks * (x1 - x3) + u) / J)
        return np.concatenate([dx, dph, dP1.ravel()])

    z0 = np.concatenate([np.zeros(4), PHAT0, (P0 * I4).ravel()])
    return rhs, z0


def best(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--batch", type=int, default=1000)
    args = ap.parse_args()

    plant = load_model("ex6_3_1")
    design = mrac(plant, poles=(-10.0,) * 4, Gamma=GAMMA, P0=P0, a0=A0, phat0=tuple(PHAT0))
    ref = sinusoid(1.0, 8.0)
    opts = SimOptions(rtol=RTOL, atol=ATOL)
    x0 = (0.0, 0.0, 0.0, 0.0)

    t0 = time.perf_counter()
    first = simulate(design, reference=ref, t_final=T_FINAL, t_eval=T_EVAL, x0=x0, options=opts)
    first_s = time.perf_counter() - t0
    ours, traj = best(
        lambda: simulate(
            design, reference=ref, t_final=T_FINAL, t_eval=T_EVAL, x0=x0, options=opts
        ),
        max(args.repeats, 5),
    )
    print(
        f"adaptrack simulate: {ours * 1e3:.2f} ms/run (status {traj.status.name}, "
        f"nfev {traj.nfev}; first call incl. compile or cache load {first_s:.2f} s)"
    )
    assert first.status == traj.status

    rhs, z0 = hand_rhs()
    scipy_s, sol = best(
        lambda: solve_ivp(rhs, (0, T_FINAL), z0, rtol=RTOL, atol=ATOL, t_eval=T_EVAL), args.repeats
    )
    err = np.abs(sol.y[:4].T - traj.x).max()
    print(
        f"SciPy solve_ivp + hand NumPy RHS: {scipy_s * 1e3:.1f} ms/run (nfev {sol.nfev}; "
        f"max |x_scipy - x_adaptrack| = {err:.2e})"
    )

    try:
        import control as ct
    except ImportError:
        ct = None
        print("python-control not installed (pip install control): baseline 1 skipped")
    ctrl_s = None
    if ct is not None:
        sys_ = ct.nlsys(
            lambda t, z, u, params: rhs(t, z),
            None,
            inputs=0,
            states=len(z0),
            outputs=len(z0),
            name="ex631_closed_loop",
        )

        def run_ct():
            return ct.input_output_response(
                sys_,
                T_EVAL,
                0,
                z0,
                solve_ivp_method="RK45",
                solve_ivp_kwargs={"rtol": RTOL, "atol": ATOL},
            )

        ctrl_s, _ = best(run_ct, args.repeats)
        print(
            f"python-control nlsys + input_output_response: {ctrl_s * 1e3:.1f} ms/run "
            f"(python-control {ct.__version__})"
        )

    rng = np.random.default_rng(631)
    phat0s = PHAT0 * rng.uniform(0.8, 1.2, size=(args.batch, 2))
    simulate_batch(
        design,
        reference=ref,
        t_final=T_FINAL,
        t_eval=T_EVAL,
        x0=[x0] * 2,
        phat0=phat0s[:2],
        options=opts,
    )  # compile the batch kernel first
    batch_s, runs = best(
        lambda: simulate_batch(
            design,
            reference=ref,
            t_final=T_FINAL,
            t_eval=T_EVAL,
            x0=[x0] * args.batch,
            phat0=phat0s,
            options=opts,
        ),
        1,
    )
    statuses = {}
    for r in runs:
        statuses[r.status.name] = statuses.get(r.status.name, 0) + 1
    print(
        f"adaptrack simulate_batch: {args.batch} runs in {batch_s:.2f} s = "
        f"{args.batch / batch_s:.0f} runs/s on {os.environ['NUMBA_NUM_THREADS']} threads "
        f"(statuses {statuses})"
    )
    print("ratios (same process):")
    if ctrl_s is not None:
        print(f"  python-control / adaptrack single run: {ctrl_s / ours:.0f}x")
    print(f"  SciPy solve_ivp / adaptrack single run: {scipy_s / ours:.0f}x")
    print(f"  batch per-run time / single run: {batch_s / args.batch / ours:.2f}")


if __name__ == "__main__":
    main()
