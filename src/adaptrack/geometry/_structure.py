"""Structure checks: pure-feedback form and extended matching conditions.

Pure-feedback form (3.2.1)-(3.2.3) with Assumption 3.2.2:
``f_i = f_i(x_1, ..., x_(i+1), p)`` for i < n with ``df_i/dx_(i+1) != 0``;
input column ``g_j`` zero above row ``n - j + 1`` with that entry non-zero;
single output ``h = h(x_1)`` with ``dh/dx_1 != 0``.

Extended matching, Assumption 4.2.1 (single input): ``Delta f in
span{g, ad_f g}`` and ``Delta g in span{g}`` for all p, phat; with
``Delta f = psi (p - phat)`` and ``Delta g = psi0 (p - phat)`` this is: every
column of psi in ``span{g, ad_f g}`` and every ``G_k`` in ``span{g}``.
Assumption 4.2.2 (several inputs): psi's columns in the intersection over i of
``span{g_i, ad_f g_i}`` and ``G_k[:, i]`` in ``span{g_i}``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import sympy as sp

from ._lie import lie_bracket
from ._numeric import generic_rank, is_generically_zero
from ._singular import singular_set

__all__ = ["StructureCheck", "extended_matching", "pure_feedback"]


@dataclass(frozen=True, kw_only=True)
class StructureCheck:
    """A structural property: whether it holds, why not, and where it degenerates.

    Attributes
    ----------
    holds
        Whether the property holds (generically in x and the parameters).
    reason
        Why not ('' when it holds).
    singular_sets
        Where a non-vanishing requirement fails (``"df1/dx2 = 0 where cos(x2) = 0"``).
    """

    holds: bool
    reason: str = ""
    singular_sets: tuple[str, ...] = ()


def pure_feedback(
    f: sp.MatrixBase,
    g: sp.MatrixBase,
    h: Sequence[sp.Expr],
    x: Sequence[sp.Symbol],
    *,
    parameters: Sequence[sp.Symbol],
    constants: Mapping[sp.Symbol, float],
) -> StructureCheck:
    """Check the pure-feedback form (3.2.1)-(3.2.3) and Assumption 3.2.2.

    Parameters
    ----------
    f, g
        Drift (n x 1) and input matrix (n x m).
    h
        The outputs (one for the pure-feedback form).
    x
        State coordinates.
    parameters
        Unknown parameters (varied in the generic tests).
    constants
        Known constants with values.

    Returns
    -------
    StructureCheck

    Examples
    --------
    >>> import sympy as sp
    >>> x1, x2 = x = sp.symbols("x1 x2", real=True)
    >>> pure_feedback(sp.Matrix([sp.sin(x2), 0]), sp.Matrix([0, 1]), [x1], x,
    ...               parameters=(), constants={}).singular_sets
    ('df1/dx2 = 0 where cos(x2) = 0',)
    """
    x = tuple(x)
    n, m = len(x), g.shape[1]
    variables = [*x, *parameters]
    problems: list[str] = []
    where: list[str] = []

    def nonzero(e: sp.Expr, label: str) -> None:
        if is_generically_zero(e, variables, fixed=constants):
            problems.append(f"{label} vanishes identically")
            return
        s = singular_set(e, x, constants=constants)
        if not s.empty:
            where.append(f"{label} = 0 where {s.describe()}")

    for i in range(n - 1):
        later = set(x[i + 2 :])
        dep = sorted(str(s) for s in sp.sympify(f[i]).free_symbols & later)
        if dep:
            problems.append(f"f{i + 1} depends on {', '.join(dep)} (only x1..x{i + 2} allowed)")
        nonzero(sp.diff(f[i], x[i + 1]), f"df{i + 1}/d{x[i + 1]}")
    for j in range(m):
        lead = n - j - 1  # 0-based row n-j+1 (1-based, column j+1)
        if lead < 0:
            problems.append(f"more inputs ({m}) than states ({n})")
            break
        nz = [
            i + 1
            for i in range(lead)
            if not is_generically_zero(g[i, j], variables, fixed=constants)
        ]
        if nz:
            problems.append(f"input column g{j + 1} has entries in rows {nz} above row {lead + 1}")
        nonzero(g[lead, j], f"g[{lead + 1},{j + 1}]")
    if len(h) != 1:
        problems.append("pure-feedback form (3.2.1) has a single output")
    else:
        dep = sorted(str(s) for s in sp.sympify(h[0]).free_symbols & set(x[1:]))
        if dep:
            problems.append(f"output depends on {', '.join(dep)} (only x1 allowed)")
        nonzero(sp.diff(h[0], x[0]), f"dh/d{x[0]}")
    return StructureCheck(
        holds=not problems, reason="; ".join(problems), singular_sets=tuple(where)
    )


def _in_span(v: sp.MatrixBase, basis: Sequence[sp.MatrixBase], variables, constants) -> bool:
    if all(e == 0 for e in v):
        return True
    B = sp.ImmutableMatrix.hstack(*basis)
    return generic_rank(B.row_join(v), variables, fixed=constants) == generic_rank(
        B, variables, fixed=constants
    )


def extended_matching(
    f: sp.MatrixBase,
    g: sp.MatrixBase,
    psi: sp.MatrixBase,
    G: Sequence[sp.MatrixBase],
    x: Sequence[sp.Symbol],
    *,
    parameters: Sequence[sp.Symbol],
    constants: Mapping[sp.Symbol, float],
) -> StructureCheck:
    """Check Assumption 4.2.1 (one input) or 4.2.2 (several inputs).

    Parameters
    ----------
    f, g
        Drift (n x 1) and input matrix (n x m).
    psi
        ``df/dp`` (n x q).
    G
        ``dg/dp_k`` (n x m each), one per parameter.
    x
        State coordinates.
    parameters
        The unknown parameters ``p_1, ..., p_q``.
    constants
        Known constants with values.

    Returns
    -------
    StructureCheck

    Examples
    --------
    ``x1' = x2 + p x1^2, x2' = u``: ``psi = (x1^2, 0)`` lies in ``span{g, ad_f g}``.

    >>> import sympy as sp
    >>> x1, x2, p = sp.symbols("x1 x2 p", real=True)
    >>> extended_matching(sp.Matrix([x2 + p * x1**2, 0]), sp.Matrix([0, 1]),
    ...                   sp.Matrix([x1**2, 0]), [sp.zeros(2, 1)], (x1, x2),
    ...                   parameters=(p,), constants={}).holds
    True
    """
    x = tuple(x)
    m = g.shape[1]
    p = tuple(parameters)
    variables = [*x, *p]
    problems = []
    gcols = [sp.ImmutableMatrix(g[:, i]) for i in range(m)]
    spans1 = [[gi, lie_bracket(f, gi, x)] for gi in gcols]
    for k, pk in enumerate(p):
        col = sp.ImmutableMatrix(psi[:, k])
        for i, basis in enumerate(spans1):
            if not _in_span(col, basis, variables, constants):
                gi = "g" if m == 1 else f"g{i + 1}"
                problems.append(f"d f/d {pk} is not in span{{{gi}, ad_f {gi}}}")
        for i, gi in enumerate(gcols):
            if not _in_span(sp.ImmutableMatrix(G[k][:, i]), [gi], variables, constants):
                name = "g" if m == 1 else f"g{i + 1}"
                problems.append(f"d {name}/d {pk} is not in span{{{name}}}")
    return StructureCheck(holds=not problems, reason="; ".join(problems))
