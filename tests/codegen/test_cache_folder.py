"""The kernel cache folder is private: created user-only, refused when others may write."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest
import sympy as sp

from adaptrack.codegen import CacheFolderError
from adaptrack.codegen._cache import private_folder, write_atomic

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX permissions")


def test_a_new_cache_folder_is_user_only(tmp_path: Path):
    folder = tmp_path / "a" / "kernels"
    old = os.umask(0o022)  # the usual umask would leave 0o755
    try:
        write_atomic(folder / "m.py", "x = 1\n")
    finally:
        os.umask(old)
    assert stat.S_IMODE(folder.stat().st_mode) == 0o700


def test_a_folder_others_can_write_is_refused(tmp_path: Path):
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    with pytest.raises(CacheFolderError, match=r"writable by others \(mode 0o777\).*chmod go-w"):
        private_folder(shared)
    with pytest.raises(CacheFolderError):
        write_atomic(shared / "m.py", "x = 1\n")
    assert not (shared / "m.py").exists()


def test_simulate_and_the_cli_refuse_a_shared_cache(tmp_path: Path):
    import adaptrack

    shared = tmp_path / "open"
    shared.mkdir()
    shared.chmod(0o777)
    from adaptrack.model import load_model

    design = adaptrack.exact(load_model("ex3_8_1"), poles=[-1.0, -2.0])
    with pytest.raises(CacheFolderError):
        t = sp.Symbol("t", real=True)
        adaptrack.simulate(
            design,
            reference=sp.Matrix([sp.sin(t), sp.cos(t), -sp.sin(t)]),
            t_final=0.1,
            cache_dir=shared,
        )
    env = {**os.environ, "ADAPTRACK_CACHE_DIR": str(shared)}
    src = str(Path(adaptrack.__file__).parents[1])
    env["PYTHONPATH"] = src
    out = subprocess.run(
        [sys.executable, "-m", "adaptrack", "run", "ex3_8_1", "--quick", "--out", str(tmp_path)],
        capture_output=True, text=True, env=env,
    )  # fmt: skip
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert lines[-1].startswith("adaptrack: error: kernel cache folder") and len(lines) == 1
