"""The robot kernel cache: a warm process gives bit-identical kernels, base parameters
and results to a cold one, and a damaged base-parameter entry is ignored and rebuilt."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import adaptrack
from adaptrack.robots import load_robot

SRC = Path(adaptrack.__file__).resolve().parents[1]

# One process: the arm's compiled kernels at fixed states, its base parameters, and
# the text of every program generated afresh (tau, M, Y, Y_slotine_li).
_CHILD = r"""
import json, sys
import numpy as np
from adaptrack.robots import load_robot
from adaptrack.robots._program import source
out = sys.argv[1]
robot = load_robot("arm2_ex6_4_1")
dyn = robot.compile(backend="numba")
rng = np.random.default_rng(3)
q, qd, qdd, z = rng.standard_normal((4, robot.n))
arrays = {
    "tau": dyn.tau(q, qd, qdd), "M": dyn.mass_matrix(q), "Y": dyn.regressor(q, qd, qdd),
    "Ysl": dyn.slotine_li_regressor(q, qd, z, qdd), "theta": dyn.theta,
    "values": np.array(robot.base_parameters.values),
}
np.savez(out + ".npz", **arrays)
base = robot.base_parameters
text = {name: source(robot.program(name), "kernel") for name in ("tau", "M", "Y", "Y_slotine_li")}
with open(out + ".json", "w") as fh:
    json.dump({"names": base.names, "columns": base.columns, "beta": [str(v) for v in base.beta],
               "expressions": [str(e) for e in base.expressions], "text": text}, fh)
"""


def _run(tmp: Path, cache: Path, label: str) -> tuple[dict, dict]:
    env = {**os.environ, "ADAPTRACK_CACHE_DIR": str(cache), "PYTHONPATH": str(SRC)}
    out = tmp / label
    subprocess.run([sys.executable, "-c", _CHILD, str(out)], env=env, check=True)
    with np.load(f"{out}.npz") as data:
        arrays = {k: data[k] for k in data.files}
    return arrays, json.loads(Path(f"{out}.json").read_text())


@pytest.mark.slow
def test_warm_process_is_bit_identical_to_cold(tmp_path):
    cache = tmp_path / "cache"
    cold, cold_meta = _run(tmp_path, cache, "cold")
    modules = sorted(cache.glob("adaptrack_robot_*.py"))
    entries = sorted(cache.glob("adaptrack_robot_*.base.json"))
    assert len(entries) == 1 and len(modules) >= 4  # tau, M, Y, Y_slotine_li (+ Y_standard)
    stamps = {p: p.stat().st_mtime_ns for p in [*modules, *entries]}
    warm, warm_meta = _run(tmp_path, cache, "warm")
    # the warm process wrote nothing: it found every module and the base parameters
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    assert sorted(cache.glob("adaptrack_robot_*")) == sorted(stamps)
    for name in cold:
        assert np.array_equal(cold[name], warm[name]), name
    assert cold_meta == warm_meta
    # the cached module files hold exactly the text generated afresh from the model
    texts = [p.read_text() for p in modules]
    for name, text in warm_meta["text"].items():
        assert sum(t.endswith(text) for t in texts) == 1, name
    # and the numbers are the model's: Y theta = tau (rounding of a few dozen terms)
    assert np.allclose(cold["Y"] @ cold["theta"], cold["tau"], rtol=1e-12, atol=1e-12)


def _entry(cache: Path) -> Path:
    (path,) = cache.glob("adaptrack_robot_*.base.json")
    return path


@pytest.mark.parametrize(
    "damage",
    [
        "not json",
        '{"format": 1}',
        "[]",
        "wrong key",
        "column out of range",
        "entry of the wrong type",
    ],
)
def test_damaged_base_parameter_entry_is_ignored_and_rebuilt(tmp_path, monkeypatch, damage):
    monkeypatch.setenv("ADAPTRACK_CACHE_DIR", str(tmp_path))
    fresh = load_robot("arm2_ex6_4_1").base_parameters
    path = _entry(tmp_path)
    good = path.read_text()
    data = json.loads(good)
    if damage == "wrong key":
        data["key"] = "0" * 64
        text = json.dumps(data)
    elif damage == "column out of range":
        data["columns"][-1] = 10**6
        text = json.dumps(data)
    elif damage == "entry of the wrong type":
        data["beta"][0][2] = "1"
        text = json.dumps(data)
    else:
        text = damage
    path.write_text(text)
    again = load_robot("arm2_ex6_4_1").base_parameters
    assert again == fresh
    assert path.read_text() == good  # written again


def test_cache_hit_reads_the_entry(tmp_path, monkeypatch):
    """A readable entry is used as it stands: a (valid) grouping planted in the file is
    what the next process gets, so the hit path really skips the computation."""
    monkeypatch.setenv("ADAPTRACK_CACHE_DIR", str(tmp_path))
    fresh = load_robot("arm2_ex6_4_1").base_parameters
    path = _entry(tmp_path)
    data = json.loads(path.read_text())
    # a regrouping coefficient (not an identity entry) set to a value no computation gives
    k = next(k for k, e in enumerate(data["beta"]) if e[1] not in data["columns"])
    row, col = data["beta"][k][:2]
    data["beta"][k] = [row, col, 1, 3]
    path.write_text(json.dumps(data))
    planted = load_robot("arm2_ex6_4_1").base_parameters
    assert planted.columns == fresh.columns
    assert planted.beta[row, col] == sp.Rational(1, 3) != fresh.beta[row, col]


@pytest.mark.skipif(os.name != "posix", reason="folder modes are POSIX")
def test_an_unsafe_cache_folder_is_not_used(tmp_path, monkeypatch):
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    monkeypatch.setenv("ADAPTRACK_CACHE_DIR", str(shared))
    base = load_robot("arm2_ex6_4_1").base_parameters
    assert list(shared.iterdir()) == []
    monkeypatch.setenv("ADAPTRACK_CACHE_DIR", str(tmp_path / "own"))
    assert load_robot("arm2_ex6_4_1").base_parameters == base
