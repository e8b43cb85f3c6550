r"""Algorithm III: input-output adaptive control with zero dynamics (Ch. 5, SISO and MIMO).

Algorithm A of section 5.3 (Theorem 5.3.1). The plant has relative degree
r < n; the analysis supplies ``zhat1 = (h, L_fhat h, ..., L_fhat^(r-1) h)``
(5.3.2)-(5.3.4) (``lin.yhat``, length r), the complementary coordinates
``z2 = T_(r+1..n)(x)`` with ``L_g z2 = 0`` (5.3.3) and the r-row regressors
``Z_x = (d zhat1/dx)(psi + psi0 u)``, ``Z_p = -(d zhat1/d phat)``. With the
control (5.3.7)-(5.3.8) in adaptrack's gain convention (docs/errata.md L1),

    e = zhat1 - Y_d,  v = y_d^(r) + k_1 e_1 + ... + k_r e_r,  u = (v - alpha_hat) / beta_hat,

the r-dimensional error model is (5.3.11), exactly Algorithm I's (3.3.20):

    e' = A1 e + Z_x ptilde + Z_p ptilde',        z2' = Psi_1(e, z2)            (5.3.11)

since ``L_ghat zhat1_i = 0`` for i < r (the derivation of the error model in
docs/errata.md section L uses only the first r rows). Algorithm A (5.3.12) is the law of
Algorithm I on it (sign of erratum L4: (5.3.12c) is written for ptilde, so phat' has the plus sign):

    phat' = + Gamma^{-1} Z_x^T P1^{-1} e                                     (5.3.12c)
    P1'   = P1 A1^T + A1 P1 + Q1,  Q1 = (a0 + 1) I + D D^T,  D = Z_p Gamma^{-1} Z_x^T

The controller state is P1 itself (r x r, row-major), exactly as in :mod:`._mrac`: the
same function (``_adaptation.algorithm_one``) builds both laws, ``P1^{-1} e`` is the
symbolic LDL^T solve of ``P1 w = e`` and ``P1(0) = P0``. (Earlier versions of adaptrack
stored ``Pinv = P1^{-1}`` with ``Pinv' = -(A1^T Pinv + Pinv A1 + Pinv Q1 Pinv)``:
the same solution, with more step-size rejections.) Below, ``Pinv = P1^{-1}``, which
obeys ``Pinv' = -Pinv P1' Pinv`` (from ``P1 Pinv = I``).

Lyapunov function (the e-part of (5.3.16), with ptilde^T Gamma ptilde, erratum 16)

    V = e^T Pinv e + ptilde^T Gamma ptilde = e^T w + ptilde^T Gamma ptilde.

With phat' above, ``Z_p ptilde' = -D Pinv e``, so ``e' = (A1 - D Pinv) e + Z_x ptilde``
(5.3.12a) and, term by term as in Algorithm I,

    V' = 2 e^T Pinv e' + e^T Pinv' e - 2 ptilde^T Gamma phat'
       = e^T [Pinv A1 + A1^T Pinv - Pinv (D + D^T) Pinv] e + 2 e^T Pinv Z_x ptilde
         - e^T [A1^T Pinv + Pinv A1 + Pinv Q1 Pinv] e - 2 ptilde^T Z_x^T Pinv e
       = -e^T Pinv (a0 I + (I + D)(I + D)^T) Pinv e  <= 0.

This V does not contain z2: boundedness of z2 is the part of Theorem 5.3.1 that
needs exponentially stable zero dynamics (the converse-Lyapunov term c1 V2(z2)
of (5.3.16) has no closed form in general), so the method refuses a plant whose
zero dynamics are not exponentially stable at the operating point.

Option ``zero_dynamics_feedback`` (Ex 5.6.1, (5.6.11)-(5.6.17), docs/errata.md L15)
-----------------------------------------------------------------------------------
The printed controller of Ex 5.6.1 also feeds back z2 = x3 (k3 = -8) and adapts
with the full 3 x 3 closed-loop matrix. adaptrack implements it when the
complementary dynamics of the TRUE plant are linear with constant coefficients
and free of p, phat and u:

    z2' = A21 zhat1 + A22 z2        (checked symbolically; else SynthesisError)

Then a reference filter ``z2d' = A21 Y_d + A22 z2d`` (controller state, z2d(0) = 0;
identically 0 for regulation) and the augmented error ``E = (e, z2 - z2d)``
(length n) give, with ``v = y_d^(r) + k^T e + k_z^T (z2 - z2d)``,

    E' = Ac E + [Z_x; 0] ptilde + [Z_p; 0] ptilde',
    Ac = [[A1 + b_r k_z-columns], [A21, A22]]   (n x n, must be Hurwitz)

(rows 1..r from (5.3.11) plus ``b k_z^T (z2 - z2d)``; rows r+1..n by subtracting
the filter). That is Algorithm I's error model on E, so the same law with
P1 (and ``Pinv``) n x n, ``Z_x, Z_p`` padded with zero rows, ``D = [Z_p;0] Gamma^{-1} [Z_x;0]^T``
and ``Q1 = (a0 + 1) I + D D^T`` gives ``V = E^T Pinv E + ptilde^T Gamma ptilde`` with

    V' = -E^T Pinv (a0 I + (I + D)(I + D)^T) Pinv E <= 0,

the derivation above with e -> E and A1 -> Ac. Here V bounds z2 too. For Ex 5.6.1
(x3' = x1 - 4 x3): A21 = (1, 0), A22 = -4, and k = (-52, -14), k_z = -8 give
``det(sI - Ac) = (s + 6)^3`` (5.6.14).

Option ``variant = "B"`` (Theorem 5.3.2, (5.3.20)-(5.3.23))
-----------------------------------------------------------
The pole-placement law of Algorithm II on the r-dimensional error, under the extended
matching condition for that error (only ``zhat1_r`` depends on phat): state-dependent
gains ``k_j(x) = a2_j + (D P2)_(r, j)``, ``phat' = Gamma^{-1} Z_x^T P2 e`` with
``P2 A2 + A2^T P2 = -Q2``, ``e' = A2 e + Z_x ptilde`` and ``V' = -e^T Q2 e``; derivation
and errata Z1, Z2 in :mod:`._input_output_b`. SISO only; no P0, a0 or
``zero_dynamics_feedback`` (refused when given).

MIMO (sections 5.4-5.5, (5.5.1)-(5.5.8), Theorem 5.5.1)
-------------------------------------------------------
For a square plant with m = 2 inputs and vector relative degree (r_1, r_2), R = r_1 + r_2
< n, the analysis layer gives ``zhat1`` stacked per output (5.5.2) (``lin.yhat``, R
entries), ``alpha_hat = (L_fhat^(r_i) h_i)_i``, the estimated decoupling matrix
``S_hat(x, phat)`` (5.4.4) (``lin.beta_hat``), the R-row regressors ``Z_xm, Z_pm`` (5.5.6)
and the complementary coordinates z2 (``normal_form.z2``, n - R functions with
``L_(g_j) z2 = 0`` for every input column, chosen among the states or given in the model
file). The control (5.5.4) ``u = S_hat^{-1} (v - alpha_hat)``, ``v_i = y_(d,i)^(r_i) +
k_i^T e_i``, gives the error model (5.5.5) in the form (5.3.11) with the block companion
``A1 = diag(A1_1, A1_2)`` (R x R): every ``zhat1`` coordinate that is not the last of its
block has ``L_ghat = 0``, and the last ones obey ``zhat1' = alpha_hat + S_hat u +
Z_xm ptilde + Z_pm ptilde'`` by the same computation as (3.3.12). Hence the law (5.5.8) is
Algorithm A above with P1 R x R, ``D_m = Z_pm Gamma^{-1} Z_xm^T`` and
``Q_m = (a0 + 1) I + D_m D_m^T`` (the thesis leaves Q_m undefined; this is (5.3.12e)), and
the same V and V' hold, with e of length R. The Design's guard is ``det S_hat``: a run
stops with status SINGULAR where it reaches ``guard_min``. The zero dynamics (5.4.10)
must be exponentially stable at the operating point (else SynthesisError); the
zero-dynamics states and ``z2' = Psi(0, z2)`` are named in the Design's description and
``options["zero_dynamics"]``. Local exponential stability does not bound z2 globally: a run
whose z2 escapes stops on the simulator's state bound (status STATE_BOUND).
``zero_dynamics_feedback`` and variant B are SISO only.

Option ``variant`` is the keyword :func:`mrac` uses for its theorems: ``"A"`` (default)
or ``"B"``. The Design records it as ``options["variant"]`` and the z2 coordinates as
``Design.zero_dynamics`` (a run that stops on the state bound names them).
"""

