"""The linearizing transformation with estimated parameters (3.3.9), (3.5.2)-(3.5.3).

``yhat = T(x, phat)`` stacks ``h_i, L_fhat h_i, ..., L_fhat^(r_i - 1) h_i`` with
``fhat = f(x, phat)`` (for r = n this is (3.3.9)); ``alpha_hat`` stacks
``L_fhat^(r_i) h_i`` and ``beta_hat`` is the estimated decoupling matrix
``[L_ghat_j L_fhat^(r_i - 1) h_i]`` (a 1 x 1 matrix for SISO). Because h does
not depend on p, ``L_fhat^k h = (L_f^k h)(x, p := phat)``, so the Lie
derivatives of the relative-degree computation are reused by substitution.

The regressors of the error model (3.3.13)-(3.3.14):
``Y_x = (d yhat/dx)(psi(x) + sum_j psi0_j(x) u_j)`` and ``Y_p = -(d yhat/d phat)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from ._polynomial import jacobian, rename

__all__ = ["LinearizingTransformation", "estimate_symbols", "linearizing_transformation"]


def estimate_symbols(parameters: Sequence[sp.Symbol], taken: set[str]) -> tuple[sp.Symbol, ...]:
    """``phat`` symbols named ``<p>_hat`` (displayed as hats), avoiding clashes.

    Parameters
    ----------
    parameters
        The parameter symbols.
    taken
        Names already in use; the new names are added to it.
    """
    out = []
    for p in parameters:
        name = f"{p.name}_hat"
        while name in taken:
            name += "_"
        taken.add(name)
        out.append(sp.Symbol(name, real=True))
    return tuple(out)


@dataclass(frozen=True, kw_only=True)
class LinearizingTransformation:
    """``yhat(x, phat)`` with its Jacobians, ``alpha_hat``, ``beta_hat`` and regressors.

    Attributes
    ----------
    parameters, estimates
        ``p`` and the ``phat`` symbols that replace them.
    yhat
        ``T(x, phat)`` (3.3.9), R x 1.
    dyhat_dx, dyhat_dphat
        Its Jacobians in x and phat.
    alpha_hat, beta_hat
        ``L_fhat^(r_i) h_i`` and the estimated decoupling matrix.
    Y_x, Y_p
        Regressors of the error model (3.3.13)-(3.3.14).
    """

    parameters: tuple[sp.Symbol, ...]
    estimates: tuple[sp.Symbol, ...]
    yhat: sp.ImmutableMatrix
    dyhat_dx: sp.ImmutableMatrix
    dyhat_dphat: sp.ImmutableMatrix
    alpha_hat: sp.ImmutableMatrix
    beta_hat: sp.ImmutableMatrix
    Y_x: sp.ImmutableMatrix
    Y_p: sp.ImmutableMatrix

    @property
    def to_estimates(self) -> dict[sp.Symbol, sp.Symbol]:
        return dict(zip(self.parameters, self.estimates, strict=True))


def linearizing_transformation(
    lie: Sequence[Sequence[sp.Expr]],
    degrees: Sequence[int],
    S: sp.MatrixBase,
    x: Sequence[sp.Symbol],
    inputs: Sequence[sp.Symbol],
    parameters: Sequence[sp.Symbol],
    psi: sp.MatrixBase,
    psi0: Sequence[sp.MatrixBase],
    estimates: Sequence[sp.Symbol],
) -> LinearizingTransformation:
    """Assemble the transformation from the Lie derivatives of ``relative_degree``.

    Parameters
    ----------
    lie
        ``lie[i] = (h_i, L_f h_i, ..., L_f^(r_i) h_i)`` (from :func:`relative_degree`).
    degrees
        ``(r_1, ..., r_m)``.
    S
        The decoupling matrix in the true parameters.
    x
        State coordinates.
    inputs
        Input symbols (for ``Y_x``).
    parameters
        Unknown parameters ``p``.
    psi
        ``df/dp`` (n x q).
    psi0
        ``psi0_j`` (n x q), one per input: ``g(p) - g(phat) = psi0 ptilde``.
    estimates
        The ``phat`` symbols, one per parameter.

    Returns
    -------
    LinearizingTransformation

    Examples
    --------
    ``x1' = x2 + p x1, x2' = u, y = x1``: ``yhat = (x1, x2 + phat x1)``.

    >>> import sympy as sp
    >>> x1, x2, u, p, ph = sp.symbols("x1 x2 u p p_hat", real=True)
    >>> lie = [(x1, x2 + p * x1, p * (x2 + p * x1))]
    >>> tr = linearizing_transformation(lie, [2], sp.Matrix([[1]]), (x1, x2), (u,), (p,),
    ...                                 sp.Matrix([x1, 0]), [sp.zeros(2, 1)], (ph,))
    >>> list(tr.yhat), list(tr.Y_p)
    ([x1, p_hat*x1 + x2], [0, -x1])
    """
    to_hat = dict(zip(parameters, estimates, strict=True))
    z1 = [e for chain, r in zip(lie, degrees, strict=True) for e in chain[:r]]
    yhat = sp.ImmutableMatrix([rename(e, to_hat) for e in z1])
    alpha = sp.ImmutableMatrix(
        [rename(chain[r], to_hat) for chain, r in zip(lie, degrees, strict=True)]
    )
    beta = sp.ImmutableMatrix(S).subs(to_hat)
    # d yhat/dx is d z1/dx with p renamed: the Jacobian of z1 (the normal form's map)
    # is computed once, and renaming is cheaper than differentiating again
    dx = jacobian(z1, x).applyfunc(lambda e: rename(e, to_hat)) if to_hat else jacobian(z1, x)
    dp = (
        jacobian(z1, parameters).applyfunc(lambda e: rename(e, to_hat))
        if estimates
        else sp.ImmutableMatrix.zeros(len(yhat), 0)
    )
    W = sp.ImmutableMatrix(psi)
    for j, uj in enumerate(inputs):
        W = W + sp.ImmutableMatrix(psi0[j]) * uj
    Y_x = _times(dx, W) if estimates else sp.ImmutableMatrix.zeros(len(yhat), 0)
    return LinearizingTransformation(
        parameters=tuple(parameters),
        estimates=tuple(estimates),
        yhat=yhat,
        dyhat_dx=dx,
        dyhat_dphat=dp,
        alpha_hat=alpha,
        beta_hat=beta,
        Y_x=Y_x,
        Y_p=(-dp).as_immutable(),
    )


def _times(A: sp.MatrixBase, B: sp.MatrixBase) -> sp.ImmutableMatrix:
    """``A B`` for finite entries: SymPy's product, less its test ``0 * A[i, k] == 0``
    against infinities, which asks assumptions of every term of a long sum (seconds on
    the long chains' Jacobians)."""
    return sp.ImmutableMatrix(
        A.rows,
        B.cols,
        [
            sp.Add(*[A[i, k] * B[k, j] for k in range(A.cols) if A[i, k] != 0 and B[k, j] != 0])
            for i in range(A.rows)
            for j in range(B.cols)
        ],
    )
