"""``adaptrack sweep``: killed mid-way, the same command resumes it; nothing is lost or
written twice."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

import adaptrack
from adaptrack.cli import main
from adaptrack.sweep import read_rows, run_sweep
from sweep._scenarios import MONTE_CARLO, write

SRC = str(Path(adaptrack.__file__).parents[1])


def test_kill_and_resume(tmp_path: Path, capsys):
    path = write(tmp_path, "mc", MONTE_CARLO.replace("runs_per_task = 5", "runs_per_task = 2"),
                 n=40)  # fmt: skip
    out = tmp_path / "out"
    parts = out / "mc" / "parts"
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen(
        [sys.executable, "-m", "adaptrack", "sweep", str(path), "--out", str(out)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 120
        while not (parts.is_dir() and any(parts.glob("*.parquet"))):
            assert proc.poll() is None, "the sweep ended before its first part file was seen"
            assert time.monotonic() < deadline
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    done = len(list(parts.glob("*.parquet")))
    assert 1 <= done < 20  # killed mid-way: some of the 20 tasks finished, not all
    assert main(["sweep", str(path), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert f"{40 - 2 * done} run(s) computed, {2 * done} found finished" in text
    resumed = read_rows(out / "mc")
    assert len(resumed) == 40 and not resumed.duplicated(["design", "run"]).any()
    whole = run_sweep(path, tmp_path / "whole")
    pd.testing.assert_frame_equal(resumed, read_rows(whole.folder))
