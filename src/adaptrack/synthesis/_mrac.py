r"""Algorithm I: state-space model reference adaptive control (Ch. 3, §3.4-3.7).

Control law (3.3.11) / (3.5.1) with the estimates phat, e = yhat(x, phat) - Y_d
(3.3.18), and, from the error model ((3.3.20), docs/errata.md section L)

    e' = A1 e + Y_x ptilde + Y_p ptilde',  ptilde = p - phat,  ptilde' = -phat'    (3.3.20)
    Y_x = (d yhat/dx)(psi + sum_j psi0_j u_j),  Y_p = -(d yhat/d phat)  (3.3.13)-(3.3.14), (3.7.10)

the adaptive law of Theorems 3.4.1/3.4.2 (signs corrected, docs/errata.md L4):

    phat' = + Gamma^{-1} Y_x^T P1^{-1} e                                   (3.4.2)
    P1'   = P1 A1^T + A1 P1 + Q1,   P1(0) = P0 > 0                          (3.4.3)
    Q1    = (a0 + 1) I + D D^T,     D = Y_p Gamma^{-1} Y_x^T                (3.4.4), (3.4.1)

State of the controller. P1 itself, as (3.4.3) has it (row-major, n x n; the
expressions read its upper triangle). The law needs ``w = P1^{-1} e``; it is written
as the symbolic LDL^T solve of ``P1 w = e`` (SymPy ``LDLsolve``: after CSE about 70
operations for n = 4, no pivoting, stable because P1 is symmetric positive definite),
never as an explicit inverse. (Until adaptrack 0.1 the state was ``Pinv = P1^{-1}``
with ``Pinv' = -(A1^T Pinv + Pinv A1 + Pinv Q1 Pinv)``: the same solution, but its
quadratic term made the step control take ~1.5 times as many steps on Ex 6.3.1.)

Lyapunov function (Theorem 3.4.1 proof; (3.4.23) with ptilde for phat, erratum 5),
with ``Pinv = P1^{-1}`` and ``Pinv' = -Pinv P1' Pinv`` (from ``P1 Pinv = I``):

    V = e^T Pinv e + ptilde^T Gamma ptilde = e^T w + ptilde^T Gamma ptilde.

With phat' from (3.4.2), ``Y_p ptilde' = -Y_p Gamma^{-1} Y_x^T Pinv e = -D Pinv e``, so
``e' = (A1 - D Pinv) e + Y_x ptilde`` (3.4.5), and

    V' = 2 e^T Pinv e' + e^T Pinv' e + 2 ptilde^T Gamma ptilde'
       = e^T [Pinv A1 + A1^T Pinv - Pinv (D + D^T) Pinv] e + 2 e^T Pinv Y_x ptilde
         - e^T [A1^T Pinv + Pinv A1 + Pinv Q1 Pinv] e - 2 ptilde^T Y_x^T Pinv e
       = -e^T Pinv (D + D^T + Q1) Pinv e
       = -e^T Pinv (a0 I + (I + D)(I + D)^T) Pinv e  <= 0.

The cross terms cancel only with the plus sign of phat' (the thesis's minus
sign in (3.4.2) would double them).

Variants
--------
``"theorem_3_4_1"`` (default) the law above (Theorems 3.4.1/3.4.2).
``"corollary_3_4_1"`` ``Y_p = 0`` (yhat independent of phat), ``Q1 = (a0 + 1) I``
    (3.4.20)-(3.4.21); ``V' = -(a0 + 1) |Pinv e|^2`` (3.4.24). Refused when Y_p != 0.
``"corollary_3_4_2"`` constant ``P`` with ``P A1 + A1^T P = -Q`` (3.4.26), law
    ``phat' = Gamma^{-1} Y_x^T P e`` (3.4.25, sign corrected), ``V = e^T P e +
    ptilde^T Gamma ptilde``, ``V' = -e^T Q e``. Refused when Y_p != 0. The entries
    of P (upper triangle) are runtime constants ``P_i_j`` solved for the chosen
    gains: a batch that changes the gains k must re-solve P.
``"theorem_3_6_1"`` ``Q1 = T S T^T`` with ``D + D^T = T Lambda T^T`` (T orthogonal)
    and S diagonal with ``S + Lambda > 0`` (3.6.1)-(3.6.3). adaptrack takes
    ``S = s I``, ``s = a0 + ||D + D^T||_F``: it is positive definite, and
    ``S + Lambda >= a0 I > 0`` because every eigenvalue of ``D + D^T`` is bounded
    by its Frobenius norm. Then ``Q1 = s I`` needs no eigen-decomposition and
    ``V' = -e^T Pinv (s I + D + D^T) Pinv e <= -a0 |Pinv e|^2`` (3.6.5).

Regulation (3.4.17)-(3.4.18) is the same Design driven by the reference ``constant(0)``.
Several inputs (§3.7, (3.7.10)-(3.7.16)): ``u = S_hat^{-1}(v - alpha_hat)``, e stacked
per output, A1 block diagonal, Y_x with ``sum_j psi0_j u_j``; the same law.
"""

