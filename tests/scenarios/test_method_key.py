"""``[simulation] method``: the integration method of a scenario's runs (``SimOptions.method``)."""

from __future__ import annotations

import numpy as np
import pytest

from _tolerances import CLOSED_FORM_FACTOR
from adaptrack.scenarios import ScenarioError, parse_scenario, run_scenario

TEXT = """
name = "m"
plant = "ex3_8_1"
[reference]
kind = "sinusoid"
amplitude = 0.25
frequency = 2.0
[simulation]
t_final = 1.0
n_points = 11
rtol = 1e-9
atol = 1e-11
x0 = [0.1, 0.0]
backend = "{backend}"
{extra}
[[design]]
label = "fixed"
method = "nonadaptive"
gains = [-100.0, -50.0]
phat = [2.0]
"""


def _scenario(extra: str, backend: str = "numba"):
    return parse_scenario(TEXT.format(extra=extra, backend=backend), filename="m.toml")


@pytest.mark.parametrize("method", ["auto", "RK45", "DOP853", "Radau", "BDF"])
def test_every_method_of_simoptions_is_read(method):
    sim = _scenario(f'method = "{method}"').simulation
    assert sim.method == method
    assert sim.options()["method"] == method
    assert sim.to_dict()["method"] == method


def test_without_the_key_nothing_changes():
    sim = _scenario("").simulation
    assert sim.method is None
    # the simulator's default; config.json of the earlier scenarios keeps its keys
    assert "method" not in sim.options() and "method" not in sim.to_dict()


@pytest.mark.parametrize(
    "extra, message",
    [
        (
            'method = "rk4"',
            "m.toml: simulation.method: unknown integration method 'rk4'; expected one of "
            "auto, RK45, DOP853, Radau, BDF (SimOptions.method)",
        ),
        ("method = 45", "simulation.method: must be a string; got 45"),
        (
            'method = "Radau"\nTs = 0.01',
            "simulation.method: 'Radau' is an implicit method for continuous control; "
            "with Ts = 0.01",
        ),
    ],
)
def test_a_bad_method_is_one_line_naming_the_field(extra, message):
    with pytest.raises(ScenarioError) as caught:
        _scenario(extra)
    text = str(caught.value)
    assert message in text and "\n" not in text


def test_a_robot_scenario_refuses_the_key():
    from importlib import resources

    bundled = resources.files("adaptrack.scenarios").joinpath("bundled", "sec6_2.toml")
    text = bundled.read_text(encoding="utf-8").replace(
        "[simulation]", '[simulation]\nmethod = "DOP853"', 1
    )
    with pytest.raises(ScenarioError, match=r"simulation\.method: a robot scenario runs"):
        parse_scenario(text, filename="r.toml")


def test_the_runs_use_the_method():
    # the same loop by both compiled methods: each run records the method it used, and
    # the two agree within the solvers' tolerance (two independent integrations); the
    # numpy backend runs the same steps without compiling kernels for the test
    runs = {}
    for method in ("RK45", "DOP853"):
        result = run_scenario(_scenario(f'method = "{method}"', backend="numpy"))
        (run,) = result.runs
        assert run.trajectory.settings["method"].startswith(method + " ")
        runs[method] = run.trajectory
    # DOP853 takes 12 evaluations per step, RK45 6: another integrator ran
    assert runs["RK45"].nfev != runs["DOP853"].nfev
    tol = CLOSED_FORM_FACTOR * (1e-11 + 1e-9)
    np.testing.assert_allclose(runs["RK45"].x, runs["DOP853"].x, rtol=tol, atol=tol)
