"""Generated kernels: numba == NumPy == SymPy at generic points; source, errors, disk cache."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import adaptrack
from _tolerances import KERNEL_RTOL
from adaptrack import Plant
from adaptrack.codegen import CodegenError, compile_kernels
from adaptrack.codegen._cache import write_atomic
from adaptrack.sim import simulate
from codegen._zoo import B_CONST, EMPTY, T, cache_dir, scalar_adaptive, van_der_pol

SEED = 20261212


@pytest.fixture(scope="module")
def vdp():
    design, ref = van_der_pol()
    numba_k = compile_kernels(design, reference=ref, cache_dir=cache_dir())
    numpy_k = compile_kernels(design, reference=ref, backend="numpy")
    return design, ref, numba_k, numpy_k


def _points(rng, k, n_points=6):
    for _ in range(n_points):
        yield {
            "t": float(rng.uniform(0.0, 3.0)),  # both branches of the quintic Piecewise
            "x": rng.uniform(-1.5, 1.5, k.n_states),
            "c": rng.uniform(-1.0, 1.0, k.n_controller),
            "u": rng.uniform(-2.0, 2.0, k.n_inputs),
            "r": rng.uniform(-1.0, 1.0, k.n_reference),
            "d": rng.uniform(0.5, 2.0, k.n_gains),  # bhat = d[3] away from 0
            "p": rng.uniform(0.5, 2.0, k.n_parameters),
        }


def _call_all(k, pt):
    t, x, c, u, r, d, p = (pt[s] for s in "txcurdp")
    out = {}
    out["reference"] = np.empty(k.n_reference)
    k.reference(t, out["reference"])
    out["disturbance"] = np.empty(k.n_inputs)
    k.disturbance(t, out["disturbance"])
    out["plant_rhs"] = np.empty(k.n_states)
    k.plant_rhs(t, x, u, p, out["plant_rhs"])
    out["control"] = np.empty(k.n_inputs)
    k.control(t, x, c, r, d, out["control"])
    out["controller_rhs"] = np.empty(k.n_controller)
    k.controller_rhs(t, x, c, u, r, d, out["controller_rhs"])
    out["error"] = np.empty(k.n_error)
    k.error(t, x, c, r, d, out["error"])
    out["lyapunov"] = np.array([k.lyapunov(t, x, c, r, d, p)])
    out["guard"] = np.array([k.guard(t, x, c, r, d)])
    out["output"] = np.empty(k.n_outputs)
    k.output(x, out["output"])
    return out


def _sympy_all(design, ref, pt):
    plant = design.plant
    const = plant.constant_values
    sub = {T: pt["t"]}
    sub.update(dict(zip(plant.states, pt["x"], strict=True)))
    sub.update(dict(zip(design.controller_states, pt["c"], strict=True)))
    sub.update(dict(zip(plant.inputs, pt["u"], strict=True)))
    sub.update(dict(zip(design.reference_symbols, pt["r"], strict=True)))
    sub.update(dict(zip(design.gain_symbols, pt["d"], strict=True)))
    sub.update(dict(zip(plant.parameter_symbols, pt["p"], strict=True)))
    sub = {s: sp.Float(v, 30) for s, v in sub.items()}

    def ev(exprs):
        return np.array(
            [float(sp.sympify(e).subs(const).evalf(30, subs=sub)) for e in exprs], dtype=float
        )

    return {
        "reference": ev(ref),
        "disturbance": np.zeros(len(plant.inputs)),
        "plant_rhs": ev(plant.rhs),
        "control": ev(design.control),
        "controller_rhs": ev(design.controller_rhs),
        "error": ev(design.error),
        "lyapunov": ev([design.lyapunov]),
        "guard": ev([design.guard]),
        "output": ev(plant.outputs),
    }


def test_numba_numpy_and_sympy_agree_at_generic_points(vdp):
    design, ref, numba_k, numpy_k = vdp
    rng = np.random.default_rng(SEED)
    for pt in _points(rng, numba_k):
        got = _call_all(numba_k, pt)
        alt = _call_all(numpy_k, pt)
        exact = _sympy_all(design, ref, pt)
        for name, want in exact.items():
            msg = f"kernel {name} at t = {pt['t']:.4f} (seed {SEED})"
            # atol: entries can be exactly zero (disturbance, reference past t = 2)
            np.testing.assert_allclose(got[name], want, rtol=KERNEL_RTOL, atol=1e-14, err_msg=msg)
            np.testing.assert_allclose(alt[name], want, rtol=KERNEL_RTOL, atol=1e-14, err_msg=msg)


def test_piecewise_reference_takes_both_branches(vdp):
    _, _, k, _ = vdp
    r = np.empty(3)
    k.reference(1.0, r)  # s = 1/2: 10/8 - 15/16 + 6/32 = 1/2
    np.testing.assert_allclose(r[0], 0.5, rtol=KERNEL_RTOL)
    k.reference(5.0, r)
    np.testing.assert_array_equal(r, [1.0, 0.0, 0.0])


def test_source_is_a_readable_hashed_module(vdp):
    design, _, k, _ = vdp
    assert re.fullmatch(r"adaptrack_k_[0-9a-f]{20}\.py", k.path.name)
    assert k.path.stem.endswith(k.key)
    text = k.path.read_text()
    assert text == k.source
    assert f"# design method : {design.method}" in text
    assert "# simulated     : van_der_pol" in text
    assert re.search(r"# expressions   : \d+ \(\d+ common subexpressions", text)
    assert "def control(t, x, c, r, d, out_u):" in text
    assert "x_0 = x[0]  # x1" in text
    assert re.search(r"\) if _s\d+ else \(", text)  # Piecewise printed as a ternary
    assert repr(B_CONST) in text  # constants substituted as exact literals
    assert "njit(cache=True, fastmath=False" in text
    assert k.n_expressions > 0 and k.n_subexpressions > 0


def test_compile_is_memoized_and_does_not_rewrite_the_module(vdp):
    design, ref, k, _ = vdp
    mtime = k.path.stat().st_mtime_ns
    again = compile_kernels(design, reference=ref, cache_dir=cache_dir())
    assert again is k
    assert write_atomic(k.path, k.source) is False  # identical text: left alone
    assert k.path.stat().st_mtime_ns == mtime


def test_write_atomic_replaces_changed_text(tmp_path):
    path = tmp_path / "m.py"
    assert write_atomic(path, "a = 1\n") is True
    assert write_atomic(path, "a = 1\n") is False
    assert write_atomic(path, "a = 2\n") is True
    assert path.read_text() == "a = 2\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.py"]  # no temporary left


def test_second_process_reuses_module_file_and_numba_cache():
    design, ref = scalar_adaptive()
    run = simulate(design, reference=ref, t_final=1.0, x0=[1.0], cache_dir=cache_dir())
    assert run.ok
    k = compile_kernels(design, reference=ref, cache_dir=cache_dir())
    mtime = k.path.stat().st_mtime_ns
    pycache = k.path.parent / "__pycache__"
    # the design's own functions (compiled for their signatures when the module is
    # imported) and the generic step loop of the scaffold module, each cached by numba
    for stem in (f"{k.path.stem}._rhs_into", "adaptrack_scaffold_*._integrate"):
        assert list(pycache.glob(f"{stem}-*.nbi")), f"numba index file of {stem} missing"
        assert list(pycache.glob(f"{stem}-*.nbc")), f"numba data file of {stem} missing"
    tests_dir = str(Path(__file__).resolve().parent.parent)
    src_dir = str(Path(adaptrack.__file__).resolve().parent.parent)
    script = f"""