from __future__ import annotations

from typing import Any, TypeAlias

import sympy as sp

from ..geometry import Analysis, is_generically_zero
from ..model import Plant
from ._adaptation import (
    algorithm_one,
    gain_matrix,
    gamma_inverse,
    parameter_error,
    require_parameters,
    theorem_3_4_1_Q1,
)
from ._design import Adaptation, Design
from ._law import Namer, gains_for, linearization, parameter_energy, tracking_law
from ._options import (
    SynthesisError,
    adaptation_options,
    check_unknown,
    positive_scalar,
    raise_problems,
    spd_matrix,
)
from ._reference_model import lyapunov_solution

__all__ = ["OPTIONS", "VARIANTS", "mrac"]

VARIANTS = ("theorem_3_4_1", "corollary_3_4_1", "corollary_3_4_2", "theorem_3_6_1")
#: the options mrac takes (besides ``analysis``)
OPTIONS = ("poles", "coefficients", "gains", "Gamma", "P0", "a0", "Q", "phat0", "variant")

Matrix: TypeAlias = sp.ImmutableMatrix


def _validate(
    model: Plant,
    variant: Any,
    Gamma: Any,
    P0: Any,
    a0: Any,
    Q: Any,
    phat0: Any,
    unknown: dict[str, Any],
) -> tuple[list[str], dict[str, Any]]:
    problems = check_unknown("mrac", unknown, (*OPTIONS, "analysis"))
    n = model.n_states
    out: dict[str, Any] = {}
    if variant not in VARIANTS:
        problems.append(f"unknown variant {variant!r} (allowed: {', '.join(VARIANTS)})")
    require_parameters(model, problems)
    if variant == "corollary_3_4_2":
        for name, value in (("P0", P0), ("a0", a0)):
            if value is not None:
                problems.append(
                    f"option {name!r} is not used by variant corollary_3_4_2 "
                    "(constant P from the Lyapunov equation); remove it"
                )
        out["Q"] = spd_matrix("Q", 1.0 if Q is None else Q, n, problems)
    else:
        if Q is not None:
            problems.append(f"option 'Q' applies only to variant corollary_3_4_2, not {variant}")
        if P0 is None:
            problems.append("option 'P0' is required: P1(0) > 0, n x n or a scalar times I")
        else:
            out["P0"] = spd_matrix("P0", P0, n, problems)
        out["a0"] = positive_scalar("a0", 1.0 if a0 is None else a0, problems)
    out.update(adaptation_options(Gamma, phat0, model, problems))
    return problems, out


