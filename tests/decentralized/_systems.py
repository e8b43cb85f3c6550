"""Small interconnected systems built in Python for the tests (every number chosen here)."""

from __future__ import annotations

import sympy as sp

from adaptrack.decentralized import InterconnectedSystem, Subsystem

t = sp.Symbol("t", real=True)


def scalar_pair(a1: float, a2: float, c: float) -> InterconnectedSystem:
    """``x1' = a1 x1 + u1 + c y2``, ``x2' = a2 x2 + u2``, ``y_i = x_i``: one-way linear link."""
    x1, x2, u1, u2 = sp.symbols("x1 x2 u1 u2", real=True)
    y2 = sp.Symbol("y2", real=True)
    s1 = Subsystem(
        name="S1",
        states=(x1,),
        inputs=(u1,),
        dynamics=(sp.nsimplify(a1) * x1 + u1,),
        outputs=(x1,),
        output_names=("y1",),
        coupling=(sp.nsimplify(c) * y2,),
    )
    s2 = Subsystem(
        name="S2",
        states=(x2,),
        inputs=(u2,),
        dynamics=(sp.nsimplify(a2) * x2 + u2,),
        outputs=(x2,),
        output_names=("y2",),
    )
    return InterconnectedSystem(name="scalar_pair", subsystems=(s1, s2))


def single(a: float, b: float) -> InterconnectedSystem:
    """One scalar subsystem ``x' = a x + b u`` without interconnection (N = 1)."""
    x, u = sp.symbols("x u", real=True)
    s = Subsystem(
        name="S",
        states=(x,),
        inputs=(u,),
        dynamics=(sp.nsimplify(a) * x + sp.nsimplify(b) * u,),
        outputs=(x,),
        output_names=("y",),
    )
    return InterconnectedSystem(name="single", subsystems=(s,))


def oscillator_pair(coupling: str = "sin", region: float = 1.0) -> InterconnectedSystem:
    """Two double integrators ``q_i'' = u_i + h_i``, ``h_1 = 0.5 f(y2)``, ``h_2 = 0.4 f(y1)``."""
    q1, v1, q2, v2, u1, u2 = sp.symbols("q1 v1 q2 v2 u1 u2", real=True)
    y1, y2 = sp.symbols("y1 y2", real=True)
    f = {"sin": sp.sin, "cube": lambda y: y**3, "offset": lambda y: sp.Rational(1, 10) + y}
    fn = f[coupling]
    s1 = Subsystem(
        name="S1",
        states=(q1, v1),
        inputs=(u1,),
        dynamics=(v1, u1),
        outputs=(q1,),
        output_names=("y1",),
        coupling=(0, sp.Rational(1, 2) * fn(y2)),
    )
    s2 = Subsystem(
        name="S2",
        states=(q2, v2),
        inputs=(u2,),
        dynamics=(v2, u2),
        outputs=(q2,),
        output_names=("y2",),
        coupling=(0, sp.Rational(2, 5) * fn(y1)),
    )
    return InterconnectedSystem(name="oscillators", subsystems=(s1, s2), region=region)
