"""adaptrack's speed figures, measured in one run: ``python benchmarks/run.py [--json]``.

Problem: the Ex 6.3.1 closed loop under the real ``adaptrack.synthesis.mrac``
design (22 states: x (4), phat (2), P1 (16)), t in [0, 10], rtol 1e-6, atol 1e-9,
y_d = sin 8t, four poles at -10, phat(0) = (12, 2), Gamma = 10 I, P1(0) = 0.1 I,
a0 = 1, x(0) = 0 (the settings and the two hand-written baselines are those of
``bench_ex631.py``; the scenario's Gamma = I stops SINGULAR at t = 0.045, which
would flatter every engine).

Figures (ratios are measured in this process, against baselines run here):

- ``single_speedup_vs_python_control``: python-control ``nlsys`` +
  ``input_output_response`` (RK45, hand-written NumPy RHS) time over adaptrack's
  ``simulate`` time after compilation, each the minimum over repeats, with the
  specialized engine (``SimOptions(engine="specialized")``: the step loop compiled
  for the design); ``*_generic`` is the default engine (one compiled step loop
  for every design, the design's functions by pointer);
- ``single_speedup_vs_solve_ivp_numpy``: the same with SciPy ``solve_ivp``;
- ``batch_runs_per_second``: ``simulate_batch`` of ``--batch`` runs with random
  phat(0) (uniform +-20 % around (12, 2)), on NUMBA_NUM_THREADS threads (default:
  the machine's cores);
- start-up, each a fresh process (a child interpreter) timed from after its imports
  (``import adaptrack`` and the ``adaptrack.sim`` / ``synthesis`` names it uses; SymPy
  comes with them, numba does not: it is imported, and its compiled code loaded, inside
  the timed part); ``*_with_imports_s`` add the interpreter start and the imports:

  - ``first_run_empty_cache_s``: a machine that never ran adaptrack, kernel cache
    empty, no ``adaptrack warmup``: the first run (of the theorem_3_6_1 variant)
    compiles the shared step loop too;
  - ``warmup_s``: ``adaptrack warmup`` (what the README's install line runs after
    ``pip install``) on a second empty cache: it compiles the step loop;
  - ``first_run_cold_machine_s``: the first run on that machine, set up as the
    README says (the same theorem_3_6_1 run: load the model, analyse, synthesise,
    generate and compile the design's kernels, integrate to t = 10);
  - ``first_run_s``: the next process, a design never compiled before (the
    theorem_3_4_1 mrac of the problem above);
  - ``warm_start_s``: one more process running that design again (its kernels in
    the cache), until the integrator has taken its first step (a run to t = 1e-3);
  - ``import_s``: ``import adaptrack`` alone (its layers load on first use);
  - ``numba_floor_s``: what any program built on numba pays before its first compiled
    call, measured the same way: ``import numba`` and the first call of a one-line
    function from numba's cache (numba's first call sets up its typing and target
    registries, which import SciPy's BLAS bindings); ``warm_start_above_numba_s`` is
    ``warm_start_s`` less that floor (adaptrack's own part: the SymPy model, analysis and
    design, the kernel-cache lookup, loading its compiled functions and the run);
  - ``*_cpu_s``: the CPU time of the same processes after their imports (on a machine
    shared with other work, the wall times grow with its load and these much less);
- the compiled floor (``floor.py``: the same closed loop typed by hand in numba,
  minimal SciPy-identical RK45 / DOP853 loops, final state only), on its problem
  (P1(0) = 10 I): ``floor_rk45_ms``, ``floor_dop853_ms``,
  ``batch_floor_runs_per_second`` (DOP853, prange); adaptrack on that problem with
  either engine and method (``floor_problem_<engine>[_dop853]_ms``), and its batch
  with grid output, with ``output="final"`` (final states and in-loop metrics) and
  with ``output="final"`` under DOP853 (``floor_problem_batch[_final[_dop853]]_
  runs_per_second`` and ``..._thread_scaling``, each mode's 2- and 1-thread runs
  alternated; ``..._cpu_ms_per_run`` and ``..._cpu_growth``, the process's CPU time
  per run on all threads and its ratio to one thread's); ``ratio_to_floor`` is
  adaptrack's best single run on that problem (either method, with its 1001-point
  output grid) over ``floor_dop853_ms``; ``batch_ratio_to_floor`` the floor's batch rate over
  adaptrack's best batch mode on that problem; ``batch_thread_scaling`` that mode's
  rate on all threads over one thread.

The child processes write bytecode (as an installed package has it: the benchmark runs
``compileall`` on the package first, and clears ``PYTHONDONTWRITEBYTECODE`` for them).

Absolute times drift with machine load; the ratios, measured back to back in one
process, much less. Needs ``pip install -e '.[bench]'`` (python-control).
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", str(os.cpu_count() or 1))
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"  # small matrices: BLAS threads only add overhead

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_ex631 import A0, ATOL, GAMMA, P0, PHAT0, RTOL, T_EVAL, T_FINAL, best, hand_rhs  # noqa: E402

# the child process of first_run_s / warm_start_s: prints one JSON line
_CHILD = r"""
import json, sys, time
t_start = float(sys.argv[2])
import adaptrack
from adaptrack import analyze, load_model
from adaptrack.sim import SimOptions, simulate
from adaptrack.synthesis import mrac, sinusoid
t0, c0 = time.perf_counter(), time.process_time()
plant = load_model("ex6_3_1")
design = mrac(plant, poles=(-10.0,) * 4, Gamma={gamma}, P0={p0}, a0={a0},
              phat0=(12.0, 2.0), analysis=analyze(plant), variant=sys.argv[3])
