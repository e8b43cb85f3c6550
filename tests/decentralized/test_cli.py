"""``adaptrack decentralized``: the JSON contract, text output and exit codes."""

from __future__ import annotations

import json
from importlib import resources

import numpy as np
import pytest

from adaptrack.cli import main
from adaptrack.decentralized import design_decentralized, load_system, solve_algebraic

KEYS = {"subsystems", "alpha", "w", "matching", "xi", "bound_constant"}
SUB_KEYS = {"name", "A", "B", "C", "K", "P", "rho", "theta", "delta"}


def test_json_contract(capsys):
    assert main(["decentralized", "pair_sine", "--alpha", "1", "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert KEYS <= set(d)
    assert all(SUB_KEYS <= set(s) for s in d["subsystems"])
    assert d["alpha"] == 1.0 and d["w"] == 2.0
    # K and P against an independent solve from the printed A, B and rho
    for s in d["subsystems"]:
        A, B = np.array(s["A"]), np.array(s["B"])
        P = solve_algebraic(A, B, alpha=1.0, w=2.0)
        assert np.array(s["P"]) == pytest.approx(P, rel=1e-12)
        assert np.array(s["K"]) == pytest.approx(-0.5 * s["rho"] * B.T @ P, rel=1e-12)
        assert s["theta"] == pytest.approx(np.linalg.eigvalsh(P)[0], rel=1e-12)
    theta = min(s["theta"] for s in d["subsystems"])
    delta = max(s["delta"] for s in d["subsystems"])
    assert d["bound_constant"] == pytest.approx(np.sqrt(delta / theta), rel=1e-12)
    assert [m["verdict"] for m in d["matching"]] == ["holds", "holds"]
    names = {c["name"] for c in d["checks"]}
    assert {"matching", "controllability", "bounds", "linear growth", "lipschitz"} <= names


def test_time_varying_json_has_c_at_zero_and_horizon(capsys):
    args = ["decentralized", "triple_tv", "--alpha", "0.5", "--horizon", "4", "--format", "json"]
    assert main(args) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["horizon"] == 4.0 and d["w"] == 3.0
    assert d["subsystems"][0]["A"] == [[0.0, 1.0], [-1.0, 0.0]]  # -(1 + 0.5 sin 0)
    ref = design_decentralized(load_system("triple_tv"), alpha=0.5, horizon=4.0)
    assert d["bound_constant"] == pytest.approx(ref.bound_constant, rel=1e-12)


def test_text_output_and_a_file(capsys, tmp_path):
    path = tmp_path / "mine.toml"
    bundled = resources.files("adaptrack.decentralized").joinpath("systems", "pair_sine.toml")
    path.write_text(bundled.read_text(encoding="utf-8"))
    assert main(["decentralized", str(path), "--alpha", "2"]) == 0
    out = capsys.readouterr().out
    assert "certified bound: ||x(t)|| <=" in out and "exp(-2 t)" in out
    assert "S1 matching: holds" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["pair_sine", "--alpha", "-1"], "alpha must be a positive"),
        (["pair_sine", "--alpha", "one"], "--alpha must be a number"),
        (["pair_sine", "--alpha", "1", "--w", "1"], "w must be a finite number >= N = 2"),
        (["nope", "--alpha", "1"], "no interconnected-system file"),
        (["/no/such.toml", "--alpha", "1"], "no such file"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, args, message):
    assert main(["decentralized", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
