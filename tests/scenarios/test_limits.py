"""Scenario files: the documented limits, refused up front with one line naming file and field."""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import pytest

from adaptrack.scenarios import ScenarioError, parse_scenario
from adaptrack.scenarios._specs import (
    DEFAULT_MEMORY_BUDGET_MB,
    MAX_COEFFS,
    MAX_N_POINTS,
    MAX_T_FINAL,
    MIN_T_FINAL,
    memory_budget,
)

BASE = textwrap.dedent("""
    name = "s"
    plant = "ex3_8_1"
    [reference]
    kind = "sinusoid"
    amplitude = 0.25
    frequency = 2.0
    [simulation]
    t_final = 1.0
    n_points = 101
    [[design]]
    label = "adaptive"
    method = "mrac"
    gains = [-2.0, -1.0]
    Gamma = 1.0
    P0 = 1.0
    phat0 = 2.0
""")
SINUSOID = 'kind = "sinusoid"\namplitude = 0.25\nfrequency = 2.0'
HUGE = "1" + "0" * 309


def refused(text: str) -> str:
    with pytest.raises(ScenarioError) as err:
        parse_scenario(text, filename="s.toml")
    message = str(err.value)
    assert "\n" not in message and message.startswith("s.toml: ")
    return message[len("s.toml: ") :]


def expression(text: str) -> str:
    return BASE.replace(SINUSOID, f'kind = "expression"\nexpression = "{text}"')


@pytest.mark.parametrize(
    "edit,expected",
    [
        (("t_final = 1.0", f"t_final = {HUGE}"), "simulation.t_final: integer with 310 digits"),
        (("Gamma = 1.0", f"Gamma = {HUGE}"), "design[0].Gamma: integer with 310 digits"),
        (("Gamma = 1.0", "Gamma = 1" + "0" * 5000), "line 15: integer literal with over 4300"),
        (("t_final = 1.0", "t_final = 5e-324"), "simulation.t_final: must be in [1e-09, 1e+12] s"),
        (("t_final = 1.0", "t_final = 1e13"), "simulation.t_final: must be in [1e-09, 1e+12] s"),
        (("n_points = 101", "n_points = 1"), "simulation.n_points: must be in [2, 10000000]"),
        (("n_points = 101", "n_points = " + "1" + "0" * 30), "simulation.n_points: must be in"),
        (('name = "s"', 'name = "s\\n"'), "name: must be a name of letters, digits"),
        (("phat0 = 2.0", "phat0 = 2.0\nx = " + "[" * 500 + "]" * 500), "nested too deeply: 500"),
    ],
)
def test_refused_up_front(edit, expected):
    assert refused(BASE.replace(*edit)).startswith(expected)


def test_limits_are_inclusive():
    for t_final in (MIN_T_FINAL, MAX_T_FINAL):
        s = parse_scenario(BASE.replace("t_final = 1.0", f"t_final = {t_final!r}"))
        assert s.simulation.t_final == t_final
    s = parse_scenario(BASE.replace("n_points = 101", "n_points = 2"))
    assert s.simulation.n_points == 2


def test_memory_estimate_against_the_budget(monkeypatch):
    # ex3_8_1: n = 2 states, q = 1 parameter, m = 1 input, 1 output, so by hand
    # columns = 4 + 3*2 + 2*1 + 1 + 1*(2 + 3) = 18 and a run of N points needs
    # 3 copies * 8 bytes * 18 * N = 432 N bytes; the budget is 2048 MiB by default
    assert memory_budget() == DEFAULT_MEMORY_BUDGET_MB * 2**20
    limit = DEFAULT_MEMORY_BUDGET_MB * 2**20 // 432
    assert parse_scenario(BASE.replace("n_points = 101", f"n_points = {limit}"))
    msg = refused(BASE.replace("n_points = 101", f"n_points = {limit + 1}"))
    assert msg.startswith("simulation.n_points: 1 run(s) of 4971027 points need about 2 GiB")
    assert msg.endswith("lower n_points or raise ADAPTRACK_MEMORY_BUDGET_MB")
    # ten million points: 4.32e9 bytes = 4.02 GiB
    assert "need about 4.02 GiB" in refused(BASE.replace("n_points = 101", "n_points = 10000000"))
    monkeypatch.setenv("ADAPTRACK_MEMORY_BUDGET_MB", "1")
    msg = refused(BASE.replace("n_points = 101", f"n_points = {2**20 // 432 + 1}"))
    assert "over the budget of 0.000977 GiB" in msg
    assert MAX_N_POINTS * 432 > 2 * 2**30  # the fixed cap is not what limits ex3_8_1


