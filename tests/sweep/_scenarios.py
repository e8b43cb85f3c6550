"""Small sweep scenarios on the plant of Example 7.3.1 (the designs of fig7_4_1, so that
the compiled kernels are shared with the bundled sweep)."""

from __future__ import annotations

from pathlib import Path

HEAD = """
name = "{name}"
plant = "ex7_3_1"

[reference]
kind = "constant"
value = 0.0

[simulation]
t_final = {t_final}
n_points = 101
rtol = 1e-6
atol = 1e-9
state_bound = 1000.0
x0 = [0.5, 0.0]

[[design]]
label = "adaptive"
method = "mrac"
gains = [-20.0, -10.0]
a0 = 1.0
Gamma = 10.0
P0 = 10.0
phat0 = [1.5]

[[design]]
label = "nonadaptive"
method = "nonadaptive"
gains = [-20.0, -10.0]
phat = [1.5]
"""

GRID = """
[sweep]
kind = "grid"
designs = ["adaptive", "nonadaptive"]
criterion = [
    "unbounded",
    {{ kind = "not_regulated", metric = "max_abs_e1_tail", threshold = 0.01 }},
]
n_points = 101
runs_per_task = {runs_per_task}

[[sweep.axis]]
target = "phat0.p"
values = [0.5, 1.5, 3.0]

[[sweep.axis]]
target = "mu"
values = [0.01, 0.05, 0.12, 0.3]
"""

MONTE_CARLO = """
[sweep]
kind = "monte_carlo"
designs = ["adaptive"]
n = {n}
seed = 11
criterion = {{ kind = "not_regulated", metric = "max_abs_e1_tail", threshold = 0.01 }}
runs_per_task = 5

[[sweep.random]]
target = "p.p"
distribution = "uniform"
low = 0.5
high = 1.5

[[sweep.random]]
target = "x0.x1"
distribution = "normal"
mean = 0.5
std = 0.1
"""

BISECTION = """
[sweep]
kind = "bisection"
designs = ["nonadaptive"]
criterion = {{ kind = "not_regulated", metric = "max_abs_e1_tail", threshold = 0.01 }}
linearized = ["nonadaptive"]
n_points = 201

[[sweep.axis]]
target = "phat0.p"
values = [1.0, 3.0]

[sweep.bisection]
target = "mu"
lower = 0.01
upper = 0.5
rel_tol = 0.01
"""


def write(folder: Path, name: str, sweep: str, *, t_final: float = 10.0, **fmt) -> Path:
    """The scenario file ``folder/<name>.toml`` with the given ``[sweep]`` table."""
    path = folder / f"{name}.toml"
    path.write_text(HEAD.format(name=name, t_final=t_final) + sweep.format(**fmt), encoding="utf-8")
    return path
