r"""Algorithm II: adaptive pole placement (§4.2, Theorems 4.2.1-4.2.2; docs/errata.md L8-L12).

Under the extended matching conditions (Assumption 4.2.1) only ``yhat_n`` depends on
phat, so ``Y_p = -(d yhat/d phat)`` (3.3.14) and ``D = Y_p Gamma^{-1} Y_x^T`` (4.2.9)
have a single non-zero (last) row. Choose a constant Hurwitz companion matrix ``A2``
with last row ``a2 = (a2_1, ..., a2_n)`` (the gains convention of
:func:`companion_gains`), ``Q2 > 0`` and ``P2 A2 + A2^T P2 = -Q2`` (4.2.6). Then

    v      = y_d^(n) + k(x)^T e,      u = (v - alpha_hat) / beta_hat           (4.2.4)
    k_j(x) = a2_j + (D P2)_(n, j) = a2_j + sum_i D_(n,i) (P2)_(i,j)     (4.2.13), erratum 9
    phat'  = + Gamma^{-1} Y_x^T P2 e                                 (4.2.5), erratum 4

so that ``A + b k^T - D P2 = A2`` (4.2.11) = (4.2.7) and, because
``Y_p ptilde' = -Y_p phat' = -D P2 e``, the error model (3.3.20) becomes

    e' = (A + b k^T) e + Y_x ptilde - D P2 e = A2 e + Y_x ptilde                  (4.2.12)

With ``V = e^T P2 e + ptilde^T Gamma ptilde`` (4.2.14, erratum 10):
``V' = e^T (P2 A2 + A2^T P2) e + 2 e^T P2 Y_x ptilde - 2 ptilde^T Y_x^T P2 e = -e^T Q2 e``.

Example 4.2.4 (plant (4.2.37) = ex3_8_1): ``Y_x = (sin x2, 0)^T``, ``Y_p = (0, -sin x2)^T``,
so ``D = [[0, 0], [-Gamma^{-1} sin^2 x2, 0]]`` and ``k_1 = d2 - Gamma^{-1} P11 sin^2 x2``,
``k_2 = d1 - Gamma^{-1} P12 sin^2 x2`` (4.2.41), with ``A2 = [[0, 1], [d2, d1]]`` (4.2.7):
the thesis's ``(d2, d1) = (-5, -20)`` is ``gains = [-5, -20]`` here (poles of
``s^2 + 20 s + 5``).

Choices and limits
------------------
- ``P2`` is solved numerically for the chosen ``A2``, ``Q2``; its upper triangle enters
  the expressions as runtime constants ``P2_i_j`` (as in Algorithm I's corollary_3_4_2),
  so a batch that changes the gains or ``Q2`` must re-solve ``P2``.
- The constant part of the gain, ``a2``, is the runtime symbols ``k_1, ..., k_n`` (the
  same names as in the other methods); the state-dependent part ``(D P2)_(n, .)`` is
  written out in ``Gamma^{-1}`` and ``P2`` symbols.
- ``psi0 != 0`` (g depends on p): ``Y_x`` then contains u, so ``k(x)`` does too and the law
  is implicit in u (``u (beta_hat - (dk/du)^T e) = ...``). Its denominator depends on the
  reference, which the Design's guard (in x, c, d only) cannot express, so this case is
  **refused**, not solved.
- Relative degree below n, or extended matching failing, are refused.

Several inputs (§4.2.3, (4.2.30)-(4.2.36); errata M1, M2)
---------------------------------------------------------
A square plant with m = 2 inputs and vector relative degree ``(r_1, r_2)``,
``r_1 + r_2 = n``. As in Algorithm I (§3.7), e stacks one block of size ``r_i`` per
output, ``e' = A e + B (v - Y_d^(r)) + Y_x ptilde + Y_p ptilde'`` with
``u = S_hat^{-1} (v - alpha_hat)`` ((3.7.12), S_hat the estimated decoupling matrix,
(5.4.4)); ``A`` is block diagonal with one shift block per output and
``B = [b_1, ..., b_m]``, ``b_i`` the unit vector of row ``l_i = r_1 + ... + r_i`` (the
last row of block i). With ``v_i = y_d,i^(r_i) + K_i(x)^T e`` and (4.2.35)
``phat' = Gamma^{-1} Y_x^T P2 e`` (so ``Y_p ptilde' = -D P2 e``, ``D = Y_p Gamma^{-1}
Y_x^T`` (3.7.14)):

    e' = (A + B K(x)^T - D P2) e + Y_x ptilde                                  (4.2.34)

and ``A + B K(x)^T - D P2 = A2 = blockdiag(companion(a2^1), companion(a2^2))`` asks
``B K^T = A2 - A + D P2``. ``B K^T`` and ``A2 - A`` vanish outside the rows ``l_i``, so
``D P2`` must, and, P2 being non-singular, so must D: **D (and Y_p) may be non-zero
only in the rows l_i**, i.e. only ``yhat^i_(r_i) = L_fhat^(r_i - 1) h_i`` may depend on
phat. This is checked on ``Y_p`` (a row of Y_p that is not zero makes that row of D
non-zero for a generic Gamma) and refused otherwise. In the rows ``l_i``:

    K_i,j(x) = A2[l_i, j] + (D P2)[l_i, j],   j = 1, ..., n                     (M2)

The own-block part ``j in block i`` is ``a2^i + (D P2)[l_i, block i]``; the cross-block
entries ``(D P2)[l_i, j]``, j in the other block, are extra feedback of the other
output's error (the thesis's (4.2.32e) has one k(x) from the last row of D only, in
u_1 only). V and V' are those of the single-input case. The gate is the analysis
layer's Assumption 4.2.2, (4.2.31) (psi in the intersection of ``span{g_i, ad_f g_i}``);
erratum M1: when every ``r_i >= 2`` that intersection is ``{0}`` (the components
``dh(c1 g1 + c2 ad_f g1) = -c2 S[:, 1]`` and ``dh(d1 g2 + d2 ad_f g2) = -d2 S[:, 2]``
must agree, S non-singular), so plants with unknown parameters pass it only with some
``r_i = 1``; the row structure the law needs holds for any psi when every ``r_i <= 2``.
"""

