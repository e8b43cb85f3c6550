"""Measurement noise at the controller input and time-varying true parameters.

Plant x' = a x + u (a = 1). Under the exact linearizing law with the pole at -3 and
y_d = 0 the controller computes u = (k - a) x_m = -4 x_m from its measured state
x_m = x + n(t), so the noise it saw is n = -u / 4 - x, read back from a run and compared
with :meth:`MeasurementNoise.evaluate` and with the documented statistics.

The drift run is Algorithm II on the same plant with a(t) = 1 + 0.5 sin(2 t), against an
independent SciPy ``solve_ivp`` of the closed loop written by hand:
x' = a(t) x + u, u = k e + y_d' - phat x, phat' = W P2 x e (4.2.5), P2 = 1/(2 |k|).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from tests._tolerances import CLOSED_FORM_FACTOR, ROUNDING_ATOL, ROUNDING_RTOL

from adaptrack import Plant
from adaptrack.sim import MeasurementNoise, SimOptions, simulate
from adaptrack.synthesis import constant, exact, pole_placement, sinusoid

x, u, a = sp.symbols("x u a", real=True)
PLANT = Plant(
    name="first", states=(x,), inputs=(u,), rhs=(a * x + u,), outputs=(x,), parameters={a: 1.0}
)
NOISE = MeasurementNoise(std=0.02, bandwidth=25.0, seed=11, components=16)
# the grid of one period, endpoint excluded: N equally spaced samples of cosines at
# harmonics 1..K < N / 2 of the period sum to exactly zero, their squares to N / 2
PERIOD_GRID = np.linspace(0.0, NOISE.period, 4001)


def _noisy_run(noise: MeasurementNoise):
    design = exact(PLANT, poles=[-3.0])
    return simulate(
        design,
        reference=constant(0.0),
        t_final=noise.period,
        t_eval=PERIOD_GRID,
        x0=[0.3],
        options=SimOptions(noise=noise, rtol=1e-9, atol=1e-12),
    )


def test_documented_statistics_of_the_noise():
    n = NOISE.evaluate(["x"], PERIOD_GRID[:-1])[:, 0]
    assert abs(np.mean(n)) <= ROUNDING_ATOL
    np.testing.assert_allclose(np.sqrt(np.mean(n**2)), NOISE.std, rtol=ROUNDING_RTOL)
    # the power lies at the K harmonics of 1 / period, up to the bandwidth
    spectrum = np.abs(np.fft.rfft(n)) / n.size
    lines = np.flatnonzero(spectrum > 1e-9)
    assert lines.tolist() == list(range(1, NOISE.components + 1))


def test_the_controller_sees_x_plus_n():
    run = _noisy_run(NOISE)
    assert run.ok
    seen = -run.u[:, 0] / 4.0 - run.x[:, 0]
    np.testing.assert_allclose(seen, NOISE.evaluate(["x"], run.t)[:, 0], atol=ROUNDING_ATOL)
    # so at the controller input the statistics are the documented ones
    assert abs(np.mean(seen[:-1])) <= ROUNDING_ATOL
    np.testing.assert_allclose(np.sqrt(np.mean(seen[:-1] ** 2)), 0.02, rtol=1e-10)
    assert run.settings["noise"] == {
        "std": 0.02,
        "bandwidth": 25.0,
        "seed": 11,
        "components": 16,
    }


def test_seeds_reproduce_and_differ():
    again = _noisy_run(MeasurementNoise(std=0.02, bandwidth=25.0, seed=11, components=16))
    other = _noisy_run(MeasurementNoise(std=0.02, bandwidth=25.0, seed=12, components=16))
    first = _noisy_run(NOISE)
    np.testing.assert_array_equal(first.u, again.u)
    assert np.max(np.abs(first.u - other.u)) > 1e-3


def test_noise_per_state_and_refusals():
    noise = MeasurementNoise(std={"x": 0.0}, bandwidth=1.0, seed=0)
    assert noise.expressions(["x"], sp.Symbol("t", real=True)) == (0,)
    with pytest.raises(ValueError, match="noise std names y, not states"):
        MeasurementNoise(std={"y": 1.0}, bandwidth=1.0, seed=0).levels(["x"])
    with pytest.raises(ValueError, match="bandwidth must be a finite number > 0") as info:
        MeasurementNoise(std=-1.0, bandwidth=0.0, seed=1.5)
    assert "std must be finite and >= 0" in str(info.value)
    assert "seed must be an integer" in str(info.value)
    with pytest.raises(ValueError, match="noise must be a MeasurementNoise"):
        SimOptions(noise=0.1)


def test_drift_matches_solve_ivp():
    k, W, P2 = -2.0, 3.0, 0.25
    design = pole_placement(PLANT, poles=[k], adaptation_gain=W, phat0=[0.0])
    opts = SimOptions(rtol=1e-10, atol=1e-12, parameter_drift={"a": "1 + 0.5*sin(2*t)"})
    t = np.linspace(0.0, 4.0, 401)
    run = simulate(
        design, reference=sinusoid(0.5, 1.0), t_final=4.0, t_eval=t, x0=[0.2], options=opts
    )

    def closed(tt, s):
        xx, ph = s
        yd, yd1 = 0.5 * math.sin(tt), 0.5 * math.cos(tt)
        e = xx - yd
        uu = k * e + yd1 - ph * xx
        return [(1 + 0.5 * math.sin(2 * tt)) * xx + uu, W * P2 * xx * e]

    ref = solve_ivp(closed, (0.0, 4.0), [0.2, 0.0], t_eval=t, rtol=1e-12, atol=1e-14)
    assert run.ok and ref.success
    tol = CLOSED_FORM_FACTOR * 1e-10
    np.testing.assert_allclose(run.x[:, 0], ref.y[0], rtol=tol, atol=tol)
    np.testing.assert_allclose(run.phat[:, 0], ref.y[1], rtol=tol, atol=tol)
    assert run.settings["parameter_drift"] == {"a": "sin(2*t)/2 + 1"}


def test_drift_as_sympy_and_refusals():
    tsym = sp.Symbol("t")
    opts = SimOptions(parameter_drift={"a": 1 + tsym / 10})
    design = exact(PLANT, poles=[-3.0])
    run = simulate(design, reference=constant(0.0), t_final=1.0, x0=[0.1], options=opts)
    assert run.ok
    with pytest.raises(ValueError, match="parameter_drift names b, not parameters"):
        simulate(
            design,
            reference=constant(0.0),
            t_final=1.0,
            options=SimOptions(parameter_drift={"b": "t"}),
        )
    with pytest.raises(ValueError, match=r"parameter_drift\.a may depend only on t; got x"):
        SimOptions(parameter_drift={"a": x})
    with pytest.raises(ValueError, match=r"parameter_drift\.a"):
        SimOptions(parameter_drift={"a": "__import__('os')"})


def test_to_pandas_names_estimate_and_true_parameter():
    design = pole_placement(PLANT, poles=[-2.0], adaptation_gain=3.0, phat0=[0.0])
    opts = SimOptions(parameter_drift={"a": "1 + 0.5*sin(2*t)"})
    run = simulate(design, reference=sinusoid(0.5, 1.0), t_final=1.0, x0=[0.2], options=opts)
    df = run.to_pandas()
    np.testing.assert_array_equal(df["phat:a"].to_numpy(), run.phat[:, 0])
    np.testing.assert_allclose(
        df["p_true:a"].to_numpy(), 1 + 0.5 * np.sin(2 * run.t), rtol=ROUNDING_RTOL
    )


SCENARIO = """
name = "noisy"
plant = "first.toml"
[reference]
kind = "constant"
value = 0.0
[simulation]
t_final = 0.64
n_points = 4001
rtol = 1e-9
atol = 1e-12
backend = "numpy"
x0 = [0.3]
[simulation.noise]
std = { x = 0.02 }
bandwidth = 25.0
seed = 11
components = 16
[simulation.parameter_drift]
a = "1 + 0.5*sin(2*t)"
[[design]]
label = "exact"
method = "exact"
poles = [-3.0]
"""
FIRST = """
name = "first"
states = ["x"]
inputs = ["u"]
[parameters]
a = 1.0
[dynamics]
x = "a*x + u"
[outputs]
y = "x"
"""


def test_scenario_file_fields(tmp_path):
    from adaptrack.scenarios import ScenarioError, parse_scenario, run_scenario

    (tmp_path / "first.toml").write_text(FIRST)
    scenario = parse_scenario(SCENARIO, base_dir=tmp_path)
    (run,) = run_scenario(scenario).runs
    traj = run.trajectory
    assert traj.ok and traj.settings["noise"]["seed"] == 11
    # exact law on the nominal a = 1: u = (k - 1) x_m = -4 x_m, whatever a(t) does
    seen = -traj.u[:, 0] / 4.0 - traj.x[:, 0]
    np.testing.assert_allclose(seen, NOISE.evaluate(["x"], traj.t)[:, 0], atol=ROUNDING_ATOL)
    assert scenario.to_dict()["simulation"]["parameter_drift"] == {"a": "1 + 0.5*sin(2*t)"}
    for old, new, message in (
        ("std = { x = 0.02 }", "std = { z = 0.02 }", "simulation.noise.std.z: unknown state"),
        ("seed = 11", "seed = -1", "simulation.noise.seed: must be >= 0"),
        ('a = "1 + 0.5*sin(2*t)"', 'b = "t"', "simulation.parameter_drift.b: unknown key"),
        ('a = "1 + 0.5*sin(2*t)"', 'a = "x*t"', "simulation.parameter_drift.a"),
    ):
        with pytest.raises(ScenarioError) as info:
            parse_scenario(SCENARIO.replace(old, new), base_dir=tmp_path)
        assert message in str(info.value)
