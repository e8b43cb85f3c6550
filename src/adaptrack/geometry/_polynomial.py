"""Lie derivatives of large expressions in a polynomial ring (against expression swell).

Repeated Lie derivatives ``L_f^k h`` computed on SymPy expression trees grow
exponentially: the product rule copies whole subtrees, and nothing is collected.
On the strict-feedback chain ``x1' = x2 + p sin(x1), x_i' = x_(i+1), x_n' = u``
the tree of ``L_f^9 h`` has about 470,000 operations, while the same function
written as a sum of monomials has 188 terms.

So once an expression is large, its derivative is taken in a polynomial ring
instead: the state symbols, the other symbols, and every non-polynomial atom
(``sin(x1)``, ``cos(x1)``, ``sqrt(x2)``, ...) are generators; the derivative of
an atom by a state is itself a polynomial in the generators (``d sin(x1)/dx1 =
cos(x1)``, a new generator; the closure is computed once), so

    d P / d x_i = dP/dX_i + sum_a dP/dA_a * dA_a/dx_i

is exact polynomial arithmetic, and the result is collected. Expressions that are
not polynomial in their atoms (a denominator in the states, an atom whose
derivatives do not close within a few generators) keep the tree path: rational
functions of the states, as in the robot models, stay trees, since their
collected forms would multiply out the common denominator.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any

import sympy as sp
from sympy.polys.polyerrors import CoercionFailed, PolynomialError
from sympy.polys.rings import PolyRing

from ._derivative import gradient_entries

__all__ = ["LARGE_OPS", "is_large", "jacobian", "polynomial_dual_product", "rename"]

#: ``dual_product`` switches to the ring for expressions with more operations than
#: this (the Lie derivatives of every bundled plant except the 2-link flexible arm
#: stay below it, so their results are the plain tree derivatives).
LARGE_OPS = 200
#: Most atoms (generators beyond the symbols) a ring may have.
_MAX_ATOMS = 24


def is_large(e: sp.Expr) -> bool:
    """Whether the tree of ``e`` has more than ``LARGE_OPS`` nodes (stops counting there,
    so the test costs O(LARGE_OPS) whatever the size)."""
    for k, _ in enumerate(sp.preorder_traversal(e)):
        if k > LARGE_OPS:
            return True
    return False


def _has_denominator(e: sp.Expr, x: Sequence[sp.Symbol]) -> bool:
    """Whether ``e`` divides by an expression in the states (then it is no polynomial)."""
    states = set(x)
    return any(a.exp.is_negative and bool(a.base.free_symbols & states) for a in e.atoms(sp.Pow))


def _atoms(e: sp.Expr) -> set[sp.Expr]:
    out: set[sp.Expr] = set(e.atoms(sp.Function))
    out |= {a for a in e.atoms(sp.Pow) if not (a.exp.is_Integer and a.exp > 0)}
    return out


class _Ring:
    """A polynomial ring for one vector field: generators and atom derivatives."""

    def __init__(self, f: Sequence[sp.Expr], x: Sequence[sp.Symbol], h: sp.Expr):
        self.x = tuple(x)
        exprs = [h, *f]
        atoms: set[sp.Expr] = set().union(*(_atoms(e) for e in exprs))
        derivatives: dict[tuple[sp.Expr, int], sp.Expr] = {}
        todo = list(atoms)
        while todo:
            a = todo.pop()
            for i, xi in enumerate(self.x):
                d = sp.diff(a, xi)
                if d != 0:
                    derivatives[(a, i)] = d
                    for b in _atoms(d) - atoms:
                        atoms.add(b)
                        todo.append(b)
            if len(atoms) > _MAX_ATOMS:
                raise PolynomialError("the atoms' derivatives do not close")
        ordered = sorted(atoms, key=sp.default_sort_key)
        self.to_dummy = {a: sp.Dummy(f"a{k}") for k, a in enumerate(ordered)}
        free: set[sp.Symbol] = set()
        for e in [*exprs, *derivatives.values()]:
            free |= {s for s in e.free_symbols if isinstance(s, sp.Symbol)}
        others = sorted(free - set(self.x), key=sp.default_sort_key)
        gens = [*self.x, *others, *self.to_dummy.values()]
        floats = any(e.has(sp.Float) for e in [*exprs, *derivatives.values()])
        self.ring: PolyRing = PolyRing(gens, sp.RR if floats else sp.QQ)
        self.gen = dict(zip(gens, self.ring.gens, strict=True))
        # what each generator stands for: expressions are built on the atoms directly
        # (no pass over the result to put the atoms back in place of the dummies)
        self.meaning = [*self.x, *others, *ordered]
        self.f = [self.element(fi) for fi in f]
        n = len(self.x)
        self.unit = [
            [self.ring.one if j == i else self.ring.zero for j in range(n)] for i in range(n)
        ]
        self.atom_derivatives = [
            [
                (self.gen[self.to_dummy[a]], self.element(d))
                for (a, j), d in derivatives.items()
                if j == i
            ]
            for i in range(len(self.x))
        ]

    def covers(self, e: sp.Expr) -> bool:
        """Whether every atom and symbol of ``e`` is a generator."""
        names = {s for s in e.free_symbols if isinstance(s, sp.Symbol)}
        return all(a in self.to_dummy for a in _atoms(e)) and names <= set(self.gen)

    def element(self, e: sp.Expr) -> Any:
        """``e`` as a ring element (PolynomialError when it is not polynomial)."""
        known = _ELEMENTS.get(e)
        if known is not None and known[0] is self:
            return known[1]
        return self.ring.from_expr(sp.sympify(e).xreplace(self.to_dummy))

    def expr(self, p: Any) -> sp.Expr:
        """``p`` as a SymPy expression, remembered with its element (the next
        derivative or a Jacobian of the result starts from the element)."""
        e = canonical_expr(p, self.meaning)
        if len(_ELEMENTS) > _MAX_ELEMENTS:
            _ELEMENTS.clear()
        _ELEMENTS[e] = (self, p)
        return e

    def dual_product(self, p: Any, v: Sequence[Any] | None = None) -> Any:
        """``<dp, v>`` in the ring (``v`` defaults to the field f)."""
        v = self.f if v is None else v
        total = self.ring.zero
        for i, vi in enumerate(v):
            if not vi:
                continue
            d = p.diff(self.gen[self.x[i]])
            for a, da in self.atom_derivatives[i]:
                d += p.diff(a) * da
            total += d * vi
        return total


_SORT_KEY = functools.cmp_to_key(sp.Basic.compare)


def canonical_expr(p: Any, meaning: Sequence[sp.Expr]) -> sp.Expr:
    """The ring element ``p`` as the SymPy expression ``p.as_expr(*meaning)``, built
    without SymPy's flattening.

    ``Add(*terms)`` and ``Mul(*factors)`` canonicalize their arguments: they collect
    like terms, combine powers and ask assumptions of every factor, which on long sums
    costs most of an analysis. A collected polynomial has nothing to collect or
    combine, so its canonical form is its terms in SymPy's argument order
    (``Basic.compare``, the number first), and that is what is built here
    (``tests/geometry/test_polynomial.py`` checks the equality with ``as_expr``).

    Parameters
    ----------
    p
        An element of a polynomial ring with rational or float coefficients.
    meaning
        The expression each generator stands for (symbols or function atoms).

    Returns
    -------
    sympy.Expr
    """
    # the direct build is exact for generators that are symbols or functions other than
    # exp (exp(x)**2 evaluates to exp(2*x), sqrt(x)**2 to x: those are flattened)
    plain = [m.is_Symbol or (isinstance(m, sp.Function) and not isinstance(m, sp.exp))
             for m in meaning]  # fmt: skip
    domain = p.ring.domain
    powers: dict[tuple[int, int], sp.Expr] = {}
    terms = []
    numbers = []
    flatten = False
    for monom, coeff in p.terms():
        c = domain.to_sympy(coeff)
        used = [i for i, m in enumerate(monom) if m]
        if not used:
            numbers.append(c)
            continue
        factors = []
        for i in used:
            f = powers.get((i, monom[i]))
            if f is None:
                f = powers[(i, monom[i])] = sp.Pow(meaning[i], monom[i])
            factors.append(f)
        if not all(plain[i] for i in used):
            flatten = True
            terms.append(sp.Mul(c, *factors))
            continue
        factors.sort(key=_SORT_KEY)
        if c is sp.S.One:
            terms.append(factors[0] if len(factors) == 1 else sp.Mul._from_args(factors))
        else:
            terms.append(sp.Mul._from_args([c, *factors]))
    if flatten or len(numbers) > 1:
        return sp.Add(*numbers, *terms)
    if not terms:
        return numbers[0] if numbers else sp.Integer(0)
    if len(terms) == 1 and not numbers:
        return terms[0]
    terms.sort(key=_SORT_KEY)
    return sp.Add._from_args(numbers + terms)


_RINGS: dict[tuple[Any, ...], _Ring | None] = {}
#: Expressions this module built, with their ring and element: Lie derivatives are
#: differentiated again (the next order, their Jacobian), and converting a long sum
#: back into the ring costs more than differentiating it.
_ELEMENTS: dict[sp.Expr, tuple[_Ring, Any]] = {}
_MAX_ELEMENTS = 4096


def polynomial_dual_product(
    h: sp.Expr, f: Sequence[sp.Expr], x: Sequence[sp.Symbol]
) -> sp.Expr | None:
    """``<dh, f>`` computed in a polynomial ring, collected; None when ``h`` or ``f``
    is not polynomial in its atoms (the caller then differentiates the tree).

    Parameters
    ----------
    h
        A scalar function of the states.
    f
        The vector field, as a sequence of expressions.
    x
        The state coordinates, in order.

    Returns
    -------
    sympy.Expr or None

    Examples
    --------
    >>> import sympy as sp
    >>> x1, x2, p = sp.symbols("x1 x2 p")
    >>> polynomial_dual_product((x2 + p*sp.sin(x1))**2, (x2, x1), (x1, x2))
    2*p**2*x2*sin(x1)*cos(x1) + 2*p*x1*sin(x1) + 2*p*x2**2*cos(x1) + 2*x1*x2
    """
    h = sp.sympify(h)
    f = [sp.sympify(fi) for fi in f]
    key = (tuple(f), tuple(x))
    known = _ELEMENTS.get(h)
    if known is not None and known[0] is _RINGS.get(key):
        return known[0].expr(known[0].dual_product(known[1]))
    if _has_denominator(h, x) or any(_has_denominator(fi, x) for fi in f):
        return None
    try:
        ring = _RINGS.get(key)
        if ring is None or not ring.covers(h):
            ring = _Ring(f, x, h)
            if len(_RINGS) > 64:
                _RINGS.clear()
            _RINGS[key] = ring
        return ring.expr(ring.dual_product(ring.element(h)))
    except (PolynomialError, CoercionFailed, ValueError, TypeError):
        return None


def _gradient(e: sp.Expr, x: Sequence[sp.Symbol]) -> list[sp.Expr] | None:
    key = ("gradient", tuple(x))
    known = _ELEMENTS.get(e)
    # the ring e was built in, when it has the same coordinates and exact coefficients
    # (a fresh ring for e alone would have them too: the same derivatives result)
    if known is not None and known[0].ring.domain == sp.QQ:
        own, p = known
        if own.x == tuple(x):
            return [own.expr(own.dual_product(p, own.unit[i])) for i in range(len(x))]
        if all(v in own.gen and not any(v in a.free_symbols for a in own.to_dummy) for v in x):
            # parameters: generators that no atom contains, so d/dv is the ring's own
            return [own.expr(p.diff(own.gen[v])) for v in x]
    if _has_denominator(e, x):
        return None
    try:
        ring = _RINGS.get(key)
        if ring is None or not ring.covers(e):
            ring = _Ring([sp.Integer(0)] * len(x), x, e)
            _RINGS[key] = ring
        p = ring.element(e)
        return [ring.expr(ring.dual_product(p, ring.unit[i])) for i in range(len(x))]
    except (PolynomialError, CoercionFailed, ValueError, TypeError):
        return None


def jacobian(rows: Sequence[sp.Expr], x: Sequence[sp.Symbol]) -> sp.ImmutableMatrix:
    """``d rows / d x`` (len(rows) x len(x)); large entries differentiated in a ring.

    Parameters
    ----------
    rows
        Scalar functions of the states.
    x
        The state coordinates, in order.

    Returns
    -------
    sympy.ImmutableMatrix

    Examples
    --------
    >>> import sympy as sp
    >>> x1, x2 = sp.symbols("x1 x2")
    >>> jacobian([x1 * sp.sin(x2)], (x1, x2))
    Matrix([[sin(x2), x1*cos(x2)]])
    """
    return _jacobian(tuple(sp.sympify(e) for e in rows), tuple(x))


@functools.lru_cache(maxsize=64)
def _jacobian(rows: tuple[sp.Expr, ...], x: tuple[sp.Symbol, ...]) -> sp.ImmutableMatrix:
    out = []
    for e in rows:
        grad = _gradient(e, x) if is_large(e) else None
        out.append(grad if grad is not None else gradient_entries(e, x))
    return sp.ImmutableMatrix(out) if out else sp.ImmutableMatrix.zeros(0, len(x))


def rename(e: sp.Expr, names: Mapping[sp.Symbol, sp.Symbol]) -> sp.Expr:
    """``e`` with symbols replaced by other symbols (``p -> p_hat``).

    An expression built in a ring is rebuilt from its element with the new names
    (no pass over a long sum); others are rebuilt with the symbols replaced
    (``xreplace``: for symbols by symbols it builds what ``subs`` builds, without
    ``subs``'s pattern tests at every node, which cost seconds on the trees of the
    robot models). Both give SymPy's canonical form of the renamed expression.

    Parameters
    ----------
    e
        An expression.
    names
        Old symbol to new symbol.

    Returns
    -------
    sympy.Expr

    Examples
    --------
    >>> import sympy as sp
    >>> x1, p, q = sp.symbols("x1 p q")
    >>> rename(p * sp.sin(x1), {p: q})
    q*sin(x1)
    """
    e = sp.sympify(e)
    known = _ELEMENTS.get(e)
    if known is not None:
        ring = known[0]
        if all(old in ring.gen and not any(old in a.free_symbols for a in ring.to_dummy)
               for old in names):  # fmt: skip
            return canonical_expr(known[1], [names.get(m, m) for m in ring.meaning])
    if all(isinstance(k, sp.Symbol) and isinstance(v, sp.Symbol) for k, v in names.items()):
        return e.xreplace(dict(names))
    return e.subs(names)
