"""Generic rank and generic non-vanishing by evaluation at random points.

Deciding the rank of a large symbolic matrix by elimination is slow and,
with transcendental entries, undecidable in general. Instead the matrix is
evaluated at random points in 50-digit arithmetic (mpmath) and the rank of the
numeric matrix is taken from its singular values.

Guard against unlucky points: the rank at a point can only be *lower* than the
generic rank (minors vanish on a proper analytic subset, which random points
miss with probability one), so the generic rank is the maximum over several
independent points (``trials``, default 4). Points are drawn from a seeded
generator, are non-symmetric (different values for every variable) and avoid
0 and +-1, where structured models are typically degenerate. A singular value
counts as zero below ``1e-30`` times the largest (or times 1 when all are
smaller): 50-digit evaluation leaves
rounding near 1e-45, and a true singular value that small at a random point
would need the point to lie within ~1e-30 of the singular set.
"""

from __future__ import annotations

import functools
import random
from collections.abc import Mapping, Sequence
from typing import Any

import mpmath
import sympy as sp

__all__ = ["NumericMatrix", "generic_rank", "is_generically_zero", "random_points", "rank_at"]

_DPS = 50
_REL_TOL = mpmath.mpf("1e-30")
_TRIALS = 4


def random_points(
    variables: Sequence[sp.Symbol],
    count: int,
    seed: int = 0,
) -> list[dict[sp.Symbol, sp.Rational]]:
    """``count`` seeded random points with a distinct rational value per variable."""
    rng = random.Random(seed)
    points = []
    for _ in range(count):
        pt = {}
        for v in variables:
            # magnitude in [0.2, 1.8] away from 1, random sign only for states
            # would risk log/sqrt domain errors, so values stay positive.
            mag = rng.randint(200_000, 1_800_000)
            while 950_000 <= mag <= 1_050_000:
                mag = rng.randint(200_000, 1_800_000)
            pt[v] = sp.Rational(mag, 1_000_000)
        points.append(pt)
    return points


#: Above this many operations in all, entries are compiled without common
#: subexpression elimination: on long collected sums (the Lie derivatives of a
#: long chain) CSE costs more than it saves for the few evaluations made here.
_CSE_MAX_OPS = 2000

# One-argument functions the direct evaluator knows, with their mpmath
# counterparts (the ones lambdify's mpmath printer uses for the same names).
_FUNCTIONS: dict[str, Any] = {
    name: getattr(mpmath, name)
    for name in (
        "sin", "cos", "tan", "exp", "log", "sqrt", "sinh", "cosh", "tanh",
        "asin", "acos", "atan", "asinh", "acosh", "atanh", "sign",
    )
}  # fmt: skip
_FUNCTIONS["Abs"] = abs


class _Unsupported(Exception):
    """A node the direct evaluator does not know (the matrix is lambdified instead)."""


def _supported(entries: Sequence[sp.Expr]) -> bool:
    """Whether every node of ``entries`` is one the direct evaluator knows."""
    seen: set[sp.Basic] = set()
    todo = list(entries)
    while todo:
        e = todo.pop()
        if e in seen:
            continue
        seen.add(e)
        if e.is_Symbol or e.is_Rational or e.is_Float or e in (sp.pi, sp.E):
            continue
        if e.is_Add or e.is_Mul or e.is_Pow:
            todo.extend(e.args)
        elif isinstance(e, sp.Function) and type(e).__name__ in _FUNCTIONS and len(e.args) == 1:
            todo.append(e.args[0])
        else:
            return False
    return True


def _evaluate(entries: Sequence[sp.Expr], values: Mapping[sp.Basic, Any]) -> list[Any]:
    """``entries`` at ``values`` (mpmath numbers), each shared subtree evaluated once.

    Evaluating the tree directly costs one mpmath operation per node; compiling it
    first (lambdify prints the tree as Python source) costs far more than the handful
    of evaluations a rank test makes.
    """
    memo: dict[sp.Basic, Any] = dict(values)

    def ev(e: sp.Basic) -> Any:
        v = memo.get(e)
        if v is not None:
            return v
        if e.is_Rational:
            v = mpmath.mpf(e.p) / e.q
        elif e.is_Float:
            v = mpmath.mpf(e)
        elif e.is_Add:
            v = mpmath.fsum(ev(a) for a in e.args)
        elif e.is_Mul:
            v = mpmath.fprod(ev(a) for a in e.args)
        elif e.is_Pow:
            base, exp = e.args
            if exp.is_Integer:
                v = ev(base) ** int(exp)
            elif exp == sp.S.Half:
                v = mpmath.sqrt(ev(base))
            else:
                v = ev(base) ** ev(exp)
        elif e is sp.pi:
            v = +mpmath.pi
        elif e is sp.E:
            v = mpmath.e()
        elif isinstance(e, sp.Function) and type(e).__name__ in _FUNCTIONS:
            v = _FUNCTIONS[type(e).__name__](ev(e.args[0]))
        else:  # pragma: no cover - _supported() rules these out
            raise _Unsupported(str(e))
        memo[e] = v
        return v

    return [ev(e) for e in entries]


@functools.lru_cache(maxsize=128)
def _compiled(entries: tuple[sp.Expr, ...], variables: tuple[sp.Symbol, ...]) -> Any:
    """Evaluation of ``entries`` at the mpmath values of ``variables`` (cached).

    Entries made of arithmetic and the functions of ``_FUNCTIONS`` are evaluated by
    walking their trees; others (Piecewise, Min, ...) are lambdified.
    """
    if _supported(entries):
        return lambda *args: _evaluate(entries, dict(zip(variables, args, strict=True)))
    cse = sum(sp.count_ops(e) for e in entries) <= _CSE_MAX_OPS
    return sp.lambdify(variables, list(entries), modules="mpmath", cse=cse)


