"""Start-up: the index from a design's module inputs to its file, warmup, a light import.

A hit must give the module a miss would generate (so the same compiled code and the
same numbers bit for bit, also in another process with another hash seed); a corrupted,
foreign-version or dangling entry is ignored and rebuilt; parallel writers leave whole
entries only. ``adaptrack warmup`` compiles the very step loop a run then uses, and
``import adaptrack`` loads none of the heavy libraries (its layers load on first use).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from collections import OrderedDict
from pathlib import Path

import numba
import numpy as np
import pytest

from adaptrack.codegen import _compile, _numba_backend, _source_cache
from adaptrack.codegen._cache import CODEGEN_VERSION, PREFIX, module_key
from adaptrack.sim import SimOptions, simulate
from codegen._zoo import cache_dir, scalar_adaptive

NV = numba.__version__
RUN = dict(t_final=2.0, x0=[1.0], phat0=[-0.5], options=SimOptions(rtol=1e-8, atol=1e-10))
TESTS = Path(__file__).resolve().parents[1]


def _entries(folder: Path) -> list[Path]:
    return sorted(folder.glob(f"{_source_cache.SOURCE_PREFIX}*.json"))


def _fresh_memo(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make compile_kernels and simulate look the kernels up again (no in-process memo)."""
    from adaptrack.sim import _setup

    monkeypatch.setattr(_compile, "_MEMO", OrderedDict())
    monkeypatch.setattr(_setup, "_STATIC", OrderedDict())


def _flat(tr) -> np.ndarray:
    return np.concatenate([tr.t, tr.x.ravel(), tr.c.ravel(), tr.u.ravel()])


def _no_generation(*args, **kwargs):
    raise AssertionError("the module text was generated although the index has it")


def test_a_hit_loads_the_module_a_miss_generates(monkeypatch):
    folder = Path(cache_dir())
    design, ref = scalar_adaptive()
    for entry in _entries(folder):
        entry.unlink()
    _fresh_memo(monkeypatch)
    miss = simulate(design, reference=ref, cache_dir=folder, **RUN)
    written = _entries(folder)
    assert len(written) == 1
    # in this process: the hit skips generating the text and finds the same module
    _fresh_memo(monkeypatch)
    monkeypatch.setattr(_numba_backend, "_module_source", _no_generation)
    hit = simulate(design, reference=ref, cache_dir=folder, **RUN)
    assert _flat(hit).tobytes() == _flat(miss).tobytes()
    monkeypatch.undo()
    # another process, another hash seed: the same key, the same numbers bit for bit
    out = folder / "hit.npy"
    code = (
        "import sys, numpy as np\n"
        "from adaptrack.codegen import _numba_backend as nb\n"
        "def boom(*a, **k):\n    raise SystemExit('index missed: the text was generated')\n"
        "nb._module_source = boom\n"
        "from adaptrack.sim import SimOptions, simulate\n"
        "from codegen._zoo import scalar_adaptive\n"
        "design, ref = scalar_adaptive()\n"
        "tr = simulate(design, reference=ref, t_final=2.0, x0=[1.0], phat0=[-0.5],\n"
        "              options=SimOptions(rtol=1e-8, atol=1e-10), cache_dir=sys.argv[1])\n"
        "np.save(sys.argv[2], np.concatenate([tr.t, tr.x.ravel(), tr.c.ravel(), tr.u.ravel()]))\n"
    )
    src = str(Path(_compile.__file__).resolve().parents[2])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([src, str(TESTS)]), "PYTHONHASHSEED": "7"}
    subprocess.run(
        [sys.executable, "-c", code, str(folder), str(out)], check=True, env=env, timeout=600
    )
    other = np.load(out)
    assert other.tobytes() == _flat(miss).tobytes()