from __future__ import annotations

from typing import Any, TypeAlias

import numpy as np
import sympy as sp

from ..geometry import Analysis, is_generically_zero
from ..model import Plant
from ._adaptation import (
    algorithm_one,
    gamma_inverse,
    parameter_error,
    require_parameters,
    theorem_3_4_1_Q1,
)
from ._design import Adaptation, Design
from ._input_output_b import algorithm_b, check_matching
from ._law import (
    Linearization,
    Namer,
    exact_number,
    gains_for,
    linearization,
    parameter_energy,
    tracking_law,
)
from ._options import (
    OptionsError,
    SynthesisError,
    check_unknown,
    finite_vector,
    positive_scalar,
    raise_problems,
    spd_matrix,
)

__all__ = ["OPTIONS", "VARIANTS", "input_output"]

_METHOD = "input_output"
#: Algorithm A (Theorem 5.3.1 / 5.5.1, (5.3.12)) and Algorithm B (Theorem 5.3.2)
VARIANTS = ("A", "B")
#: the options input_output takes (besides ``analysis``)
OPTIONS = (
    "poles",
    "coefficients",
    "gains",
    "Gamma",
    "P0",
    "a0",
    "phat0",
    "zero_dynamics_feedback",
    "variant",
    "Q2",
)
# random points used to fit A21, A22 of the option (then verified symbolically)
_FIT_SEED = 5061

