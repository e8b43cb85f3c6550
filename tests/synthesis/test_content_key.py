"""``Design.content_key()``: what it hashes, what it ignores, stable across processes.

The key is a Merkle hash over SymPy's expression DAG; the references here are
independent of that scheme: equality of the expressions (an unchanged field keeps the
key, a changed one moves it), a pickle round trip (the same expressions as other
objects), and fresh interpreters with other ``PYTHONHASHSEED`` values.
"""

from __future__ import annotations

import dataclasses
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from _tolerances import ROUNDING_RTOL
from adaptrack import load_model
from adaptrack.synthesis import Adaptation, mrac
from adaptrack.synthesis._adaptation import spd_solve, symmetric

SRC = Path(__file__).resolve().parents[2] / "src"

_KEY_SCRIPT = """
from adaptrack import load_model
from adaptrack.synthesis import mrac
plant = load_model("ex3_8_1")
for variant in ("theorem_3_4_1", "theorem_3_6_1"):
    print(mrac(plant, gains=[-100, -50], Gamma=0.1, P0=1.0, variant=variant).content_key())
"""


@pytest.fixture(scope="module")
def base():
    return mrac(load_model("ex3_8_1"), gains=[-100, -50], Gamma=0.1, P0=1.0, phat0=[2.0])


def _renamed(syms, i, name):
    out = list(syms)
    out[i] = sp.Symbol(name, real=True)
    return tuple(out)


def _changes(d):
    """One replacement per hashed field (each a valid Design that differs only there)."""
    x1 = d.states[0]
    other_plant = load_model("ex3_8_1")
    other_plant = dataclasses.replace(
        other_plant, rhs=(other_plant.rhs[0] + x1 / 7, *other_plant.rhs[1:])
    )
    a = d.adaptation
    return {
        "method": dict(method="other"),
        "plant": dict(plant=other_plant),
        "controller_states": dict(controller_states=_renamed(d.controller_states, 1, "P1_other")),
        "reference_symbols": dict(reference_symbols=_renamed(d.reference_symbols, 0, "yd_other")),
        "reference_orders": dict(reference_orders=(1, 0)),  # 3 reference symbols either way
        "gain_symbols": dict(gain_symbols=_renamed(d.gain_symbols, 0, "k_other")),
        "control": dict(control=d.control + sp.ImmutableMatrix([x1 / 2])),
        "control, a float": dict(control=d.control + sp.ImmutableMatrix([sp.Float(0.5) * x1])),
        "controller_rhs": dict(
            controller_rhs=d.controller_rhs
            + sp.ImmutableMatrix([x1] + [0] * (len(d.controller_states) - 1))
        ),
        "error": dict(error=sp.ImmutableMatrix([*d.error, x1])),
        "lyapunov": dict(lyapunov=d.lyapunov + x1**2),
        "lyapunov None": dict(lyapunov=None),
        "guard": dict(guard=2 * d.guard),
        "estimate_slice": dict(estimate_slice=(1, 2)),  # still q = 1 estimate
        "adaptation metric": dict(adaptation=dataclasses.replace(a, metric="direct")),
        "adaptation rate_filter": dict(adaptation=dataclasses.replace(a, rate_filter=(2,))),
        "adaptation None": dict(adaptation=None),
    }


def test_every_hashed_field_moves_the_key(base):
    key = base.content_key()
    assert len(key) == 64 and int(key, 16) >= 0  # a SHA-256 hex digest
    seen = {key: "base"}
    for what, change in _changes(base).items():
        other = dataclasses.replace(base, **change)
        assert other != base or what.startswith("adaptation"), what  # the change is real
        k = other.content_key()
        assert k not in seen, f"{what} gives the key of {seen.get(k)}"
        seen[k] = what


def test_integer_and_float_constants_differ():
    x = sp.Symbol("x", real=True)
    from adaptrack.model._digest import expression_digest as digest

    assert digest(2 * x, {}) != digest(sp.Float(2.0) * x, {})
    assert digest(x, {}) != digest(sp.Symbol("x"), {})  # assumptions are part of a symbol


