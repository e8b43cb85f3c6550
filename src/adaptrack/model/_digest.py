"""A Merkle digest of SymPy expressions: the same bytes in every process.

A node's digest is the SHA-256 of its class name and its arguments' digests (in SymPy's
canonical argument order); a leaf's is that of its ``srepr`` (names, assumptions, the
exact value of a number). Each distinct node is hashed once per memo, so the cost grows
with the number of distinct nodes of the expression DAG, not with the size of the
printed tree (``srepr`` of an LDL^T solve that shares its factors many times over grows
exponentially). Neither object identity, nor string interning, nor hash randomisation
enter, which is what makes it a cache key across processes (``pickle`` is not one:
its memo writes a string once or twice depending on whether equal strings are the same
object, which depends on the process's history).
"""

from __future__ import annotations

import hashlib

import sympy as sp

__all__ = ["Memo", "expression_digest"]

#: ``id(node) -> (node, digest)``; the node is kept so no id is reused within one memo
Memo = dict[int, tuple[sp.Basic, bytes]]


def expression_digest(expr: sp.Basic, memo: Memo) -> bytes:
    """The 32-byte Merkle digest of ``expr`` (see the module docstring).

    Parameters
    ----------
    expr
        A SymPy object (expression, symbol, number, relational, boolean).
    memo
        Digests of nodes already seen; share one between the expressions of one key.

    Examples
    --------
    >>> import sympy as sp
    >>> x, y = sp.symbols("x y")
    >>> a = expression_digest(sp.sin(x) + y, {})
    >>> a == expression_digest(y + sp.sin(x), {}), a == expression_digest(sp.cos(x) + y, {})
    (True, False)
    """
    hit = memo.get(id(expr))
    if hit is not None:
        return hit[1]
    if expr.args:
        h = hashlib.sha256(type(expr).__name__.encode() + b"(")
        for a in expr.args:
            h.update(expression_digest(a, memo))
    else:
        h = hashlib.sha256(b"leaf " + sp.srepr(expr).encode())
    value = h.digest()
    memo[id(expr)] = (expr, value)
    return value