Matrix: TypeAlias = sp.ImmutableMatrix


def _linear_complement(lin: Linearization, z2: tuple[sp.Expr, ...]) -> tuple[Matrix, Matrix]:
    """``(A21, A22)`` with ``z2' = A21 zhat1 + A22 z2`` identically, or SynthesisError."""
    model = lin.model
    consts = {s: exact_number(v) for s, v in model.constants}
    X = Matrix(list(model.states))
    Z2 = Matrix(list(z2)).xreplace(consts)
    F = Matrix(list(model.rhs)).xreplace(consts)
    psi = (Z2.jacobian(X) * F).applyfunc(sp.expand)
    basis = [*lin.yhat, *Z2]
    variables = [*model.states, *model.inputs, *model.parameter_symbols, *lin.estimates]
    rng = np.random.default_rng(_FIT_SEED)
    nb = len(basis)
    pts = [
        dict(zip(variables, rng.uniform(-1.5, 1.5, len(variables)), strict=True))
        for _ in range(3 * nb + 6)
    ]
    B = np.array([[float(b.xreplace(pt)) for b in basis] for pt in pts])
    rows = []
    for i in range(len(z2)):
        target = np.array([float(psi[i].xreplace(pt)) for pt in pts])
        coef = np.linalg.lstsq(B, target, rcond=None)[0]
        exact = [sp.nsimplify(round(float(c), 9), rational=True) for c in coef]
        residual = psi[i] - sum(c * b for c, b in zip(exact, basis, strict=True))
        if not is_generically_zero(residual, variables):
            raise SynthesisError(
                f"{_METHOD}: zero_dynamics_feedback needs z2' = A21 zhat1 + A22 z2 with "
                f"constant A21, A22 (free of p, phat and u); for {model.name}, "
                f"{z2[i]}' = {psi[i]} is not of that form"
            )
        rows.append(exact)
    A = Matrix(rows)
    r = len(lin.yhat)
    return A[:, :r], A[:, r:]


