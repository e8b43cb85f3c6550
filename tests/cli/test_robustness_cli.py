"""``adaptrack robustness``: the JSON contract, the text view and the exit codes (in-process)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.linalg

from adaptrack.cli import main

KEYS = {"rho0", "mu_b", "mu_c", "J_b", "J_c", "mu", "rho", "stability_radius", "method"}


def test_json_contract_ex741(capsys):
    assert main(["robustness", "ex7_4_1", "--format", "json", "--mu-max", "2"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert KEYS <= set(d)
    # Ex 7.4.1, a = 1: A(mu) = [[-1, 1], [0, -1/mu]] has eigenvalues -1, -1/mu, so
    # no zero of rho (mu_c = inf) and rho ~ 1/(2 mu): J_c diverges; both are null
    assert d["mu_c"] is None and d["J_c"] is None
    assert d["rho0"] == pytest.approx(1.0, rel=1e-12)
    mu = np.array(d["mu"])
    assert mu[0] == 0.0 and mu[-1] == pytest.approx(2.0, rel=1e-15)
    # rho on the grid against SciPy's Lyapunov solve, independently of the module
    for m, rho in zip(mu[1::20], d["rho"][1::20], strict=True):
        A = np.array([[-1.0, 1.0], [0.0, -1.0 / m]])
        P = scipy.linalg.solve_continuous_lyapunov(A.T, -2.0 * np.eye(2))
        assert rho == pytest.approx(1.0 / np.linalg.eigvalsh(P).max(), rel=1e-10)
    assert all(r >= p * (1 - 1e-9) for r, p in zip(d["stability_radius"], d["rho"], strict=True))
    assert isinstance(d["method"], str) and "Patel-Toda" in d["method"]
    assert d["linearization"]["A21"] == [[0.0]]


def test_json_finite_mu_c_ex731(capsys):
    assert main(["robustness", "ex7_3_1", "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    # Routh-Hurwitz of mu s^3 + (1 - 10 mu) s^2 + (10 + 1.2 mu) s + 20 (test_robustness_cases):
    # 12 mu^2 + 118.8 mu - 10 = 0
    assert d["mu_c"] == pytest.approx((-118.8 + math.sqrt(118.8**2 + 480.0)) / 24.0, rel=1e-10)
    assert d["J_c"] is not None and 0 < d["J_b"] < d["J_c"]
    assert d["rho"][-1] == 0.0  # the default grid runs to 1.25 mu_c


def test_text(capsys):
    assert main(["robustness", "ex7_4_2"]) == 0
    out = capsys.readouterr().out
    assert "rho0 = 4" in out and "mu_c = inf" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["robustness", "no_such_case"], "no model file or bundled plant named 'no_such_case'"),
        (["robustness", "ex3_8_1"], "has no fast subsystem"),
        (["robustness", "ex7_4_1", "--mu-max", "-1"], "--mu-max must be a positive"),
        (["robustness", "ex7_4_1", "--mu-max", "abc"], "--mu-max must be a positive"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err
    assert err.count("\n") == 1 and err.startswith("adaptrack: error: ")


def test_bad_format_is_a_usage_error(capsys):
    assert main(["robustness", "ex7_4_1", "--format", "latex"]) == 2
    assert "invalid choice" in capsys.readouterr().err
