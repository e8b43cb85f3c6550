"""Deciding zero and affinity without expanding the equations.

:func:`_is_zero` and :func:`_not_affine` are what :class:`~adaptrack.Plant`
uses to refuse a right-hand side that is not affine in u or in p. They evaluate
at seeded random points (two precisions) instead of expanding, so a short text
such as ``(x1 + u)**100`` is refused in milliseconds.
"""

from __future__ import annotations

import random

import mpmath
import sympy as sp

from ._evaluate import evaluate, noise, vanishes_at

__all__: list[str] = []


#: Largest power of a sum that :func:`_cheap` lets ``sympy.expand`` multiply out.
_MAX_EXPANDED_POWER = 4
#: Terms of an equation searched for the offending ones a message shows.
_MAX_TERMS_SEARCHED = 200
#: Largest expression (in nodes) :func:`_cheap` lets ``sympy.expand`` work on.
_MAX_EXPANDED_NODES = 400


def _cheap(expr: sp.Expr) -> bool:
    """True when expanding ``expr`` is cheap: small, and no sum raised beyond a small power.

    ``(x1 + x2 + u + 1)**100`` is 9 nodes but expands to about 177 000 terms.
    """
    count = 0
    for node in sp.preorder_traversal(expr):
        count += 1
        if count > _MAX_EXPANDED_NODES:
            return False
        if node.is_Pow and node.base.is_Add:
            e = node.exp
            if not (e.is_Integer and abs(int(e)) <= _MAX_EXPANDED_POWER):
                return False
    return True


def _is_zero(expr: sp.Expr) -> bool:
    """Decide ``expr == 0`` without a blanket simplify.

    Structural zero, then an expansion where it is cheap (:func:`_cheap`). If
    neither shows zero, evaluate at three seeded random points: any clearly
    non-zero value settles it (the common case for non-affine terms); an
    expression that vanishes at all three is zero with probability one (it is
    analytic), e.g. sin^2 + cos^2 - 1. The evaluation
    (:func:`~._evaluate.vanishes_at`) takes each distinct subexpression once and
    is bounded, so a deep chain-rule derivative costs little; a point where it
    cannot evaluate counts as non-zero.
    """
    if expr == 0:
        return True
    e = sp.expand(expr) if _cheap(expr) else expr
    if e == 0:
        return True
    syms = sorted(e.free_symbols, key=str)
    rng = random.Random(20260101)
    for _ in range(3):
        point = {s: rng.uniform(0.3, 1.7) for s in syms}
        if vanishes_at(e, point) is not True:
            return False
    return True


def _not_affine(expr: sp.Expr, a: sp.Symbol, b: sp.Symbol) -> bool:
    """True when ``d2 expr / da db`` is not identically zero.

    A kink in ``a`` or ``b`` (``abs`` or ``sign`` of an argument that depends
    on it) counts as non-affine although the second derivative vanishes away
    from it. Otherwise the second difference is tested at three seeded random
    points (:func:`_second_difference_vanishes`: no symbolic second derivative,
    which SymPy builds slowly for a deep chain rule); where it cannot be
    evaluated, the symbolic second derivative decides.
    """
    if a == b and _kinked(expr, a):  # (a, b) pairs are tested with (a, a) and (b, b) too
        return True
    zero = _second_difference_vanishes(expr, a, b)
    if zero is None:
        d2 = sp.diff(expr, a, b)
        return d2.has(sp.DiracDelta) or not _is_zero(d2)
    return not zero


def _kinked(expr: sp.Expr, s: sp.Symbol) -> bool:
    return any(
        isinstance(node, (sp.Abs, sp.sign)) and s in node.free_symbols
        for node in sp.preorder_traversal(expr)
    )


def _second_difference_vanishes(expr: sp.Expr, a: sp.Symbol, b: sp.Symbol) -> bool | None:
    """Whether the second difference of ``expr`` in ``(a, b)`` is zero at three random points.

    ``f(a+h, b+k) - f(a+h, b) - f(a, b+k) + f(a, b)`` (``f(a+h) - 2 f(a) + f(a-h)`` when
    ``a is b``) is zero for every step exactly when ``f`` is affine in each of them (for
    the analytic functions of the expression language), and for random steps a
    non-zero second derivative gives a non-zero difference with probability one. The
    points and steps are multiples of 1/1024, so every shifted point is exact and an
    affine ``f`` gives only rounding noise (:func:`~._evaluate.vanishes_at`'s two-precision
    test). None when ``f`` cannot be evaluated at a point.
    """
    rng = random.Random(20260101)
    syms = sorted(expr.free_symbols | {a, b}, key=str)
    for _ in range(3):
        base = {s: rng.randint(307, 1741) / 1024 for s in syms}
        h, k = rng.randint(205, 614) / 1024, rng.randint(205, 614) / 1024
        if a == b:
            shifts = [((a, -h),), (), ((a, h),)]
            weights = [1, -2, 1]
        else:
            shifts = [((a, h), (b, k)), ((a, h),), ((b, k),), ()]
            weights = [1, -1, -1, 1]
        sums = []
        for dps in (30, 50):
            total = mpmath.mpc(0)
            for shift, w in zip(shifts, weights, strict=True):
                point = dict(base)
                for s, d in shift:
                    point[s] = base[s] + d
                value = evaluate(expr, point, dps)
                if value is None:
                    return None
                with mpmath.workdps(dps):
                    total += w * value
            sums.append(total)
        coarse, fine = sums
        if not noise(coarse, fine):
            return False
    return True
