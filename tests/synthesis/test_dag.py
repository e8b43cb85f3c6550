"""Substitution, free symbols and CSE ordering on shared subexpressions (DAGs).

The reference is SymPy's own tree walk (``xreplace``, ``free_symbols``, ``cse`` without
the memoized node count) on expressions small enough for it; the results must be
identical, not merely equal in value: the generated code must not change.
"""

from __future__ import annotations

import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptrack.codegen._cse import dag_ordering
from adaptrack.codegen._printer import KernelSpec, _NumbaPrinter, lower_kernel
from adaptrack.synthesis._adaptation import spd_solve, symmetric
from adaptrack.synthesis._dag import free_symbols_shared, replace_shared

X = sp.symbols("x0:4", real=True)


def _ldl_dag(n: int) -> sp.ImmutableMatrix:
    P = symmetric([[sp.Symbol(f"P_{i}_{j}", real=True) for j in range(n)] for i in range(n)])
    return spd_solve(P, sp.ImmutableMatrix([sp.sin(X[i % 4]) + i for i in range(n)]))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 3), st.integers(-3, 3)), max_size=12))
def test_replace_and_free_symbols_match_sympy(ops):
    # a random DAG: each step combines two earlier nodes (sharing them)
    nodes: list[sp.Expr] = [*X, sp.Integer(2)]
    for i, j, c in ops:
        a, b = nodes[-1 - i % len(nodes)], nodes[-1 - j % len(nodes)]
        nodes.append(a * b + c if c % 2 else sp.cos(a) - b**2)
    expr = nodes[-1]
    rule = {X[0]: X[1] + 1, X[2]: sp.Float(0.5)}
    assert sp.srepr(replace_shared(expr, rule)) == sp.srepr(expr.xreplace(rule))
    assert free_symbols_shared([expr, 3]) == expr.free_symbols


def test_an_ldl_solve_keeps_its_sharing():
    w = _ldl_dag(5)
    rule = {X[0]: X[3] ** 2}
    memo: dict = {}
    got = [replace_shared(e, rule, memo) for e in w]
    assert [sp.srepr(e) for e in got] == [sp.srepr(e.xreplace(rule)) for e in w]
    assert free_symbols_shared(w) == set().union(*(e.free_symbols for e in w))


def test_dag_ordering_keeps_the_cse_of_sympy():
    exprs = list(_ldl_dag(4))
    plain = sp.cse(exprs, symbols=sp.numbered_symbols("_s"), order="canonical")
    with dag_ordering():
        shared = sp.cse(exprs, symbols=sp.numbered_symbols("_s"), order="canonical")
    assert sp.srepr(shared) == sp.srepr(plain)
    # and SymPy's own functions are back afterwards
    import sympy.core.sorting as sorting
    from sympy.simplify import cse_main

    assert sorting._node_count.__module__ == "sympy.core.sorting"
    assert cse_main.ordered is sorting.ordered


def test_lower_kernel_of_an_ldl_solve_is_unchanged():
    exprs = tuple(_ldl_dag(4))
    syms = tuple(sorted(free_symbols_shared(exprs), key=str))
    spec = KernelSpec(
        name="w", args=("a", "out"), arrays=(("a", syms),), exprs=exprs, out="out", doc="w."
    )
    rendered = lower_kernel(spec)
    # the same kernel from the tree-walked expressions, by the plain CSE and printer
    replace = {s: sp.Symbol(f"a_{i}", **s.assumptions0) for i, s in enumerate(syms)}
    temps, reduced = sp.cse(
        [e.xreplace(replace) for e in exprs], symbols=sp.numbered_symbols("_s"), order="canonical"
    )
    printer = _NumbaPrinter()
    assert rendered.body == tuple(f"{sym} = {printer.doprint(e)}" for sym, e in temps)
    assert rendered.results == tuple(printer.doprint(e) for e in reduced)
