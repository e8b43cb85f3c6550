r"""The second half every adaptive law shares: its runtime matrices, ptilde, Algorithms I and II.

The first half of a method is the linearizing tracking law (:mod:`._law`): e, v, u and
the guard. The adaptive methods then add the same pieces, built here once:

- :func:`gain_matrix`: runtime symbols of a design matrix (``Gammainv_i_j`` for
  ``Gamma^{-1}``, ``P2_i_j`` for the upper triangle of P2, ...) and their values;
  :func:`gamma_inverse` is the one of Algorithms I-III (values: the symmetrized
  ``Gamma^{-1}`` of the options);
- :func:`symmetric`: the symmetric matrix that reads only the upper triangle;
- :func:`parameter_error`: ``ptilde = p - phat``;
- :func:`require_parameters`: the "nothing to adapt" refusal;
- :func:`algorithm_one`: the law of Algorithm I, Theorem 3.4.1 with erratum 4, on any
  error model ``e' = A1 e + Y_x ptilde + Y_p ptilde'`` (3.3.20): ``mrac`` and
  Algorithm III-A (5.3.12), whose error model (5.3.11) has that form;
- :func:`algorithm_two`: the state-dependent gains of Algorithm II (4.2.13) / (M2)
  and its law (4.2.5): ``pole_placement`` and Algorithm III-B (5.3.20)-(5.3.23);
- :func:`with_adaptation_gain`: the keyword ``adaptation_gain`` (W of ``phat' = W tau``),
  the same quantity for every adaptive method, beside each method's thesis ``Gamma``.

Algorithm I, the state P1. (3.4.2)-(3.4.4) with the plus sign of erratum 4:

    phat' = + Gamma^{-1} Y_x^T P1^{-1} e                                   (3.4.2)
    P1'   = P1 A1^T + A1 P1 + Q1,   P1(0) = P0 > 0                          (3.4.3)

The controller state is P1 itself (row-major; the expressions read its upper
triangle). ``w = P1^{-1} e`` is the symbolic LDL^T solve of ``P1 w = e`` (SymPy
``LDLsolve``, no pivoting, stable because P1 is symmetric positive definite), never an
explicit inverse; ``V = e^T w + ptilde^T Gamma ptilde``. (Storing ``Pinv = P1^{-1}``
instead, with ``Pinv' = -(A1^T Pinv + Pinv A1 + Pinv Q1 Pinv)``, is the same solution,
but its quadratic term makes the step control take about 1.5 times as many steps on
Ex 6.3.1.)

Algorithm II, the gains. Where ``D = Y_p Gamma^{-1} Y_x^T`` is non-zero only in the
rows ``l_i`` (the last row of each output's block), ``K_i,j(x) = A2[l_i, j] +
(D P2)[l_i, j]`` makes ``A + B K(x)^T - D P2 = A2`` (4.2.11), and with ``phat' =
Gamma^{-1} Y_x^T P2 e`` (4.2.5) the error model becomes ``e' = A2 e + Y_x ptilde``,
``V = e^T P2 e + ptilde^T Gamma ptilde``, ``V' = -e^T Q2 e``. The derivations are in
:mod:`._mrac`, :mod:`._pole_placement` and :mod:`._input_output_b`.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypeAlias

import numpy as np
import sympy as sp

from ..model import Plant
from ._dag import replace_shared
from ._design import Adaptation, Design
from ._law import Linearization, Namer, TrackingLaw, parameter_energy
from ._options import raise_problems, spd_matrix
from ._reference_model import lyapunov_solution

__all__ = [
    "AlgorithmOne",
    "AlgorithmTwo",
    "GainMatrix",
    "algorithm_one",
    "algorithm_two",
    "gain_matrix",
    "gamma_inverse",
    "parameter_error",
    "require_parameters",
    "spd_solve",
    "symmetric",
    "theorem_3_4_1_Q1",
    "with_adaptation_gain",
]

Matrix: TypeAlias = sp.ImmutableMatrix


def symmetric(syms: Sequence[Sequence[sp.Symbol | None]]) -> Matrix:
    """The symmetric matrix that reads only the upper triangle of ``syms``.

    Examples
    --------
    >>> a, b, c = sp.symbols("a b c")
    >>> symmetric([[a, b], [None, c]])
    Matrix([
    [a, b],
    [b, c]])
    """
    n = len(syms)
    return Matrix(n, n, lambda i, j: syms[min(i, j)][max(i, j)])


@dataclass(frozen=True, kw_only=True)
class GainMatrix:
    """A design matrix as runtime symbols: the matrix, its symbols in gain order, their values."""

    matrix: Matrix
    symbols: tuple[sp.Symbol, ...]
    values: tuple[float, ...]


def gain_matrix(namer: Namer, stem: str, value: np.ndarray, *, upper: bool) -> GainMatrix:
    """Runtime symbols ``<stem>_i_j`` (1-based) for the square matrix ``value``.

    ``upper=False``: every entry is a symbol (row-major), the values are ``value``'s
    entries. ``upper=True``: only the upper triangle has symbols, the matrix is
    :func:`symmetric` in them and the values are ``value``'s upper triangle (row by row).
    """
    n = value.shape[0]
    if not upper:
        rows = [[namer(f"{stem}_{i}_{j}") for j in range(1, n + 1)] for i in range(1, n + 1)]
        return GainMatrix(
            matrix=Matrix(rows),
            symbols=tuple(s for row in rows for s in row),
            values=tuple(float(v) for v in value.ravel()),
        )
    tri = [
        [namer(f"{stem}_{i}_{j}") if j >= i else None for j in range(1, n + 1)]
        for i in range(1, n + 1)
    ]
    return GainMatrix(
        matrix=symmetric(tri),
        symbols=tuple(s for i, row in enumerate(tri) for s in row[i:] if s is not None),
        values=tuple(float(value[i, j]) for i in range(n) for j in range(i, n)),
    )


def gamma_inverse(namer: Namer, Gamma: np.ndarray) -> GainMatrix:
    """``Gammainv_i_j`` for every entry of ``Gamma^{-1}``, valued by the symmetrized inverse."""
    Gi = np.linalg.inv(Gamma)
    return gain_matrix(namer, "Gammainv", (Gi + Gi.T) / 2, upper=False)


def parameter_error(lin: Linearization) -> Matrix:
    """``ptilde = p - phat`` (3.3.19) in the plant's parameter and estimate symbols."""
    return Matrix(lin.model.parameter_symbols) - Matrix(lin.estimates)


