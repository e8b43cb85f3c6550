"""Scenario files: parsing, expansion, and one-line errors naming the file and field."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from _tolerances import ROUNDING_ATOL, ROUNDING_RTOL
from adaptrack.scenarios import (
    ScenarioError,
    bundled_scenarios,
    load_scenario,
    parse_scenario,
)
from adaptrack.scenarios._config import QUICK_N_POINTS, QUICK_T_FINAL
from adaptrack.synthesis import TIME
from scenarios.fakes import SCENARIO


def test_bundled_scenarios_load():
    assert {"ex3_8_1", "ex6_3_1"} <= set(bundled_scenarios())
    assert bundled_scenarios() == sorted(bundled_scenarios())
    s = load_scenario("ex3_8_1")
    assert [d.label for d in s.designs] == [
        "mrac phat0=2",
        "mrac phat0=5",
        "mrac phat0=10",
        "exact",
    ]
    assert [d.options["phat0"] for d in s.designs[:3]] == [[2.0], [5.0], [10.0]]
    assert s.designs[0].options["gains"] == [-100.0, -50.0]
    assert s.designs[0].options["Gamma"] == 0.1 and s.designs[0].options["a0"] == 1.0
    assert s.simulation.x0 == (0.0, 0.0) and s.simulation.t_final == 10.0
    assert {a.setting for a in s.assumptions} >= {"x(0)", "P1(0)", "time span"}
    assert {c.id for c in s.claims} == {"error-converges", "lyapunov-decreases"}
    six = load_scenario("ex6_3_1")
    assert [d.label for d in six.designs] == ["adaptive", "nonadaptive", "exact"]
    assert six.designs[0].options["phat0"] == [12.0, 2.0]
    assert six.designs[1].options["phat"] == [12.0, 2.0]
    assert six.sensitivity.design == "adaptive" and len(six.sensitivity.Gamma) >= 3
    assert six.plant.true_values == (9.8, 1.0)
    # the resolved config is plain JSON
    json.dumps(six.to_dict())


def test_quick_version_shortens():
    s = load_scenario("ex6_3_1").quick_version()
    assert s.quick and s.simulation.t_final == QUICK_T_FINAL
    assert s.simulation.n_points == QUICK_N_POINTS
    assert len(s.sensitivity.Gamma) == 2 and len(s.sensitivity.P0_scale) == 1


def test_expansion_labels_and_groups():
    s = parse_scenario(SCENARIO, filename="fake.toml")
    assert [d.label for d in s.designs] == ["ad phat0=2", "ad phat0=5", "fixed"]
    assert s.groups == ("ad", "fixed")
    assert [d.slug for d in s.designs] == ["ad_phat0_2", "ad_phat0_5", "fixed"]
    better = next(c for c in s.claims if c.id == "better")
    assert better.check.a == ("ad phat0=2", "ad phat0=5") and better.check.b == ("fixed",)


def _err(text: str, filename: str = "bad.toml") -> str:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, filename=filename)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize(
    "old,new,needle",
    [
        (
            "t_final = 10.0",
            "t_fnal = 10.0",
            "bad.toml: 2 problems: simulation.t_fnal: unknown key (did you mean 't_final'?",
        ),
        ('kind = "sinusoid"', 'kind = "square"', "reference.kind: unknown kind 'square'"),
        ("Gamma = 0.1", "Gamma = -0.1", "design[0].Gamma: must be > 0"),
        ("Gamma = 0.1", "gamma = 0.1", "design[0].gamma: unknown key (did you mean 'Gamma'?"),
        ("x0 = [0.0, 0.0]", "x0 = [0.0]", "simulation.x0: must have 2 entries"),
        ("phat = [2.0]", "phat = [2.0, 3.0]", "design[1].phat: each vector needs 1 entries"),
        (
            'runs = "ad", below',
            'runs = "nope", below',
            "claim[0].check.runs: no run or design labelled 'nope'",
        ),
        ('kind = "lyapunov_ok"', 'kind = "looks_ok"', "claim[2].check.kind: unknown check kind"),
        ('method = "mrac"', 'method = "magic"', "design[0].method: unknown method 'magic'"),
        ('plant = "ex3_8_1"', 'plant = "nope"', "bad.toml: plant: no model file or bundled"),
        ('id = "look"', 'id = "conv"', "claim: id 'conv' is used more than once"),
    ],
)
def test_errors_name_file_and_field(old, new, needle):
    assert old in SCENARIO
    msg = _err(SCENARIO.replace(old, new, 1))
    assert msg.startswith("bad.toml: ") and needle in msg


def test_unknown_top_level_key_and_bad_toml():
    assert "bad.toml: color: unknown key" in _err('color = "red"\n' + SCENARIO)
    assert "bad.toml: not valid TOML" in _err("name = \n")


def test_all_problems_reported_at_once():
    bad = SCENARIO.replace("t_final = 10.0", "t_final = -1.0").replace("Gamma = 0.1", "")
    msg = _err(bad)
    assert "simulation.t_final: must be > 0" in msg and "design[0].Gamma: required" in msg


def test_expression_reference_uses_the_safe_parser():
    text = SCENARIO.replace(
        'kind = "sinusoid"\namplitude = 0.25\nfrequency = 2.0',
        'kind = "expression"\nexpression = "sin(2*t)/4 + t**2"',
    )
    s = parse_scenario(text)
    ref = s.reference[0].build()
    assert sp.simplify(ref.expressions[0] - (sp.sin(2 * TIME) / 4 + TIME**2)) == 0
    hostile = text.replace("sin(2*t)/4 + t**2", "__import__('os').system('true')")
    assert "reference.expression" in _err(hostile)
    unknown = text.replace("sin(2*t)/4 + t**2", "sin(x1)")
    assert "unknown name 'x1'" in _err(unknown)


@pytest.mark.parametrize(
    "table,expect",
    [
        ('kind = "constant"\nvalue = 0.5', sp.Rational(1, 2)),
        ('kind = "polynomial"\ncoeffs = [1.0, 0.0, 2.0]', 1 + 2 * TIME**2),
        (
            'kind = "sum_of_sinusoids"\ncomponents = [[1.0, 2.0], [0.5, 3.0, 0.0]]',
            sp.sin(2 * TIME) + sp.sin(3 * TIME) / 2,
        ),
    ],
)
def test_reference_kinds(table, expect):
    text = SCENARIO.replace('kind = "sinusoid"\namplitude = 0.25\nfrequency = 2.0', table)
    ref = parse_scenario(text).reference[0].build()
    # exactly: the file's numbers are dyadic floats, so their rationals are exact, and
    # every derivative the controllers use (up to the fourth) is the expected one
    got = [sp.nsimplify(d, rational=True) for d in ref.derivatives(4)]
    want = [sp.diff(expect, TIME, k) for k in range(5)]
    assert [sp.expand(g - w) for g, w in zip(got, want, strict=True)] == [0] * 5
    # and the compiled evaluation of the same reference, at many points
    ts = np.linspace(-3.0, 7.0, 101)
    vals = ref.evaluate(ts, 4)
    exact = np.array([[float(w.subs(TIME, t)) for w in want] for t in ts])
    np.testing.assert_allclose(vals, exact, rtol=ROUNDING_RTOL, atol=ROUNDING_ATOL)


def test_quintic_order_checked():
    table = 'kind = "quintic"\nt0 = 2.0\nt1 = 1.0\ny0 = 0.0\ny1 = 1.0'
    text = SCENARIO.replace('kind = "sinusoid"\namplitude = 0.25\nfrequency = 2.0', table)
    assert "reference.t1: quintic needs t0 < t1" in _err(text)


def test_plant_path_relative_to_the_scenario_file(tmp_path: Path):
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "lin.toml").write_text(
        'name = "lin"\nstates = ["x1", "x2"]\ninputs = ["u"]\n'
        "[parameters]\na = { value = 2.0 }\n"
        '[dynamics]\nx1 = "x2"\nx2 = "-a*x1 + u"\n[outputs]\ny = "x1"\n'
    )
    path = tmp_path / "my.toml"
    path.write_text(SCENARIO.replace('plant = "ex3_8_1"', 'plant = "models/lin.toml"'))
    s = load_scenario(path)
    assert s.plant.name == "lin" and s.plant_file == str(tmp_path / "models" / "lin.toml")
    assert s.path == str(path)


def test_missing_file_and_unknown_name(tmp_path: Path):
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "none.toml")
    with pytest.raises(ScenarioError, match="bundled: ex3_8_1, "):
        load_scenario("nope")
