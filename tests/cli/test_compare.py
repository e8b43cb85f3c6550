"""``adaptrack compare``, in-process, end to end (with --quick), and ``adaptrack.compare``."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import pytest

import adaptrack
from adaptrack.analysis import metrics
from adaptrack.cli import main
from adaptrack.report import comparison_figures
from adaptrack.scenarios import COLUMNS, TAIL_FRACTION, bundled_scenarios

try:  # the simulator is built in parallel; say so instead of failing to import
    from adaptrack.sim import simulate  # noqa: F401
    from adaptrack.sim._io import load
except ImportError:  # pragma: no cover
    pytest.skip("adaptrack.sim is not available yet", allow_module_level=True)

TOP_KEYS = {
    "scenario",
    "title",
    "quick",
    "t_final",
    "tail_fraction",
    "tail_definition",
    "settle_band",
    "columns",
    "runs",
    "claims",
    "figures",
    "run_folder",
}
LABELS = ["exact", "nonadaptive", "mrac", "pole_placement"]
FIGURES = ("tracking", "e1", "u", "x", "beta_hat", "phat")
# the metrics of the table that analysis.metrics computes (same names)
METRIC_COLUMNS = (
    "rms_e1",
    "max_abs_e1",
    "rms_e1_tail",
    "max_abs_e1_tail",
    "iae",
    "control_effort",
    "max_abs_u",
    "settling_time",
    "final_parameter_error",
    "final_phat",
    "true_p",
    "status",
)


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, str):
        return a == b
    return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-300)


@pytest.fixture(scope="module")
def compared(tmp_path_factory) -> tuple[int, Path, str, str]:
    """One quick ``adaptrack compare sec4_2_5`` shared by the tests: (code, folder, out, err)."""
    out = tmp_path_factory.mktemp("cmp")
    so, se = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(so), contextlib.redirect_stderr(se):
        code = main(["compare", "sec4_2_5", "--out", str(out), "--quick"])
    return code, out / "sec4_2_5-compare", so.getvalue(), se.getvalue()


def test_sec4_2_5_is_bundled():
    assert "sec4_2_5" in bundled_scenarios()


def test_compare_exit_code_and_files(compared):
    code, folder, out, err = compared
    assert code == 0
    assert f"wrote {folder}" in out and "exact-is-best: " in out
    assert err.count("[sec4_2_5 ") == 4  # one progress line per run
    for name in ("comparison.json", "comparison.md", "compare.html"):
        assert (folder / name).is_file()
    for fig in FIGURES:
        assert (folder / "figures" / f"{fig}.png").stat().st_size > 0
        assert (folder / "figures" / f"{fig}.svg").read_text().lstrip().startswith("<?xml")
    page = (folder / "compare.html").read_text()
    assert page.count("data:image/png;base64,") == len(FIGURES)
    assert 'src="http' not in page and "<script src" not in page
    md = (folder / "comparison.md").read_text()
    assert all(f"| {label} |" in md for label in LABELS)


def test_comparison_json_keys(compared):
    _, folder, _, _ = compared
    data = json.loads((folder / "comparison.json").read_text())
    assert set(data) == TOP_KEYS
    assert data["scenario"] == "sec4_2_5" and data["quick"] is True
    assert data["tail_fraction"] == TAIL_FRACTION
    assert data["columns"] == list(COLUMNS)
    assert [r["label"] for r in data["runs"]] == LABELS
    assert all(list(r) == list(COLUMNS) for r in data["runs"])
    assert [c["claim"] for c in data["claims"]] == [
        "exact-is-best",
        "nonadaptive-large-error",
        "nonadaptive-10x-adaptive",
        "adaptive-errors-converge",
        "algorithm-II-better-transient",
    ]
    assert data["figures"] == list(FIGURES)


def test_table_equals_metrics_of_saved_data(compared):
    # independent recomputation: analysis.metrics of the NetCDF files of the run folder
    _, folder, _, _ = compared
    data = json.loads((folder / "comparison.json").read_text())
    run_folder = folder / data["run_folder"]
    for r in data["runs"]:
        traj = load(run_folder / "data" / f"{r['label']}.nc")
        m = metrics(traj, tail_fraction=data["tail_fraction"]).to_dict()
        for key in METRIC_COLUMNS:
            assert _same(r[key], m[key]), (r["label"], key, r[key], m[key])


def test_python_api_matches_returned_trajectories(tmp_path):
    comp = adaptrack.compare("sec4_2_5", quick=True)
    assert comp.out_dir is None and [r["label"] for r in comp.rows] == LABELS
    for run, r in zip(comp.runs, comp.rows, strict=True):
        m = metrics(run.trajectory, tail_fraction=TAIL_FRACTION).to_dict()
        assert all(_same(r[k], m[k]) for k in METRIC_COLUMNS)
        assert r["lyapunov_ok"] == run.lyapunov.ok
    assert set(comparison_figures(comp)) == set(FIGURES)


def test_bad_scenario_is_exit_2(tmp_path: Path, capsys):
    assert main(["compare", "no_such_scenario", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("adaptrack: error: ")
    assert not any(tmp_path.iterdir())


def test_bad_option_is_exit_2(tmp_path: Path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "b"\nplant = "ex3_8_1"\n[reference]\nkind = "constant"\nvalue = 1\n'
        "[simulation]\nt_final = 1.0\n"
        '[[design]]\nlabel = "e"\nmethod = "exact"\ngains = [-1.0, -2.0]\n'
        "Gamma = 3.0\n"
    )
    assert main(["compare", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Gamma" in err


def test_internal_error_is_exit_3(tmp_path: Path, capsys, monkeypatch):
    import adaptrack.scenarios as scenarios

    def boom(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(scenarios, "compare", boom)
    assert main(["compare", "sec4_2_5", "--out", str(tmp_path), "--quick"]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error: RuntimeError: boom" in err
