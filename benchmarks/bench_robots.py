"""A 6-joint URDF arm: build and compile time, and evaluation speed against Pinocchio.

1. Build + compile: a fresh process loads the URDF, makes the first call of
   the numba ``tau``, ``M`` and base-regressor kernels and asks for the base
   parameters, with an empty kernel cache (cold) and then again with the cache
   it left (warm: the modules and the base parameters are found under the
   model's content hash, so neither the symbolic programs nor the machine code
   nor the base-parameter reduction are computed again). ``import
   adaptrack.robots`` is reported separately (it is not part of the build).
2. Evaluation, in one process: adaptrack's compiled ``tau(q, qd, qdd)``,
   ``M(q)`` and regressor ``Y(q, qd, qdd)`` (the public methods, which check
   their arguments, and the raw kernels) against Pinocchio's ``rnea``, ``crba``
   and ``computeJointTorqueRegressor`` called from Python; minimum over repeats
   of the time per call, and the ratio adaptrack / Pinocchio (below 1:
   adaptrack is faster). The same straight-line code run by the interpreter
   (``backend="python"``, no compile step) is timed too, as the alternative to
   numba.
3. A Slotine-Li run of the arm over 10 s (``simulate_robot``, the compiled closed
   loop): in a fresh process with the kernel cache of sections 1-2, the time to
   make the law (base parameters from the cache) and the first run (which
   compiles the Slotine-Li regressor and the reference); then, in that
   process, the minimum over repeats of the time per run, with the solver's
   right-hand-side evaluations and the time per evaluation.

The arm: the UR5 of ``example-robot-data`` when that package is installed,
otherwise the 6-joint test arm ``tests/robots/data/chain6.urdf`` (3-D axes, offsets
and off-diagonal inertia tensors everywhere, fixed links merged, a continuous joint:
Pinocchio stores its angle as (cos, sin)); ``--urdf PATH`` picks another.

Run: ``python benchmarks/bench_robots.py [--repeats 5] [--calls 2000] [--kernel-repeats 200]
[--urdf PATH] [--json]``
(needs ``pip install pin``; ``example-robot-data`` optional). ``--json`` prints
one JSON object with every number instead of the table.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"  # small matrices: BLAS threads only add overhead

import argparse  # noqa: E402
import json  # noqa: E402
import site  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
_ERD = "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"

_SLOTINE_LI = """
import json, sys, time
import numpy as np
t0 = time.perf_counter()
import adaptrack.robots as robots
from adaptrack.synthesis import Reference, sum_of_sinusoids
robot = robots.from_urdf(sys.argv[1])
n = robot.n
ref = Reference.stack([sum_of_sinusoids([(0.3, 0.8 + 0.2 * i), (0.1, 2.7 * (0.8 + 0.2 * i))])
                       for i in range(1, n + 1)])
t1 = time.perf_counter()
law = robots.slotine_li(robot, Lambda=5.0, K_D=20.0, Gamma=20.0,
                        theta0=np.zeros(len(robot.base_parameters.names)))
t2 = time.perf_counter()
grid = np.linspace(0.0, 10.0, 1001)
run = robots.simulate_robot(law, reference=ref, t_final=10.0, t_eval=grid, q0=np.zeros(n),
                            qd0=np.zeros(n))
t3 = time.perf_counter()
best = float("inf")
for _ in range(int(sys.argv[2])):
    t = time.perf_counter()
    run = robots.simulate_robot(law, reference=ref, t_final=10.0, t_eval=grid, q0=np.zeros(n),
                                qd0=np.zeros(n))
    best = min(best, time.perf_counter() - t)
print(json.dumps({"load": t1 - t0, "law": t2 - t1, "first_run": t3 - t2, "run": best,
                  "nfev": run.nfev, "status": run.status.name,
                  "max_abs_e_tail": float(np.abs(run.e[grid >= 8.0, :n]).max())}))
"""

_CHILD = """
import json, sys, time
t0 = time.perf_counter()
import adaptrack.robots as robots
t1 = time.perf_counter()
robot = robots.from_urdf(sys.argv[1])
t2 = time.perf_counter()
dyn = robot.compile(backend="numba")
q = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6]
dyn.tau(q, q, q)
t3 = time.perf_counter()
dyn.mass_matrix(q)
t4 = time.perf_counter()
dyn.regressor(q, q, q)
dyn.theta
t5 = time.perf_counter()
robot.base_parameters
t6 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "load": t2 - t1, "tau": t3 - t2, "M": t4 - t3,
                  "Y": t5 - t4, "base": t6 - t5, "build_compile": t6 - t1}))
"""


def arm() -> Path:
    for root in [*site.getsitepackages(), *sys.path]:
        path = Path(root) / _ERD
        if path.is_file():
            return path
    return ROOT / "tests" / "robots" / "data" / "chain6.urdf"


def _child(script: str, cache: str, *args: str) -> dict:
    env = {**os.environ, "ADAPTRACK_CACHE_DIR": cache}
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    res = subprocess.run(
        [sys.executable, "-c", script, *args], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(res.stdout.strip().splitlines()[-1])


def build_times(path: Path, cache: str) -> dict[str, dict[str, float]]:
    """Section 1: a fresh process on the empty folder ``cache`` (cold), then another (warm)."""
    return {label: _child(_CHILD, cache, str(path)) for label in ("cold", "warm")}


def slotine_li_run(path: Path, cache: str, repeats: int) -> dict[str, float]:
    """Section 3 in a fresh process (the kernel cache ``cache``)."""
    return _child(_SLOTINE_LI, cache, str(path), str(repeats))


def per_call(fn, args, calls: int) -> float:
    t = time.perf_counter()
    for _ in range(calls):
        fn(*args)
    return (time.perf_counter() - t) / calls


def _pin_configuration(model, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration vector: a continuous joint's angle is stored as (cos, sin)."""
    out: list[float] = []
    for k, joint in enumerate(model.joints[1:]):
        out += [np.cos(q[k]), np.sin(q[k])] if joint.nq == 2 else [q[k]]
    return np.array(out)


