"""``d e / d s`` by SymPy's own rules, without the bookkeeping of ``Derivative``.

``sp.diff(e, s)`` builds ``Derivative(e, s, evaluate=True)`` at every node of the
tree: each node recomputes its free symbols, asks ``is_zero`` of its result (an
assumption query that walks the whole subtree) and walks the result once more for
unevaluated derivatives to make canonical. On the rational Lie derivatives of a
robot model (M^-1 by the adjugate) that overhead is about three quarters of the
cost of a derivative, and it grows with the depth of the tree.

:func:`derivative` applies the same rules, node by node, as SymPy 1.14 does for a
first derivative by a symbol:

- ``d(a + b + ...) = da + db + ...`` (``Add._eval_derivative``);
- ``d(a b ...) = sum_i a ... da_i ... b``, the terms in the order of the general
  Leibniz rule (``Mul._eval_derivative_n_times`` with n = 1: ``Add`` collects
  float coefficients in the order the terms come, so the order is kept);
- ``d(b^e) = b^e (de log(b) + db e / b)`` (``Pow._eval_derivative``);
- any other node (sin, cos, a symbol, ...) through ``sp.diff`` itself;
- a subtree without ``s`` is 0 (``Derivative``'s own early exit).

The ``is_zero`` test only decides whether ``Derivative`` returns early with the
same object, and the canonicalizing walk changes nothing in a tree without
unevaluated derivatives, so the results are the same expressions
(``tests/geometry/test_derivative.py`` compares them with ``sp.diff``). Each
subtree is differentiated once per call (shared subtrees are common in M^-1), and
the results are remembered: the stages of an analysis differentiate the same Lie
derivatives again (``L_f^k h`` by the relative degree, its Jacobian by the normal
form and the transformation), which ``sp.diff`` found in SymPy's own cache.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import sympy as sp
from sympy.ntheory.multinomial import multinomial_coefficients_iterator

__all__ = ["derivative", "gradient_entries"]

#: ``(e, s) -> d e / d s`` of earlier calls (cleared when it holds _MAX_KNOWN).
_KNOWN: dict[tuple[sp.Expr, sp.Symbol], sp.Expr] = {}
_MAX_KNOWN = 4096
_RULES = (sp.Add, sp.Mul, sp.Pow)
_NOT_FINITE = (sp.S.Infinity, sp.S.NegativeInfinity, sp.S.ComplexInfinity, sp.S.NaN)


def derivative(e: sp.Expr, s: sp.Symbol) -> sp.Expr:
    """``d e / d s``, the expression ``sp.diff(e, s)`` returns.

    Parameters
    ----------
    e
        A scalar expression.
    s
        The symbol to differentiate by.

    Returns
    -------
    sympy.Expr

    Examples
    --------
    >>> import sympy as sp
    >>> x, y = sp.symbols("x y")
    >>> derivative(x * sp.sin(y) / (1 + x**2), x)
    -2*x**2*sin(y)/(x**2 + 1)**2 + sin(y)/(x**2 + 1)
    """
    e = sp.sympify(e)
    known = _KNOWN.get((e, s))
    if known is not None:
        return known
    if not isinstance(s, sp.Symbol) or _unusual(e):
        return sp.diff(e, s)
    memo: dict[sp.Expr, sp.Expr] = {}
    seen: dict[sp.Expr, bool] = {}

    def has_s(node: sp.Expr) -> bool:
        # ``s in node.free_symbols`` without rebuilding the set at every node
        found = seen.get(node)
        if found is None:
            if type(node) in _RULES:
                found = any(has_s(a) for a in node.args)
            else:
                found = s in node.free_symbols
            seen[node] = found
        return found

    def d(node: sp.Expr) -> sp.Expr:
        known = memo.get(node)
        if known is not None:
            return known
        if not has_s(node):
            out = sp.S.Zero
        elif type(node) is sp.Add:
            out = sp.Add(*[d(a) for a in node.args])
        elif type(node) is sp.Mul:
            args = node.args
            out = sp.Add(
                *[
                    c * sp.Mul(*[d(a) if k else a for k, a in zip(ks, args, strict=True)])
                    for ks, c in multinomial_coefficients_iterator(len(args), 1)
                ]
            )
        elif type(node) is sp.Pow:
            out = node * (d(node.exp) * sp.log(node.base) + d(node.base) * node.exp / node.base)
        else:
            out = sp.diff(node, s)
        memo[node] = out
        return out

    out = d(e)
    if len(_KNOWN) >= _MAX_KNOWN:
        _KNOWN.clear()
    _KNOWN[(e, s)] = out
    return out


def gradient_entries(e: sp.Expr, x: Sequence[sp.Symbol]) -> list[sp.Expr]:
    """``[d e / d x_1, ..., d e / d x_n]`` (each by :func:`derivative`).

    Parameters
    ----------
    e
        A scalar expression.
    x
        The symbols, in order.

    Returns
    -------
    list of sympy.Expr
    """
    return [derivative(e, xi) for xi in x]


@functools.lru_cache(maxsize=1024)
def _unusual(e: sp.Expr) -> bool:
    """Trees where ``Derivative`` does more than the rules above: unevaluated
    derivatives or undefined functions inside (they are made canonical), and
    infinities (``0 * oo`` is nan, so a zero factor does not drop a term)."""
    return e.has(sp.Derivative, sp.core.function.AppliedUndef, *_NOT_FINITE) or any(
        sym.is_finite is False for sym in e.free_symbols
    )
