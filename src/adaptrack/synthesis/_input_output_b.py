r"""Algorithm III, Algorithm B (Theorem 5.3.2, (5.3.20)-(5.3.23); docs/errata.md L4, L9, L10, L16).

Algorithm B is the pole-placement law of Algorithm II (:mod:`._pole_placement`) applied to
the r-dimensional error of (5.3.11),

    e' = A1 e + Z_x ptilde + Z_p ptilde',        z2' = Psi_1(e, z2),          (5.3.11)

``e = zhat1 - Y_d`` (r entries), ``Z_x = (d zhat1/dx)(psi + psi0 u)`` and
``Z_p = -(d zhat1/d phat)`` (the analysis layer's ``Y_x, Y_p``, r rows).

Extended matching for the r-dimensional error. Theorem 5.3.2 asks for "the extended
matching conditions (4.2.1)"; what its proof uses is that only the last coordinate
``zhat1_r`` depends on phat, i.e. rows 1..r-1 of ``Z_p`` vanish identically. Then
``D = Z_p Gamma^{-1} Z_x^T`` (5.3.12e) has a single non-zero (r-th) row and so has
``D P2`` for any P2. The method checks exactly that (symbolically) and refuses otherwise.

Choose a constant Hurwitz companion ``A2`` (r x r) with last row
``a2 = (a2_1, ..., a2_r)`` (the ``poles``/``coefficients``/``gains`` options, convention of
:func:`companion_gains`), ``Q2 > 0`` and

    P2 A2 + A2^T P2 = -Q2                      (5.3.22, erratum Z1: printed P2 A1 + A2^T P2)

    v     = y_d^(r) + k(x)^T e,  u = (v - alpha_hat) / beta_hat                  (5.3.20)
    k_j(x) = a2_j + (D P2)_(r, j) = a2_j + sum_i D_(r,i) (P2)_(i,j),  j = 1..r   (5.3.23)
    phat' = + Gamma^{-1} Z_x^T P2 e        ((5.3.21) is written for ptilde: ptilde' = -phat')

(erratum Z2: (5.3.23) prints the row index n and ``- d_(n-j+1)``; with r < n the row of D
that is non-zero is the r-th, and the constant part is ``a2_j`` of A2's last row, as in
docs/errata.md L9 for (4.2.13).) The closed loop: ``A + b k(x)^T = A2 + b (D P2)_(r, .)
= A2 + D P2`` because D P2 has only its r-th row, and ``Z_p ptilde' = -Z_p phat' = -D P2 e``,
so (5.3.11) becomes

    e' = (A2 + D P2) e + Z_x ptilde - D P2 e = A2 e + Z_x ptilde.

With ``V = e^T P2 e + ptilde^T Gamma ptilde`` ((5.3.24) without ``c2 z2^T z2``; erratum 16
for the Gamma term):

    V' = e^T (P2 A2 + A2^T P2) e + 2 e^T P2 Z_x ptilde - 2 ptilde^T Gamma Gamma^{-1} Z_x^T P2 e
       = -e^T Q2 e <= 0.

As for Algorithm A, V does not contain z2: boundedness of z2 rests on exponentially stable
zero dynamics ((A3) of Theorem 5.3.1), which the caller has checked. Not implemented (refused):
several inputs, ``zero_dynamics_feedback``, and ``Z_x`` depending on u (g depends on p), where
k(x) contains u and (5.3.20) is implicit in u (as in :mod:`._pole_placement`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..geometry import is_generically_zero
from ._adaptation import algorithm_two
from ._design import Design
from ._law import Linearization, Namer, TrackingLaw
from ._options import SynthesisError

__all__ = ["algorithm_b", "check_matching"]


def check_matching(lin: Linearization, method: str) -> None:
    """Refuse unless only ``zhat1_r`` depends on phat and ``Z_x`` is free of u."""
    model = lin.model
    r, q = lin.size, len(lin.estimates)
    Yx, Yp = lin.Y_x, lin.Y_p
    variables = [*model.states, *lin.estimates]
    upper = [
        (i, j)
        for i in range(r - 1)
        for j in range(q)
        if not is_generically_zero(Yp[i, j], variables)
    ]
    if upper:
        i, j = upper[0]
        raise SynthesisError(
            f"{method}: variant 'B' needs the extended matching condition for the "
            f"{r}-dimensional error (only zhat1_{r} may depend on phat, Theorem 5.3.2); "
            f"for {model.name}, Z_p[{i + 1}, {j + 1}] = {Yp[i, j]} is not zero: use "
            "variant 'A'"
        )
    in_u = sorted(str(s) for s in Yx.free_symbols & set(model.inputs))
    if in_u:
        raise SynthesisError(
            f"{method}: Z_x of {model.name} depends on the input ({', '.join(in_u)}: g "
            "depends on p), so k(x) of (5.3.23) contains u and (5.3.20) is implicit in u; "
            "adaptrack does not solve that case: use variant 'A'"
        )


def algorithm_b(
    lin: Linearization,
    law: TrackingLaw,
    namer: Namer,
    *,
    Gamma: np.ndarray,
    Q2: np.ndarray,
    phat0: np.ndarray,
    phat0_defaulted: bool,
    description: str,
    method: str,
    zero_dynamics: tuple[Any, ...] = (),
    extra_options: dict[str, Any] | None = None,
) -> Design:
    """The Design of Algorithm B (module doc) from the shared linearizing law."""
    q = len(lin.estimates)
    alg = algorithm_two(lin, law, namer, Gamma, Q2)
    return Design.from_law(
        law,
        method=method,
        plant=lin.model,
        control=alg.control,
        controller_states=tuple(lin.estimates),
        controller_init=tuple(float(v) for v in phat0),
        gain_symbols=alg.gain_symbols,
        gain_values=alg.gain_values,
        controller_rhs=alg.phat_dot,
        lyapunov=alg.lyapunov,
        estimate_slice=(0, q),
        adaptation=alg.adaptation,
        zero_dynamics=zero_dynamics,
        options={
            "variant": "B",
            "gains": [k.tolist() for k in law.gains],  # A2's last row
            "Gamma": Gamma.tolist(),
            "Q2": Q2.tolist(),
            "P2": alg.P2.tolist(),
            "phat0": phat0.tolist(),
            "zero_dynamics_feedback": None,
            **(extra_options or {}),
        },
        description=(
            description + " Algorithm B (Theorem 5.3.2): k_j(x) = a2_j + (D P2)_(r,j), "
            "phat' = Gamma^{-1} Z_x^T P2 e, e' = A2 e + Z_x ptilde, V' = -e^T Q2 e. "
            "P2 depends on A2 and Q2: re-solve it when they change."
            + alg.gamma_note
            + (" phat0 defaulted to the true values." if phat0_defaulted else "")
        ),
    )