tr = simulate(design, reference=sinusoid(1.0, 8.0), t_final={t_final}, x0=(0, 0, 0, 0),
              options=SimOptions(rtol={rtol}, atol={atol}), cache_dir=sys.argv[1])
t1 = time.perf_counter()
print(json.dumps({{"after_imports_s": t1 - t0, "with_imports_s": time.time() - t_start,
                  "after_imports_cpu_s": time.process_time() - c0,
                  "status": tr.status.name, "nsteps": tr.nsteps}}))
"""


# the numba floor's child: numba imported and one cached function called, in a fresh process
_NUMBA_CHILD = r"""
import sys, time
t0 = time.perf_counter()
import numba
t1 = time.perf_counter()
sys.path.insert(0, sys.argv[1])
import adaptrack_bench_numba_floor as m
m.one(1.0)
t2 = time.perf_counter()
print(t1 - t0, t2 - t0)
"""

_NUMBA_MODULE = """
from numba import njit


@njit(cache=True)
def one(x):
    return x + 1.0
"""


def _child_env(**extra: str) -> dict[str, str]:
    """The environment of a child process: bytecode written, as on a user's machine."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return {**env, **extra}


def _compile_bytecode() -> None:
    """Write the bytecode of adaptrack's modules (what installing the package does)."""
    import adaptrack

    subprocess.run(
        [sys.executable, "-m", "compileall", "-q", str(Path(adaptrack.__file__).parent)],
        check=False,
        capture_output=True,
        env=_child_env(),
    )


def _numba_floor() -> tuple[float, float]:
    """(import numba, import + first cached call) in seconds: the least of three processes."""
    with tempfile.TemporaryDirectory(prefix="adaptrack-bench-numba-") as folder:
        Path(folder, "adaptrack_bench_numba_floor.py").write_text(_NUMBA_MODULE)
        runs = []
        for _ in range(4):  # the first fills numba's cache
            out = subprocess.run(
                [sys.executable, "-c", _NUMBA_CHILD, folder],
                check=True,
                capture_output=True,
                text=True,
                env=_child_env(),
            ).stdout.split()
            runs.append((float(out[0]), float(out[1])))
    return min(r[0] for r in runs[1:]), min(r[1] for r in runs[1:])


def _warmup(cache_dir: str) -> float:
    """Seconds of ``adaptrack warmup`` into ``cache_dir`` (a fresh process)."""
    env = _child_env(ADAPTRACK_CACHE_DIR=cache_dir)
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "adaptrack", "warmup"], check=True, capture_output=True, env=env
    )
    return time.perf_counter() - start


def _import_s() -> float:
    """Seconds of ``import adaptrack`` in a fresh process (the least of three)."""
    code = "import time; t = time.perf_counter(); import adaptrack; print(time.perf_counter() - t)"
    runs = [
        float(
            subprocess.run(
                [sys.executable, "-c", code],
                check=True,
                capture_output=True,
                text=True,
                env=_child_env(),
            ).stdout
        )
        for _ in range(3)
    ]
    return min(runs)