class NumericMatrix:
    """A symbolic matrix prepared once for mpmath evaluation at several points."""

    def __init__(self, matrix: sp.MatrixBase, variables: Sequence[sp.Symbol]):
        self.shape = tuple(matrix.shape)
        self.variables = tuple(variables)
        entries = list(matrix)
        free = set().union(*(sp.sympify(e).free_symbols for e in entries)) if entries else set()
        missing = free - set(self.variables)
        if missing:
            raise ValueError(
                f"matrix depends on symbols without values: {sorted(map(str, missing))}"
            )
        self._fn = _compiled(tuple(sp.sympify(e) for e in entries), self.variables)

    def __call__(self, point: Mapping[sp.Symbol, object]) -> mpmath.matrix:
        with mpmath.workdps(_DPS):
            args = [
                mpmath.mpf(sp.Rational(point[v]).p) / sp.Rational(point[v]).q
                if isinstance(point[v], (sp.Rational, int))
                else mpmath.mpf(str(point[v]))
                for v in self.variables
            ]
            vals = self._fn(*args)
            rows, cols = self.shape
            return mpmath.matrix([[vals[i * cols + j] for j in range(cols)] for i in range(rows)])

    def rank(self, point: Mapping[sp.Symbol, object]) -> int:
        return _rank(self(point))


def _rank(m: mpmath.matrix) -> int:
    if m.rows == 0 or m.cols == 0:
        return 0
    with mpmath.workdps(_DPS):
        if any(not mpmath.isfinite(v) for v in m):
            raise ArithmeticError("matrix is not finite at the evaluation point")
        complex_ = any(isinstance(v, mpmath.mpc) and v.imag != 0 for v in m)
        if not complex_:
            m = mpmath.matrix([[mpmath.re(m[i, j]) for j in range(m.cols)] for i in range(m.rows)])
        sv = (mpmath.svd_c if complex_ else mpmath.svd_r)(m, compute_uv=False)
        # relative to the largest singular value, but never below an absolute
        # floor: an all-zero matrix evaluates to ~1e-50 rounding noise.
        scale = max(max(abs(s) for s in sv), mpmath.mpf(1))
        return sum(1 for s in sv if abs(s) > _REL_TOL * scale)


def generic_rank(
    matrix: sp.MatrixBase,
    variables: Sequence[sp.Symbol],
    *,
    fixed: Mapping[sp.Symbol, float] | None = None,
    trials: int = _TRIALS,
    seed: int = 0,
) -> int:
    """Generic rank of ``matrix`` over ``variables`` (max rank at random points).

    Parameters
    ----------
    matrix
        A symbolic matrix in ``variables`` and the ``fixed`` symbols.
    variables
        Symbols given random values.
    fixed
        Values for symbols that are not varied (e.g. constants, or the
        parameters at their true values).
    trials
        Number of random points (the rank is the maximum over them).
    seed
        Seed of the point generator (the answer is repeatable).

    Returns
    -------
    int

    Examples
    --------
    >>> import sympy as sp
    >>> x1, x2 = sp.symbols("x1 x2")
    >>> generic_rank(sp.Matrix([[x1, x2], [x1**2, x1 * x2]]), (x1, x2))
    1
    """
    fixed = dict(fixed or {})
    free = [v for v in variables if v not in fixed]
    nm = NumericMatrix(matrix, [*free, *fixed])
    best = 0
    for pt in random_points(free, trials, seed):
        pt.update(fixed)
        try:
            best = max(best, nm.rank(pt))
        except (ArithmeticError, ValueError, ZeroDivisionError):
            continue
        if best == min(nm.shape):
            break
    return best


def rank_at(matrix: sp.MatrixBase, point: Mapping[sp.Symbol, object]) -> int | None:
    """Rank at one given point (``None`` if the matrix is not finite there).

    Parameters
    ----------
    matrix
        A symbolic matrix.
    point
        Values for every symbol of ``matrix``.

    Returns
    -------
    int or None

    Examples
    --------
    >>> import sympy as sp
    >>> x1 = sp.Symbol("x1")
    >>> rank_at(sp.Matrix([[x1, 1], [0, x1]]), {x1: 0}), rank_at(sp.Matrix([[1 / x1]]), {x1: 0})
    (1, None)
    """
    try:
        return NumericMatrix(matrix, list(point)).rank(point)
    except (ArithmeticError, ValueError, ZeroDivisionError):
        return None


def is_generically_zero(
    expr: sp.Expr,
    variables: Sequence[sp.Symbol],
    *,
    fixed: Mapping[sp.Symbol, float] | None = None,
    trials: int = _TRIALS,
    seed: int = 1,
) -> bool:
    """True when ``expr`` vanishes identically (structurally, or at all random points).

    Parameters
    ----------
    expr
        A scalar expression.
    variables
        Symbols given random values.
    fixed
        Values for symbols that are not varied.
    trials
        Number of random points.
    seed
        Seed of the point generator.

    Returns
    -------
    bool

    Examples
    --------
    >>> import sympy as sp
    >>> x = sp.Symbol("x")
    >>> is_generically_zero(sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1, (x,))
    True
    """
    expr = sp.sympify(expr)
    if expr == 0:
        return True
    if not expr.free_symbols:
        return bool(sp.Abs(expr.evalf(_DPS)) < sp.Float("1e-40"))
    return (
        generic_rank(sp.ImmutableMatrix([[expr]]), variables, fixed=fixed, trials=trials, seed=seed)
        == 0
    )
