"""Robot scenarios: ``robot = ...`` files, their runs through the robot closed loop."""

from __future__ import annotations

import numpy as np
import pytest

from adaptrack.robots import Manipulator, load_robot, simulate_robot, slotine_li
from adaptrack.scenarios import ScenarioError, load_scenario, parse_scenario, run_scenario
from adaptrack.synthesis import Reference, sinusoid

_FILE = """
name = "arm2_sl"
robot = "arm2_ex6_4_1"
[[reference]]
kind = "sinusoid"
amplitude = 0.5
frequency = 1.0
[[reference]]
kind = "sinusoid"
amplitude = 0.4
frequency = 1.7
[simulation]
t_final = 1.0
n_points = 101
rtol = 1e-8
atol = 1e-10
x0 = [0.1, 0.0, 0.0, 0.0]
[[design]]
label = "sl"
method = "slotine_li"
Lambda = 5.0
K_D = 20.0
Gamma = 2.0
theta0 = [5.0, 0.3, 4.0, 5.0, 0.3, 4.0]
[[claim]]
id = "v"
text = "V does not increase."
role = "adaptrack"
check = { kind = "lyapunov_ok", runs = "all-adaptive" }
"""


def test_bundled_robot_scenario_parses():
    s = load_scenario("sec6_2")
    assert isinstance(s.robot, Manipulator) and s.robot.name == "arm2_ex6_4_1"
    assert s.plant.n_states == 4 and s.plant.n_parameters == 6
    assert [d.method for d in s.designs] == ["craig", "craig", "slotine_li", "computed_torque"]
    assert s.plant.true_values == s.robot.base_parameters.values


def test_robot_scenario_runs_the_robot_closed_loop():
    """The scenario run is simulate_robot with the file's settings, number for number."""
    result = run_scenario(parse_scenario(_FILE))
    run = result.run("sl")
    arm = load_robot("arm2_ex6_4_1")
    ref = Reference.stack([sinusoid(0.5, 1.0), sinusoid(0.4, 1.7)])
    direct = simulate_robot(
        slotine_li(arm, Lambda=5.0, K_D=20.0, Gamma=2.0, theta0=[5.0, 0.3, 4.0, 5.0, 0.3, 4.0]),
        reference=ref,
        t_final=1.0,
        t_eval=np.linspace(0, 1, 101),
        q0=[0.1, 0.0],
        qd0=[0.0, 0.0],
    )
    np.testing.assert_array_equal(run.trajectory.x, direct.x)
    np.testing.assert_array_equal(run.trajectory.phat, direct.phat)
    assert run.ok and run.lyapunov.checked and run.lyapunov.ok
    assert str(result.claims[0].verdict) == "holds"
    assert run.metrics.true_p == list(arm.base_parameters.values)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (('robot = "arm2_ex6_4_1"', 'robot = "no_such_robot"'), "robot:"),
        (('robot = "arm2_ex6_4_1"', 'robot = "arm2_ex6_4_1"\nplant = "ex3_8_1"'), "remove plant"),
        (("theta0 = [5.0, 0.3, 4.0, 5.0, 0.3, 4.0]", "theta0 = [5.0]"), "6 entries"),
        (("Lambda = 5.0", "Lambda = [[5.0, 1.0], [0.0, 5.0]]"), "Lambda must be symmetric"),
    ],
)
def test_bad_robot_scenarios_are_one_line_errors(edit, message):
    text = _FILE.replace(*edit)
    with pytest.raises(ScenarioError, match=message) as err:
        run_scenario(parse_scenario(text))
    assert "\n" not in str(err.value)
