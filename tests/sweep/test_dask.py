"""A real dask.distributed cluster (2 worker processes) gives the rows of the local engine."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from adaptrack.sweep import read_rows, run_sweep
from sweep._scenarios import BISECTION, GRID, write

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None
    ) as c:
        yield c


def test_cluster_rows_equal_local_rows(tmp_path: Path, cluster):
    path = write(tmp_path, "grid", GRID, runs_per_task=4)
    local = run_sweep(path, tmp_path / "local")
    remote = run_sweep(path, tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert remote.computed == 24
    pd.testing.assert_frame_equal(read_rows(local.folder), read_rows(remote.folder))
    assert sorted(p.name for p in (local.folder / "parts").iterdir()) == sorted(
        p.name for p in (remote.folder / "parts").iterdir()
    )


def test_cluster_bisection_equals_local(tmp_path: Path, cluster):
    path = write(
        tmp_path, "bis", BISECTION.replace("rel_tol = 0.01", "rel_tol = 0.05"), t_final=20.0
    )
    local = run_sweep(path, tmp_path / "local")
    remote = run_sweep(path, tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert remote.summary["critical"] == local.summary["critical"]
    pd.testing.assert_frame_equal(read_rows(local.folder), read_rows(remote.folder))
