"""``[[stop]]`` tables: parsed with the safe parser, run as stop events through
``adaptrack run``, refused with one clear line when wrong.

The plant x' = a x + u under the exact linearizing law tracks y_d = t exactly from
x(0) = 0 (the error obeys e' = k e with e(0) = 0), so x(t) = t: a bound x >= 0.5 is met
at t = 0.5, and the run stops at the first accepted step after it (max_step 0.01).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from adaptrack.cli import main
from adaptrack.scenarios import ScenarioError, parse_scenario, run_scenario

PLANT = """
name = "first_order"
states = ["x"]
inputs = ["u"]
[parameters]
a = 1.0
[constants]
L = 0.3
[dynamics]
x = "a*x + u"
[outputs]
y = "x"
"""
HEAD = """
name = "stops"
plant = "first.toml"
[reference]
kind = "polynomial"
coeffs = [0.0, 1.0]
[simulation]
t_final = 2.0
n_points = 201
max_step = 0.01
backend = "numpy"
x0 = [0.0]
[[design]]
label = "exact"
method = "exact"
gains = [-2.0]
"""
MAX_STEP = 0.01


def _write(tmp_path: Path, stops: str) -> Path:
    (tmp_path / "first.toml").write_text(PLANT)
    path = tmp_path / "stops.toml"
    path.write_text(HEAD + stops)
    return path


def test_state_bound_stops_the_run_through_the_cli(tmp_path: Path, capsys):
    path = _write(tmp_path, '[[stop]]\nlabel = "x reaches 0.5"\nstate = "x"\nabove = 0.5\n')
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 0
    folder = tmp_path / "o" / "stops"
    (run,) = json.loads((folder / "metrics.json").read_text())["runs"]
    assert run["status"] == "EVENT" and run["complete"] is False
    # x(t) = t crosses 0.5 at t = 0.5; the stop is the first accepted step after it
    assert 0.5 <= run["t_stop"] <= 0.5 + MAX_STEP
    reason = run["status_reason"]
    assert "stop event 'x reaches 0.5'" in reason and "(state at the stop: x = 0.5" in reason
    config = json.loads((folder / "config.json").read_text())
    assert config["stops"] == [
        {"label": "x reaches 0.5", "state": "x", "above": 0.5, "stops_when": "x >= 0.5"}
    ]


def test_expression_with_a_constant_and_below_bound(tmp_path: Path):
    # L - x crosses zero at x = L = 0.3, i.e. t = 0.3; the second table (x <= -1) never fires
    text = HEAD + (
        '[[stop]]\nlabel = "past L"\nexpression = "L - x"\n'
        '[[stop]]\nlabel = "negative"\nstate = "x"\nbelow = -1.0\n'
    )
    (tmp_path / "first.toml").write_text(PLANT)
    scenario = parse_scenario(text, base_dir=tmp_path)
    assert [s.describe() for s in scenario.stops] == ["L - x crosses zero", "x <= -1"]
    (run,) = run_scenario(scenario).runs
    assert run.status == "EVENT" and "'past L'" in run.reason
    assert 0.3 <= run.trajectory.t_stop <= 0.3 + MAX_STEP


def test_stop_at_x0_is_a_one_line_error(tmp_path: Path, capsys):
    path = _write(tmp_path, '[[stop]]\nlabel = "at zero"\nexpression = "x"\n')
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "event 'at zero'" in err and "start away from zero" in err


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ('label = "s"\nstate = "x9"\nbelow = 1.0', "stop[0].state: unknown state 'x9'"),
        ('label = "s"\nstate = "x"\nbelow = 1.0\nabove = 2.0', "exactly one of below or above"),
        ('label = "s"\nexpression = "x"\nstate = "x"', "either expression, or state"),
        ('label = "s"\nexpression = "__import__(1)"', "stop[0].expression"),
        ('label = "s"\nexpression = "a - x"', "stop[0].expression"),  # a parameter
        ('label = "s"', "give expression, or state"),
        ('label = "s"\nstate = "x"\nbelow = 1.0\nwhen = 2', "stop[0].when: unknown key"),
    ],
)
def test_refusals_name_the_table(tmp_path: Path, table: str, message: str):
    (tmp_path / "first.toml").write_text(PLANT)
    with pytest.raises(ScenarioError) as info:
        parse_scenario(HEAD + "[[stop]]\n" + table + "\n", base_dir=tmp_path)
    assert message in str(info.value)


def test_labels_are_unique(tmp_path: Path):
    (tmp_path / "first.toml").write_text(PLANT)
    twice = '[[stop]]\nlabel = "s"\nexpression = "1 - x"\n' * 2
    with pytest.raises(ScenarioError, match="stop: label 's' is used more than once"):
        parse_scenario(HEAD + twice, base_dir=tmp_path)
