"""Minimum-phase verdicts (Definition 5.2.3: asymptotically stable zero dynamics).

Every plant is ``x1' = x2, x2' = u (+ ...), y = x1`` (r = 2) plus zero-dynamics
states driven by x1, so on ``z1 = (x1, x2) = 0`` the zero dynamics are the
x3 (, x4) equations with x1 = 0, written out by hand in each case. Linear
zero dynamics' eigenvalues are checked against NumPy's eigenvalues of the
hand-written matrix (a second method).
"""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from _tolerances import EIG_ATOL
from adaptrack import analyze, parse_model
from adaptrack.cli import main


def _plant(zero_dynamics: dict[str, str]):
    states = ["x1", "x2", *zero_dynamics]
    lines = "\n".join(f'    {k} = "{v}"' for k, v in zero_dynamics.items())
    text = f"""
    name = "zd"
    states = {json.dumps(states)}
    inputs = ["u"]
    [dynamics]
    x1 = "x2"
    x2 = "u"
{lines}
    [outputs]
    y = "x1"
    """
    return parse_model(textwrap.dedent(text), filename="zd.toml")


def _eig(a) -> np.ndarray:
    return np.array(sorted(a.normal_form.eigenvalues, key=lambda c: (c.real, c.imag)))


def test_integrator_zero_dynamics_are_not_minimum_phase():
    # x3' = x1 -> on z1 = 0: x3' = 0, eigenvalue 0; every x3 is an equilibrium
    a = analyze(_plant({"x3": "x1"}))
    assert np.allclose(_eig(a), np.linalg.eigvals(np.array([[0.0]])), atol=EIG_ATOL)
    assert a.minimum_phase is False
    assert a.normal_form.exponentially_stable is False
    assert "not asymptotically stable" in a.normal_form.reason


def test_harmonic_zero_dynamics_are_not_minimum_phase():
    # x3' = x4, x4' = -x3 + x1 -> A = [[0, 1], [-1, 0]], eigenvalues +-i (a centre)
    a = analyze(_plant({"x3": "x4", "x4": "-x3 + x1"}))
    expected = sorted(np.linalg.eigvals(np.array([[0.0, 1.0], [-1.0, 0.0]])), key=lambda c: c.imag)
    assert np.allclose(_eig(a), expected, atol=EIG_ATOL)
    assert a.minimum_phase is False
    assert "linear" in a.normal_form.reason


@pytest.mark.parametrize(
    ("rhs", "verdict", "phrase"),
    [
        # x3' = x3^2: first non-zero derivative at 0 is of even order -> unstable for x3 > 0
        ({"x3": "x3**2 + x1"}, False, "not asymptotically stable"),
        # x3' = x3^3: odd order, positive coefficient -> unstable
        ({"x3": "x3**3 + x1"}, False, "not asymptotically stable"),
        # x3' = -x3^5 - x3^6: odd order 5, negative -> asymptotically stable
        ({"x3": "-x3**5 - x3**6 + x1"}, True, "asymptotically (not exponentially) stable"),
    ],
)
def test_one_dimensional_critical_zero_dynamics(rhs, verdict, phrase):
    a = analyze(_plant(rhs))
    assert abs(_eig(a)[0]) < EIG_ATOL
    assert a.minimum_phase is verdict
    assert a.normal_form.exponentially_stable is False
    assert phrase in a.normal_form.reason


def test_lyapunov_function_decides_a_nonlinear_centre():
    # x3' = x4 - x3^3, x4' = -x3 - x4^3: eigenvalues +-i; V = x3^2 + x4^2 gives
    # V' = 2 x3 (x4 - x3^3) + 2 x4 (-x3 - x4^3) = -2 x3^4 - 2 x4^4 < 0 for x != 0
    a = analyze(_plant({"x3": "x4 - x3**3", "x4": "-x3 - x4**3 + x1"}))
    assert np.allclose(np.abs(_eig(a).imag), [1.0, 1.0], atol=EIG_ATOL)
    assert a.minimum_phase is True
    assert a.normal_form.exponentially_stable is False


def test_conserved_lyapunov_function_means_not_asymptotically_stable():
    # x3' = x4 (1 + x3^2), x4' = -x3 (1 + x3^2): V' = 2 x3 x4 (1 + x3^2) - 2 x4 x3 (1 + x3^2) = 0
    a = analyze(_plant({"x3": "x4*(1 + x3**2)", "x4": "-x3*(1 + x3**2) + x1"}))
    assert a.minimum_phase is False
    assert "conserved" in a.normal_form.reason


def test_undecided_names_what_could_not_be_decided():
    # x3' = x4, x4' = -x3 + x3^2 x4: V' = 2 x3^2 x4^2 >= 0, neither sign-definite nor zero
    a = analyze(_plant({"x3": "x4", "x4": "-x3 + x3**2*x4 + x1"}))
    assert a.minimum_phase is None
    reason = a.normal_form.reason
    assert "imaginary axis" in reason and "does not decide" in reason


def test_zero_dynamics_without_complementary_coordinates_say_why(tmp_path):
    # x1' = x2 + u, x2' = -x2 + u, y = x1: r = 1; both rows of g are 1, so no state
    # has L_g x_j = 0. u* = -x2 on x1 = 0 gives x2' = -2 x2: eigenvalue -2.
    text = """
        name = "no_z2"
        states = ["x1", "x2"]
        inputs = ["u"]
        [dynamics]
        x1 = "x2 + u"
        x2 = "-x2 + u"
        [outputs]
        y = "x1"
    """
    path = tmp_path / "m.toml"
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    out = tmp_path / "m.json"
    assert main(["analyze", str(path), "--format", "json", "--out", str(out)]) == 0
    d = json.loads(out.read_text(encoding="utf-8"))
    assert d["zero_dynamics"] == []
    assert "complementary coordinates" in d["zero_dynamics_reason"]
    assert np.allclose(d["zero_dynamics_eigenvalues"], [[-2.0, 0.0]], atol=EIG_ATOL)
    assert d["minimum_phase"] is True
    # with z2 = x2 - x1 given (L_g (x2 - x1) = 0) the reason is gone
    given = textwrap.dedent(text) + '[normal_form]\ncoordinates = ["x2 - x1"]\n'
    d2 = analyze(parse_model(given, filename="m.toml")).to_dict()
    assert d2["zero_dynamics_reason"] != ""  # z2 is not a state coordinate: said so
    assert "not state coordinates" in d2["zero_dynamics_reason"]


def test_hurwitz_zero_dynamics_still_decided_by_linearization():
    # x3' = -4 x3 + x1 -> eigenvalue -4
    a = analyze(_plant({"x3": "-4*x3 + x1"}))
    assert np.allclose(_eig(a), [-4.0], atol=EIG_ATOL)
    assert a.minimum_phase is True and a.normal_form.exponentially_stable is True
    assert a.to_dict()["zero_dynamics_reason"] == ""