def require_parameters(model: Plant, problems: list[str]) -> None:
    """Append the "nothing to adapt" problem when the plant has no unknown parameters."""
    if model.n_parameters == 0:
        problems.append("the plant has no unknown parameters; nothing to adapt: use exact()")


def spd_solve(P: Matrix, b: Matrix) -> Matrix:
    """``P^{-1} b`` for a symmetric positive definite matrix of symbols, as expressions.

    The LDL^T solve is done on placeholder right-hand sides and the entries of b
    substituted afterwards, so the (possibly large) entries of b are not copied
    through the elimination.
    """
    n = P.shape[0]
    z = sp.symbols(f"_rhs0:{n}", real=True)
    w = sp.Matrix(P).LDLsolve(sp.Matrix(z))
    # a DAG: replace_shared, not xreplace (62 s for the 2-link flexible arm's 8 x 8)
    memo: dict[int, tuple[sp.Basic, sp.Basic]] = {}
    rule = dict(zip(z, b, strict=True))
    return Matrix(n, 1, [replace_shared(e, rule, memo) for e in w])


def theorem_3_4_1_Q1(a0: sp.Expr, Yx: Matrix, Yp: Matrix, Gi: Matrix) -> Matrix:
    """``Q1 = (a0 + 1) I + D D^T``, ``D = Y_p Gamma^{-1} Y_x^T`` (3.4.1), (3.4.4).

    ``D D^T = Y_p Gi (Y_x^T Y_x) Gi^T Y_p^T`` is formed through q x q products, not n x n ones.
    """
    Yg = Yp * Gi
    return Matrix((a0 + 1) * sp.eye(Yp.rows) + Yg * (Yx.T * Yx) * Yg.T)


@dataclass(frozen=True, kw_only=True)
class AlgorithmOne:
    """The law of Algorithm I on one error model: states P1 and the rows of c'."""

    P1_states: tuple[sp.Symbol, ...]
    P1_init: tuple[float, ...]
    phat_dot: Matrix
    P1_dot: Matrix
    e_weight: sp.Expr  # e^T P1^{-1} e, the e-part of V