def startup(log) -> dict:
    """The start-up figures (module docstring), each from fresh processes."""
    _compile_bytecode()
    with tempfile.TemporaryDirectory(prefix="adaptrack-bench-") as cache:
        empty = _child(cache, T_FINAL, "theorem_3_6_1")  # no warmup: compiles the step loop
    with tempfile.TemporaryDirectory(prefix="adaptrack-bench-") as cache:
        warmup_s = _warmup(cache)
        machine = _child(cache, T_FINAL, "theorem_3_6_1")  # the README's machine, first run
        cold = _child(cache, T_FINAL)  # a new design
        warm = _child(cache, 1e-3)  # that design again
    numba_import_s, numba_floor_s = _numba_floor()
    figures = dict(
        import_s=_import_s(),
        numba_import_s=numba_import_s,
        numba_floor_s=numba_floor_s,
        warm_start_above_numba_s=warm["after_imports_s"] - numba_floor_s,
        first_run_empty_cache_s=empty["after_imports_s"],
        first_run_empty_cache_with_imports_s=empty["with_imports_s"],
        warmup_s=warmup_s,
        first_run_cold_machine_s=machine["after_imports_s"],
        first_run_cold_machine_with_imports_s=machine["with_imports_s"],
        first_run_s=cold["after_imports_s"],
        first_run_with_imports_s=cold["with_imports_s"],
        warm_start_s=warm["after_imports_s"],
        warm_start_with_imports_s=warm["with_imports_s"],
        first_run_empty_cache_cpu_s=empty["after_imports_cpu_s"],
        first_run_cold_machine_cpu_s=machine["after_imports_cpu_s"],
        first_run_cpu_s=cold["after_imports_cpu_s"],
        warm_start_cpu_s=warm["after_imports_cpu_s"],
    )
    log(
        f"import adaptrack {figures['import_s']:.3f} s; first run on an empty cache "
        f"{empty['after_imports_s']:.2f} s; adaptrack warmup {warmup_s:.1f} s, then the first "
        f"run {machine['after_imports_s']:.2f} s; a new design {cold['after_imports_s']:.2f} s "
        f"after imports ({cold['with_imports_s']:.2f} s with them); warm start to the first "
        f"step {warm['after_imports_s']:.2f} s ({warm['with_imports_s']:.2f} s); numba's own "
        f"floor (import, first cached call) {numba_floor_s:.2f} s"
    )
    return figures