def test_run_time_values_and_records_keep_the_key(base):
    key = base.content_key()
    same = [
        dict(gain_values=tuple(2.0 * v for v in base.gain_values)),
        dict(controller_init=tuple(v + 1.0 for v in base.controller_init)),
        dict(options={"note": 1}, description="another text", A1=None, zero_dynamics=()),
    ]
    for change in same:
        assert dataclasses.replace(base, **change).content_key() == key, change


def test_equal_expressions_as_other_objects_give_the_same_key(base):
    copy = pickle.loads(pickle.dumps(base))
    assert copy.control[0] is not base.control[0] and copy == base
    assert copy.content_key() == base.content_key()
    again = mrac(load_model("ex3_8_1"), gains=[-100, -50], Gamma=0.1, P0=1.0, phat0=[2.0])
    assert again.content_key() == base.content_key()


def test_shared_subexpressions_are_hashed_once(base):
    # a_{k+1} = a_k^2 + a_k: a DAG of 2k nodes whose printed tree has ~2^k of them
    # (srepr of a_60 would not finish); the key of every level is distinct
    x = base.states[0]
    a, keys = x, set()
    for _ in range(60):
        a = a**2 + a
    for lyap in (a, a**2 + a):
        keys.add(dataclasses.replace(base, lyapunov=lyap).content_key())
    assert len(keys) == 2


def test_the_key_is_the_same_in_every_process():
    keys = []
    for seed in ("1", "12345"):
        env = {**os.environ, "PYTHONHASHSEED": seed, "PYTHONPATH": str(SRC)}
        out = subprocess.run(
            [sys.executable, "-c", _KEY_SCRIPT], env=env, capture_output=True, text=True, check=True
        )
        keys.append(out.stdout.split())
    assert keys[0] == keys[1] and len(keys[0]) == 2 and keys[0][0] != keys[0][1]


@pytest.mark.parametrize("n", [2, 4])
def test_spd_solve_is_the_ldl_solve_of_its_right_hand_side(n):
    """The shared-subexpression substitution gives exactly SymPy's xreplace result."""
    P = symmetric([[sp.Symbol(f"P_{i}_{j}", real=True) for j in range(n)] for i in range(n)])
    x = sp.symbols(f"x0:{n}", real=True)
    b = sp.ImmutableMatrix([sp.sin(x[i]) * x[(i + 1) % n] + i for i in range(n)])
    z = sp.symbols(f"_rhs0:{n}", real=True)
    reference = sp.Matrix(P).LDLsolve(sp.Matrix(z)).xreplace(dict(zip(z, b, strict=True)))
    got = spd_solve(P, b)
    assert [sp.srepr(e) for e in got] == [sp.srepr(e) for e in reference]


def test_spd_solve_of_an_8_by_8_matrix_solves_it():
    """n = 8 (the 2-link flexible arm): P w = b at a random SPD point, against NumPy."""
    n = 8
    rng = np.random.default_rng(8)
    print("seed 8")
    syms = [[sp.Symbol(f"P_{i}_{j}", real=True) for j in range(n)] for i in range(n)]
    P = symmetric(syms)
    b = sp.ImmutableMatrix(sp.symbols(f"b0:{n}", real=True))
    w = spd_solve(P, b)
    M = rng.normal(size=(n, n))
    Pn = M @ M.T + n * np.eye(n)
    bn = rng.normal(size=n)
    from adaptrack.synthesis._dag import replace_shared

    values = {syms[i][j]: sp.Float(Pn[i, j]) for i in range(n) for j in range(i, n)}
    values.update({s: sp.Float(v) for s, v in zip(b, bn, strict=True)})
    memo: dict = {}
    got = np.array([float(replace_shared(e, values, memo)) for e in w])
    np.testing.assert_allclose(got, np.linalg.solve(Pn, bn), rtol=ROUNDING_RTOL, atol=ROUNDING_RTOL)


def test_an_equal_adaptation_keeps_the_key(base):
    a = base.adaptation
    other = Adaptation(matrix=a.matrix, metric=a.metric, rate_filter=a.rate_filter)
    assert dataclasses.replace(base, adaptation=other).content_key() == base.content_key()