def test_the_entry_names_the_text_the_generator_writes(monkeypatch):
    folder = Path(cache_dir())
    design, ref = scalar_adaptive()
    _fresh_memo(monkeypatch)
    simulate(design, reference=ref, cache_dir=folder, **RUN)
    (entry,) = _entries(folder)
    key = entry.stem.removeprefix(_source_cache.SOURCE_PREFIX)
    found = _source_cache.read_entry(folder, key, NV)
    assert found is not None
    # the text a miss generates now, independently of the index, hashes to the entry's module
    assert module_key(found["source"], NV, CODEGEN_VERSION) == found["key"]
    assert found["path"] == folder / f"{PREFIX}{found['key']}.py"


def _valid_entry(folder: Path, text: str = "x = 1\n") -> tuple[str, str]:
    """A module file and an entry naming it, in ``folder``; (lookup key, module key)."""
    name = module_key(text, NV, CODEGEN_VERSION)
    (folder / f"{PREFIX}{name}.py").write_text(text)
    lookup = _source_cache.lookup_key(("inputs", 1), NV)
    assert lookup is not None
    _source_cache.write_entry(folder, lookup, NV, name, 3, 1)
    return lookup, name


def test_entry_round_trip(tmp_path):
    lookup, name = _valid_entry(tmp_path)
    found = _source_cache.read_entry(tmp_path, lookup, NV)
    assert found is not None
    assert (found["key"], found["source"], found["n_expressions"], found["n_subexpressions"]) == (
        name,
        "x = 1\n",
        3,
        1,
    )


@pytest.mark.parametrize(
    "damage",
    ["garbage", "torn", "foreign version", "other numba", "edited module", "missing module"],
)
def test_a_bad_entry_is_ignored(tmp_path, damage):
    lookup, name = _valid_entry(tmp_path)
    entry = tmp_path / f"{_source_cache.SOURCE_PREFIX}{lookup}.json"
    module = tmp_path / f"{PREFIX}{name}.py"
    numba_version = NV
    if damage == "garbage":
        entry.write_bytes(b"\x00\xff not json")
    elif damage == "torn":
        entry.write_text(entry.read_text()[:20])
    elif damage == "foreign version":
        data = json.loads(entry.read_text())
        data["versions"]["adaptrack"] = "0.0.0"
        entry.write_text(json.dumps(data))
    elif damage == "other numba":
        numba_version = "0.0.1"
    elif damage == "edited module":
        module.write_text("x = 2\n")
    else:
        module.unlink()
    assert _source_cache.read_entry(tmp_path, lookup, numba_version) is None


def test_a_corrupted_entry_is_rebuilt_by_the_next_run(monkeypatch):
    folder = Path(cache_dir())
    design, ref = scalar_adaptive()
    _fresh_memo(monkeypatch)
    good = simulate(design, reference=ref, cache_dir=folder, **RUN)
    (entry,) = _entries(folder)
    entry.write_text("{ not json")
    _fresh_memo(monkeypatch)
    again = simulate(design, reference=ref, cache_dir=folder, **RUN)
    assert _flat(again).tobytes() == _flat(good).tobytes()
    key = entry.stem.removeprefix(_source_cache.SOURCE_PREFIX)
    assert _source_cache.read_entry(folder, key, NV) is not None


def test_the_key_separates_inputs_and_refuses_what_does_not_pickle():
    a = _source_cache.lookup_key(("specs", 1), NV)
    assert a == _source_cache.lookup_key(("specs", 1), NV)
    assert a != _source_cache.lookup_key(("specs", 2), NV)
    assert a != _source_cache.lookup_key(("specs", 1), "0.0.1")
    assert _source_cache.lookup_key((lambda: 0,), NV) is None


