"""Lie derivatives, Lie brackets and the dual product (thesis §2.3.2).

All functions are pure and work on SymPy objects. Vector fields are column
matrices (n x 1); ``x`` is the ordered tuple of state symbols that fixes the
coordinates. No simplification is applied: results are raw derivatives, which
keeps every step linear in the size of the expressions (simplify on robot
models costs minutes and is never needed for a correct answer). A large
expression (more than ``LARGE_OPS`` operations) is differentiated in a
polynomial ring instead (``_polynomial.py``), which collects terms as it goes.
Tree derivatives are taken by ``_derivative.derivative``: the expressions of
``sp.diff``, without its per-node bookkeeping.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import sympy as sp

from ._derivative import derivative, gradient_entries
from ._polynomial import is_large, polynomial_dual_product

__all__ = ["ad", "dual_product", "gradient", "lie_bracket", "lie_derivative", "lie_derivatives"]


def _col(v: sp.MatrixBase | Sequence[sp.Expr]) -> sp.ImmutableMatrix:
    m = sp.ImmutableMatrix(v)
    if m.shape[1] != 1:
        raise ValueError(f"expected a column vector field, got shape {m.shape}")
    return m


def gradient(h: sp.Expr, x: Sequence[sp.Symbol]) -> sp.ImmutableMatrix:
    """Row vector ``dh = (dh/dx_1, ..., dh/dx_n)`` (2.3.8).

    Parameters
    ----------
    h
        A scalar function of the states.
    x
        The state coordinates, in order.

    Returns
    -------
    sympy.ImmutableMatrix
        1 x n.

    Examples
    --------
    >>> import sympy as sp
    >>> x1, x2 = sp.symbols("x1 x2")
    >>> gradient(x1 * sp.sin(x2), (x1, x2))
    Matrix([[sin(x2), x1*cos(x2)]])
    """
    return sp.ImmutableMatrix([gradient_entries(h, x)])


def dual_product(h: sp.Expr, f: sp.MatrixBase, x: Sequence[sp.Symbol]) -> sp.Expr:
    """``<dh, f> = sum_i (dh/dx_i) f_i`` (2.3.9); equal to ``L_f h``.

    Parameters
    ----------
    h
        A scalar function of the states.
    f
        A vector field (n x 1).
    x
        The state coordinates, in order.

    Returns
    -------
    sympy.Expr

    Examples
    --------
    >>> import sympy as sp
    >>> x1, x2 = sp.symbols("x1 x2")
    >>> dual_product(x1**2, sp.Matrix([x2, 0]), (x1, x2))
    2*x1*x2
    """
    f = _col(f)
    if f.shape[0] != len(x):
        raise ValueError(f"vector field has {f.shape[0]} entries, coordinates {len(x)}")
    h = sp.sympify(h)
    if is_large(h):  # differentiate large expressions without swell
        collected = polynomial_dual_product(h, list(f), x)
        if collected is not None:
            return collected
    return sp.Add(*[derivative(h, xi) * fi for xi, fi in zip(x, f, strict=True) if fi != 0])


def lie_derivative(
    h: sp.Expr | sp.MatrixBase, f: sp.MatrixBase, x: Sequence[sp.Symbol], k: int = 1
) -> sp.Expr | sp.ImmutableMatrix:
    """``L_f^k h``: k-fold Lie derivative of a scalar or a vector of functions.

    ``L_f h = <dh, f>``, ``L_f^k h = L_f (L_f^(k-1) h)``, ``L_f^0 h = h``. A vector
    ``h`` (column matrix) is differentiated entry by entry. Mixed derivatives
    are compositions: ``L_g L_f^k h = lie_derivative(lie_derivative(h, f, x, k), g, x)``.

    Parameters
    ----------
    h
        A scalar function, or a column matrix of functions.
    f
        The vector field (n x 1).
    x
        The state coordinates, in order.
    k
        How many times to differentiate (``k >= 0``).

    Returns
    -------
    sympy.Expr or sympy.ImmutableMatrix

    Examples
    --------
    >>> import sympy as sp
    >>> x1, x2 = sp.symbols("x1 x2")
    >>> lie_derivative(x1, sp.Matrix([x2, -x1]), (x1, x2), 2)
    -x1
    """
    if k < 0:
        raise ValueError(f"k must be >= 0; got {k}")
    if isinstance(h, sp.MatrixBase):
        return sp.ImmutableMatrix([lie_derivative(hi, f, x, k) for hi in h])
    out = sp.sympify(h)
    for _ in range(k):
        out = dual_product(out, f, x)
    return out


def lie_derivatives(h: sp.Expr, f: sp.MatrixBase, x: Sequence[sp.Symbol], k: int) -> list[sp.Expr]:
    """``[h, L_f h, ..., L_f^k h]`` computed incrementally (each from the last).

    Parameters
    ----------
    h
        A scalar function of the states.
    f
        The vector field (n x 1).
    x
        The state coordinates, in order.
    k
        The highest order.

    Returns
    -------
    list of sympy.Expr
        ``k + 1`` entries.

    Examples
    --------
    >>> import sympy as sp
    >>> x1, x2 = sp.symbols("x1 x2")
    >>> lie_derivatives(x1, sp.Matrix([x2, -x1]), (x1, x2), 2)
    [x1, x2, -x1]
    """
    out = [sp.sympify(h)]
    for _ in range(k):
        out.append(dual_product(out[-1], f, x))
    return out


def lie_bracket(f: sp.MatrixBase, g: sp.MatrixBase, x: Sequence[sp.Symbol]) -> sp.ImmutableMatrix:
    """``[f, g] = (dg/dx) f - (df/dx) g`` (2.3.6).

    Parameters
    ----------
    f, g
        Vector fields (n x 1).
    x
        The state coordinates, in order.

    Returns
    -------
    sympy.ImmutableMatrix
        n x 1.

    Examples
    --------
    >>> import sympy as sp
    >>> x1, x2 = sp.symbols("x1 x2")
    >>> lie_bracket(sp.Matrix([sp.sin(x2), -x1**2]), sp.Matrix([0, 1]), (x1, x2)).T
    Matrix([[-cos(x2), 0]])
    """
    f, g = _col(f), _col(g)
    return (_field_jacobian(g, tuple(x)) * f - _field_jacobian(f, tuple(x)) * g).as_immutable()


@functools.lru_cache(maxsize=64)
def _field_jacobian(v: sp.ImmutableMatrix, x: tuple[sp.Symbol, ...]) -> sp.ImmutableMatrix:
    """``dv/dx``, remembered: the drift f enters every bracket ``[f, ad_f^k g]`` of a
    linearizability test and of the structure checks (the entries of ``v.jacobian``)."""
    rows = [gradient_entries(vi, x) for vi in v]
    return sp.ImmutableMatrix(v.rows, len(x), [e for row in rows for e in row])


def ad(
    f: sp.MatrixBase, g: sp.MatrixBase, x: Sequence[sp.Symbol], k: int = 1
) -> sp.ImmutableMatrix:
    """``ad_f^k g``: ``ad_f^0 g = g``, ``ad_f^k g = [f, ad_f^(k-1) g]`` (2.3.7).

    Parameters
    ----------
    f, g
        Vector fields (n x 1).
    x
        The state coordinates, in order.
    k
        The order (``k >= 0``).

    Returns
    -------
    sympy.ImmutableMatrix
        n x 1.

    Examples
    --------
    >>> import sympy as sp
    >>> x1, x2 = sp.symbols("x1 x2")
    >>> ad(sp.Matrix([x2, 0]), sp.Matrix([0, 1]), (x1, x2), 1).T
    Matrix([[-1, 0]])
    """
    if k < 0:
        raise ValueError(f"k must be >= 0; got {k}")
    out = _col(g)
    for _ in range(k):
        out = lie_bracket(f, out, x)
    return out
