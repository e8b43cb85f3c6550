"""The local sweep engine: rows against single runs, seeds, bisection against the
linearization, resume after an interruption, a folder of another sweep refused."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from _tolerances import BATCH_ATOL, LINEARIZED_LIMIT_RTOL
from adaptrack.analysis import metrics
from adaptrack.model import load_model
from adaptrack.sim import SimOptions, simulate
from adaptrack.sweep import SweepError, read_rows, run_sweep
from adaptrack.synthesis import mrac, nonadaptive
from adaptrack.synthesis._reference import constant
from sweep._scenarios import BISECTION, GRID, MONTE_CARLO, write


def _single(design: str, phat0: float, mu: float, t_final: float):
    """The run of one grid point by ``simulate`` (not the batch engine)."""
    plant = load_model("ex7_3_1")
    if design == "adaptive":
        d = mrac(plant, gains=[-20.0, -10.0], a0=1.0, Gamma=10.0, P0=10.0, phat0=[phat0])
    else:
        d = nonadaptive(plant, gains=[-20.0, -10.0], phat=[phat0])
    return simulate(
        d,
        plant,
        reference=constant(0.0),
        t_final=t_final,
        t_eval=np.linspace(0.0, t_final, 101),
        x0=[0.5, 0.0],
        mu=mu,
        options=SimOptions(rtol=1e-6, atol=1e-9, state_bound=1000.0),
    )


def test_grid_rows_are_the_single_runs(tmp_path: Path):
    path = write(tmp_path, "grid", GRID, runs_per_task=5)
    result = run_sweep(path, tmp_path / "out")
    df = read_rows(result.folder)
    assert len(df) == 24 and result.computed == 24 and result.resumed == 0
    assert not df.duplicated(["design", "run"]).any()
    assert sorted(set(zip(df["phat0.p"], df["mu"], strict=True))) == sorted(
        (a, b) for a in (0.5, 1.5, 3.0) for b in (0.01, 0.05, 0.12, 0.3)
    )
    for design, phat0, mu in (("adaptive", 1.5, 0.05), ("nonadaptive", 3.0, 0.3)):
        row = df[(df["design"] == design) & (df["phat0.p"] == phat0) & (df["mu"] == mu)]
        traj = _single(design, phat0, mu, 10.0)
        m = metrics(traj, tail_fraction=0.2)
        assert row["status"].item() == m.status
        assert row["max_abs_e1_tail"].item() == pytest.approx(m.max_abs_e1_tail, abs=BATCH_ATOL)
        assert row["rms_e1"].item() == pytest.approx(m.rms_e1, abs=BATCH_ATOL)
        assert bool(row["failed_not_regulated"].item()) == (
            m.status != "OK" or not m.max_abs_e1_tail <= 0.01
        )
    # every adaptive row carries its Lyapunov check; the non-adaptive ones have none
    assert df[df["design"] == "adaptive"]["lyapunov_ok"].notna().any()
    assert df[df["design"] == "nonadaptive"]["lyapunov_ok"].isna().all()


def test_monte_carlo_draws_and_success_rate(tmp_path: Path):
    path = write(tmp_path, "mc", MONTE_CARLO, n=12)
    result = run_sweep(path, tmp_path / "out")
    df = read_rows(result.folder).sort_values("run")
    rng = np.random.default_rng(11)  # the recorded seed, the targets in the file's order
    np.testing.assert_array_equal(df["p.p"].to_numpy(), rng.uniform(0.5, 1.5, 12))
    np.testing.assert_array_equal(df["x0.x1"].to_numpy(), rng.normal(0.5, 0.1, 12))
    manifest = json.loads((result.folder / "manifest.json").read_text())
    assert manifest["seed"] == 11 and manifest["spec"]["n"] == 12
    ok = (df["status"] == "OK") & (df["max_abs_e1_tail"] <= 0.01)
    rec = result.summary["designs"]["adaptive"]
    assert rec["runs"] == 12 and rec["success_not_regulated"] == int(ok.sum())
    assert rec["success_rate_not_regulated"] == pytest.approx(ok.mean(), abs=BATCH_ATOL)


def test_bisection_matches_the_linearized_limit(tmp_path: Path):
    path = write(tmp_path, "bis", BISECTION, t_final=20.0)
    result = run_sweep(path, tmp_path / "out")
    df = read_rows(result.folder)
    lin = {r["phat0.p"]: r["critical"] for r in result.summary["linearized"]}
    for rec in result.summary["critical"]:
        assert rec["state"] == "converged"
        lo, hi = rec["largest_passing"], rec["smallest_failing"]
        assert hi - lo <= 0.01 * hi
        # the bracket's ends are rows of the sweep that pass and fail the criterion
        rows = df[df["point"] == rec["point"]].set_index("mu")["failed_not_regulated"]
        assert not rows[lo] and rows[hi]
        # past the linear limit the oscillation grows, below it the loop settles: the
        # simulated limit (a threshold on a finite run) lies close to the linear one
        assert rec["critical"] == pytest.approx(lin[rec["phat0.p"]], rel=LINEARIZED_LIMIT_RTOL)


def test_interrupted_sweep_resumes_without_duplicates(tmp_path: Path, monkeypatch):
    import adaptrack.sweep._engine as engine

    path = write(tmp_path, "mc", MONTE_CARLO, n=20)  # 4 tasks of 5 runs
    calls = {"n": 0}
    real = engine.run_task

    def interrupted(job, task, threads=None):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(job, task, threads)

    monkeypatch.setattr(engine, "run_task", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(path, tmp_path / "out")
    assert len(list((tmp_path / "out" / "mc" / "parts").glob("*.parquet"))) == 2
    monkeypatch.setattr(engine, "run_task", real)
    resumed = run_sweep(path, tmp_path / "out")
    assert (resumed.computed, resumed.resumed) == (10, 10)
    whole = run_sweep(path, tmp_path / "whole")
    pd.testing.assert_frame_equal(read_rows(resumed.folder), read_rows(whole.folder))
    again = run_sweep(path, tmp_path / "out")
    assert (again.computed, again.resumed) == (0, 20)


def test_folder_of_another_sweep_is_refused(tmp_path: Path):
    run_sweep(write(tmp_path, "mc", MONTE_CARLO, n=5), tmp_path / "out")
    with pytest.raises(SweepError, match="holds another sweep"):
        run_sweep(write(tmp_path, "mc", MONTE_CARLO, n=6), tmp_path / "out")


def test_row_peaks_are_the_extra_metrics():
    from adaptrack.analysis import extra_metrics
    from adaptrack.sweep._runner import peaks

    traj = _single("adaptive", 2.0, 0.05, 5.0)
    extra = extra_metrics(traj, metrics(traj, tail_fraction=0.2), tail_fraction=0.2)
    got = peaks(traj)
    assert got == {k: extra[k] for k in got}