def mrac(
    plant: Plant,
    *,
    poles: Any = None,
    coefficients: Any = None,
    gains: Any = None,
    Gamma: Any = None,
    P0: Any = None,
    a0: Any = None,
    Q: Any = None,
    phat0: Any = None,
    variant: str = "theorem_3_4_1",
    analysis: Analysis | None = None,
    **unknown: Any,
) -> Design:
    """Algorithm I, state-space MRAC (Theorems 3.4.1/3.4.2, 3.6.1, 3.7.1); see the module doc.

    Parameters
    ----------
    plant
        A plant of total relative degree n (no zero dynamics; Ch. 5 covers r < n)
        with at most two inputs (one with a fast subsystem: its mu = 0 model).
    poles, coefficients, gains
        Exactly one: the reference-model poles (3.3.2), the polynomial
        coefficients, or ``(k_1, ..., k_n)`` (convention of :func:`companion_gains`).
    Gamma
        Required: adaptation matrix ``Gamma > 0`` (q x q, or a scalar times I); the
        law uses ``Gamma^{-1}`` (Ex 3.8.1: ``Gamma = 0.1``).
    P0
        Required except for ``corollary_3_4_2``: ``P1(0) > 0`` (n x n, or a scalar
        times I). ``P1(0) = P0`` (the state is P1).
    a0
        ``a0 > 0`` of (3.4.4) (default 1).
    Q
        Only for ``corollary_3_4_2``: ``Q > 0`` of (3.4.26) (default I).
    phat0
        Initial estimates (default: the plant's true values; pass them to see adaptation).
    variant
        One of ``VARIANTS`` (module docstring).
    analysis
        ``analyze(plant)`` if already computed.
    **unknown
        Rejected: any other keyword is an :class:`OptionsError`.

    Returns
    -------
    Design
        Layout (names get a trailing ``_`` on a clash with the plant's):
        ``controller_states = (<p>_hat..., P1_1_1, P1_1_2, ..., P1_n_n)`` (phat,
        then ``P1`` row-major; the expressions read the upper triangle);
        ``reference_symbols = (yd, yd_1, ..., yd_n)`` (``yd{i}, yd{i}_1, ...`` per output);
        ``gain_symbols = (k_1, ..., k_n, a0, Gammainv_1_1, ..., Gammainv_q_q)``
        (corollary_3_4_2: ``k..., Gammainv..., P_1_1, P_1_2, ..., P_n_n`` upper triangle);
        ``controller_rhs`` depends on the applied u through Y_x (pass the saturated u);
        ``lyapunov`` = V; ``guard`` = beta_hat(x, phat) or det S_hat; ``estimate_slice = (0, q)``.

    Raises
    ------
    OptionsError
        Unknown keyword or variant, Gamma or P0 missing, a matrix not SPD or of the
        wrong size, a0 <= 0, phat0 of the wrong size, invalid gains, an option the
        variant does not use.
    SynthesisError
        Relative degree undefined or below n, more than two inputs, or a
        corollary variant on a plant with ``Y_p != 0``.

    Examples
    --------
    >>> from adaptrack import load_model
    >>> d = mrac(load_model("ex3_8_1"), gains=[-100, -50], Gamma=0.1, P0=1.0, phat0=[2.0])
    >>> [str(s) for s in d.controller_states]
    ['p_hat', 'P1_1_1', 'P1_1_2', 'P1_2_1', 'P1_2_2']
    >>> d.controller_rhs[4]  # P1' = P1 A1^T + A1 P1 + Q1, entry (2, 2): D D^T = Gi^2 sin^4
    Gammainv_1_1**2*sin(x2)**4 + 2*P1_1_2*k_1 + 2*P1_2_2*k_2 + a0 + 1
    >>> d.gain_values
    (-100.0, -50.0, 1.0, 10.0)
    """
    if not isinstance(plant, Plant):
        raise TypeError(f"mrac expects a Plant; got {type(plant).__name__}")
    model = plant.design_model()
    problems, opt = _validate(model, variant, Gamma, P0, a0, Q, phat0, unknown)
    raise_problems(problems, "mrac")
    lin = linearization(plant, analysis, "mrac")
    n, q = lin.size, len(lin.estimates)
    if not lin.full_degree:
        raise SynthesisError(
            f"mrac: {model.name} has total relative degree {lin.size} < n = {model.n_states}; "
            "Algorithm I needs full relative degree (the input-output Algorithm III of Ch. 5 "
            "handles zero dynamics)"
        )
    corollary = variant in ("corollary_3_4_1", "corollary_3_4_2")
    if corollary:
        variables = [*model.states, *lin.estimates]
        nonzero = [
            (i, j)
            for i in range(n)
            for j in range(q)
            if not is_generically_zero(lin.Y_p[i, j], variables)
        ]
        if nonzero:
            i, j = nonzero[0]
            raise SynthesisError(
                f"mrac: variant {variant} assumes Y_p = 0 (yhat independent of phat), but "
                f"Y_p[{i + 1}, {j + 1}] = {lin.Y_p[i, j]} for {model.name}; "
                "use variant='theorem_3_4_1'"
            )
    per_output = gains_for(lin, "mrac", poles=poles, coefficients=coefficients, gains=gains)
    namer = Namer(set(lin.taken))
    law = tracking_law(lin, per_output, namer)
    e, Yx, Yp, A1 = law.error, lin.Y_x, lin.Y_p, law.A1_symbolic
    a0_sym = None if variant == "corollary_3_4_2" else namer("a0")
    Gamma_num = opt["Gamma"]
    gi = gamma_inverse(namer, Gamma_num)
    Gi = gi.matrix
    gamma_term, gamma_note = parameter_energy(parameter_error(lin), Gi, Gamma_num)
    gain_syms = [*law.gain_symbols, *([a0_sym] if a0_sym is not None else []), *gi.symbols]
    gain_vals = [*law.gain_values, *([opt["a0"]] if a0_sym is not None else []), *gi.values]
    options: dict[str, Any] = {
        "variant": variant,
        "gains": [k.tolist() for k in law.gains],
        "Gamma": Gamma_num.tolist(),
        "phat0": opt["phat0"].tolist(),
    }

    if variant == "corollary_3_4_2":
        p = gain_matrix(namer, "P", lyapunov_solution(law.A1, opt["Q"]), upper=True)
        gain_syms += p.symbols
        gain_vals += p.values
        rhs = Gi * (Yx.T * (p.matrix * e))
        V = (e.T * p.matrix * e)[0] + gamma_term
        states, init = tuple(lin.estimates), tuple(float(v) for v in opt["phat0"])
        options["Q"] = opt["Q"].tolist()
        text = (
            "Corollary 3.4.2: constant P (P A1 + A1^T P = -Q), phat' = Gamma^{-1} Y_x^T P e; "
            "V' = -e^T Q e. P depends on the gains: re-solve it when k changes."
        )
    else:
        assert a0_sym is not None
        if variant == "theorem_3_6_1":
            # ||D + D^T||_F^2 = 2 tr(D D^T) + 2 tr(D^2), with D = Y_p Gi Y_x^T written
            # through q x q products: tr(D D^T) = tr(Y_p^T Y_p Gi Y_x^T Y_x Gi^T),
            # tr(D^2) = tr(C Gi C Gi), C = Y_x^T Y_p (far smaller than the n x n D).
            C = Yx.T * Yp
            frob2 = (
                2 * ((Yp.T * Yp) * Gi * (Yx.T * Yx) * Gi.T).trace() + 2 * (C * Gi * C * Gi).trace()
            )
            s = a0_sym + sp.sqrt(frob2)
            Q1 = Matrix(s * sp.eye(n))
            text = (
                "Theorem 3.6.1 with Q1 = s I, s = a0 + ||D + D^T||_F: "
                "V' = -e^T Pinv (s I + D + D^T) Pinv e <= -a0 |Pinv e|^2."
            )
        elif variant == "corollary_3_4_1":
            Q1 = Matrix((a0_sym + 1) * sp.eye(n))
            text = "Corollary 3.4.1 (Y_p = 0): Q1 = (a0 + 1) I, V' = -(a0 + 1) |Pinv e|^2."
        else:
            Q1 = theorem_3_4_1_Q1(a0_sym, Yx, Yp, Gi)
            text = (
                "Theorem 3.4.1: Q1 = (a0 + 1) I + D D^T, "
                "V' = -e^T Pinv (a0 I + (I + D)(I + D)^T) Pinv e <= 0."
            )
        alg = algorithm_one(namer, e, Yx, A1, Gi, Q1, opt["P0"])
        rhs = Matrix([*alg.phat_dot, *alg.P1_dot])
        V = alg.e_weight + gamma_term
        states = (*lin.estimates, *alg.P1_states)
        init = (*(float(v) for v in opt["phat0"]), *alg.P1_init)
        options.update(P0=opt["P0"].tolist(), a0=opt["a0"])
    default_phat = " phat0 defaulted to the true values." if phat0 is None else ""
    return Design.from_law(
        law,
        method="mrac",
        plant=lin.model,
        controller_states=tuple(states),
        controller_init=tuple(init),
        gain_symbols=tuple(gain_syms),
        gain_values=tuple(gain_vals),
        controller_rhs=Matrix(rhs),
        lyapunov=V,
        estimate_slice=(0, q),
        adaptation=Adaptation(matrix=Gi, metric="inverse"),
        options=options,
        description=(
            "Algorithm I (state-space MRAC), phat' = Gamma^{-1} Y_x^T P1^{-1} e "
            "(P1 the state; P1^{-1} e by a symbolic LDL^T solve), Pinv = P1^{-1}. "
            + text
            + gamma_note
            + default_phat
        ),
    )