@pytest.mark.parametrize(
    "text,expected",
    [
        ("abs(t - 0.5)", "not smooth: derivative 2 of y_d holds a DiracDelta"),
        ("sign(t - 0.5)", "not smooth: derivative 1 of y_d holds a DiracDelta"),
        ("1/t", "y_d is not a finite real number at t = 0"),
        ("sqrt(t)", "derivative 1 of y_d is not a finite real number at t = 0"),
        ("log(t)", "y_d is not a finite real number at t = 0"),
        ("sqrt(0.5 - t)", "y_d is not a finite real number at t = 0.6"),
    ],
)
def test_references_a_run_cannot_use(text, expected):
    if "smooth" in expected:
        tail = " (abs and sign have kinks); a design needs 2 derivatives"
    else:
        tail = " (the run spans [0, 1]); choose a reference defined there"
    assert refused(expression(text)) == f"reference.expression: {expected}{tail}"


def test_a_smooth_reference_passes():
    s = parse_scenario(expression("sin(2*t)/4 + t**2"))
    assert s.reference[0].fields == {"expression": "sin(2*t)/4 + t**2"}


def test_polynomial_and_sum_of_sinusoids_sizes():
    coeffs = ", ".join(["1.0"] * (MAX_COEFFS + 1))
    text = BASE.replace(SINUSOID, f'kind = "polynomial"\ncoeffs = [{coeffs}]')
    assert (
        refused(text) == f"reference.coeffs: at most {MAX_COEFFS} coefficients (degree 49); got 51"
    )
    comps = ", ".join(["[1.0, 1.0]"] * 101)
    text = BASE.replace(SINUSOID, f'kind = "sum_of_sinusoids"\ncomponents = [{comps}]')
    assert refused(text) == "reference.components: at most 100 components; got 101"


def test_byte_order_mark_is_accepted():
    assert parse_scenario("\ufeff" + BASE) == parse_scenario(BASE)


MAGLEV_PLANT = textwrap.dedent("""
    name = "ball"
    states = ["x1", "x2"]
    inputs = ["u"]
    [parameters]
    p = 1.0
    [dynamics]
    x1 = "x2"
    x2 = "p - u/x1**2"
    [outputs]
    y = "x1"
    [operating_point]
    x1 = 0.5
    [domain]
    x1 = "> 0"
""")


def test_x0_defaults_to_the_operating_point_and_is_checked_against_the_domain(tmp_path: Path):
    (tmp_path / "ball.toml").write_text(MAGLEV_PLANT, encoding="utf-8")
    text = BASE.replace('plant = "ex3_8_1"', 'plant = "ball.toml"')
    s = parse_scenario(text, base_dir=tmp_path)
    assert s.simulation.x0 == (0.5, 0.0)  # the model's operating point, not zeros
    outside = text.replace("n_points = 101", "n_points = 101\nx0 = [-0.1, 0.0]")
    with pytest.raises(ScenarioError) as err:
        parse_scenario(outside, filename="s.toml", base_dir=tmp_path)
    assert str(err.value) == (
        "s.toml: simulation.x0: [-0.1, 0.0] is outside the model's domain (x1 > 0 fails); "
        "choose x0 inside it"
    )


# ------------------------------------------------------- every design option documented
def accepted_design_options() -> dict[str, tuple[str, ...]]:
    """method -> option keys the scenario parser accepts (it reads the method registry)."""
    from adaptrack.synthesis import method, methods

    return {name: method(name).option_names for name in methods()}


def test_every_design_option_is_documented():
    # the options table of docs/scenarios.md has one row per key whose "methods" cell
    # names every method that accepts it: check each (method, key) pair of the parser
    docs = (Path(__file__).parents[2] / "docs" / "scenarios.md").read_text(encoding="utf-8")
    section = docs[docs.index("### `[[design]]`") : docs.index("### `[[claim]]`")]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3:
            for key in re.findall(r"`([A-Za-z_0-9]+)`", cells[0]):
                rows[key] = set(re.findall(r"`([A-Za-z_0-9]+)`", cells[1]))
    options = accepted_design_options()
    missing = [
        (method, key)
        for method, keys in options.items()
        for key in ("label", "method", *keys)
        if method not in rows.get(key, set())
    ]
    assert not missing
    methods_table = {
        m for line in section.splitlines() for m in re.findall(r"^\| `([a-z_]+)` \|", line)
    }
    assert set(options) <= methods_table