def algorithm_one(
    namer: Namer, e: Matrix, Yx: Matrix, A1: Matrix, Gi: Matrix, Q1: Matrix, P0: np.ndarray
) -> AlgorithmOne:
    """``phat' = Gi Y_x^T P1^{-1} e`` and ``P1' = P1 A1^T + A1 P1 + Q1`` (module docstring).

    Parameters
    ----------
    namer
        Names the states ``P1_i_j``.
    e, Yx, A1
        The error, its regressor ``Y_x`` (``Z_x``) and the symbolic A1 of the error model.
    Gi
        The runtime ``Gamma^{-1}`` (:func:`gamma_inverse`).
    Q1
        ``Q1`` of (3.4.3) in the runtime symbols (:func:`theorem_3_4_1_Q1` or a variant's).
    P0
        ``P1(0) > 0`` (numeric, N x N); the initial state is its symmetric part.
    """
    N = e.rows
    rows = [[namer(f"P1_{i}_{j}") for j in range(1, N + 1)] for i in range(1, N + 1)]
    P1 = symmetric(rows)
    w = spd_solve(P1, e)
    P0s = (P0 + P0.T) / 2
    return AlgorithmOne(
        P1_states=tuple(s for row in rows for s in row),
        P1_init=tuple(float(v) for v in P0s.ravel()),
        phat_dot=Matrix(Gi * (Yx.T * w)),
        P1_dot=Matrix(P1 * A1.T + A1 * P1 + Q1),
        e_weight=(e.T * w)[0],
    )


@dataclass(frozen=True, kw_only=True)
class AlgorithmTwo:
    """Algorithm II on the tracking law: the control with k(x), phat', V and the constants."""

    control: Matrix
    phat_dot: Matrix
    lyapunov: sp.Expr
    gain_symbols: tuple[sp.Symbol, ...]
    gain_values: tuple[float, ...]
    adaptation: Adaptation
    P2: np.ndarray
    gamma_note: str


def algorithm_two(
    lin: Linearization, law: TrackingLaw, namer: Namer, Gamma: np.ndarray, Q2: np.ndarray
) -> AlgorithmTwo:
    """State-dependent gains (4.2.13) / (M2) and ``phat' = Gi Y_x^T P2 e`` (4.2.5).

    The caller has checked that ``Y_p`` vanishes outside the last row of each output's
    block. ``A2 = law.A1`` (the gains options), ``P2 A2 + A2^T P2 = -Q2`` is solved
    numerically and enters as the runtime upper triangle ``P2_i_j``.
    """
    n, q = lin.size, len(lin.estimates)
    P2_num = lyapunov_solution(law.A1, Q2)
    e, Yx, Yp = law.error, lin.Y_x, lin.Y_p
    gi = gamma_inverse(namer, Gamma)
    p2 = gain_matrix(namer, "P2", P2_num, upper=True)
    Gi, P2 = gi.matrix, p2.matrix
    # rows l_i (0-based): the last row of each output's block
    last = [int(v) - 1 for v in np.cumsum(lin.degrees)]
    # K_i,j(x) = A2[l_i, j] + (D P2)[l_i, j], D[l_i, .] = Y_p[l_i, :] Gamma^{-1} Y_x^T
    # (4.2.13) with erratum 9; (M2) for two outputs. The own-block part enters through
    # the gain symbols (v_i = top_i + sum_j k_i,j e_j); the cross-block part (two outputs
    # only) is added to the top reference symbol y_d,i^(r_i), which appears only in v_i.
    k_syms = law.gain_symbols
    DP2 = Yp.extract(last, list(range(q))) * Gi * Yx.T * P2
    repl: dict[sp.Symbol, sp.Expr] = {}
    start = 0
    for i, r in enumerate(lin.degrees):
        block = range(start, start + r)
        for j in block:
            repl[k_syms[j]] = k_syms[j] + DP2[i, j]
        cross = sum((DP2[i, j] * e[j] for j in range(n) if j not in block), sp.S.Zero)
        if cross != 0:
            top = law.reference_symbols[start + i + r]  # y_d,i^(r_i): r_i + 1 symbols each
            repl[top] = top + cross
        start += r
    gamma_term, gamma_note = parameter_energy(parameter_error(lin), Gi, Gamma)
    return AlgorithmTwo(
        control=Matrix(law.control.xreplace(repl)),
        phat_dot=Matrix(Gi * (Yx.T * (P2 * e))),
        lyapunov=(e.T * P2 * e)[0] + gamma_term,
        gain_symbols=(*k_syms, *gi.symbols, *p2.symbols),
        gain_values=(*law.gain_values, *gi.values, *p2.values),
        adaptation=Adaptation(matrix=Gi, metric="inverse"),
        P2=P2_num,
        gamma_note=gamma_note,
    )


