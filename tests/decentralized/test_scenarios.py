"""Decentralized scenario files (thesis Ch. 8): parsing, one-line errors, the runner's numbers
against closed forms and a second code path, and the report section."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from _tolerances import ODE_RTOL, ROUNDING_RTOL
from adaptrack.decentralized import design_decentralized, load_system, simulate_decentralized
from adaptrack.scenarios import (
    ScenarioError,
    bundled_scenarios,
    load_scenario,
    parse_scenario,
    run_scenario,
)

SCALAR = """
name = "one"
[[subsystem]]
name = "S"
states = ["x"]
inputs = ["u"]
dynamics = { x = "u" }
outputs = { y = "x" }
"""

SCENARIO = """
kind = "decentralized"
name = "d"
problem = "stabilization"
[setup]
system = "one.toml"
[simulation]
t_final = 4.0
n_points = 401
x0 = [2.0]
[[design]]
label = "a1"
alpha = 1.0
[[claim]]
id = "rate"
check = { kind = "metric_above", runs = "all", metric = "fitted_rate_over_alpha", above = 1.0 }
text = "rate"
[[claim]]
id = "printed"
check = { kind = "metric_below", runs = "all", metric = "printed_envelope_ratio", below = 1.000001 }
text = "printed"
[[claim]]
id = "corrected"
check = { kind = "metric_below", runs = "all", metric = "envelope_ratio", below = 1.000001 }
text = "corrected"
[[claim]]
id = "lyap"
check = { kind = "lyapunov_ok", runs = "all" }
text = "lyap"
"""


@pytest.fixture
def scalar(tmp_path: Path) -> Path:
    (tmp_path / "one.toml").write_text(SCALAR)
    return tmp_path


def test_bundled_decentralized_scenarios_load():
    names = {"sec8_2", "sec8_2_connective", "sec8_3", "sec8_4", "sec8_scale"}
    assert names & set(bundled_scenarios()) >= {"sec8_2", "sec8_2_connective", "sec8_scale"}
    s = load_scenario("sec8_2")
    assert s.problem == "stabilization" and [d.options["alpha"] for d in s.designs] == [0.5, 1, 2]
    c = load_scenario("sec8_2_connective")
    # two interconnection pairs of pair_sine: the 4 vertices of {0, 1}^2 per design, nominal first
    assert c.run_labels["alpha=1"] == (
        "alpha=1 e=11",
        "alpha=1 e=10",
        "alpha=1 e=01",
        "alpha=1 e=00",
    )
    assert s.quick_version().t_final == 2.0 and s.quick_version().quick


def test_scalar_example_of_errata_d3_through_the_scenario(scalar: Path):
    # x' = u, N = 1, alpha = 1, w = 1: p = 1 + sqrt 2, |x(t)| = |x(0)| e^{-(p/2) t}
    s = parse_scenario(SCENARIO, filename="d.toml", base_dir=scalar)
    result = run_scenario(s, out_dir=scalar / "out")
    run = result.run("a1")
    p = 1 + np.sqrt(2)
    assert run.values["fitted_rate"] == pytest.approx(p / 2, rel=ODE_RTOL)
    assert run.values["bound_constant"] == pytest.approx(1.0, rel=ROUNDING_RTOL)
    # printed envelope e^{-2t}: the ratio e^{(2 - p/2) t} at the last sample above the floor
    t_last = run.series["t"][run.series["norm"] > 1e-7 * 2.0][-1]
    assert run.values["printed_envelope_ratio"] == pytest.approx(
        np.exp((2 - p / 2) * t_last), rel=1e-5
    )
    verdicts = {c.claim.id: str(c.verdict) for c in result.claims}
    assert verdicts == {
        "rate": "holds",
        "printed": "does not hold",
        "corrected": "holds",
        "lyap": "holds",
    }
    folder = scalar / "out" / "d"
    assert {p.name for p in folder.iterdir()} >= {"claims.json", "metrics.json", "config.json"}
    table = np.loadtxt(folder / "data" / "a1.csv", delimiter=",", skiprows=1)
    assert table[:, 1] == pytest.approx(run.series["norm"], rel=ROUNDING_RTOL)


def test_the_scenario_run_is_the_library_run():
    # a second path: design_decentralized + simulate_decentralized directly
    s = load_scenario("sec8_2").quick_version()
    result = run_scenario(s)
    d = design_decentralized(load_system("pair_sine"), alpha=1.0, horizon=s.t_final)
    run = simulate_decentralized(d, list(s.x0), t_end=s.t_final, samples=s.n_points)
    mine = result.run("alpha=1")
    assert mine.values["fitted_rate"] == pytest.approx(run.fitted_rate, rel=ROUNDING_RTOL)
    assert mine.values["envelope_ratio"] == pytest.approx(
        float(np.max(run.norm / run.envelope)), rel=ROUNDING_RTOL
    )


@pytest.mark.parametrize(
    "old,new,needle",
    [
        ('problem = "stabilization"', 'problem = "magic"', "problem: must be one of"),
        ("alpha = 1.0", "alpha = -1.0", "design[0].alpha: must be > 0"),
        ("alpha = 1.0", "alfa = 1.0", "design[0].alfa: unknown key"),
        ('system = "one.toml"', 'sistem = "one.toml"', "setup.sistem: unknown key"),
        ('runs = "all", metric = "fitted', 'runs = "none", metric = "fitted', "no run or design"),
    ],
)
def test_errors_are_one_line(scalar: Path, old, new, needle):
    assert old in SCENARIO
    with pytest.raises(ScenarioError) as info:
        parse_scenario(SCENARIO.replace(old, new, 1), filename="d.toml", base_dir=scalar)
    assert "\n" not in str(info.value) and needle in str(info.value)
    assert str(info.value).startswith("d.toml: ")


def test_wrong_x0_is_a_scenario_error(scalar: Path):
    s = parse_scenario(SCENARIO.replace("x0 = [2.0]", "x0 = [2.0, 1.0]"), base_dir=scalar)
    with pytest.raises(ScenarioError, match="the system has 1 states; got 2"):
        run_scenario(s)


def test_report_section_and_figures(scalar: Path):
    pytest.importorskip("matplotlib")
    from adaptrack.report import write_run_report

    s = parse_scenario(SCENARIO, filename="d.toml", base_dir=scalar)
    result = run_scenario(s, out_dir=scalar / "r")
    page = write_run_report(result).read_text()
    assert 'id="d"' in page and "<code>printed</code>" in page and "does not hold" in page
    assert (scalar / "r" / "d" / "figures" / "envelope.png").exists()


def test_cli_run_and_compare(tmp_path: Path, capsys):
    from adaptrack.cli import main

    assert main(["run", "sec8_2", "--quick", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "lyapunov-rate: holds" in out and (tmp_path / "sec8_2" / "report.html").exists()
    assert main(["compare", "sec8_2", "--quick", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a decentralized scenario" in err