def evaluation(
    path: Path, calls: int, repeats: int
) -> list[tuple[str, float, float, float, float]]:
    import pinocchio as pin

    from adaptrack.robots import from_urdf

    robot = from_urdf(path)
    dyn = robot.compile(backend="numba")
    slow = robot.compile(backend="python")
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    rng = np.random.default_rng(0)
    q, qd, qdd = rng.standard_normal((3, robot.n))
    q_pin = _pin_configuration(model, q)
    for name in ("tau", "M", "Y"):
        dyn.kernel(name)  # compile before timing
    dyn.tau(q, qd, qdd), dyn.mass_matrix(q), dyn.regressor(q, qd, qdd)
    k_tau, k_m, k_y = dyn.kernel("tau"), dyn.kernel("M"), dyn.kernel("Y")
    rows = []
    for label, ours, raw, py, ref in (
        (
            "tau / rnea",
            (dyn.tau, (q, qd, qdd)),
            (k_tau, (q, qd, qdd)),
            (slow.kernel("tau"), (q, qd, qdd)),
            (pin.rnea, (model, data, q_pin, qd, qdd)),
        ),
        (
            "M / crba",
            (dyn.mass_matrix, (q,)),
            (k_m, (q,)),
            (slow.kernel("M"), (q,)),
            (pin.crba, (model, data, q_pin)),
        ),
        (
            "Y / computeJointTorqueRegressor",
            (dyn.regressor, (q, qd, qdd)),
            (k_y, (q, qd, qdd)),
            (slow.kernel("Y"), (q, qd, qdd)),
            (pin.computeJointTorqueRegressor, (model, data, q_pin, qd, qdd)),
        ),
    ):
        # the four timed in turn within each repeat, so that a change of the machine's
        # load between repeats affects them alike; the minimum of each over the repeats
        # (many short blocks: with 5 blocks of 20000 calls the ratios moved by 1.5x
        # between runs on a shared VM, whose speed changes within seconds)
        best = [float("inf")] * 4
        for _ in range(repeats):
            for k, (fn, fargs, count) in enumerate(
                ((*ours, calls), (*raw, calls), (*py, max(1, calls // 20)), (*ref, calls))
            ):
                best[k] = min(best[k], per_call(fn, fargs, count))
        rows.append((label, *best))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--calls", type=int, default=2000, help="calls per timed block")
    ap.add_argument(
        "--kernel-repeats", type=int, default=200, help="interleaved timed blocks per kernel"
    )
    ap.add_argument("--json", action="store_true", help="print one JSON object instead")
    ap.add_argument("--urdf", type=Path, help="the arm (default: the UR5 or chain6.urdf)")
    args = ap.parse_args()
    path = args.urdf if args.urdf is not None else arm()
    with tempfile.TemporaryDirectory() as cache:
        times = build_times(path, cache)
        os.environ["ADAPTRACK_CACHE_DIR"] = cache  # section 2 loads the kernels of section 1
        rows = evaluation(path, args.calls, args.kernel_repeats)
        sl = slotine_li_run(path, cache, args.repeats)
    kernels = {
        label.split(" / ")[0]: {
            "pinocchio": label.split(" / ")[1],
            "public_us": t_ours * 1e6,
            "raw_us": t_raw * 1e6,
            "python_us": t_py * 1e6,
            "pinocchio_us": t_ref * 1e6,
            "public_ratio": t_ours / t_ref,
            "raw_ratio": t_raw / t_ref,
        }
        for label, t_ours, t_raw, t_py, t_ref in rows
    }
    if args.json:
        out = {"arm": path.name, "repeats": args.repeats, "calls": args.calls}
        out["kernel_repeats"] = args.kernel_repeats
        out |= {"build": times, "kernels": kernels, "slotine_li_10s": sl}
        print(json.dumps(out, indent=2))
        return
    print(f"arm: {path.name}")
    for label, t in times.items():
        print(
            f"{label}: import {t['import']:.2f} s (not counted); load URDF {t['load']:.2f} s; "
            f"first call of tau {t['tau']:.2f} s, M {t['M']:.2f} s, Y {t['Y']:.2f} s; "
            f"base parameters {t['base']:.2f} s; build + compile {t['build_compile']:.2f} s"
        )
    print(
        f"{'per call':34s} {'adaptrack':>11s} {'raw kernel':>11s} {'python':>11s} "
        f"{'Pinocchio':>11s}  adaptrack / Pinocchio: public, raw, python"
    )
    for label, t_ours, t_raw, t_py, t_ref in rows:
        print(
            f"{label:34s} {t_ours * 1e6:9.2f} us {t_raw * 1e6:9.2f} us {t_py * 1e6:9.1f} us "
            f"{t_ref * 1e6:9.2f} us  {t_ours / t_ref:5.2f} / {t_raw / t_ref:5.2f} / "
            f"{t_py / t_ref:5.0f}"
        )
    print(
        f"Slotine-Li, 10 s run: make the law {sl['law']:.2f} s (base parameters), first run "
        f"{sl['first_run']:.2f} s, then {sl['run']:.3f} s per run ({sl['nfev']} evaluations, "
        f"{sl['run'] / sl['nfev'] * 1e6:.1f} us each; {sl['status']}, tail max |e| "
        f"{sl['max_abs_e_tail']:.2g} rad)"
    )


if __name__ == "__main__":
    main()