def _child(cache_dir: str, t_final: float, variant: str = "theorem_3_4_1") -> dict:
    code = _CHILD.format(gamma=GAMMA, p0=P0, a0=A0, t_final=t_final, rtol=RTOL, atol=ATOL)
    start = time.time()
    out = subprocess.run(
        [sys.executable, "-c", code, cache_dir, repr(start), variant],
        check=True,
        capture_output=True,
        text=True,
        env=_child_env(),
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def measure(repeats: int, batch: int, log) -> dict:
    from adaptrack import load_model
    from adaptrack.sim import SimOptions, simulate, simulate_batch
    from adaptrack.synthesis import mrac, sinusoid

    result: dict = {
        "problem": "Ex 6.3.1, mrac (22 states), t in [0, 10], rtol 1e-6, atol 1e-9",
        "cores": os.cpu_count(),
        "numba_threads": int(os.environ["NUMBA_NUM_THREADS"]),
        "python": platform.python_version(),
        "machine": platform.processor() or platform.machine(),
    }
    result.update(startup(log))

    plant = load_model("ex6_3_1")
    design = mrac(plant, poles=(-10.0,) * 4, Gamma=GAMMA, P0=P0, a0=A0, phat0=tuple(PHAT0))
    ref, opts, x0 = sinusoid(1.0, 8.0), SimOptions(rtol=RTOL, atol=ATOL), (0.0,) * 4

    special = SimOptions(rtol=RTOL, atol=ATOL, engine="specialized")

    def ours(options=special):
        return simulate(
            design, reference=ref, t_final=T_FINAL, t_eval=T_EVAL, x0=x0, options=options
        )

    ours(), ours(opts)  # compile both engines
    single_s, traj = best(ours, max(5 * repeats, 10))
    generic_s, _ = best(lambda: ours(opts), max(5 * repeats, 10))
    result.update(
        single_run_ms=single_s * 1e3,
        single_run_generic_ms=generic_s * 1e3,
        nfev=traj.nfev,
        status=traj.status.name,
    )
    log(
        f"adaptrack simulate: {single_s * 1e3:.2f} ms/run specialized, "
        f"{generic_s * 1e3:.2f} ms/run generic (nfev {traj.nfev})"
    )

    rhs, z0 = hand_rhs()
    scipy_s, sol = best(
        lambda: solve_ivp(rhs, (0, T_FINAL), z0, rtol=RTOL, atol=ATOL, t_eval=T_EVAL), repeats
    )
    result.update(
        solve_ivp_numpy_ms=scipy_s * 1e3,
        single_speedup_vs_solve_ivp_numpy=scipy_s / single_s,
        single_speedup_vs_solve_ivp_numpy_generic=scipy_s / generic_s,
        max_abs_x_difference_vs_solve_ivp=float(np.abs(sol.y[:4].T - traj.x).max()),
    )
    log(f"SciPy solve_ivp + NumPy RHS: {scipy_s * 1e3:.1f} ms/run (nfev {sol.nfev})")
    try:
        import control as ct
    except ImportError:
        log("python-control not installed (pip install -e '.[bench]'): that ratio is null")
        result.update(
            python_control_ms=None,
            single_speedup_vs_python_control=None,
            single_speedup_vs_python_control_generic=None,
        )
    else:
        sys_ = ct.nlsys(
            lambda t, z, u, params: rhs(t, z),
            None,
            inputs=0,
            states=len(z0),
            outputs=len(z0),
            name="ex631_closed_loop",
        )
        ctrl_s, _ = best(
            lambda: ct.input_output_response(
                sys_,
                T_EVAL,
                0,
                z0,
                solve_ivp_method="RK45",
                solve_ivp_kwargs={"rtol": RTOL, "atol": ATOL},
            ),
            repeats,
        )
        result.update(
            python_control_ms=ctrl_s * 1e3,
            python_control_version=ct.__version__,
            single_speedup_vs_python_control=ctrl_s / single_s,
            single_speedup_vs_python_control_generic=ctrl_s / generic_s,
        )
        log(f"python-control: {ctrl_s * 1e3:.1f} ms/run")

    rng = np.random.default_rng(631)
    phat0s = PHAT0 * rng.uniform(0.8, 1.2, size=(batch, 2))

    def run_batch(k):  # the default (generic) engine
        return simulate_batch(
            design,
            reference=ref,
            t_final=T_FINAL,
            t_eval=T_EVAL,
            x0=[x0] * k,
            phat0=phat0s[:k],
            options=opts,
        )

    run_batch(2)  # compile the parallel kernel first
    batch_s, runs = best(lambda: run_batch(batch), 2)
    statuses: dict[str, int] = {}
    for r in runs:
        statuses[r.status.name] = statuses.get(r.status.name, 0) + 1
    result.update(
        batch_runs=batch,
        batch_s=batch_s,
        batch_runs_per_second=batch / batch_s,
        batch_statuses=statuses,
        batch_per_run_over_single=batch_s / batch / generic_s,
    )
    log(
        f"simulate_batch: {batch} runs in {batch_s:.2f} s = {batch / batch_s:.0f} runs/s "
        f"on {result['numba_threads']} threads ({statuses})"
    )
    result.update(_floor_figures(plant, repeats, batch, log))
    return result


def _floor_figures(plant, repeats: int, batch: int, log) -> dict:
    """adaptrack against the hand-written compiled floor, on the floor's problem."""
    import floor
    import numba

    from adaptrack.sim import SimOptions, simulate, simulate_batch
    from adaptrack.synthesis import mrac, sinusoid

    figures = floor.measure(repeats, batch)
    design = mrac(
        plant,
        poles=(-10.0,) * 4,
        Gamma=floor.GAMMA,
        P0=floor.P0,
        a0=floor.A0,
        phat0=floor.PHAT0,
    )
    ref, x0 = sinusoid(1.0, 8.0), (0.0,) * 4
    best_ms, traj = None, None
    for method in ("RK45", "DOP853"):
        for engine in ("specialized", "generic"):
            options = SimOptions(rtol=RTOL, atol=ATOL, engine=engine, method=method)

            def one(options=options):
                return simulate(
                    design, reference=ref, t_final=T_FINAL, t_eval=T_EVAL, x0=x0, options=options
                )

            one()
            seconds, run = best(one, max(5 * repeats, 10))
            suffix = "" if method == "RK45" else "_dop853"
            figures[f"floor_problem_{engine}{suffix}_ms"] = seconds * 1e3
            figures[f"floor_problem{suffix}_nfev"] = run.nfev
            if best_ms is None or seconds * 1e3 < best_ms:
                best_ms, traj = seconds * 1e3, run
    best_method = traj.settings["method"].split()[0]
    z_floor, nfev_floor, _, _ = floor.run("rk45")
    # the best run against the floor of its own method (the methods differ by ~1e-4 here)
    z_same = z_floor if best_method == "RK45" else floor.run("dop853")[0]
    figures.update(
        floor_problem_best_method=best_method,
        floor_rk45_nfev=nfev_floor,
        ratio_to_floor=best_ms / figures["floor_dop853_ms"],
        max_abs_x_difference_vs_floor_same_method=float(np.abs(traj.x[-1] - z_same[:4]).max()),
    )
    phat0s = floor.random_phat0s(batch)
    options = SimOptions(rtol=RTOL, atol=ATOL)

    def many(options=options):
        return simulate_batch(
            design,
            reference=ref,
            t_final=T_FINAL,
            t_eval=T_EVAL,
            x0=[x0] * batch,
            phat0=phat0s,
            options=options,
        )

    threads = numba.get_num_threads()
    rates = {}
    # grid output (RK45, the default), and final states with in-loop metrics, both methods
    for key, opts in (
        ("batch", options),
        ("batch_final", SimOptions(rtol=RTOL, atol=ATOL, output="final")),
        ("batch_final_dop853", SimOptions(rtol=RTOL, atol=ATOL, output="final", method="DOP853")),
    ):
        many(opts)
        # all threads and one thread in turn, the same number of times (load that comes
        # and goes then weighs on both); wall time and the process's CPU time of each
        wall = {threads: [], 1: []}
        cpu = {threads: [], 1: []}
        for _ in range(2):
            for count in (threads, 1):
                numba.set_num_threads(count)
                try:
                    c0, w0 = time.process_time(), time.perf_counter()
                    many(opts)
                    wall[count].append(time.perf_counter() - w0)
                    cpu[count].append(time.process_time() - c0)
                finally:
                    numba.set_num_threads(threads)
        all_s, one_s = min(wall[threads]), min(wall[1])
        rates[key] = batch / all_s
        figures[f"floor_problem_{key}_runs_per_second"] = batch / all_s
        figures[f"floor_problem_{key}_thread_scaling"] = one_s / all_s
        # CPU time per run on all threads over one thread: above 1 the threads slow each
        # other (shared cache lines, locks, page faults); unlike the wall-time scaling it
        # hardly moves when other processes share the cores
        figures[f"floor_problem_{key}_cpu_ms_per_run"] = min(cpu[threads]) / batch * 1e3
        figures[f"floor_problem_{key}_cpu_growth"] = min(cpu[threads]) / min(cpu[1])
    top = max(rates, key=rates.__getitem__)
    batch_s = batch / rates[top]
    figures.update(
        floor_problem_batch_best_mode=top,
        batch_ratio_to_floor=figures["batch_floor_runs_per_second"] / rates[top],
        batch_thread_scaling=figures[f"floor_problem_{top}_thread_scaling"],
    )
    log(
        f"floor: RK45 {figures['floor_rk45_ms']:.2f} ms, DOP853 {figures['floor_dop853_ms']:.2f}"
        f" ms, batch {figures['batch_floor_runs_per_second']:.0f} runs/s; adaptrack on the "
        f"floor's problem {best_ms:.2f} ms (ratio {figures['ratio_to_floor']:.2f}), batch "
        f"{batch / batch_s:.0f} runs/s (ratio {figures['batch_ratio_to_floor']:.2f}, "
        f"threads scaling {figures['batch_thread_scaling']:.2f}x)"
    )
    return figures


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object (only)")
    ap.add_argument("--repeats", type=int, default=3, help="repeats of each baseline")
    ap.add_argument("--batch", type=int, default=1000, help="runs in the batch")
    ap.add_argument(
        "--startup", action="store_true", help="only the start-up figures (fresh processes)"
    )
    args = ap.parse_args()
    log = (lambda msg: print(msg, file=sys.stderr)) if args.json else print
    result = startup(log) if args.startup else measure(args.repeats, args.batch, log)
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        for key in (
            "single_speedup_vs_python_control",
            "single_speedup_vs_solve_ivp_numpy",
            "batch_runs_per_second",
            "import_s",
            "first_run_cold_machine_s",
            "first_run_s",
            "warm_start_s",
            "numba_floor_s",
            "ratio_to_floor",
            "batch_ratio_to_floor",
            "batch_thread_scaling",
        ):
            if key not in result:  # --startup
                continue
            value = result[key]
            print(f"{key}: {'n/a' if value is None else f'{value:.3g}'}")


if __name__ == "__main__":
    main()
