"""A bad [sweep] table fails before any run, with one line naming the field."""

from __future__ import annotations

from pathlib import Path

import pytest

from adaptrack.cli import main
from adaptrack.scenarios import ScenarioError, parse_scenario
from adaptrack.sweep import parse_sweep
from sweep._scenarios import BISECTION, GRID, HEAD, MONTE_CARLO


def _spec(sweep: str):
    return parse_sweep(parse_scenario(HEAD.format(name="s", t_final=5.0) + sweep))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (('kind = "grid"', 'kind = "gird"'), "sweep.kind: unknown kind 'gird'"),
        (('target = "mu"', 'target = "nu"'), "sweep.axis[1].target: unknown target 'nu'"),
        (('"phat0.p"', '"phat0.q"'), "no parameter 'q' in plant ex7_3_1"),
        (("max_abs_e1_tail", "max_e1"), "unknown metric 'max_e1'"),
        (('designs = ["adaptive", "nonadaptive"]', 'designs = ["mrac"]'), "sweep.designs"),
        (("runs_per_task = 8", "runs_per_task = 0"), "sweep.runs_per_task: must be > 0"),
    ],
)
def test_grid_problems(edit, message):
    with pytest.raises(ScenarioError) as info:
        _spec(GRID.format(runs_per_task=8).replace(*edit))
    text = str(info.value)
    assert message in text and "\n" not in text


def test_monte_carlo_needs_a_seed():
    sweep = MONTE_CARLO.format(n=10).replace("seed = 11\n", "")
    with pytest.raises(ScenarioError, match=r"sweep\.seed: a monte_carlo sweep needs a seed"):
        _spec(sweep)


def test_every_problem_in_one_message():
    sweep = GRID.format(runs_per_task=8).replace('"mu"', '"Mu"').replace("0.01 }", "-1 }")
    with pytest.raises(ScenarioError) as info:
        _spec(sweep)
    assert "unknown target 'Mu'" in str(info.value) and "threshold: must be > 0" in str(info.value)


def test_grid_spec_and_quick_version():
    spec = _spec(GRID.format(runs_per_task=8))
    assert spec.kind == "grid" and spec.n_points_total() == 12
    assert [c.kind for c in spec.criteria] == ["unbounded", "not_regulated"]
    quick = spec.quick_version()
    # the ends and one inner value of each axis
    assert quick.axes[0].values == (0.5, 1.5, 3.0)
    mu = quick.axes[1].values
    assert len(mu) == 3 and (mu[0], mu[2]) == (0.01, 0.3) and mu[1] in (0.05, 0.12)


def test_linspace_and_logspace_axes():
    sweep = GRID.format(runs_per_task=8).replace(
        "values = [0.01, 0.05, 0.12, 0.3]", 'start = 0.01\nstop = 1.0\nnum = 3\nspacing = "log"'
    )
    spec = _spec(sweep)
    assert spec.axes[1].values == pytest.approx((0.01, 0.1, 1.0), rel=1e-12)


def test_cli_bad_sweep_is_exit_2_one_line(tmp_path: Path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(
        HEAD.format(name="bad", t_final=5.0) + GRID.format(runs_per_task=8).replace("mu", "nu"),
        encoding="utf-8",
    )
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("adaptrack: error:") and "\n" not in err and "'nu'" in err
    assert not (tmp_path / "out").exists()  # refused before any run


def test_a_scenario_without_sweep_is_refused(tmp_path: Path, capsys):
    assert main(["sweep", "ex3_8_1", "--out", str(tmp_path)]) == 2
    assert "has no [sweep] table" in capsys.readouterr().err


def test_linearized_limit_only_for_non_adaptive_designs():
    sweep = (
        BISECTION.format()
        .replace('designs = ["nonadaptive"]', 'designs = ["adaptive", "nonadaptive"]')
        .replace('linearized = ["nonadaptive"]', 'linearized = ["adaptive"]')
    )
    with pytest.raises(ScenarioError, match="for non-adaptive designs only"):
        _spec(sweep)
