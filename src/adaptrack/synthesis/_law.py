"""The linearizing tracking law shared by the Chapter 3 methods (3.3.11), (3.5.1)-(3.5.4).

With the transformation of the analysis, ``yhat = T(x, phat)`` (3.3.9),
``alpha_hat = L_fhat^r h`` and ``beta_hat = L_ghat L_fhat^(r-1) h`` (3.5.2)-(3.5.3)
(the estimated decoupling matrix ``S_hat`` for several outputs, (5.4.4)):

    e   = yhat - Y_d,  Y_d = (y_d, y_d', ..., y_d^(r-1))            (3.3.18)
    v   = y_d^(r) + k_1 e_1 + ... + k_r e_r                         (docs/errata.md L1)
    u   = (v - alpha_hat) / beta_hat       or  S_hat^{-1} (v - alpha_hat)   (3.5.1)

For several outputs e, v and Y_d stack per output and A1 is block diagonal,
one companion block of size r_i per output (3.7.13). Exact FL (3.3.3) is the
same law with the true parameter values in place of phat.

Symbols made here (each renamed with trailing ``_`` if the plant already uses
the name): reference ``yd, yd_1, ..., yd_r`` (one output) or ``yd{i}, yd{i}_1, ...``
(output i, 1-based); gains ``k_1, ..., k_r`` or ``k{i}_1, ..., k{i}_{r_i}``.
Known constants of the plant are substituted by their exact decimal values,
so every expression is written in ``x, u, p, c, r, d`` only (the Design contract).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np
import sympy as sp

from ..geometry import Analysis, analyze
from ..model import Plant
from ._options import OptionsError, SynthesisError
from ._reference_model import block_companion, resolve_gains

__all__ = [
    "SYMBOLIC_GAMMA_MAX_Q",
    "Linearization",
    "Namer",
    "TrackingLaw",
    "degree_note",
    "exact_number",
    "gains_for",
    "linearization",
    "parameter_energy",
    "tracking_law",
]

Matrix: TypeAlias = sp.ImmutableMatrix


#: ptilde^T Gamma ptilde is written with Gamma = adj(Gamma^{-1}) / det(Gamma^{-1}) in the
#: runtime symbols up to this q (q = 4: ~450 operations; q = 6: ~47,000); above it,
#: Gamma is the numeric inverse of the option's Gamma^{-1}.
SYMBOLIC_GAMMA_MAX_Q = 4


def parameter_energy(ptilde: Matrix, Gi: Matrix, Gamma: np.ndarray) -> tuple[sp.Expr, str]:
    """``ptilde^T Gamma ptilde`` of the Lyapunov functions, and a note when it is numeric.

    ``Gi`` holds the runtime symbols of Gamma^{-1}, so up to ``SYMBOLIC_GAMMA_MAX_Q``
    Gamma is their adjugate over their determinant and V follows a batch over Gamma;
    above it V uses the numeric ``Gamma`` of the options (the note says so).
    """
    q = Gi.shape[0]
    if q <= SYMBOLIC_GAMMA_MAX_Q:
        adj = Gi.adjugate(method="berkowitz")
        return (ptilde.T * adj * ptilde)[0] / Gi.det(method="berkowitz"), ""
    term = (ptilde.T * Matrix(np.asarray(Gamma, dtype=float).tolist()) * ptilde)[0]
    return term, (
        f" V uses the numeric Gamma of the options (q = {q} > "
        f"{SYMBOLIC_GAMMA_MAX_Q}): a batch over Gamma^{{-1}} must rebuild it."
    )


def exact_number(value: float) -> sp.Rational:
    """The exact decimal a float was typed as (``9.8 -> 49/5``), for exact symbolic work."""
    return sp.Rational(repr(float(value)))


class Namer:
    """Real symbols with names not yet taken (a clash gets trailing underscores)."""

    def __init__(self, taken: set[str]):
        self.taken = set(taken)

    def __call__(self, name: str) -> sp.Symbol:
        while name in self.taken:
            name += "_"
        self.taken.add(name)
        return sp.Symbol(name, real=True)


@dataclass(frozen=True, kw_only=True)
class Linearization:
    """The analysis pieces a design uses, with the plant's known constants substituted."""

    analysis: Analysis
    model: Plant
    degrees: tuple[int, ...]
    estimates: tuple[sp.Symbol, ...]
    yhat: Matrix
    alpha_hat: Matrix
    beta_hat: Matrix
    Y_x: Matrix
    Y_p: Matrix
    taken: frozenset[str]

    @property
    def size(self) -> int:
        """Dimension of e: the total relative degree."""
        return sum(self.degrees)

    @property
    def full_degree(self) -> bool:
        """True when the total relative degree equals n (no zero dynamics)."""
        return self.size == self.model.n_states


