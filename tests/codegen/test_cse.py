"""The DAG-cost canonical CSE (``codegen._cse``): SymPy's result, in every process.

The reference is SymPy itself (``ordered``, ``cse(order="canonical")``) on expressions
small enough for it: the results must be identical, not merely equal in value, since
the generated module's file name is a hash of its text.
"""

from __future__ import annotations

import os
import random
import subprocess
import sys
from pathlib import Path

import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from sympy.core.sorting import _nodes, ordered

from adaptrack.codegen._cse import _ordered_by_key, canonical_cse
from adaptrack.synthesis._adaptation import spd_solve, symmetric

X = sp.symbols("x0:4", real=True)

_atoms = st.sampled_from([*X, sp.Integer(2), sp.Integer(-1), sp.Float(0.5), sp.Rational(1, 3)])


def _combine(children: st.SearchStrategy) -> st.SearchStrategy:
    pairs = st.tuples(children, children)
    return st.one_of(
        pairs.map(lambda ab: sp.Add(*ab)),
        pairs.map(lambda ab: sp.Mul(*ab)),
        children.map(sp.sin),
        children.map(lambda a: a**2),
    )


_exprs = st.recursive(_atoms, _combine, max_leaves=8)


@settings(max_examples=200, deadline=None)
@given(st.lists(_exprs, max_size=8))
def test_sorting_is_the_one_of_ordered(items):
    # duplicates and equal node counts are common here: the tie-breaking is exercised
    items = items + items[::2]
    assert _ordered_by_key(items, _nodes) == list(ordered(items))


def _ldl_dag(n: int) -> list[sp.Expr]:
    P = symmetric([[sp.Symbol(f"P_{i}_{j}", real=True) for j in range(n)] for i in range(n)])
    w = spd_solve(P, sp.ImmutableMatrix([sp.sin(X[i % 4]) + i * X[(i + 1) % 4] for i in range(n)]))
    return list(w)


@settings(max_examples=40, deadline=None)
@given(st.lists(_exprs, min_size=1, max_size=6))
def test_cse_is_the_one_of_sympy(exprs):
    want = sp.cse(exprs, symbols=sp.numbered_symbols("_s"), order="canonical")
    assert sp.srepr(canonical_cse(exprs, "_s")) == sp.srepr(want)


def test_cse_of_an_ldl_solve_is_the_one_of_sympy_and_evaluates_equal():
    exprs = _ldl_dag(4)
    temps, reduced = canonical_cse(exprs, "_s")
    want = sp.cse(exprs, symbols=sp.numbered_symbols("_s"), order="canonical")
    assert sp.srepr((temps, reduced)) == sp.srepr(want)
    syms = sorted(set().union(*(e.free_symbols for e in exprs)), key=str)
    rng = random.Random(0)
    for _ in range(3):
        # 40 digits: the two evaluation orders agree to far below a double's rounding
        point = {s: sp.Float(rng.uniform(0.5, 1.5), 40) for s in syms}
        values = dict(point)
        for sym, e in temps:
            values[sym] = e.xreplace(values).evalf(40)
        for e, r in zip(exprs, reduced, strict=True):
            a, b = e.xreplace(point).evalf(40), r.xreplace(values).evalf(40)
            assert abs(a - b) <= 1e-30 * (1 + abs(a))


_PROGRAM = """
import sympy as sp
from adaptrack.codegen._printer import KernelSpec, lower_kernel
from adaptrack.synthesis._adaptation import spd_solve, symmetric
x = sp.symbols("x0:3", real=True)
P = symmetric([[sp.Symbol(f"P_{i}_{j}", real=True) for j in range(4)] for i in range(4)])
w = spd_solve(P, sp.ImmutableMatrix([sp.sin(x[i % 3]) + i * x[(i + 1) % 3] for i in range(4)]))
syms = tuple(sorted(set().union(*(e.free_symbols for e in w)), key=str))
spec = KernelSpec(name="w", args=("a", "out"), arrays=(("a", syms),), exprs=tuple(w),
                  out="out", doc="w.")
print(lower_kernel(spec).text)
"""


def test_generated_text_is_the_same_under_every_hash_seed():
    src = str(Path(__file__).resolve().parents[2] / "src")
    texts = set()
    for seed in ("1", "2", "12345"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        env["PYTHONPATH"] = os.pathsep.join([src, *filter(None, [env.get("PYTHONPATH")])])
        done = subprocess.run(
            [sys.executable, "-c", _PROGRAM], env=env, capture_output=True, text=True, check=True
        )
        texts.add(done.stdout)
    assert len(texts) == 1