import json, sys
sys.path[:0] = [{tests_dir!r}]
from codegen._zoo import scalar_adaptive
from adaptrack.codegen import compile_kernels
from adaptrack.sim import simulate
design, ref = scalar_adaptive()
run = simulate(design, reference=ref, t_final=1.0, x0=[1.0], cache_dir={cache_dir()!r})
k = compile_kernels(design, reference=ref, cache_dir={cache_dir()!r})
module = sys.modules[k.path.stem]
stats = [k.integrate.func.stats, module._rhs_into.stats, module._signals_into.stats]
print(json.dumps({{"path": str(k.path), "status": int(run.status),
                  "x_end": float(run.x[-1, 0]),
                  "hits": min(sum(s.cache_hits.values()) for s in stats),
                  "misses": sum(sum(s.cache_misses.values()) for s in stats)}}))
"""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([src_dir, os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    assert info["path"] == str(k.path)
    assert k.path.stat().st_mtime_ns == mtime  # the module was not rewritten
    assert info["hits"] >= 1 and info["misses"] == 0  # numba loaded, did not compile
    assert info["status"] == 0 and info["x_end"] == float(run.x[-1, 0])


# ----------------------------------------------------------------------------- errors
X, U = sp.symbols("x u", real=True)


def _tiny(**kw):
    from adaptrack.synthesis._design import Design

    x, u = X, U
    plant = kw.pop("plant", None) or Plant(
        name="tiny", states=(x,), inputs=(u,), rhs=(u,), outputs=(x,)
    )
    base = dict(
        method="tiny",
        plant=plant,
        controller_states=(),
        controller_init=(),
        reference_symbols=(),
        reference_orders=(),
        gain_symbols=(),
        gain_values=(),
        control=sp.ImmutableMatrix([-x]),
        controller_rhs=EMPTY,
        error=sp.ImmutableMatrix([x]),
        lyapunov=None,
        guard=sp.Integer(1),
    )
    base.update(kw)
    return Design(**base)


def test_undeclared_symbols_are_named():
    q = sp.Symbol("q", real=True)
    design = _tiny(control=sp.ImmutableMatrix([-q * X]), guard=q + 1)
    with pytest.raises(CodegenError, match=r"design.control uses undeclared symbols q.*guard"):
        compile_kernels(design, reference=EMPTY, backend="numpy")


def test_unsupported_function_is_reported():
    design = _tiny(control=sp.ImmutableMatrix([sp.besselj(0, X)]))
    with pytest.raises(CodegenError, match="besselj"):
        compile_kernels(design, reference=EMPTY, cache_dir=cache_dir())


def test_reference_problems_are_reported():
    design = _tiny()
    with pytest.raises(CodegenError, match="callable reference needs backend='numpy'"):
        compile_kernels(design, reference=lambda t: [], cache_dir=cache_dir())
    with pytest.raises(CodegenError, match="reference has 1 entries, expected 0"):
        compile_kernels(design, reference=sp.ImmutableMatrix([T]), backend="numpy")
    y = sp.Symbol("y")
    design2 = _tiny(reference_symbols=(sp.Symbol("yd", real=True),), reference_orders=(0,))
    with pytest.raises(CodegenError, match="only on the time symbol t; got y"):
        compile_kernels(design2, reference=sp.ImmutableMatrix([y]), backend="numpy")
    with pytest.raises(CodegenError, match="backend must be one of"):
        compile_kernels(design, reference=EMPTY, backend="c")


def test_simulated_plant_must_match_the_design():
    design = _tiny()
    z, v = sp.symbols("z v", real=True)
    other = Plant(name="other", states=(z,), inputs=(v,), rhs=(v,), outputs=(z,))
    with pytest.raises(CodegenError, match=r"states.*differ.*inputs.*differ"):
        compile_kernels(design, other, EMPTY, backend="numpy")


def test_numpy_backend_accepts_a_callable_reference():
    yd = sp.Symbol("yd", real=True)
    design = _tiny(
        reference_symbols=(yd,),
        reference_orders=(0,),
        control=sp.ImmutableMatrix([yd - X]),
        error=sp.ImmutableMatrix([X - yd]),
    )
    k = compile_kernels(design, reference=lambda t: [np.sin(t)], backend="numpy")
    assert k.reference_is_callable
    r = np.empty(1)
    k.reference(0.5, r)
    assert r[0] == np.sin(0.5)
    with pytest.raises(CodegenError, match="must return 1 values"):
        compile_kernels(design, reference=lambda t: [1.0, 2.0], backend="numpy")


def test_compilation_is_lazy(vdp):
    _, _, k, _ = vdp
    module = sys.modules[k.path.stem]
    # the design's closed-loop functions are compiled when its module is imported (they
    # have signatures: the generic engine takes them as function pointers) ...
    for fn in (module._rhs_into, module._control_into, module._guard_at, module._stops_at):
        assert len(fn.signatures) == 1, fn
    # ... its own specialized step loop only on a first call, which no test makes for
    # this design: numba has compiled nothing for it
    for fn in (module.integrate, module.integrate_batch, module.evaluate):
        assert fn.signatures == [], fn