def linearization(plant: Plant, analysis: Analysis | None, method: str) -> Linearization:
    """Analyse ``plant`` (or check the given analysis) and collect the transformation.

    Raises
    ------
    TypeError
        ``plant`` is not a Plant.
    OptionsError
        ``analysis`` is not the analysis of ``plant``.
    SynthesisError
        The relative degree is not defined, or the plant is not square.
    """
    if not isinstance(plant, Plant):
        raise TypeError(f"{method} expects a Plant; got {type(plant).__name__}")
    if analysis is None:
        analysis = analyze(plant)
    elif not isinstance(analysis, Analysis) or analysis.plant != plant:
        raise OptionsError(
            "analysis must be analyze(plant) of this plant (pass None to compute it)",
            method=method,
        )
    rd, tr, model = analysis.relative_degree, analysis.transformation, analysis.model
    if not rd.defined or tr is None:
        raise SynthesisError(
            f"{method}: {model.name} has no well-defined (vector) relative degree: {rd.reason}"
        )
    m = model.n_inputs
    if m > 2:
        raise SynthesisError(
            f"{method}: {model.name} has {m} inputs; the control law needs S_hat^{{-1}} in closed "
            "form, which adaptrack forms symbolically only for m <= 2 (the inverse of a "
            f"{m} x {m} matrix of Lie derivatives swells); reduce the plant or decouple it"
        )
    consts = {s: exact_number(v) for s, v in model.constants}

    def sub(mat: sp.MatrixBase) -> Matrix:
        return Matrix(mat).xreplace(consts) if consts else Matrix(mat)

    names = {
        str(s)
        for s in (
            *model.states,
            *model.inputs,
            *model.parameter_symbols,
            *model.constant_symbols,
            *tr.estimates,
        )
    }
    degrees = tuple(int(r) for r in rd.degrees if r is not None)
    assert len(degrees) == len(rd.degrees)  # a defined relative degree has one per output
    return Linearization(
        analysis=analysis,
        model=model,
        degrees=degrees,
        estimates=tr.estimates,
        yhat=sub(tr.yhat),
        alpha_hat=sub(tr.alpha_hat),
        beta_hat=sub(tr.beta_hat),
        Y_x=sub(tr.Y_x),
        Y_p=sub(tr.Y_p),
        taken=frozenset(names),
    )


@dataclass(frozen=True, kw_only=True)
class TrackingLaw:
    """Reference and gain symbols, ``e``, ``u`` and the guard of one linearizing law."""

    reference_symbols: tuple[sp.Symbol, ...]
    reference_orders: tuple[int, ...]
    gain_symbols: tuple[sp.Symbol, ...]
    gain_values: tuple[float, ...]
    gains: tuple[np.ndarray, ...]
    A1: np.ndarray
    A1_symbolic: Matrix
    error: Matrix
    control: Matrix
    guard: sp.Expr


def _inverse_times(S: Matrix, w: Matrix) -> Matrix:
    """``S^{-1} w`` in closed form for m <= 2 (adjugate over determinant)."""
    if S.shape == (1, 1):
        return Matrix([w[0] / S[0, 0]])
    a, b, c, d = S[0, 0], S[0, 1], S[1, 0], S[1, 1]
    det = a * d - b * c
    return Matrix([(d * w[0] - b * w[1]) / det, (a * w[1] - c * w[0]) / det])


def tracking_law(
    lin: Linearization,
    gains: Sequence[np.ndarray],
    namer: Namer,
    *,
    estimates: Mapping[sp.Symbol, sp.Expr] | None = None,
) -> TrackingLaw:
    """Build ``e``, ``v`` and ``u`` (module docstring) for the given per-output gains.

    ``estimates`` replaces phat (the true numbers for exact FL); None keeps the
    phat symbols.
    """
    ny = len(lin.degrees)
    rep = dict(estimates or {})
    yhat, alpha, S = (
        m.xreplace(rep) if rep else m for m in (lin.yhat, lin.alpha_hat, lin.beta_hat)
    )
    ref_syms: list[sp.Symbol] = []
    gain_syms: list[sp.Symbol] = []
    Yd: list[sp.Symbol] = []
    top: list[sp.Symbol] = []
    k_blocks = []
    for i, r in enumerate(lin.degrees):
        tag = "" if ny == 1 else str(i + 1)
        syms = [namer(f"yd{tag}")] + [namer(f"yd{tag}_{j}") for j in range(1, r + 1)]
        ref_syms += syms
        Yd += syms[:r]
        top.append(syms[r])
        ks = [namer(f"k{tag}_{j}") for j in range(1, r + 1)]
        gain_syms += ks
        k_blocks.append(ks)
    e = (yhat - Matrix(Yd)).as_immutable()
    v_rows, at = [], 0
    for i, r in enumerate(lin.degrees):
        v_rows.append(top[i] + sum(k * e[at + j] for j, k in enumerate(k_blocks[i])))
        at += r
    w = Matrix(v_rows) - alpha
    control = _inverse_times(S, w)
    guard = S[0, 0] if S.shape == (1, 1) else S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]
    N = lin.size
    A1s = sp.zeros(N, N)
    at = 0
    for ks in k_blocks:
        r = len(ks)
        for j in range(r - 1):
            A1s[at + j, at + j + 1] = 1
        for j, k in enumerate(ks):
            A1s[at + r - 1, at + j] = k
        at += r
    return TrackingLaw(
        reference_symbols=tuple(ref_syms),
        reference_orders=tuple(lin.degrees),
        gain_symbols=tuple(gain_syms),
        gain_values=tuple(float(v) for k in gains for v in k),
        gains=tuple(np.asarray(k, dtype=float) for k in gains),
        A1=block_companion(gains),
        A1_symbolic=A1s.as_immutable(),
        error=e,
        control=control,
        guard=guard,
    )


def gains_for(lin: Linearization, method: str, **options: object) -> list[np.ndarray]:
    """Per-output gains from poles / coefficients / gains, errors prefixed by ``method``."""
    try:
        return resolve_gains(lin.degrees, **options)
    except OptionsError as exc:
        raise OptionsError(exc.problems, method=method) from None


def degree_note(lin: Linearization) -> str:
    """One sentence on the zero dynamics when the relative degree is below n."""
    if lin.full_degree:
        return ""
    mp = lin.analysis.minimum_phase
    verdict = {True: "minimum phase", False: "NOT minimum phase", None: "minimum phase unknown"}
    return (
        f" Total relative degree {lin.size} < n = {lin.model.n_states}: the law linearizes "
        f"input-output only; the zero dynamics must be stable ({verdict[mp]})."
    )
