"""Desired outputs y_d(t) with every derivative a design needs (3.3.18), (3.4.17).

A design's reference vector ``r`` stacks, per output i, ``y_di, y_di', ..., y_di^(rho_i)``
(``Design.reference_orders`` gives ``rho_i``). A :class:`Reference` supplies it:

- symbolically, as SymPy expressions in the time symbol :data:`TIME`, so the
  derivatives are exact (``constant``, ``sinusoid``, ``sum_of_sinusoids``,
  ``polynomial``, ``quintic``, ``expression``);
- numerically, from a user function returning the derivatives
  (``callable_reference``; ``symbolic`` is False and nothing is compiled).

Regulation (3.4.17)-(3.4.18) is tracking of ``constant(0)``.

Examples
--------
>>> ref = sinusoid(0.25, 2.0)
>>> ref.derivatives(2)
[0.25*sin(2.0*t), 0.5*cos(2.0*t), -1.0*sin(2.0*t)]
>>> ref.evaluate(0.0, 2).tolist()
[0.0, 0.5, -0.0]
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp
from sympy.core.add import _addsort

from ._options import OptionsError

__all__ = [
    "TIME",
    "Reference",
    "callable_reference",
    "constant",
    "expression",
    "polynomial",
    "quintic",
    "sinusoid",
    "sum_of_sinusoids",
]

TIME = sp.Symbol("t", real=True)
"""The time symbol of every symbolic reference."""


def _number(value: Any, name: str) -> sp.Expr:
    try:
        num = sp.sympify(value, strict=True)
    except (sp.SympifyError, TypeError):
        raise OptionsError(f"{name} must be a number; got {value!r}") from None
    if num.free_symbols or not num.is_finite or not num.is_real:
        raise OptionsError(f"{name} must be a finite real number; got {value!r}")
    return num


@dataclass(frozen=True, kw_only=True)
class Reference:
    """Desired outputs ``y_d(t)`` (one per plant output) and their derivatives.

    Build one with the factory functions of this module; ``Reference.stack``
    joins single-output references for a MIMO plant.

    Attributes
    ----------
    kind
        The factory that made it (``"sinusoid"``, ``"quintic"``, ``"callable"``, ...).
    expressions
        ``y_d(t)`` per output, SymPy expressions in :data:`TIME` (empty for a callable).
    function
        For a callable reference: ``func(t) -> (n_outputs, order + 1)`` array of
        ``y_d, y_d', ..., y_d^(order)``.
    order
        Highest derivative a callable supplies (None: symbolic, any order).
    n_outputs
        Number of outputs.

    Examples
    --------
    >>> ref = Reference(kind="expression", expressions=(TIME**2,))
    >>> ref.derivatives(2), ref.symbolic, ref.n_outputs
    ([t**2, 2*t, 2], True, 1)
    """

    kind: str
    expressions: tuple[sp.Expr, ...] = ()
    function: Callable[[float], Any] | None = None
    order: int | None = None
    n_outputs: int = 1

    def __post_init__(self) -> None:
        if self.function is None:
            exprs = tuple(sp.sympify(e, strict=True) for e in self.expressions)
            object.__setattr__(self, "expressions", exprs)
            object.__setattr__(self, "n_outputs", len(exprs))
            if not exprs:
                raise OptionsError("a symbolic reference needs at least one expression")
            for e in exprs:
                extra = e.free_symbols - {TIME}
                if extra:
                    raise OptionsError(
                        f"reference {e} may depend only on the time symbol TIME "
                        f"(Symbol('t', real=True)); got {sorted(map(str, extra))}"
                    )

    @property
    def symbolic(self) -> bool:
        """True when ``y_d`` is a SymPy expression (False for a callable)."""
        return self.function is None

    @staticmethod
    def stack(references: Sequence[Reference]) -> Reference:
        """One reference for several outputs, in order (any mix of kinds).

        Parameters
        ----------
        references
            Single- or multi-output references, stacked in this order.

        Examples
        --------
        >>> Reference.stack([constant(1), sinusoid(1, 3)]).n_outputs
        2
        """
        refs = list(references)
        if not refs or not all(isinstance(r, Reference) for r in refs):
            raise OptionsError("Reference.stack needs a non-empty list of references")
        if all(r.symbolic for r in refs):
            exprs = tuple(e for r in refs for e in r.expressions)
            return Reference(kind="stack", expressions=exprs)
        order = min(int(r.order) for r in refs if r.order is not None)
        parts = [(r.n_outputs, r.function_of(order)) for r in refs]

        def func(t: float) -> np.ndarray:
            return np.vstack([np.asarray(f(t)).reshape(ny, order + 1) for ny, f in parts])

        return Reference(
            kind="stack",
            function=func,
            order=order,
            n_outputs=sum(r.n_outputs for r in refs),
        )

    # ----------------------------------------------------------- derivatives
    def derivatives(self, order: int, output: int | None = None) -> list[sp.Expr]:
        """``[y_d, y_d', ..., y_d^(order)]`` of one output, exact (symbolic only).

        Parameters
        ----------
        order
            Highest derivative wanted (>= 0).
        output
            Output index (0-based); may be omitted for a single output.
        """
        if not self.symbolic:
            raise OptionsError(
                "a callable reference has no symbolic derivatives; use evaluate(t, orders)"
            )
        if output is None:
            if self.n_outputs != 1:
                raise OptionsError(
                    f"the reference has {self.n_outputs} outputs; pass output=0..."
                    f"{self.n_outputs - 1}"
                )
            output = 0
        if not 0 <= output < self.n_outputs:
            raise OptionsError(f"output {output} out of range for {self.n_outputs} outputs")
        if int(order) != order or order < 0:
            raise OptionsError(f"order must be a non-negative integer; got {order!r}")
        out = [self.expressions[output]]
        for _ in range(int(order)):
            out.append(_derivative(out[-1]))
        return out

    def _orders(self, orders: int | Sequence[int]) -> tuple[int, ...]:
        if isinstance(orders, (int, np.integer)):
            orders = (int(orders),) * self.n_outputs
        orders = tuple(int(o) for o in orders)
        if len(orders) != self.n_outputs or any(o < 0 for o in orders):
            raise OptionsError(
                f"orders must be one non-negative integer per output ({self.n_outputs}); "
                f"got {orders}"
            )
        if self.order is not None and max(orders) > self.order:
            raise OptionsError(
                f"the callable reference supplies derivatives up to order {self.order}; "
                f"{max(orders)} requested"
            )
        return orders

    def vector(self, orders: int | Sequence[int]) -> sp.ImmutableMatrix:
        """The reference vector: per output i, ``y_di, ..., y_di^(orders[i])``, stacked.

        This is what a Design's ``reference_symbols`` stand for, with
        ``orders = design.reference_orders``.

        Parameters
        ----------
        orders
            Per output, the highest derivative (an int means the same for all).

        Examples
        --------
        >>> polynomial([0, 0, 3]).vector(2).T
        Matrix([[3*t**2, 6*t, 6]])
        """
        orders = self._orders(orders)
        return sp.ImmutableMatrix(
            [e for i, o in enumerate(orders) for e in self.derivatives(o, output=i)]
        )

    def function_of(self, orders: int | Sequence[int]) -> Callable[[Any], np.ndarray]:
        """A compiled ``t -> reference vector`` (see :meth:`evaluate`), built once.

        Parameters
        ----------
        orders
            Per output, the highest derivative (an int means the same for all).

        Examples
        --------
        >>> f = sinusoid(1, 1).function_of(1)
        >>> f(0.0).tolist()
        [0.0, 1.0]
        """
        orders = self._orders(orders)
        if self.symbolic:
            entries = list(self.vector(orders))
            raw = sp.lambdify(TIME, entries, modules="numpy")

            def symbolic_fn(t: Any) -> np.ndarray:
                t_arr = np.asarray(t, dtype=float)
                vals = [
                    np.broadcast_to(np.asarray(v, dtype=float), t_arr.shape) for v in raw(t_arr)
                ]
                return np.stack(vals, axis=-1)

            return symbolic_fn
        fn = self.function
        assert fn is not None and self.order is not None  # not symbolic: a callable reference
        width = self.order + 1

        def callable_fn(t: Any) -> np.ndarray:
            t_arr = np.asarray(t, dtype=float)
            rows = []
            for tk in t_arr.ravel():
                full = np.asarray(fn(float(tk)), dtype=np.float64).reshape(self.n_outputs, width)
                rows.append(np.concatenate([full[i, : o + 1] for i, o in enumerate(orders)]))
            out = np.array(rows)
            return out[0] if t_arr.ndim == 0 else out.reshape(*t_arr.shape, -1)

        return callable_fn

    def evaluate(self, t: Any, orders: int | Sequence[int]) -> np.ndarray:
        """The reference vector at time(s) ``t``, as floats.

        Parameters
        ----------
        t
            A time (result shape ``(N,)``) or an array of times (shape ``(len(t), N)``).
        orders
            Per output, the highest derivative (an int means the same for all).
        """
        return self.function_of(orders)(t)


@functools.cache
def _power(k: int) -> sp.Expr:
    """``TIME**k``, one object per k: SymPy's own cache holds 1,000 entries, and a new
    Pow object re-derives its assumptions (about 0.5 ms each), so a polynomial of
    degree ~1,000 would rebuild every power at every derivative."""
    return TIME**k


def _monomial(term: sp.Expr) -> tuple[sp.Expr, int] | None:
    """``(c, k)`` when ``term`` is ``c * TIME**k`` with a number c (k >= 0), else None."""
    coeff, rest = term.as_coeff_Mul()
    if rest == 1:
        return coeff, 0
    if rest == TIME:
        return coeff, 1
    if rest.is_Pow and rest.base == TIME and rest.exp.is_Integer and rest.exp > 1:
        return coeff, int(rest.exp)
    return None


def _sum_of_monomials(pairs: Sequence[tuple[sp.Expr, int]]) -> sp.Expr:
    """``sum c t^k`` for numbers c and distinct k, as the canonical Add SymPy would build.

    Built from its parts: ``Mul(c, t^k)`` and ``Add(...)`` evaluated one term at a time
    re-derive the assumptions of every new object (about 1.4 ms a term), so a 1,000-term
    polynomial took tens of seconds. The parts are those evaluation would give: no zero
    terms, ``1 t^k`` is ``t^k``, the constant first and the other terms in SymPy's
    canonical order (``_addsort``); tests/synthesis/test_reference.py compares the result
    with ``diff`` structurally (``srepr``).
    """
    constant: sp.Expr = sp.S.Zero
    terms: list[sp.Expr] = []
    for c, k in pairs:
        if c.is_zero:
            continue
        if k == 0:
            constant = constant + c
        elif c == 1:
            terms.append(_power(k))
        else:
            terms.append(sp.Mul._from_args((c, _power(k)), is_commutative=True))
    _addsort(terms)
    args = terms if constant.is_zero else [constant, *terms]
    if not args:
        return sp.S.Zero
    if len(args) == 1:
        return args[0]
    return sp.Add._from_args(args, is_commutative=True)


def _derivative(expr: sp.Expr) -> sp.Expr:
    """``d expr / dt``: term by term from the coefficients where expr is a polynomial in t.

    SymPy's ``diff`` of a sum of n monomials builds and simplifies a Derivative per term
    (about 9 s for n = 1,000). For ``c t^k`` the derivative is ``(k c) t^(k-1)``, with
    ``k c`` the same number SymPy's product rule computes (an exact product, or the
    correctly rounded one for a Float). Any other expression goes to ``diff``.
    """
    terms = expr.args if expr.is_Add else (expr,)
    monomials = [_monomial(t) for t in terms]
    if any(m is None for m in monomials):
        return sp.diff(expr, TIME)
    return _sum_of_monomials([(k * c, k - 1) for c, k in monomials if k])  # type: ignore[misc]


# ---------------------------------------------------------------- factories
def constant(value: float) -> Reference:
    """``y_d(t) = value`` (regulation is ``constant(0)``, (3.4.17)).

    Parameters
    ----------
    value
        The constant desired output.

    Examples
    --------
    >>> constant(0).derivatives(2)
    [0, 0, 0]
    """
    return Reference(kind="constant", expressions=(_number(value, "value"),))


def sinusoid(amplitude: float, frequency: float, phase: float = 0, offset: float = 0) -> Reference:
    """``y_d(t) = offset + amplitude sin(frequency t + phase)`` (frequency in rad/s).

    Parameters
    ----------
    amplitude, frequency, phase, offset
        Real numbers; e.g. Ex 3.8.1 uses ``sinusoid(0.25, 2)``, Ex 6.3.1 ``sinusoid(1, 8)``.

    Examples
    --------
    >>> sinusoid(0.25, 2).derivatives(1)
    [0.25*sin(2*t), 0.5*cos(2*t)]
    """
    a, w = _number(amplitude, "amplitude"), _number(frequency, "frequency")
    ph, off = _number(phase, "phase"), _number(offset, "offset")
    return Reference(kind="sinusoid", expressions=(off + a * sp.sin(w * TIME + ph),))


def sum_of_sinusoids(components: Sequence[Sequence[float]], offset: float = 0) -> Reference:
    """``y_d(t) = offset + sum_i A_i sin(w_i t + phi_i)``.

    Parameters
    ----------
    components
        ``[(A_1, w_1), (A_2, w_2, phi_2), ...]``: amplitude, frequency and optional phase.
    offset
        Constant added to the sum.

    Examples
    --------
    >>> sum_of_sinusoids([(1, 2), (3, 5, 1)], offset=1).expressions[0]
    sin(2*t) + 3*sin(5*t + 1) + 1
    """
    terms = [_number(offset, "offset")]
    items = list(components)
    if not items:
        raise OptionsError("sum_of_sinusoids needs at least one (amplitude, frequency) pair")
    for i, comp in enumerate(items):
        comp = tuple(comp)
        if len(comp) not in (2, 3):
            raise OptionsError(
                f"component {i} must be (amplitude, frequency[, phase]); got {comp!r}"
            )
        a, w = _number(comp[0], "amplitude"), _number(comp[1], "frequency")
        ph = _number(comp[2], "phase") if len(comp) == 3 else 0
        terms.append(a * sp.sin(w * TIME + ph))
    # one Add of all terms (as polynomial): summing one by one is quadratic in the count
    return Reference(kind="sum_of_sinusoids", expressions=(sp.Add(*terms),))


def polynomial(coeffs: Sequence[float]) -> Reference:
    """``y_d(t) = c_0 + c_1 t + ... + c_d t^d`` (ascending powers).

    Parameters
    ----------
    coeffs
        ``(c_0, c_1, ..., c_d)``.

    Examples
    --------
    >>> polynomial([1, 2, 0, 4]).derivatives(2)
    [4*t**3 + 2*t + 1, 12*t**2 + 2, 24*t]
    """
    cs = [_number(c, "coefficient") for c in coeffs]
    if not cs:
        raise OptionsError("polynomial needs at least one coefficient")
    # built from its terms: summing term by term re-flattens the growing sum each time
    # (quadratic: 1,000 coefficients took 10 s)
    return Reference(
        kind="polynomial", expressions=(_sum_of_monomials([(c, i) for i, c in enumerate(cs)]),)
    )


def quintic(t0: float, t1: float, y0: float, y1: float) -> Reference:
    """Rest-to-rest move from ``y0`` at ``t0`` to ``y1`` at ``t1``, constant outside.

    ``y_d = y0 + (y1 - y0) (10 s^3 - 15 s^4 + 6 s^5)``, ``s = (t - t0)/(t1 - t0)``
    on ``[t0, t1]``: zero velocity and acceleration at both ends. The
    expression is a ``Piecewise``, so every derivative is piecewise; the third
    derivative jumps at ``t0`` and ``t1`` (a design needing y_d''' sees a step).

    Parameters
    ----------
    t0, t1
        Start and end times, ``t0 < t1``.
    y0, y1
        Start and end values.

    Examples
    --------
    >>> ref = quintic(0, 2, 0, 1)
    >>> ref.evaluate(1.0, 1).tolist()  # half way: y = 0.5, y' = 15/16 at s = 1/2
    [0.5, 0.9375]
    """
    a, b = _number(t0, "t0"), _number(t1, "t1")
    if not b > a:
        raise OptionsError(f"quintic needs t0 < t1; got t0 = {t0}, t1 = {t1}")
    ya, yb = _number(y0, "y0"), _number(y1, "y1")
    s = (TIME - a) / (b - a)
    move = ya + (yb - ya) * (10 * s**3 - 15 * s**4 + 6 * s**5)
    expr = sp.Piecewise((ya, TIME < a), (move, TIME <= b), (yb, True))
    return Reference(kind="quintic", expressions=(expr,))


def expression(expr: sp.Expr) -> Reference:
    """A SymPy expression in :data:`TIME` as the desired output.

    Parameters
    ----------
    expr
        Any SymPy expression whose only free symbol is ``TIME`` (strings are
        not parsed).

    Examples
    --------
    >>> import sympy as sp
    >>> expression(sp.exp(-TIME)).derivatives(1)
    [exp(-t), -exp(-t)]
    """
    if isinstance(expr, str):
        raise OptionsError("expression() takes a SymPy expression in TIME, not a string")
    return Reference(kind="expression", expressions=(expr,))


def callable_reference(func: Callable[[float], Any], order: int) -> Reference:
    """A numeric reference: ``func(t)`` returns the derivatives, shape ``(ny, order + 1)``.

    Not compiled and not symbolic (``symbolic`` is False). The shape is checked
    once at ``t = 0``.

    Parameters
    ----------
    func
        ``t -> [[y_d1, y_d1', ..., y_d1^(order)], ...]`` (a 1-D array is one output).
    order
        Highest derivative supplied; must cover the design's ``reference_orders``.

    Examples
    --------
    >>> import numpy as np
    >>> ref = callable_reference(lambda t: [np.sin(t), np.cos(t), -np.sin(t)], order=2)
    >>> ref.symbolic, ref.evaluate(0.0, 1).tolist()
    (False, [0.0, 1.0])
    """
    if not callable(func):
        raise OptionsError(f"callable_reference needs a function of t; got {func!r}")
    if int(order) != order or order < 0:
        raise OptionsError(f"order must be a non-negative integer; got {order!r}")
    order = int(order)
    probe = np.asarray(func(0.0), dtype=float)
    if probe.ndim == 1:
        probe = probe.reshape(1, -1)
    if probe.ndim != 2 or probe.shape[1] != order + 1:
        raise OptionsError(
            f"func(t) must return shape (n_outputs, {order + 1}); got {probe.shape} at t = 0"
        )
    return Reference(kind="callable", function=func, order=order, n_outputs=probe.shape[0])
