"""Base (identifiable) inertial parameters of a serial chain.

The 10 n standard parameters are not all identifiable from joint torques: some
never act (the inertia of link 1 about axes other than its joint axis), others
act only in fixed combinations (the mass of link 2 together with the first
moment of link 1). The base parameters are a minimal set of such
combinations, ``theta_b = theta_B + beta theta_D``, with
``Y theta = Y_B theta_b`` for every motion.

Method (Gautier's numerical approach, made deterministic): evaluate the
standard regressor at 40 seeded random states (q uniform in [-pi, pi],
velocities and accelerations standard normal), stack the rows into W and
scale each column to unit norm. A QR decomposition of W *without* pivoting
decides the columns in their natural order (link 1 first; within a link
``m, mx, my, mz, ixx, ixy, ixz, iyy, iyz, izz``): column j is independent
when ``|R_jj|`` exceeds ``1e-9 * max |R_kk|`` (double-precision rounding of
a well-scaled W is about 1e-15, and a genuinely independent column of these
regressors is far above the threshold), otherwise it is a combination of the
independent columns before it. ``beta`` solves ``W_B beta = W_D`` by least
squares; its entries are then snapped to the nearest rational with
denominator at most 10^6 where that is within 1e-10 (the groupings are sums
of products of link lengths), and the relation ``Y_D = Y_B beta`` is checked
again at fresh random states (a failure raises, it would be a bug).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import sympy as sp

__all__ = ["BaseParameters", "assemble", "base_parameters"]

_STATES = 40
_RANK_TOL = 1e-9
_SNAP_TOL = 1e-10
_CHECK_TOL = 1e-8


@dataclass(frozen=True, kw_only=True)
class BaseParameters:
    """A base parameter set ``theta_b = theta_B + beta theta_D``.

    Parameters
    ----------
    names
        Names of the base parameters (the leading standard parameter, with
        ``_r`` appended where others are regrouped into it).
    columns
        Indices of the independent standard parameters B (into the 10 n list).
    beta
        ``len(columns) x 10 n`` matrix with ``theta_b = beta_full theta``
        (identity on B, the regrouping coefficients on D, zero elsewhere).
    expressions
        Each base parameter as a combination of the standard parameter symbols.
    values
        Numeric values of the base parameters for the chain's own links.
    """

    names: tuple[str, ...]
    columns: tuple[int, ...]
    beta: sp.ImmutableMatrix
    expressions: tuple[sp.Expr, ...]
    values: tuple[float, ...]

    @property
    def symbols(self) -> tuple[sp.Symbol, ...]:
        """Real symbols named like :attr:`names`."""
        return tuple(sp.Symbol(n, real=True) for n in self.names)


def _snap(x: float) -> sp.Expr:
    frac = Fraction(x).limit_denominator(10**6)
    if abs(float(frac) - x) <= _SNAP_TOL * max(1.0, abs(x)):
        return sp.Rational(frac.numerator, frac.denominator)
    return sp.Float(x)


def _random_states(n: int, count: int, seed: int) -> list[tuple[np.ndarray, ...]]:
    rng = np.random.default_rng(seed)
    return [
        (rng.uniform(-np.pi, np.pi, n), rng.standard_normal(n), rng.standard_normal(n))
        for _ in range(count)
    ]


def base_parameters(
    regressor: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    n: int,
    standard_names: tuple[str, ...],
    standard_symbols: tuple[sp.Symbol, ...],
    standard_values: np.ndarray,
) -> BaseParameters:
    """Compute the base parameters from a numeric standard regressor ``Y(q, qd, qdd)``.

    Parameters
    ----------
    regressor
        ``Y(q, qd, qdd)`` as an n x 10n float array.
    n
        Number of joints.
    standard_names, standard_symbols, standard_values
        Names, symbols and values of the 10 n standard parameters.
    """
    w = np.vstack([regressor(*s) for s in _random_states(n, _STATES, 20260101)])
    scale = np.linalg.norm(w, axis=0)
    nonzero = scale > 1e-300
    ws = w / np.where(nonzero, scale, 1.0)
    r = np.linalg.qr(ws, mode="r")
    diag = np.abs(np.diag(r))
    top = diag.max() if diag.size else 0.0
    independent = [j for j in range(w.shape[1]) if nonzero[j] and diag[j] > _RANK_TOL * top]
    dependent = [j for j in range(w.shape[1]) if j not in independent]
    wb = w[:, independent]
    coef, *_ = np.linalg.lstsq(wb, w[:, dependent], rcond=None)
    beta = sp.zeros(len(independent), w.shape[1])
    for row, j in enumerate(independent):
        beta[row, j] = 1
    for col, j in enumerate(dependent):
        for row in range(len(independent)):
            beta[row, j] = _snap(float(coef[row, col]))
    # the snapped grouping must reproduce the regressor at states it has not seen
    beta_np = np.array(beta.tolist(), dtype=float)
    for s in _random_states(n, 5, 7):
        y = regressor(*s)
        err = np.abs(y[:, independent] @ beta_np - y).max()
        if err > _CHECK_TOL * max(1.0, np.abs(y).max()):
            raise RuntimeError(f"base parameter grouping fails by {err:.3g}")  # a bug
    return assemble(tuple(independent), beta, standard_names, standard_symbols, standard_values)


def assemble(
    columns: tuple[int, ...],
    beta: sp.MatrixBase,
    standard_names: tuple[str, ...],
    standard_symbols: tuple[sp.Symbol, ...],
    standard_values: np.ndarray,
) -> BaseParameters:
    """The :class:`BaseParameters` of a grouping (names, expressions and values from it).

    Parameters
    ----------
    columns
        Indices of the independent standard parameters.
    beta
        The ``len(columns) x 10 n`` grouping matrix (exact rationals or floats).
    standard_names, standard_symbols, standard_values
        Names, symbols and values of the 10 n standard parameters.
    """
    dependent = [j for j in range(beta.cols) if j not in columns]
    names = []
    for row, j in enumerate(columns):
        grouped = any(beta[row, k] != 0 for k in dependent)
        names.append(standard_names[j] + ("_r" if grouped else ""))
    beta_np = np.array(beta.tolist(), dtype=float)
    # the sum of the nonzero terms: the expression the row times theta expands to
    expressions = tuple(
        sp.expand(
            sp.Add(
                *(beta[row, j] * standard_symbols[j] for j in range(beta.cols) if beta[row, j] != 0)
            )
        )
        for row in range(beta.rows)
    )
    values = tuple(float(v) for v in beta_np @ np.asarray(standard_values, dtype=float))
    return BaseParameters(
        names=tuple(names),
        columns=tuple(columns),
        beta=sp.ImmutableMatrix(beta),
        expressions=expressions,
        values=values,
    )
