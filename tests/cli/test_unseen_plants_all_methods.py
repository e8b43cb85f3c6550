"""Every method from scenario files on plants adaptrack has never seen, through the CLI.

Three plants written here (SISO r = n, SISO r < n with stable zero dynamics, and
two-input r = n) and one scenario each with every method that applies, run by
``adaptrack compare``. Each run must finish, each adaptive run must carry a
passing Lyapunov check, and the claim (Algorithm I/III beats a badly tuned
non-adaptive controller on the tail RMS of e1) must hold. The numpy backend
keeps the test free of compilation.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from adaptrack.cli import main

SISO_FULL = """
name = "unseen_siso_full"
states = ["x1", "x2"]
inputs = ["u"]
[parameters]
a = { value = -1.5 }
b = { value = 0.7 }
[dynamics]
x1 = "x2"
x2 = "a*sin(x1) + b*x2 + u"
[outputs]
y = "x1"
"""
SISO_ZERO_DYNAMICS = """
name = "unseen_siso_zd"
states = ["x1", "x2", "x3"]
inputs = ["u"]
[parameters]
a = { value = 2.0 }
[dynamics]
x1 = "x2"
x2 = "a*sin(x1) + u"
x3 = "-2*x3 + x1"
[outputs]
y = "x1"
"""
TWO_INPUT = """
name = "unseen_mimo"
states = ["x1", "x2", "x3", "x4"]
inputs = ["u1", "u2"]
[parameters]
p1 = { value = 0.8 }
[dynamics]
x1 = "x2"
x2 = "p1*sin(x1) + u1 + 0.5*u2"
x3 = "x4"
x4 = "-x3 + 0.3*u1 + u2"
[outputs]
y1 = "x1"
y2 = "x3"
"""

_SIM = """
[simulation]
t_final = 8.0
n_points = 401
rtol = 1e-7
atol = 1e-9
backend = "numpy"
"""


def _scenario(name: str, plant: str, reference: str, x0: str, designs: str) -> str:
    return (
        f'name = "{name}"\nplant = "plants/{plant}.toml"\n{reference}\n'
        f"{_SIM}x0 = {x0}\n{designs}\n"
        '[[claim]]\nid = "adaptive-beats-wrong"\ntext = "adaptation beats a wrong fixed '
        'estimate"\ncheck = { kind = "better_than", a = "mrac", b = "wrong", '
        'metric = "rms_e1_tail" }\n'
    )


SISO_FULL_DESIGNS = """
[[design]]
label = "exact"
method = "exact"
poles = [-2.0, -3.0]
[[design]]
label = "wrong"
method = "nonadaptive"
poles = [-2.0, -3.0]
phat = [1.0, -1.0]
[[design]]
label = "mrac"
method = "mrac"
poles = [-2.0, -3.0]
Gamma = 0.05
P0 = 1.0
phat0 = [1.0, -1.0]
[[design]]
label = "pole_placement"
method = "pole_placement"
poles = [-2.0, -3.0]
Gamma = 0.05
phat0 = [1.0, -1.0]
[[design]]
label = "augmented_error"
method = "augmented_error"
poles = [-2.0, -3.0]
Gamma = 50.0
phat0 = [1.0, -1.0]
filter_init = "error"
[[design]]
label = "mrac_projected"
method = "mrac"
poles = [-2.0, -3.0]
Gamma = 0.05
P0 = 1.0
phat0 = [1.0, -1.0]
projection = { lower = [-5.0, -5.0], upper = [5.0, 5.0] }
"""
ZD_DESIGNS = """
[[design]]
label = "wrong"
method = "nonadaptive"
poles = [-2.0, -3.0]
phat = [0.0]
[[design]]
label = "mrac"
method = "input_output"
poles = [-2.0, -3.0]
Gamma = 0.05
P0 = 1.0
phat0 = [0.5]
[[design]]
label = "algorithm_b"
method = "input_output"
variant = "B"
poles = [-2.0, -3.0]
Gamma = 0.05
phat0 = [0.5]
"""
MIMO_DESIGNS = """
[[design]]
label = "wrong"
method = "nonadaptive"
poles = [[-2.0, -3.0], [-2.0, -4.0]]
phat = [-1.0]
[[design]]
label = "mrac"
method = "mrac"
poles = [[-2.0, -3.0], [-2.0, -4.0]]
Gamma = 0.05
P0 = 1.0
phat0 = [-1.0]
[[design]]
label = "augmented_error"
method = "augmented_error"
poles = [[-2.0, -3.0], [-2.0, -4.0]]
Gamma = 50.0
phat0 = [-1.0]
"""
SINE = '[reference]\nkind = "sinusoid"\namplitude = 0.5\nfrequency = 1.0'
TWO_SINES = (
    '[[reference]]\nkind = "sinusoid"\namplitude = 0.5\nfrequency = 1.0\n'
    '[[reference]]\nkind = "sinusoid"\namplitude = 0.3\nfrequency = 0.7'
)

CASES = {
    "siso_full": (
        SISO_FULL,
        "unseen_siso_full",
        SINE,
        "[0.2, 0.0]",
        SISO_FULL_DESIGNS,
        [-1.5, 0.7],
    ),
    "siso_zero_dynamics": (
        SISO_ZERO_DYNAMICS,
        "unseen_siso_zd",
        SINE,
        "[0.2, 0.0, 0.0]",
        ZD_DESIGNS,
        [2.0],
    ),
    "two_input": (TWO_INPUT, "unseen_mimo", TWO_SINES, "[0.2, 0.0, 0.0, 0.0]", MIMO_DESIGNS, [0.8]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_every_method_runs_on_an_unseen_plant(tmp_path: Path, case: str, capsys):
    plant_text, plant, reference, x0, designs, true_p = CASES[case]
    (tmp_path / "plants").mkdir()
    (tmp_path / "plants" / f"{plant}.toml").write_text(plant_text)
    path = tmp_path / f"{case}.toml"
    path.write_text(_scenario(case, plant, reference, x0, designs))
    assert main(["compare", str(path), "--out", str(tmp_path / "o")]) == 0, capsys.readouterr()
    folder = tmp_path / "o" / f"{case}-compare"
    table = json.loads((folder / "comparison.json").read_text())
    runs = {r["label"]: r for r in table["runs"]}
    assert set(runs) == {
        line.split('"')[1] for line in designs.splitlines() if line.startswith("label")
    }
    for label, run in runs.items():
        assert run["status"] == "OK", (label, run["status_reason"])
        if label in ("exact", "wrong"):
            assert not run["lyapunov_checked"]
            continue
        assert run["lyapunov_ok"] is True, (label, run["lyapunov_max_increase"])
        assert run["true_p"] == pytest.approx(true_p)
    claims = {c["claim"]: c["verdict"] for c in table["claims"]}
    assert claims == {"adaptive-beats-wrong": "holds"}, claims
    assert (folder / "compare.html").is_file()
    metrics = json.loads((folder / table["run_folder"] / "metrics.json").read_text())
    assert {r["label"] for r in metrics["runs"]} == set(runs)
