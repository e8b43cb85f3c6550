"""Substitution and free symbols that visit each shared subexpression once.

SymPy expressions are DAGs: the LDL^T solve of Algorithm I (:func:`._adaptation.spd_solve`)
reuses the entries of L and D in every later entry, so the 8 x 8 solve of the 2-link
flexible arm is a DAG of a few thousand nodes whose printed tree has billions.
``xreplace`` and ``free_symbols`` walk the tree (exponential in the nesting depth);
these walk the DAG (linear in its size) and return the very same results. Codegen
uses them on every design expression.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import sympy as sp

__all__ = ["free_symbols_shared", "replace_shared"]


def replace_shared(
    expr: sp.Basic,
    rule: Mapping[sp.Basic, sp.Basic],
    memo: dict[int, tuple[sp.Basic, sp.Basic]] | None = None,
) -> sp.Basic:
    """``expr.xreplace(rule)``, each shared subexpression visited once.

    Parameters
    ----------
    expr
        The expression.
    rule
        Old -> new subexpressions (as for ``xreplace``).
    memo
        ``id(node) -> (node, result)`` shared by the calls of one rule (e.g. over the
        entries of a matrix, which share subexpressions too); it holds each node, so no
        id is reused while it lives. None: a fresh one.

    Returns
    -------
    sympy.Basic
        Equal to ``expr.xreplace(rule)``: unchanged nodes are kept, changed ones rebuilt
        with ``func(*args)`` as ``xreplace`` does.

    Examples
    --------
    >>> x, y = sp.symbols("x y")
    >>> a = x
    >>> for _ in range(60):  # a printed tree of ~2^60 nodes (b.free_symbols would walk it)
    ...     a = a**2 + a
    >>> b = replace_shared(a, {x: y})
    >>> top = max((t for t in b.args if t.is_Pow), key=lambda t: len(t.base.args))
    >>> free_symbols_shared([b]), all(any(u is v for v in b.args) for u in top.base.args)
    ({y}, True)
    >>> replace_shared(sp.sin(x) + x**2, {x: y + 1})
    (y + 1)**2 + sin(y + 1)
    """
    if not rule:
        return expr
    if memo is None:
        memo = {}
    return _replace(expr, rule, memo)


def _replace(
    expr: sp.Basic, rule: Mapping[sp.Basic, sp.Basic], memo: dict[int, tuple[sp.Basic, sp.Basic]]
) -> sp.Basic:
    hit = memo.get(id(expr))
    if hit is not None:
        return hit[1]
    if expr in rule:
        out = rule[expr]
    elif expr.args:
        args = tuple(_replace(a, rule, memo) for a in expr.args)
        changed = any(a is not b for a, b in zip(args, expr.args, strict=True))
        out = expr.func(*args) if changed else expr
    else:
        out = expr
    memo[id(expr)] = (expr, out)
    return out


def free_symbols_shared(exprs: Iterable[sp.Basic]) -> set[sp.Basic]:
    """The union of ``e.free_symbols`` over ``exprs``, each shared node visited once.

    A node that binds variables (an integral, a lambda: ``bound_symbols``) is asked for
    its own ``free_symbols``.

    Parameters
    ----------
    exprs
        Expressions (anything ``sympify`` accepts).

    Returns
    -------
    set

    Examples
    --------
    >>> x, y = sp.symbols("x y")
    >>> sorted(free_symbols_shared([sp.sin(x) * y, 2]), key=str)
    [x, y]
    """
    out: set[sp.Basic] = set()
    seen: set[int] = set()
    keep: list[sp.Basic] = []  # the visited nodes stay alive: their ids stay unique
    stack = [sp.sympify(e) for e in exprs]
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        keep.append(node)
        if node.is_Symbol:
            out.add(node)
        elif not node.args or getattr(node, "bound_symbols", None):
            out |= node.free_symbols
        else:
            stack.extend(node.args)
    return out