_GAIN_DOC = """\
adaptation_gain
    The matrix W that multiplies the update, ``phat' = W tau`` (q x q SPD, or a scalar
    times I): the same quantity for every adaptive method. Give it or ``Gamma``, not
    both. Here W = {which}; the resolved W is ``design.options["adaptation_gain"]``.
"""


def with_adaptation_gain(method: Callable[..., Design], metric: str) -> Callable[..., Design]:
    """Give an adaptive method the keyword ``adaptation_gain`` (W of ``phat' = W tau``).

    ``Gamma`` stays the thesis's symbol of each method: Algorithms I-III use
    ``Gamma^{-1}`` in the law (``metric = "inverse"``: W = Gamma^{-1}), Algorithm IV uses
    Gamma itself (``"direct"``: W = Gamma). ``adaptation_gain = W`` means the same matrix
    for every method: the wrapper turns it into the method's Gamma, and for the inverse
    metric writes W itself (symmetrized) into the runtime values of ``Gamma^{-1}``, so the
    law uses exactly the given W. Every Design it returns records the effective W as
    ``options["adaptation_gain"]`` (for reports).

    Parameters
    ----------
    method
        ``Plant, options -> Design`` of an adaptive method with a ``Gamma`` option.
    metric
        ``"inverse"`` or ``"direct"``: what W is in terms of the method's Gamma.

    Returns
    -------
    callable
        The wrapped method, with ``adaptation_gain`` in its signature and docstring.

    Examples
    --------
    >>> from adaptrack import load_model
    >>> from adaptrack.synthesis import _mrac
    >>> mrac = with_adaptation_gain(_mrac.mrac, "inverse")
    >>> d = mrac(load_model("ex3_8_1"), gains=[-100, -50], adaptation_gain=10.0, P0=1.0)
    >>> d.options["adaptation_gain"], d.options["Gamma"]
    ([[10.0]], [[0.1]])
    """
    name = method.__name__

    @functools.wraps(method)
    def wrapped(plant: Any, *args: Any, adaptation_gain: Any = None, **kwargs: Any) -> Design:
        W = None
        if adaptation_gain is not None:
            problems: list[str] = []
            if kwargs.get("Gamma") is not None:
                problems.append(
                    "give Gamma (the thesis's symbol) or adaptation_gain (W of phat' = W tau), "
                    f"not both; got Gamma = {kwargs['Gamma']!r}, adaptation_gain = "
                    f"{adaptation_gain!r}"
                )
            q = plant.design_model().n_parameters if hasattr(plant, "design_model") else 0
            if q:
                W = spd_matrix("adaptation_gain", adaptation_gain, q, problems)
            raise_problems(problems, name)
            if W is not None:
                kwargs["Gamma"] = W if metric == "direct" else np.linalg.inv(W)
        design = method(plant, *args, **kwargs)
        a = design.adaptation
        if a is None:
            return design
        values = dict(zip(design.gain_symbols, design.gain_values, strict=True))
        if W is not None and metric == "inverse":
            exact = dict(zip(a.matrix, ((W + W.T) / 2).ravel(), strict=True))
            values.update(exact)
        W_eff = np.array(
            [[float(values[s]) for s in a.matrix.row(i)] for i in range(a.matrix.rows)]
        )
        return dataclasses.replace(
            design,
            gain_values=tuple(float(values[s]) for s in design.gain_symbols),
            options={**dict(design.options), "adaptation_gain": W_eff.tolist()},
        )

    sig = inspect.signature(method)
    ps = list(sig.parameters.values())
    extra = inspect.Parameter("adaptation_gain", inspect.Parameter.KEYWORD_ONLY, default=None)
    at = next((i for i, p in enumerate(ps) if p.name == "Gamma"), len(ps)) + 1
    # functools' _Wrapped type does not declare __signature__, which inspect reads
    wrapped.__signature__ = sig.replace(  # type: ignore[attr-defined]
        parameters=[*ps[:at], extra, *ps[at:]]
    )
    which = "Gamma^{-1}" if metric == "inverse" else "Gamma"
    block = "".join(
        "    " + line + "\n" if line else "\n"
        for line in _GAIN_DOC.format(which=which).splitlines()
    )
    doc = method.__doc__ or ""
    marker = re.search(r"^ *\*\*unknown", doc, re.M)
    wrapped.__doc__ = (
        doc[: marker.start()] + block + doc[marker.start() :] if marker else doc + "\n" + block
    )
    return wrapped
