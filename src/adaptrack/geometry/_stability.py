"""Asymptotic stability of critical zero dynamics (Definition 5.2.3).

When the linearized zero dynamics have an eigenvalue on the imaginary axis
the linearization does not decide; the exact zero dynamics ``z' = F(z)``
(written symbolically in state coordinates) decide in three simple cases,
each a sufficient test with a proof in its docstring. Anything else stays
undecided, with a reason saying what was tried.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import sympy as sp

__all__ = ["exact_verdict"]


def exact_verdict(
    states: Sequence[sp.Symbol],
    rhs: Sequence[sp.Expr],
    point: Mapping[sp.Symbol, float],
    true: Mapping[sp.Symbol, float],
    why: str,
) -> tuple[bool | None, str]:
    """Asymptotic stability of the exact zero dynamics when the linearization is critical.

    Three sufficient tests, with e = z - z0:

    (a) linear zero dynamics ``e' = A e``: an eigenvalue on the imaginary axis
        gives a solution ``exp(lambda t) v`` that does not decay, so they are
        not asymptotically stable;
    (b) one state, ``e' = F(z0 + e) = c e^k + O(e^(k+1))`` with c the first
        non-vanishing derivative: near 0 the sign of e' is that of ``c e^k``,
        so |e| decreases to 0 iff k is odd and c < 0; otherwise solutions on
        at least one side move away; ``F = 0`` makes every point an equilibrium
        (stable, not attractive);
    (c) polynomial zero dynamics and ``V = |e|^2``: if ``V'`` is a sum of
        negative terms in even powers with a pure term ``-c e_i^(2k)`` for
        every coordinate, ``V' < 0`` for e != 0 (Lyapunov: asymptotically
        stable); if ``V' = 0``, |e| is constant along solutions (not attractive).

    Parameters
    ----------
    states
        The zero-dynamics states (state coordinates z2).
    rhs
        ``z2' = Psi(0, z2)``, expressions in ``states`` and the parameters.
    point
        Operating point (values of every state; z0 is its z2 part).
    true
        True parameter and constant values.
    why
        What the linearization said, kept in an undecided reason.

    Returns
    -------
    tuple
        ``(verdict, reason)``: True / False / None and the explanation.
    """
    if not rhs:
        return None, why + ", and the zero dynamics could not be written symbolically"
    z = list(states)
    e = sp.symbols(f"e1:{len(z) + 1}", real=True)
    shift = {zi: float(point[zi]) + ei for zi, ei in zip(z, e, strict=True)}
    try:
        F = [sp.expand(sp.sympify(r).subs(true).subs(shift)) for r in rhs]
    except (TypeError, ValueError):
        return None, why + ", and the zero dynamics could not be evaluated"
    if all(Fi.is_polynomial(*e) for Fi in F) and all(
        sp.Poly(Fi, *e).total_degree() <= 1 for Fi in F
    ):
        return False, (
            "the zero dynamics are linear with an eigenvalue on the imaginary axis: "
            "not asymptotically stable"
        )
    if len(e) == 1:
        return _one_dimensional(F[0], e[0], why)
    if all(Fi.is_polynomial(*e) for Fi in F):
        vdot = sp.expand(2 * sum(ei * Fi for ei, Fi in zip(e, F, strict=True)))
        if vdot == 0:
            return False, (
                "V = |z - z0|^2 is conserved by the zero dynamics: not asymptotically stable"
            )
        if _negative_definite(sp.Poly(vdot, *e)):
            return True, (
                "eigenvalue on the imaginary axis, but V = |z - z0|^2 has V' < 0 for "
                "z != z0: asymptotically (not exponentially) stable"
            )
    return None, (why + "; the zero dynamics are not linear and V = |z - z0|^2 does not decide")


_MAX_ORDER = 12


def _one_dimensional(F: sp.Expr, e: sp.Symbol, why: str) -> tuple[bool | None, str]:
    if F.has(sp.Abs, sp.sign, sp.Piecewise, sp.Max, sp.Min, sp.Heaviside):
        # not smooth at z0 in general: Taylor coefficients do not decide
        return None, why + "; the zero dynamics are not smooth at x0"
    if F == 0:
        return False, "the zero dynamics are z' = 0: not asymptotically stable"
    d = F
    for k in range(1, _MAX_ORDER + 1):
        d = sp.diff(d, e)
        try:
            c = complex(d.subs(e, 0).evalf(30))
        except (TypeError, ValueError):
            break
        if abs(c) > 1e-12:
            sign = "<" if c.real < 0 else ">"
            text = f"z' = c e^{k} + O(e^{k + 1}) with c {sign} 0 (e = z - z0)"
            if k % 2 == 1 and c.real < 0:
                return True, (
                    f"eigenvalue on the imaginary axis, but {text}: asymptotically "
                    "(not exponentially) stable"
                )
            return False, f"{text}: not asymptotically stable"
    return None, why + f"; the first {_MAX_ORDER} derivatives of the zero dynamics vanish at x0"


def _negative_definite(poly: sp.Poly) -> bool:
    """Sufficient: every term is -c e^(even), and each e_i has a pure term -c e_i^(2k)."""
    pure = set()
    for monom, coeff in poly.terms():
        if not coeff < 0 or any(k % 2 for k in monom):
            return False
        used = [i for i, k in enumerate(monom) if k]
        if len(used) == 1:
            pure.add(used[0])
    return len(pure) == len(poly.gens)