def test_the_key_does_not_depend_on_object_identity():
    # a plain pickle writes an equal string once (memo) or twice depending on whether the
    # two are one object, i.e. on the process's interning history: a process that had run
    # other scenarios missed the entries of a fresh one
    import pickle

    import sympy as sp

    one = "x" * 3
    two = "".join(["xx", "x"])  # equal, another object
    assert one == two and one is not two
    assert pickle.dumps((one, one), protocol=4) != pickle.dumps((one, two), protocol=4)
    assert _source_cache.lookup_key((one, one), NV) == _source_cache.lookup_key((one, two), NV)
    x, y = sp.Symbol("x", real=True), sp.Symbol("y")
    shared = sp.sin(x) * y
    assert _source_cache.lookup_key(((shared, shared),), NV) == _source_cache.lookup_key(
        ((sp.sin(x) * y, y * sp.sin(x)),), NV
    )
    assert _source_cache.lookup_key((sp.sin(x),), NV) != _source_cache.lookup_key(
        (sp.sin(sp.Symbol("x")),),
        NV,  # other assumptions: another key
    )


def test_parallel_writers_leave_whole_entries(tmp_path):
    lookup, name = _valid_entry(tmp_path)
    errors: list[BaseException] = []
    seen: list[object] = []

    def write() -> None:
        try:
            for _ in range(40):
                _source_cache.write_entry(tmp_path, lookup, NV, name, 3, 1)
        except BaseException as exc:  # pragma: no cover - reported below
            errors.append(exc)

    def read() -> None:
        for _ in range(200):
            seen.append(_source_cache.read_entry(tmp_path, lookup, NV))

    threads = [threading.Thread(target=write) for _ in range(4)] + [threading.Thread(target=read)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors
    # os.replace is atomic: a reader sees the whole entry every time (never a torn one)
    assert all(s is not None and s["key"] == name for s in seen)
    assert not list(tmp_path.glob("*.tmp"))


# ---- adaptrack warmup: the step loop a default run uses, compiled ahead ----------------------


def test_warmup_compiles_the_step_loop_a_run_uses(monkeypatch, capsys):
    from adaptrack.cli import main
    from adaptrack.codegen import warmup

    folder = Path(cache_dir())
    (scaffold,) = warmup(folder)
    design, ref = scalar_adaptive()
    _fresh_memo(monkeypatch)
    run = simulate(design, reference=ref, cache_dir=folder, **RUN)
    assert run.ok
    from adaptrack.sim._setup import setup_run

    used = setup_run(design, None, ref, 2.0, None, RUN["options"], "numba", folder)
    assert Path(used.kernels.integrate.func.py_func.__globals__["__file__"]) == scaffold
    # numba kept the machine code next to it: a later process loads instead of compiling
    assert list((folder / "__pycache__").glob(f"{scaffold.stem}._integrate-*.nbi"))
    monkeypatch.setenv("ADAPTRACK_CACHE_DIR", str(folder))
    assert main(["warmup"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"ready: {scaffold}"
    assert out[-1].startswith(f"kernel cache {folder} ready in ")


def test_warmup_refuses_a_shared_folder_in_one_line(tmp_path, monkeypatch, capsys):
    from adaptrack.cli import main

    shared = tmp_path / "shared"
    shared.mkdir(mode=0o777)
    shared.chmod(0o777)
    monkeypatch.setenv("ADAPTRACK_CACHE_DIR", str(shared))
    assert main(["warmup"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is writable by others" in err[0]


@pytest.mark.heavy
def test_warmup_everything_compiles_every_shared_module(tmp_path):
    from adaptrack.codegen import warmup

    files = warmup(tmp_path / "k", everything=True)
    stems = [f.stem.rsplit("_", 1)[0] for f in files]
    assert stems == [
        "adaptrack_scaffold",
        "adaptrack_scaffold_d8",
        "adaptrack_batch",
        "adaptrack_batch_final",
        "adaptrack_batch_d8",
        "adaptrack_batch_final_d8",
    ]


# ---- import adaptrack stays light ------------------------------------------------------------


def test_import_adaptrack_loads_neither_sympy_nor_numba_nor_scipy():
    src = str(Path(_compile.__file__).resolve().parents[2])
    heavy = "('sympy', 'numba', 'scipy', 'llvmlite')"
    code = f"import adaptrack, sys; print(sorted(m for m in {heavy} if m in sys.modules))"
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "PYTHONPATH": src},
    )
    assert out.stdout.strip() == "[]"
