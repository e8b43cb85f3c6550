"""Notebook display (_repr_latex_, _repr_markdown_, _repr_html_) and the table files."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
import sympy as sp

from adaptrack import Plant, analyze, load_model, mrac, simulate
from adaptrack.sim import Status, Trajectory
from adaptrack.synthesis import Design


def _rows(latex: str) -> list[str]:
    body = re.fullmatch(r"\$+\\begin\{aligned\}(.*)\\end\{aligned\}\$+", latex, re.S)
    assert body, latex[:80]
    return body.group(1).split(r" \\ ")


def test_plant_shows_its_equations():
    plant = load_model("ex3_8_1")
    assert _rows(plant._repr_latex_()) == [
        r"\dot{x_{1}} &= p \sin{\left(x_{2} \right)}",
        r"\dot{x_{2}} &= u - x_{1}^{2}",
        r"y &= x_{1}",
    ]
    md = plant._repr_markdown_()
    assert md == plant.to_markdown()
    assert "| `x1'` | `p*sin(x2)` |" in md


def test_analysis_shows_the_model_and_the_transformation():
    rows = _rows(analyze(load_model("ex3_8_1"))._repr_latex_())
    assert rows[:3] == [
        r"\dot{x_{1}} &= p \sin{\left(x_{2} \right)}",
        r"\dot{x_{2}} &= u - x_{1}^{2}",
        r"y &= x_{1}",
    ]
    # yhat = (x1, phat sin x2) and beta_hat = L_g L_f yhat = phat cos x2 (3.8.4)-(3.8.6)
    assert rows[3].startswith(r"\hat y &= ") and r"p_{hat} \sin{\left(x_{2} \right)}" in rows[3]
    assert rows[4].startswith(r"\hat\beta &= ") and r"p_{hat} \cos{\left(x_{2} \right)}" in rows[4]


def test_design_shows_control_and_adaptation_laws():
    design = mrac(load_model("ex3_8_1"), gains=[-100, -50], Gamma=0.1, P0=1.0)
    rows = _rows(design._repr_latex_())
    # u, the estimate's law, then P1's four entries (2 x 2)
    assert [r.split(" &= ")[0] for r in rows] == [
        "u",
        r"\dot{\hat{p}}",
        r"\dot{P_{1 1 1}}",
        r"\dot{P_{1 1 2}}",
        r"\dot{P_{1 2 1}}",
        r"\dot{P_{1 2 2}}",
    ]
    # u = x1^2 + (y_d'' + k1 e1 + k2 e2) / (phat cos x2), the law of Ex 3.8.1: the
    # displayed expression is the Design's with its symbols renamed
    p, x2 = sp.Symbol("p_hat", real=True), sp.Symbol("x2", real=True)
    assert rows[0].endswith(r"}{\hat{p} \cos{\left(x_{2} \right)}}")
    assert r"y_{d}^{(2)}" in rows[0] and r"y_{d}^{(1)}" in rows[0]
    assert design.control[0].has(p * sp.cos(x2))
    md = design._repr_markdown_()
    assert md.startswith("### Design `mrac` for plant `ex3_8_1`")
    assert "`k_1` = -100, `k_2` = -50, `a0` = 1, `Gammainv_1_1` = 10" in md
    assert "$$" + design._repr_latex_().strip("$") + "$$" in md


def test_design_with_many_controller_states_names_the_rest():
    design = mrac(load_model("ex6_3_1"), poles=[-10.0] * 4, Gamma=1.0, P0=1.0)
    rows = _rows(design._repr_latex_())
    assert [r.split(" &= ")[0] for r in rows[:3]] == [
        "u",
        r"\dot{\hat{p_{1}}}",
        r"\dot{\hat{p_{2}}}",
    ]
    assert rows[3].startswith(r"&\text{and 16 more controller states }")
    assert len(rows) == 4


def _integrator():
    x, u, k = sp.symbols("x u k", real=True)
    plant = Plant(name="int", states=(x,), inputs=(u,), rhs=(u,), outputs=(x,))
    return Design(
        method="p",
        plant=plant,
        controller_states=(),
        controller_init=(),
        reference_symbols=(),
        reference_orders=(),
        gain_symbols=(k,),
        gain_values=(1.0,),
        control=sp.ImmutableMatrix([-k * x]),
        controller_rhs=sp.ImmutableMatrix(0, 1, []),
        error=sp.ImmutableMatrix([x]),
        lyapunov=x**2,
        guard=sp.Integer(1),
    )


@pytest.fixture(scope="module")
def decay():
    """x' = -x from x(0) = 1: e1 = x = exp(-t)."""
    return simulate(
        _integrator(), reference=None, t_final=1.0, x0=[1.0], backend="numpy", label="decay"
    )


def test_trajectory_html_shows_status_numbers_and_a_figure(decay):
    page = decay._repr_html_()
    cells = dict(re.findall(r"<th[^>]*>(.*?)</th><td[^>]*>(.*?)</td>", page))
    assert cells["status"] == "OK"
    assert cells["max |e1|"] == "1"  # exp(0)
    assert cells["|e1| at the end"] == f"{math.exp(-1):.4g}"
    grid = np.linspace(0.0, 1.0, 1001)
    assert cells["RMS e1 (grid points)"] == f"{np.sqrt(np.mean(np.exp(-2 * grid))):.4g}"
    assert cells["V(0), V(end)"] == f"1, {math.exp(-2):.4g}"  # V = x^2
    assert page.count("<svg") == 1 and "</svg>" in page


def test_trajectory_html_of_a_stopped_run_says_why():
    t = np.linspace(0.0, 0.5, 3)
    run = Trajectory(
        t=t, x=np.ones((3, 1)), c=np.empty((3, 0)), u=np.zeros((3, 1)), y=np.ones((3, 1)),
        y_d=np.zeros((3, 1)), r=np.zeros((3, 1)), e=np.ones((3, 1)), phat=np.empty((3, 0)),
        V=None, guard=np.ones(3), status=Status.SINGULAR, reason="|guard| < 1e-6 at t = 0.5",
        t_stop=0.5, state_names=("x",), input_names=("u",), output_names=("y",),
        controller_names=(), parameter_names=(), true_parameters=(),
    )  # fmt: skip
    page = run._repr_html_()
    assert "SINGULAR: |guard| &lt; 1e-6 at t = 0.5" in page
    assert "#cf222e" in page  # not the colour of an OK run


def test_parquet_and_csv_hold_the_table_exactly(decay, tmp_path):
    table = decay.to_pandas()
    back = pd.read_parquet(decay.to_parquet(tmp_path / "run.parquet"))
    pd.testing.assert_frame_equal(back, table, check_exact=True, check_freq=False)
    meta = json.loads(pq.read_schema(tmp_path / "run.parquet").metadata[b"adaptrack"])
    assert meta["status"] == "OK" and meta["format"] == "adaptrack.Trajectory"
    assert meta["names"]["state_names"] == ["x"]
    csv = pd.read_csv(decay.to_csv(tmp_path / "run.csv"), index_col="t")
    assert list(csv.columns) == list(table.columns)
    np.testing.assert_array_equal(csv.to_numpy(), table.to_numpy())  # repr floats: exact
    np.testing.assert_array_equal(csv.index.to_numpy(), table.index.to_numpy())


def test_importing_the_simulator_loads_neither_pyarrow_nor_matplotlib():
    code = "import adaptrack.sim, sys; print(sorted({'pyarrow', 'matplotlib'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
