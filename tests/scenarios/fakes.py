"""Synthetic scenario results (no simulation) for claim and report tests."""

from __future__ import annotations

import numpy as np

from adaptrack.analysis import lyapunov_check, metrics
from adaptrack.scenarios import RunResult, ScenarioResult, parse_scenario
from adaptrack.scenarios._checks import evaluate_claim
from adaptrack.sim._trajectory import Status, Trajectory

SCENARIO = """
name = "fake"
title = "A fake scenario"
description = "Synthetic runs for tests."
plant = "ex3_8_1"
[reference]
kind = "sinusoid"
amplitude = 0.25
frequency = 2.0
[simulation]
t_final = 10.0
x0 = [0.0, 0.0]
[[design]]
label = "ad"
method = "mrac"
gains = [-100.0, -50.0]
Gamma = 0.1
P0 = 1.0
phat0 = [[2.0], [5.0]]
[[design]]
label = "fixed"
method = "nonadaptive"
gains = [-100.0, -50.0]
phat = [2.0]
[[assumption]]
setting = "x(0)"
value = "(0, 0)"
reason = "thesis silent"
[[claim]]
id = "conv"
text = "the error converges"
source = "Fig. 0"
check = { kind = "converges", runs = "ad", below = 1e-3, shrink = 0.01 }
[[claim]]
id = "better"
text = "adaptive beats fixed"
check = { kind = "better_than", a = "all-adaptive", b = "fixed", metric = "rms_e1_tail", \
factor = 10 }
[[claim]]
id = "lyap"
text = "V decreases"
check = { kind = "lyapunov_ok", runs = "all-adaptive" }
[[claim]]
id = "look"
text = "the figure looks nice"
check = { kind = "manual", reason = "a matter of taste", runs = "ad" }
"""


def trajectory(
    label: str,
    *,
    decay: float,
    adaptive: bool,
    status: Status = Status.OK,
    n: int = 501,
    t_final: float = 10.0,
    phat_final: float = 1.0,
) -> Trajectory:
    t = np.linspace(0.0, t_final, n)
    e1 = 0.1 * np.exp(-decay * t) * np.sin(2 * t) + (0.0 if decay > 0 else 0.05 * np.sin(2 * t))
    e = np.column_stack([e1, np.gradient(e1, t)])
    y_d = 0.25 * np.sin(2 * t)
    phat = (
        np.column_stack([phat_final + (2.0 - phat_final) * np.exp(-t)])
        if adaptive
        else np.zeros((n, 0))
    )
    V = 10 * np.exp(-t) if adaptive else None
    return Trajectory(
        t=t,
        x=np.column_stack([y_d + e1, np.cos(t)]),
        c=phat,
        u=np.column_stack([np.sin(t)]),
        y=(y_d + e1)[:, None],
        y_d=y_d[:, None],
        r=y_d[:, None],
        e=e,
        phat=phat,
        V=V,
        guard=np.ones(n),
        status=status,
        reason="" if status == Status.OK else "diverged",
        t_stop=float(t[-1]),
        state_names=("x1", "x2"),
        input_names=("u",),
        output_names=("y",),
        controller_names=("p_hat",) if adaptive else (),
        parameter_names=("p",) if adaptive else (),
        true_parameters=(1.0,),
        label=label,
        settings={"rtol": 1e-8, "atol": 1e-10},
    )


def run_result(spec, traj: Trajectory) -> RunResult:
    from adaptrack.analysis import extra_metrics

    m = metrics(traj)
    return RunResult(
        spec=spec,
        design=None,
        trajectory=traj,
        metrics=m,
        extra=extra_metrics(traj, m),
        lyapunov=lyapunov_check(traj),
        seconds=0.01,
        kernel_key="fake",
    )


def fake_result(*, good: bool = True, text: str = SCENARIO) -> ScenarioResult:
    """A ScenarioResult with synthetic runs: decaying errors when ``good``."""
    s = parse_scenario(text, filename="fake.toml")
    runs = {}
    for spec in s.designs:
        traj = trajectory(
            spec.label,
            decay=(2.0 if good else 0.0) if spec.adaptive else 0.0,
            adaptive=spec.adaptive,
        )
        runs[spec.label] = run_result(spec, traj)
    claims = tuple(evaluate_claim(c, runs) for c in s.claims)
    return ScenarioResult(scenario=s, runs=tuple(runs.values()), claims=claims, seconds=0.1)