from __future__ import annotations

from typing import Any, TypeAlias

import numpy as np
import sympy as sp

from ..geometry import Analysis, is_generically_zero
from ..model import Plant
from ._adaptation import algorithm_two, require_parameters
from ._design import Design
from ._law import Namer, gains_for, linearization, tracking_law
from ._options import (
    SynthesisError,
    adaptation_options,
    check_unknown,
    raise_problems,
    spd_matrix,
)

__all__ = ["OPTIONS", "pole_placement"]

_METHOD = "pole_placement"
#: the options pole_placement takes (besides ``analysis``)
OPTIONS = ("poles", "coefficients", "gains", "Gamma", "Q2", "phat0")

Matrix: TypeAlias = sp.ImmutableMatrix


def _validate(
    model: Plant, Gamma: Any, Q2: Any, phat0: Any, unknown: dict[str, Any]
) -> tuple[list[str], dict[str, Any]]:
    problems = check_unknown(_METHOD, unknown, (*OPTIONS, "analysis"))
    out: dict[str, Any] = {}
    require_parameters(model, problems)
    out["Q2"] = spd_matrix("Q2", 1.0 if Q2 is None else Q2, model.n_states, problems)
    out.update(adaptation_options(Gamma, phat0, model, problems))
    return problems, out


def pole_placement(
    plant: Plant,
    *,
    poles: Any = None,
    coefficients: Any = None,
    gains: Any = None,
    Gamma: Any = None,
    Q2: Any = 1.0,
    phat0: Any = None,
    analysis: Analysis | None = None,
    **unknown: Any,
) -> Design:
    """Algorithm II, adaptive pole placement (Theorem 4.2.1); see the module docstring.

    Parameters
    ----------
    plant
        A plant of (total) relative degree n with one input satisfying the extended
        matching conditions (Assumption 4.2.1), or with two inputs (square, vector
        relative degree) satisfying Assumption 4.2.2; g independent of p (psi0 = 0).
    poles, coefficients, gains
        Exactly one: the poles of ``A2``, its polynomial coefficients, or ``A2``'s last
        row ``(a2_1, ..., a2_n)`` (convention of :func:`companion_gains`; Ex 4.2.4's
        ``d2 = -5, d1 = -20`` is ``gains = [-5, -20]``). Two outputs: one list per
        output (``gains=[[-2, -3], [-4]]``: A2 = blockdiag of the companion blocks),
        or one list for both when ``r_1 = r_2``.
    Gamma
        Required: ``Gamma > 0`` (q x q or a scalar times I); the law uses ``Gamma^{-1}``.
    Q2
        ``Q2 > 0`` of (4.2.6) (n x n, or a scalar times I; default I).
    phat0
        Initial estimates (default: the plant's true values).
    analysis
        ``analyze(plant)`` if already computed.
    **unknown
        Rejected: any other keyword is an :class:`OptionsError`.

    Returns
    -------
    Design
        ``method = "pole_placement"``; ``controller_states = (<p>_hat...)``;
        ``reference_symbols = (yd, yd_1, ..., yd_n)``; ``gain_symbols = (k_1, ..., k_n,
        Gammainv_1_1, ..., Gammainv_q_q, P2_1_1, P2_1_2, ..., P2_n_n)`` (k = A2's last row,
        P2 upper triangle); ``lyapunov = e^T P2 e + ptilde^T Gamma ptilde``;
        ``guard = beta_hat``; ``A1 = A2`` (numeric). Two outputs: ``yd1, yd1_1, ...,
        yd2, ...`` and ``k1_1, ..., k2_1, ...`` per output, ``guard = det S_hat``.

    Raises
    ------
    OptionsError
        Unknown keyword, Gamma missing, a matrix not SPD or of the wrong size,
        phat0 of the wrong size, invalid gains.
    SynthesisError
        Extended matching fails, relative degree below n, more than two inputs,
        psi0 != 0 (implicit law), or ``Y_p`` non-zero outside the last row of each
        output's block.

    Examples
    --------
    >>> from adaptrack import load_model
    >>> d = pole_placement(load_model("ex3_8_1"), gains=[-5, -20], Gamma=0.1, phat0=[2.0])
    >>> d.controller_rhs[0]
    Gammainv_1_1*(P2_1_1*(x1 - yd) + P2_1_2*(p_hat*sin(x2) - yd_1))*sin(x2)
    """
    if not isinstance(plant, Plant):
        raise TypeError(f"{_METHOD} expects a Plant; got {type(plant).__name__}")
    model = plant.design_model()
    problems, opt = _validate(model, Gamma, Q2, phat0, unknown)
    raise_problems(problems, _METHOD)
    lin = linearization(plant, analysis, _METHOD)
    name, n, q = model.name, lin.size, len(lin.estimates)
    m = model.n_inputs
    em = lin.analysis.extended_matching
    if not em.holds:
        which = (
            "the extended matching conditions (Assumption 4.2.1)"
            if m == 1
            else "the multi-input extended matching conditions (Assumption 4.2.2, (4.2.31))"
        )
        raise SynthesisError(
            f"{_METHOD}: {name} does not satisfy {which}: "
            f"{em.reason or 'check failed'}; use mrac() (Algorithm I)"
        )
    if not lin.full_degree:
        raise SynthesisError(
            f"{_METHOD}: {name} has relative degree {n} < n = {model.n_states}; "
            "Algorithm II needs full relative degree"
        )
    Yx, Yp = lin.Y_x, lin.Y_p
    in_u = sorted(str(s) for s in Yx.free_symbols & set(model.inputs))
    if in_u:
        raise SynthesisError(
            f"{_METHOD}: Y_x of {name} depends on the input ({', '.join(in_u)}: g depends on "
            "p, psi0 != 0), so k(x) contains u and the law (4.2.4) is implicit in u; "
            "adaptrack does not solve that case: use mrac()"
        )
    # rows l_i (0-based) that B selects: the last row of each output's block
    last = [int(v) - 1 for v in np.cumsum(lin.degrees)]
    variables = [*model.states, *lin.estimates]
    outside = [
        (i, j)
        for i in range(n)
        if i not in last
        for j in range(q)
        if not is_generically_zero(Yp[i, j], variables)
    ]
    if outside:
        i, j = outside[0]
        where = (
            "only yhat_n to depend on phat (Assumption 4.2.1)"
            if m == 1
            else "D = Y_p Gamma^{-1} Y_x^T to be non-zero only in the last row of each "
            f"output's block (rows {[r + 1 for r in last]}: only L_fhat^(r_i - 1) h_i may "
            "depend on phat; Assumption 4.2.2)"
        )
        raise SynthesisError(
            f"{_METHOD}: Y_p[{i + 1}, {j + 1}] = {Yp[i, j]} of {name} is not zero; "
            f"Algorithm II needs {where}"
        )

    per_output = gains_for(lin, _METHOD, poles=poles, coefficients=coefficients, gains=gains)
    namer = Namer(set(lin.taken))
    law = tracking_law(lin, per_output, namer)
    Gamma_num = opt["Gamma"]
    alg = algorithm_two(lin, law, namer, Gamma_num, opt["Q2"])
    default_phat = " phat0 defaulted to the true values." if phat0 is None else ""
    return Design.from_law(
        law,
        method=_METHOD,
        plant=lin.model,
        control=alg.control,
        controller_states=tuple(lin.estimates),
        controller_init=tuple(float(v) for v in opt["phat0"]),
        gain_symbols=alg.gain_symbols,
        gain_values=alg.gain_values,
        controller_rhs=alg.phat_dot,
        lyapunov=alg.lyapunov,
        estimate_slice=(0, q),
        adaptation=alg.adaptation,
        options={
            "gains": [k.tolist() for k in law.gains],  # A2's last row
            "Gamma": Gamma_num.tolist(),
            "Q2": opt["Q2"].tolist(),
            "P2": alg.P2.tolist(),
            "phat0": opt["phat0"].tolist(),
        },
        description=(
            (
                "Algorithm II (adaptive pole placement, Theorem 4.2.1): k_j(x) = a2_j + "
                "(D P2)_(n,j), "
                if m == 1
                else "Algorithm II, two inputs (Theorem 4.2.2): K_i,j(x) = A2[l_i,j] + "
                "(D P2)[l_i,j] for the last row l_i of each output's block, "
                "u = S_hat^{-1}(v - alpha_hat), "
            )
            + "phat' = Gamma^{-1} Y_x^T P2 e, e' = A2 e + Y_x ptilde, "
            "V' = -e^T Q2 e. P2 depends on A2 and Q2: re-solve it when they change."
            + alg.gamma_note
            + default_phat
        ),
    )