def _zero_dynamics_summary(nf: Any) -> tuple[str, dict[str, Any]]:
    """A sentence and a JSON-ready record of z2, the zero-dynamics states and Psi(0, z2)."""
    eig = [complex(z) for z in nf.eigenvalues]
    record: dict[str, Any] = {
        "z2": [str(e) for e in nf.z2],
        "states": [str(s) for s in nf.zero_dynamics_states],
        "dynamics": [str(e) for e in nf.zero_dynamics],
        "eigenvalues": [[z.real, z.imag] for z in eig],
    }
    text = f"zero-dynamics states z2 = ({', '.join(record['z2'])})"
    if nf.zero_dynamics:
        pairs = ", ".join(
            f"{s}' = {e}" for s, e in zip(record["states"], record["dynamics"], strict=True)
        )
        text += f" with zero dynamics z2' = Psi(0, z2): {pairs} (true parameters)"
    text += f", linearized eigenvalues {', '.join(f'{z:.4g}' for z in eig) or '?'}"
    return text, record


def input_output(
    plant: Plant,
    *,
    poles: Any = None,
    coefficients: Any = None,
    gains: Any = None,
    Gamma: Any = None,
    P0: Any = None,
    a0: Any = None,
    phat0: Any = None,
    zero_dynamics_feedback: Any = None,
    variant: Any = "A",
    Q2: Any = None,
    analysis: Analysis | None = None,
    **unknown: Any,
) -> Design:
    """Algorithm III: Algorithm A (Theorem 5.3.1, SISO; Theorem 5.5.1, MIMO) or B (5.3.2).

    See the module doc.

    Parameters
    ----------
    plant
        SISO plant of relative degree r < n, or square 2-input plant of vector relative
        degree (r_1, r_2) with r_1 + r_2 < n, with exponentially stable zero dynamics.
    poles, coefficients, gains
        Exactly one, for the r-dimensional error (convention of :func:`companion_gains`;
        one list per output for MIMO). With ``algorithm="B"`` they give ``A2``.
    Gamma
        Required: ``Gamma > 0`` (q x q or a scalar times I); the law uses ``Gamma^{-1}``.
    P0
        Required for variant A: ``P1(0) > 0``, r x r (n x n with
        ``zero_dynamics_feedback``), or a scalar times I. ``P1(0) = P0`` (the state is P1).
    a0
        ``a0 > 0`` of (5.3.12e) (default 1).
    phat0
        Initial estimates (default: the true values).
    zero_dynamics_feedback
        Optional gains ``k_z`` (n - r numbers) on ``z2 - z2d`` (module doc); needs
        linear complementary dynamics and a Hurwitz ``Ac``.
    variant
        Which theorem: ``"A"`` (default; Algorithm A, Theorem 5.3.1 / 5.5.1, (5.3.12) /
        (5.5.8)) or ``"B"`` (Algorithm B, Theorem 5.3.2, (5.3.20)-(5.3.23), SISO, extended
        matching for the r-dimensional error); the keyword ``mrac`` uses for its theorems.
    Q2
        Variant B only: ``Q2 > 0`` (r x r or a scalar times I; default I) of
        ``P2 A2 + A2^T P2 = -Q2``.
    analysis
        ``analyze(plant)`` if already computed.
    **unknown
        Rejected: any other keyword is an :class:`OptionsError`.

    Returns
    -------
    Design
        Algorithm B: as :func:`pole_placement`'s layout (states ``<p>_hat...``, gains
        ``k_1..k_r, Gammainv_.., P2_i_j`` upper triangle, ``V = e^T P2 e + ptilde^T Gamma
        ptilde``, ``A1 = A2``). Algorithm A: ``method = "input_output"``;
        ``controller_states = (<p>_hat..., P1_1_1, ...,
        P1_N_N[, z2d_1, ...])`` with N = r (N = n and the filter with the option);
        ``gain_symbols = (k_1, ..., k_r[, kz_1, ...], a0, Gammainv_1_1, ...)``;
        ``error`` = e (r) or E = (e, z2 - z2d) (n); ``A1`` = A1 or Ac;
        ``lyapunov`` = V; ``estimate_slice = (0, q)``.

    Raises
    ------
    OptionsError
        Unknown keyword, Gamma or P0 missing or invalid, a0 <= 0, invalid gains,
        ``zero_dynamics_feedback`` of the wrong length or with a non-Hurwitz Ac,
        ``variant`` not "A"/"B", Q2 with A, or P0/a0/zero_dynamics_feedback with B.
    SynthesisError
        Relative degree undefined, r = n (use mrac), more than two inputs, zero
        dynamics not exponentially stable, (option) nonlinear z2 dynamics, variant B
        or zero_dynamics_feedback with several inputs, variant B without the extended
        matching condition for the r-dimensional error or with Z_x depending on u.

    Examples
    --------
    >>> from adaptrack import load_model
    >>> d = input_output(load_model("ex5_6_1"), poles=[-6, -6], Gamma=0.1, P0=10.0,
    ...                  phat0=[0.5])
    >>> [str(s) for s in d.controller_states]
    ['p_hat', 'P1_1_1', 'P1_1_2', 'P1_2_1', 'P1_2_2']
    >>> d.gain_values
    (-36.0, -12.0, 1.0, 10.0)
    """
    if not isinstance(plant, Plant):
        raise TypeError(f"{_METHOD} expects a Plant; got {type(plant).__name__}")
    model = plant.design_model()
    n, q = model.n_states, model.n_parameters
    problems = check_unknown(_METHOD, unknown, (*OPTIONS, "analysis"))
    alg = variant
    if alg not in VARIANTS:
        problems.append(
            f"unknown variant {variant!r} (allowed: 'A', Theorem 5.3.1, (5.3.12); "
            "'B', Theorem 5.3.2, (5.3.20)-(5.3.23))"
        )
    require_parameters(model, problems)
    if Gamma is None:
        problems.append("option 'Gamma' is required: the adaptation gain, q x q SPD or a scalar")
    if alg == "B":
        for name, value in (
            ("P0", P0),
            ("a0", a0),
            ("zero_dynamics_feedback", zero_dynamics_feedback),
        ):
            if value is not None:
                problems.append(
                    f"option '{name}' is not used by variant 'B' (P2 is fixed by "
                    f"P2 A2 + A2^T P2 = -Q2); got {value!r}"
                )
    else:
        if P0 is None:
            problems.append("option 'P0' is required: P1(0) > 0, a matrix or a scalar times I")
        if Q2 is not None:
            problems.append(f"option 'Q2' is used only by variant 'B'; got {Q2!r}")
    a0v = positive_scalar("a0", 1.0 if a0 is None else a0, problems)
    raise_problems(problems, _METHOD)

    lin = linearization(plant, analysis, _METHOD)
    m = model.n_inputs
    if m != 1 and (alg == "B" or zero_dynamics_feedback is not None):
        what = "variant 'B'" if alg == "B" else "zero_dynamics_feedback"
        raise SynthesisError(
            f"{_METHOD}: {model.name} has {m} inputs; {what} is implemented for SISO "
            "plants only (section 5.3); the MIMO version (section 5.5) is variant 'A'"
        )
    r = lin.size
    if lin.full_degree:
        raise SynthesisError(
            f"{_METHOD}: {model.name} has relative degree r = n = {n}: there are no zero "
            "dynamics; use mrac (Algorithm I)"
        )
    nf = lin.analysis.normal_form
    if nf is None or nf.exponentially_stable is not True:
        eig = ", ".join(f"{complex(z):.4g}" for z in (nf.eigenvalues if nf else ()))
        raise SynthesisError(
            f"{_METHOD}: the zero dynamics of {model.name} are not exponentially stable "
            f"(minimum_phase = {lin.analysis.minimum_phase}; linearized zero-dynamics "
            f"eigenvalues: {eig or 'unavailable'}"
            + (f"; {nf.reason}" if nf is not None and nf.reason else "")
            + "); Theorem 5.3.1 (A3) needs them"
        )
    nz = n - r
    use_zdf = zero_dynamics_feedback is not None
    N = n if use_zdf else r
    problems = []
    Q2m = P0m = None
    if alg == "B":
        Q2m = spd_matrix("Q2", 1.0 if Q2 is None else Q2, r, problems)
    else:
        P0m = spd_matrix("P0", P0, N, problems)
    Gm = spd_matrix("Gamma", Gamma, q, problems)
    ph0 = finite_vector(
        "phat0", model.true_values if phat0 is None else phat0, model.parameter_symbols, problems
    )
    kz = None
    if use_zdf:
        try:
            kz = np.asarray(zero_dynamics_feedback, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            kz = None
        if kz is None or kz.size != nz or not np.all(np.isfinite(kz)):
            problems.append(
                f"option 'zero_dynamics_feedback' must be {nz} finite numbers (one per z2 "
                f"coordinate); got {zero_dynamics_feedback!r}"
            )
    raise_problems(problems, _METHOD)
    if alg == "B":
        check_matching(lin, _METHOD)
    per_output = gains_for(lin, _METHOD, poles=poles, coefficients=coefficients, gains=gains)
    namer = Namer(set(lin.taken))
    law = tracking_law(lin, per_output, namer)
    zd_text, zd_record = _zero_dynamics_summary(nf)
    consts = {s: exact_number(v) for s, v in model.constants}
    z2 = tuple(sp.sympify(z).xreplace(consts) for z in (nf.z2 if nf is not None else ()))
    head = (
        f"Algorithm III (input-output, Theorem {'5.3.2' if alg == 'B' else '5.3.1'}"
        + (f", MIMO section 5.5, vector relative degree {lin.degrees}" if m > 1 else "")
        + f"), total relative degree {r} < n = {n}; {zd_text}."
    )
    assert Gm is not None and ph0 is not None and a0v is not None  # checked above
    if alg == "B":
        assert Q2m is not None
        return algorithm_b(
            lin,
            law,
            namer,
            Gamma=Gm,
            Q2=Q2m,
            phat0=ph0,
            phat0_defaulted=phat0 is None,
            description=head,
            method=_METHOD,
            zero_dynamics=z2,
            extra_options={"zero_dynamics": zd_record},
        )
    e, Yx, Yp, A1s = law.error, lin.Y_x, lin.Y_p, law.A1_symbolic
    A1num = law.A1
    beta = lin.beta_hat[0, 0]
    control = law.control
    extra_states: list[sp.Symbol] = []
    extra_rhs: list[sp.Expr] = []
    kz_syms: list[sp.Symbol] = []
    note = ""
    if use_zdf:
        assert nf is not None and kz is not None
        A21, A22 = _linear_complement(lin, nf.z2)
        Z2 = Matrix(list(z2))
        kz_syms = [namer(f"kz_{j}") for j in range(1, nz + 1)]
        zd = [namer(f"z2d_{j}") for j in range(1, nz + 1)]
        ez = Z2 - Matrix(zd)
        control = Matrix([control[0] + sum(k * w for k, w in zip(kz_syms, ez, strict=True)) / beta])
        Yd = Matrix(law.reference_symbols[:r])
        extra_states, extra_rhs = zd, list(A21 * Yd + A22 * Matrix(zd))
        e = Matrix([*e, *ez])
        Yx = Matrix.vstack(Yx, sp.zeros(nz, q))
        Yp = Matrix.vstack(Yp, sp.zeros(nz, q))
        top = A1s.row_join(sp.zeros(r, nz)).as_mutable()
        for j, k in enumerate(kz_syms):
            top[r - 1, r + j] = k
        A1s = Matrix(Matrix(top).col_join(A21.row_join(A22)))
        Ac = np.zeros((n, n))
        Ac[:r, :r] = A1num
        Ac[r - 1, r:] = kz
        Ac[r:, :] = np.array(A21.row_join(A22).tolist(), dtype=float)
        ac_eig = np.linalg.eigvals(Ac)
        if not np.all(ac_eig.real < 0):
            raise OptionsError(
                [
                    f"the closed-loop matrix Ac with zero_dynamics_feedback = {kz.tolist()} is not "
                    f"Hurwitz (ac_eigenvalues {', '.join(f'{z:.4g}' for z in ac_eig)})"
                ],
                method=_METHOD,
            )
        A1num = Ac
        note = (
            f" zero_dynamics_feedback k_z = {kz.tolist()}: E = (e, z2 - z2d) of length {n}, "
            f"z2' = A21 zhat1 + A22 z2 with A21 = {A21.tolist()}, A22 = {A22.tolist()}; "
            f"Ac eigenvalues {', '.join(f'{z:.4g}' for z in ac_eig)}."
        )
    assert P0m is not None
    a0s = namer("a0")
    gi = gamma_inverse(namer, Gm)
    Gi = gi.matrix
    gamma_term, _ = parameter_energy(parameter_error(lin), Gi, Gm)
    law_a = algorithm_one(namer, Matrix(e), Yx, A1s, Gi, theorem_3_4_1_Q1(a0s, Yx, Yp, Gi), P0m)
    rhs = Matrix([*law_a.phat_dot, *law_a.P1_dot, *extra_rhs])
    V = law_a.e_weight + gamma_term
    states = (*lin.estimates, *law_a.P1_states, *extra_states)
    init = (
        *(float(v) for v in ph0),
        *law_a.P1_init,
        *([0.0] * len(extra_states)),
    )
    gain_syms = (*law.gain_symbols, *kz_syms, a0s, *gi.symbols)
    gain_vals = (
        *law.gain_values,
        *([float(v) for v in kz] if kz is not None else []),
        float(a0v),
        *gi.values,
    )
    options: dict[str, Any] = {
        "gains": [k.tolist() for k in law.gains],
        "Gamma": Gm.tolist(),
        "P0": P0m.tolist(),
        "a0": float(a0v),
        "phat0": ph0.tolist(),
        "zero_dynamics_feedback": None if kz is None else kz.tolist(),
        "variant": "A",
        "zero_dynamics": zd_record,
    }
    return Design.from_law(
        law,
        method=_METHOD,
        plant=lin.model,
        control=control,
        error=e,
        A1=A1num,
        controller_states=states,
        controller_init=init,
        gain_symbols=gain_syms,
        gain_values=gain_vals,
        controller_rhs=rhs,
        lyapunov=V,
        estimate_slice=(0, q),
        adaptation=Adaptation(matrix=Gi, metric="inverse"),
        zero_dynamics=z2,
        options=options,
        description=(
            head + " Algorithm A: phat' = Gamma^{-1} Z_x^T P1^{-1} e (P1 the state; "
            "P1^{-1} e by a symbolic LDL^T solve), "
            "V' = -e^T Pinv (a0 I + (I + D)(I + D)^T) Pinv e, Pinv = P1^{-1}."
            + (
                " u = S_hat^{-1} (v - alpha_hat) (5.5.4); the run stops (SINGULAR) where "
                "det S_hat reaches guard_min."
                if m > 1
                else ""
            )
            + note
            + (" phat0 defaulted to the true values." if phat0 is None else "")
        ),
    )
