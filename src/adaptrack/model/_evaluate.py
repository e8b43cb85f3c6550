"""Numeric evaluation of parsed expressions in multiple precision, bounded.

:func:`evaluate` computes an expression at a point in mpmath at a given
precision, each distinct subexpression once, and gives up (None) instead of
building huge numbers; :func:`vanishes_at` and :func:`noise` decide "zero up
to rounding" by comparing two precisions. The parser uses them to refuse
divisors that vanish identically, the model layer to decide affinity without
expanding.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Mapping

import mpmath
import sympy

__all__ = ["evaluate", "noise", "vanishes_at"]

_SAME_NAME = ("acos", "asin", "atan", "cos", "cosh", "exp", "log", "sin", "sinh", "tan", "tanh")

# The same in mpmath, keyed by SymPy class, for :func:`evaluate`.
_MPMATH: dict[type, Callable[..., mpmath.mpc]] = {
    **{getattr(sympy, name): getattr(mpmath, name) for name in _SAME_NAME},
    sympy.Abs: lambda z: mpmath.mpc(abs(z)),
    sympy.atan2: lambda y, x: mpmath.atan2(y.real, x.real) if not (y.imag or x.imag) else None,
    sympy.sign: lambda z: z / abs(z) if z else mpmath.mpc(0),
}
_GROWING = (sympy.exp, sympy.sinh, sympy.cosh)


def evaluate(expr: sympy.Expr, point: Mapping[sympy.Symbol, float], dps: int) -> mpmath.mpc | None:
    """The value of ``expr`` at ``point`` with ``dps`` significant digits (mpmath), or None.

    Each distinct subexpression is evaluated once, bottom-up and without recursion, so a
    deep or repetitive tree (a nested ``sin``, a second derivative by the chain rule) costs
    its number of distinct nodes. Nothing can run away: a value beyond about 10**330 in
    magnitude, an ``exp`` or power that would exceed it, a division by zero or an unknown
    symbol gives None.

    Parameters
    ----------
    expr : sympy.Expr
        The expression.
    point : Mapping[sympy.Symbol, float]
        A value for every free symbol.
    dps : int
        Working precision in decimal digits.

    Returns
    -------
    mpmath.mpc or None
        None when ``expr`` cannot be evaluated there within the bounds.

    Examples
    --------
    >>> x = sympy.Symbol("x")
    >>> abs(evaluate(sympy.sin(x)**2 + sympy.cos(x)**2 - 1, {x: 0.7}, 30)) < 1e-29
    True
    >>> evaluate(sympy.exp(sympy.exp(1000 * x)), {x: 0.7}, 30) is None
    True
    """
    memo: dict[sympy.Basic, mpmath.mpc] = {}
    stack: list[sympy.Basic] = [expr]
    with mpmath.workdps(dps):
        try:
            while stack:
                node = stack[-1]
                if node in memo:
                    stack.pop()
                    continue
                known = node.is_Add or node.is_Mul or node.is_Pow or type(node) in _MPMATH
                pending = [a for a in node.args if a not in memo] if known else []
                if pending:
                    stack.extend(pending)
                    continue
                stack.pop()
                value = _value(node, [memo[a] for a in node.args]) if known else _leaf(node, point)
                if value is None or not mpmath.isfinite(value) or mpmath.mag(value) > _MAX_MAG:
                    return None
                memo[node] = mpmath.mpc(value)
        except (ArithmeticError, ValueError, TypeError, KeyError, RecursionError):
            return None
    return memo[expr]


_MAX_MAG = 1100  # bits: about 10**330, beyond any double


def _value(node: sympy.Basic, args: list[mpmath.mpc]) -> mpmath.mpc | None:
    if node.is_Add:
        return mpmath.fsum(args)
    if node.is_Mul:
        return mpmath.fprod(args)
    if node.is_Pow:
        base, exp = args
        if base == 0:
            return None if exp.real <= 0 else mpmath.mpc(0)
        if abs(exp) * max(abs(mpmath.mag(base)), 1) > _MAX_MAG:
            return None
        return mpmath.power(base, exp)
    if type(node) in _GROWING and abs(args[0].real) > _MAX_MAG:
        return None  # exp, sinh, cosh of a large argument: beyond the bound anyway
    return _MPMATH[type(node)](*args)


def _leaf(node: sympy.Basic, point: Mapping[sympy.Symbol, float]) -> mpmath.mpc | None:
    if node.is_Symbol:
        return mpmath.mpc(point[node])
    if node.is_Rational:
        return mpmath.mpc(mpmath.mpf(node.p) / node.q)
    if not node.free_symbols:  # pi, E, I, a Float
        re, im = sympy.N(node, mpmath.mp.dps + 5).as_real_imag()
        return mpmath.mpc(sympy.Float(re)._mpf_, sympy.Float(im)._mpf_)
    return None  # a function this evaluator does not know: undecided


def _vanishes(expr: sympy.Expr, values: Mapping[sympy.Symbol, float]) -> bool:
    """True when ``expr`` is zero at three seeded random points (so identically zero).

    Symbols with a known value take it; the others are drawn from [0.3, 1.7]. An expression
    that cannot be evaluated there is not called zero.
    """
    rng = random.Random(20260101)
    syms = sorted(expr.free_symbols, key=str)
    return all(
        vanishes_at(expr, {s: values.get(s, rng.uniform(0.3, 1.7)) for s in syms}) is True
        for _ in range(3)
    )


def noise(coarse: mpmath.mpc, fine: mpmath.mpc) -> bool:
    """True when a value computed with 30 digits (``coarse``) and with 50 (``fine``) is zero.

    A zero leaves only rounding noise, which shrinks by about 20 orders of magnitude
    from 30 to 50 digits (or is exactly zero in one of them); a non-zero value stays put.

    Parameters
    ----------
    coarse, fine : mpmath.mpc
        The two values.

    Returns
    -------
    bool
    """
    return bool(coarse == 0 or fine == 0 or abs(fine) <= mpmath.mpf(10) ** -12 * abs(coarse))


def vanishes_at(expr: sympy.Expr, point: Mapping[sympy.Symbol, float]) -> bool | None:
    """Whether ``expr`` is zero at ``point``: None when it cannot be evaluated there.

    Evaluated with 30 and with 50 digits: a zero gives only rounding noise, which shrinks
    by about 20 orders of magnitude from the first to the second, while a non-zero value
    stays put. No scale is needed, so tiny and huge values are judged alike.

    Parameters
    ----------
    expr : sympy.Expr
        The expression.
    point : Mapping[sympy.Symbol, float]
        A value for every free symbol.

    Returns
    -------
    bool or None

    Examples
    --------
    >>> x = sympy.Symbol("x")
    >>> vanishes_at((x + 1)**30 - sympy.expand((x + 1)**30), {x: 0.7})
    True
    >>> vanishes_at(1e-300 * x, {x: 0.7})
    False
    """
    coarse, fine = evaluate(expr, point, 30), evaluate(expr, point, 50)
    if coarse is None or fine is None:
        return None
    return noise(coarse, fine)
