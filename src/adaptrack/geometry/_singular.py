"""Where a scalar condition (a determinant, L_g L_f^(r-1) h) vanishes.

The known constants are substituted (as exact rationals) and the expression is
factored (only when small enough for factoring to be cheap). Each numerator
factor is simplified with trigonometric identities and sorted into:

- factors that can never vanish: numbers, ``sin^2 + cos^2`` (which simplifies
  to 1), terms SymPy proves positive for real symbols (``exp(x1)``,
  ``x2**2 + 1``), and terms that a sufficient interval check bounds away from
  zero after replacing sin/cos/tanh/atan by their ranges, also after the
  rewrites ``cos^2 = 1 - sin^2`` and ``sin^2 = 1 - cos^2`` (so the rigid
  two-link inertia determinant ``m1 + m2 - m2 cos^2 q2`` with positive known
  masses is dropped);
- factors in the parameters only: conditions on the plant, e.g. ``k != 0``;
- factors in the states: the singular set is the union of their zeros.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import sympy as sp

__all__ = ["SingularSet", "singular_set"]

# Up to _FACTOR_OPS operations factor() is fast. Up to _CANCEL_OPS, cancel()
# first (the 8 x 8 determinant of the two-link flexible arm, ~4,400 operations,
# cancels to ~130 in about 5 s); beyond that factoring is skipped: it can take
# minutes and the rank test at random points already decides the verdict.
_FACTOR_OPS = 1500
_CANCEL_OPS = 12000
# trigsimp and the positivity rewrites are run on factors up to this size:
# singular-set factors of the plants met so far are below 60 operations, and
# trigsimp's cost grows quickly beyond a few hundred.
_SIMPLIFY_OPS = 200

_RANGES = {
    sp.sin: (-1, 1),
    sp.cos: (-1, 1),
    sp.tanh: (-1, 1),
    sp.atan: (-sp.pi / 2, sp.pi / 2),
}


@dataclass(frozen=True, kw_only=True)
class SingularSet:
    """Zero set of a scalar condition ``expression != 0``.

    Attributes
    ----------
    expression
        The condition with the known constants substituted, factored when that
        was cheap.
    state_factors
        Factors that depend on the states and may vanish; the singular set is
        the union of their zeros (empty when none can vanish).
    parameter_factors
        Factors in the parameters only; each must be non-zero.
    factored
        False when the expression was too large to factor; then
        ``state_factors`` holds the whole numerator.

    Examples
    --------
    >>> import sympy as sp
    >>> x1, x2, k = sp.symbols("x1 x2 k", real=True)
    >>> s = singular_set(k * sp.cos(x2) * (sp.sin(x1) ** 2 + sp.cos(x1) ** 2), (x1, x2))
    >>> s.describe(), s.parameter_conditions()
    ('cos(x2) = 0', ['k != 0'])
    """

    expression: sp.Expr
    state_factors: tuple[sp.Expr, ...]
    parameter_factors: tuple[sp.Expr, ...]
    factored: bool
    _states: tuple[sp.Symbol, ...] = ()

    @property
    def empty(self) -> bool:
        """True when no state-dependent factor can vanish."""
        return not self.state_factors and not self.never_vanishes_identically

    @property
    def depends_on_parameters(self) -> bool:
        """True when whether/where the condition fails depends on the parameters."""
        return bool(self.parameter_factors) or any(
            f.free_symbols - set(self._states) for f in self.state_factors
        )

    @property
    def never_vanishes_identically(self) -> bool:
        """True when the condition itself is identically zero (it holds nowhere)."""
        return self.expression == 0

    def describe(self) -> str:
        """``"cos(x2) = 0"``-style text for the singular set ('' if empty)."""
        if self.never_vanishes_identically:
            return "everywhere (the condition vanishes identically)"
        if not self.factored:
            return (
                f"not factored (expression of {sp.count_ops(self.expression)} operations); "
                "zero set of that expression"
            )
        return " or ".join(f"{f} = 0" for f in self.state_factors)

    def parameter_conditions(self) -> list[str]:
        """``["k != 0", ...]``: what the parameters must satisfy."""
        return [f"{f} != 0" for f in self.parameter_factors]

    def violated_conditions(self, values: Mapping[sp.Symbol, float]) -> list[str]:
        """The parameter conditions that ``values`` violate, as ``"a != 0 (a = 0)"``.

        Parameters
        ----------
        values
            Values of the parameters (and constants), e.g. the true values.

        Returns
        -------
        list of str
            One entry per parameter factor that vanishes at ``values``.
        """
        out = []
        for fac in self.parameter_factors:
            try:
                val = complex(fac.subs(values).evalf())
            except (TypeError, ValueError):
                continue
            if abs(val) < 1e-12:
                names = ", ".join(
                    f"{s} = {values[s]:g}"
                    for s in sorted(fac.free_symbols, key=str)
                    if s in values  # type: ignore[operator]
                )
                out.append(f"{fac} != 0 ({names})")
        return out

    def contains(self, point: Mapping[sp.Symbol, float]) -> bool | None:
        """Whether ``point`` (states, parameters, constants) lies on the singular set.

        Parameters
        ----------
        point
            Values for every symbol of the state factors.

        Returns
        -------
        bool or None
            None when a factor cannot be evaluated there (or the set was not factored).
        """
        if self.never_vanishes_identically:
            return True
        if not self.factored:
            return None
        for fac in self.state_factors:
            try:
                val = complex(fac.subs(point).evalf())
            except (TypeError, ValueError):
                return None
            if abs(val) < 1e-12:
                return True
        return False


def _exact(value: float) -> sp.Rational:
    # the decimal the user wrote, exactly: 3.4 -> 17/5 (Float would factor poorly)
    return sp.Rational(repr(float(value)))


def singular_set(
    expr: sp.Expr,
    states: Sequence[sp.Symbol],
    *,
    constants: Mapping[sp.Symbol, float] | None = None,
) -> SingularSet:
    """Factor ``expr`` and sort its numerator factors (see the module docstring).

    Parameters
    ----------
    expr
        The condition ``expr != 0`` (a determinant, ``L_g L_f^(r-1) h``, ...).
    states
        The state symbols: factors in them form the singular set.
    constants
        Known constants with values; they are substituted before factoring.

    Returns
    -------
    SingularSet

    Examples
    --------
    >>> import sympy as sp
    >>> q2, m1, m2 = sp.symbols("q2 m1 m2", real=True)
    >>> det = m1 + m2 - m2 * sp.cos(q2) ** 2  # rigid two-link arm, masses known
    >>> singular_set(det, (q2,), constants={m1: 1.0, m2: 2.0}).empty
    True
    >>> singular_set(det, (q2,)).describe()
    'm1 + m2*sin(q2)**2 = 0'
    """
    expr = sp.sympify(expr)
    states = tuple(states)
    if constants:
        expr = expr.xreplace({s: _exact(v) for s, v in constants.items()})
    if expr == 0:
        return SingularSet(
            expression=expr, state_factors=(), parameter_factors=(), factored=True, _states=states
        )
    ops = sp.count_ops(expr)
    if _FACTOR_OPS < ops <= _CANCEL_OPS:
        expr = sp.cancel(sp.together(expr))
        ops = sp.count_ops(expr)
    factored = ops <= _FACTOR_OPS
    if factored:
        expr = sp.factor(sp.together(expr))
        candidates = [_simplified(f) for f in sp.Mul.make_args(sp.numer(expr))]
        factors = [g for f in candidates for g in sp.Mul.make_args(f)]
    else:
        factors = [expr]
    st: list[sp.Expr] = []
    par: list[sp.Expr] = []
    for fac in factors:
        if isinstance(fac, sp.Pow) and fac.exp.is_positive:
            fac = fac.base
        if fac.is_number:
            if fac == 0:
                return SingularSet(
                    expression=sp.Integer(0),
                    state_factors=(),
                    parameter_factors=(),
                    factored=True,
                    _states=states,
                )
            continue
        if _never_zero(fac):
            continue
        target = st if fac.free_symbols & set(states) else par
        if fac not in target and -fac not in target:
            target.append(fac)
    return SingularSet(
        expression=expr,
        state_factors=tuple(st),
        parameter_factors=tuple(par),
        factored=factored,
        _states=states,
    )


def _simplified(fac: sp.Expr) -> sp.Expr:
    """``fac`` after trigsimp and refactoring, when that is smaller (and cheap)."""
    if fac.is_number or not fac.has(sp.sin, sp.cos, sp.tan) or sp.count_ops(fac) > _SIMPLIFY_OPS:
        return fac
    simple = sp.factor(sp.trigsimp(fac))
    return simple if sp.count_ops(simple) <= sp.count_ops(fac) else fac


def _never_zero(fac: sp.Expr) -> bool:
    """A sufficient check that the real factor ``fac`` vanishes nowhere."""
    if fac.is_positive or fac.is_negative or fac.is_nonzero:
        return True
    if sp.count_ops(fac) > _SIMPLIFY_OPS:
        return False
    for form in _rewrites(fac):
        if form.is_positive or form.is_negative or _bounded_away_from_zero(form):
            return True
    return False


def _rewrites(fac: sp.Expr) -> list[sp.Expr]:
    """``fac`` and its forms with ``cos^2 -> 1 - sin^2`` and ``sin^2 -> 1 - cos^2``."""
    out = [fac]
    for fn, other in ((sp.cos, sp.sin), (sp.sin, sp.cos)):
        form = fac.replace(
            lambda e, fn=fn: e.is_Pow and e.exp == 2 and isinstance(e.base, fn),
            lambda e, other=other: 1 - other(*e.base.args) ** 2,
        )
        if form != fac:
            out.append(sp.expand(form))
    return out


def _bounded_away_from_zero(fac: sp.Expr) -> bool:
    """True if replacing sin/cos/tanh/atan by their ranges shows ``fac`` never vanishes.

    Interval arithmetic (AccumBounds) is sound but coarse: it proves
    ``cos(x1) + 2 != 0`` and ``cos(x3)/2 + 1 != 0`` and gives up otherwise.
    """
    apps = [a for a in fac.atoms(sp.Function) if a.func in _RANGES]
    if not apps:
        return False
    repl = fac.xreplace({a: sp.AccumBounds(*_RANGES[a.func]) for a in apps})
    if repl.free_symbols:
        return False
    if isinstance(repl, sp.AccumBounds):
        return bool(repl.min > 0) or bool(repl.max < 0)
    return bool(repl.is_nonzero)
