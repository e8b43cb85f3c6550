"""The Python model of (8.2.1): the matrix constructor against the expression path."""

from __future__ import annotations

import pytest
import sympy as sp

from adaptrack import ModelError
from adaptrack.decentralized import InterconnectedSystem, Subsystem

t = sp.Symbol("t", real=True)


def test_linear_constructor_matches_differentiating_the_dynamics():
    A = [[0, 1], [-(1 + sp.sin(t) / 2), -0.25]]
    s = Subsystem.linear(name="S", A=A, B=[[0], [2]], C=[[1, 0]], coupling=(0, sp.Symbol("z")))
    again = Subsystem(
        name="S",
        states=s.states,
        inputs=s.inputs,
        dynamics=s.dynamics,
        outputs=s.outputs,
        output_names=s.output_names,
        coupling=s.coupling,
    )
    assert again.is_linear and s.is_linear
    assert sp.simplify(again.A - s.A) == sp.zeros(2, 2)
    assert again.g == s.g and again.C == s.C
    assert s.A[1, 1] == sp.Rational(-1, 4)  # floats kept exactly, as rationals
    z = Subsystem.linear(name="Z", A=[[0]], B=[[1]], C=[[1]], output_names=("z",))
    system = InterconnectedSystem(name="pair", subsystems=(s, z))
    assert system.is_time_varying and system.depends_on(0) == (1,)


def test_nonlinear_form_is_recognised():
    x, v, u = sp.symbols("x v u", real=True)
    s = Subsystem(
        name="N",
        states=(x, v),
        inputs=(u,),
        dynamics=(v, -sp.sin(x) + u),
        outputs=(x,),
        output_names=("y",),
    )
    assert not s.is_linear


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"A": [[0, 1]], "B": [[1]], "C": [[1]]}, "must be n x n"),
        ({"A": [[sp.Symbol("q")]], "B": [[1]], "C": [[1]]}, "may depend on t only"),
    ],
)
def test_linear_constructor_refuses_bad_matrices(kwargs, message):
    with pytest.raises(ModelError, match=message):
        Subsystem.linear(name="S", **kwargs)


def test_subsystem_refusals():
    x, u = sp.symbols("x u", real=True)
    with pytest.raises(ModelError, match="not affine in u"):
        Subsystem(
            name="S", states=(x,), inputs=(u,), dynamics=(u**2,), outputs=(x,), output_names=("y",)
        )
    with pytest.raises(ModelError, match="give a SymPy expression or a number"):
        Subsystem(
            name="S",
            states=(x,),
            inputs=(u,),
            dynamics=("x + u",),
            outputs=(x,),
            output_names=("y",),
        )
