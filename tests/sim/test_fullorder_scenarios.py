"""Scenario files with full-order runs: [[design]] mu and [simulation] z0 (docs/scenarios.md)."""

from __future__ import annotations

import pytest

from adaptrack.scenarios import ScenarioError, load_scenario

BASE = """
name = "t"
plant = "{plant}"
[reference]
kind = "constant"
value = 0.0
[simulation]
t_final = 1.0
{simulation}
[[design]]
label = "d"
method = "nonadaptive"
gains = {gains}
phat = {phat}
{design}
"""
EX731 = {"plant": "ex7_3_1", "gains": "[-20.0, -10.0]", "phat": "[1.5]"}


def _load(tmp_path, simulation="", design="", **plant):
    path = tmp_path / "t.toml"
    fields = {**EX731, **plant}
    path.write_text(BASE.format(simulation=simulation, design=design, **fields))
    return load_scenario(path)


def test_mu_list_expands_into_full_order_runs(tmp_path):
    sc = _load(tmp_path, simulation="z0 = [0.0]", design="mu = [0.01, 0.05]")
    assert [(d.label, d.group, d.mu) for d in sc.designs] == [
        ("d mu=0.01", "d", 0.01),
        ("d mu=0.05", "d", 0.05),
    ]
    assert sc.simulation.z0 == (0.0,)
    assert sc.designs[0].to_dict()["mu"] == 0.01


def test_without_mu_the_design_runs_on_the_reduced_model(tmp_path):
    sc = _load(tmp_path)
    assert sc.designs[0].mu is None and "mu" not in sc.designs[0].to_dict()
    assert "z0" not in sc.simulation.to_dict()


@pytest.mark.parametrize(
    ("simulation", "design", "plant", "match"),
    [
        ("z0 = [0.0, 1.0]", "", {}, "must have 1 entries"),
        ("", "mu = -0.1", {}, "must be positive finite"),
        (
            "",
            "mu = 0.1",
            {"plant": "ex3_8_1", "gains": "[-1.0, -2.0]", "phat": "[1.0]"},
            "no fast subsystem",
        ),
        (
            "z0 = [0.0]",
            "",
            {"plant": "ex3_8_1", "gains": "[-1.0, -2.0]", "phat": "[1.0]"},
            "no fast subsystem",
        ),
    ],
)
def test_bad_full_order_fields_are_refused(tmp_path, simulation, design, plant, match):
    with pytest.raises(ScenarioError, match=match):
        _load(tmp_path, simulation=simulation, design=design, **plant)
