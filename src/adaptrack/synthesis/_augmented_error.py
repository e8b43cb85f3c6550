r"""Algorithm IV: augmented-error adaptive control (§4.3-4.4, Theorems 4.3.1 and 4.4.1).

Square plants (m inputs, m outputs, m <= 2) of full (vector) relative degree, total = n:
SISO (§4.3) and multi-input (§4.4). Control law (3.3.11), or (3.7.8)
``u = S_hat^{-1} (v - alpha_hat)`` for m = 2, with the estimates phat (the shared
:func:`tracking_law`; A1 block companion, one block per output, (3.7.13)), and the
error model of Algorithm I ((3.3.20), docs/errata.md section L):

    e' = A1 e + Y_x ptilde + Y_p ptilde',   ptilde = p - phat,  ptilde' = -phat'.

Filters (H_t of (4.3.9) realised as ODEs; all controller states):

    Sigma' = A1 Sigma + Y_x,        Sigma(0) = 0   (Sigma = H_t(Y_x), n x q, (4.3.22))
    w'     = A1 w + Y_x phat,       w(0) = 0       (w = H_t(Y_x phat))
    eta'   = A1 eta + Y_p phat',    eta(0) = 0     (eta = H_t(Y_p phat'))
    s'     = A1 s,                  s(0) = e(0)    (s = e^{A1 t} e(0))

Augmented error (4.3.12) and prediction error (4.3.17):

    epsilon = Sigma phat - w,       xi = e - s + eta - epsilon.

Why xi = Sigma ptilde (4.3.18). Variation of constants on the error model gives
``e = H(Y_x ptilde) - H(Y_p phat') + e^{A1 t} e(0) = Sigma p - w - eta + s``, hence
``e - s + eta = Sigma p - w = Sigma ptilde + epsilon``.

No algebraic loop: xi is built from states (e(x, phat, r), Sigma, w, eta, s), never from
eta'. The law is explicit in the states; eta' is then A1 eta + Y_p times that expression.

Adaptive law (replaces (4.3.19)-(4.3.21), whose signs push ptilde away from 0 with the
filter signs above; docs/errata.md L14). With M = (I_n + Sigma Sigma^T)^{-1}:

    phat' = Gamma Sigma^T M xi = Gamma (I_q + Sigma^T Sigma)^{-1} Sigma^T xi

(push-through identity (4.3.32)); only the q x q inverse is formed, symbolically, for
q <= 2 (adjugate over determinant; refused above).

Lyapunov function. Let ``m = xi - Sigma ptilde`` (computable with the true p, as every
Lyapunov function here is). From the derivation, ``m = e^{A1 t}(e(0) - s(0))``, so
``m' = A1 m`` and m = 0 when s(0) = e(0). With ``P A1 + A1^T P = -I``:

    V = ptilde^T Gamma^{-1} ptilde + 2 m^T P m,
    V' = -2 ptilde^T Sigma^T M xi - 2 |m|^2 = -2 (xi - m)^T M xi - 2 |m|^2
       = -2 xi^T M xi + 2 m^T M xi - 2 |m|^2
      <= -xi^T M xi + m^T M m - 2 |m|^2 <= -xi^T M xi - |m|^2 <= 0

(Cauchy-Schwarz in the M inner product, and M <= I). With s(0) = e(0) (m = 0): V is the
``ptilde^T Gamma^{-1} ptilde`` (docs/augmented-error.md) and ``V' = -2 xi^T M xi``.

Initial state of s. The Design has a fixed ``controller_init``, made before x0 and the
reference are known; it uses s(0) = 0, so m(0) = e(0) and xi = Sigma ptilde + e^{A1 t} e(0)
(an exponentially decaying perturbation, covered by V above). For the thesis's algorithm
exactly (s(0) = e(0), xi = Sigma ptilde for all t), pass
``c0 = augmented_error_initial_state(design, x0, reference)`` to ``simulate`` (a
scenario's ``filter_init = "error"`` does this).

Multi-input (§4.4). (4.4.2)-(4.4.7) are (4.3.19)-(4.3.23) with the stacked error, so the
same filters and the same normalized law are used, with N = n = sum of the relative
degrees. Y_x may then contain u (a parameter in g gives psi0 u, (3.3.12)): Sigma' reads
the applied u, which the Design contract allows in ``controller_rhs``. (4.4.4) as printed
ends in ``H_t(Y_xm) Omega_hat'``; it is ``H_t(Y_xm) Omega_tilde``, the analogue of
(4.3.18) (erratum A1).

Signals. :func:`augmented_error_signals` recomputes epsilon and xi from saved
controller states (the scenario claims ``signal_vanishes`` read them).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeAlias

import numpy as np
import sympy as sp

from ..geometry import Analysis
from ..model import Plant
from ._adaptation import gain_matrix, parameter_error, require_parameters
from ._design import Adaptation, Design
from ._law import Namer, gains_for, linearization, tracking_law
from ._options import (
    OptionsError,
    SynthesisError,
    check_unknown,
    finite_vector,
    raise_problems,
    spd_matrix,
)
from ._reference_model import lyapunov_solution

__all__ = [
    "FILTER_INITS",
    "OPTIONS",
    "augmented_error",
    "augmented_error_initial_state",
    "augmented_error_signals",
    "epsilon_signal",
    "filter_initial_state",
    "xi_signal",
]

_METHOD = "augmented_error"
#: the options augmented_error takes (besides ``analysis``)
OPTIONS = ("poles", "coefficients", "gains", "Gamma", "phat0")
#: run option ``filter_init``: the initial value of the filter s (``"zero"``: s(0) = 0, the
#: Design's controller_init; ``"error"``: s(0) = e(0), :func:`augmented_error_initial_state`)
FILTER_INITS = ("zero", "error")
_MAX_Q = 2

Matrix: TypeAlias = sp.ImmutableMatrix


def _inverse(A: Matrix) -> Matrix:
    """Closed-form inverse of a 1 x 1 or 2 x 2 symbolic matrix."""
    if A.shape == (1, 1):
        return Matrix([[1 / A[0, 0]]])
    a, b, c, d = A[0, 0], A[0, 1], A[1, 0], A[1, 1]
    det = a * d - b * c
    return Matrix([[d / det, -b / det], [-c / det, a / det]])


def augmented_error(
    plant: Plant,
    *,
    poles: Any = None,
    coefficients: Any = None,
    gains: Any = None,
    Gamma: Any = None,
    phat0: Any = None,
    analysis: Analysis | None = None,
    **unknown: Any,
) -> Design:
    """Algorithm IV, augmented-error adaptive control (§4.3); see the module docstring.

    Parameters
    ----------
    plant
        Square plant (1 or 2 inputs) of full (vector) relative degree n, with at most two
        unknown parameters.
    poles, coefficients, gains
        Exactly one (convention of :func:`companion_gains`).
    Gamma
        Required: adaptation gain ``Gamma > 0`` (q x q or a scalar times I); the law
        uses Gamma itself, ``phat' = Gamma Sigma^T (I + Sigma Sigma^T)^{-1} xi``.
    phat0
        Initial estimates (default: the true values).
    analysis
        ``analyze(plant)`` if already computed.
    **unknown
        Rejected: any other keyword is an :class:`OptionsError`.

    Returns
    -------
    Design
        ``method = "augmented_error"``; ``controller_states = (<p>_hat..., Sigma_1_1, ...,
        Sigma_n_q (row-major), w_1..w_n, eta_1..eta_n, s_1..s_n)`` with
        ``controller_init`` = (phat0, 0, ..., 0) (s(0) = 0: see
        :func:`augmented_error_initial_state`); ``gain_symbols = (k_1..k_n,
        Gamma_1_1..Gamma_q_q, P_1_1, P_1_2, ..., P_n_n)`` (P upper triangle, solving
        ``P A1 + A1^T P = -I`` for the chosen gains: re-solve it when k changes);
        ``lyapunov`` = ``ptilde^T Gamma^{-1} ptilde + 2 m^T P m``; ``guard`` = beta_hat;
        ``estimate_slice = (0, q)``.

    Raises
    ------
    OptionsError
        Unknown keyword, Gamma missing or not SPD, phat0 of the wrong size, invalid gains.
    SynthesisError
        Relative degree undefined or below n, not square, no parameters, or q > 2.

    Examples
    --------
    >>> from adaptrack import load_model
    >>> d = augmented_error(load_model("ex3_8_1"), gains=[-100, -50], Gamma=1.0, phat0=[2.0])
    >>> [str(s) for s in d.controller_states]
    ['p_hat', 'Sigma_1_1', 'Sigma_2_1', 'w_1', 'w_2', 'eta_1', 'eta_2', 's_1', 's_2']
    """
    if not isinstance(plant, Plant):
        raise TypeError(f"{_METHOD} expects a Plant; got {type(plant).__name__}")
    model = plant.design_model()
    q = model.n_parameters
    problems = check_unknown(_METHOD, unknown, (*OPTIONS, "analysis"))
    require_parameters(model, problems)
    if Gamma is None:
        problems.append("option 'Gamma' is required: the adaptation gain, q x q SPD or a scalar")
    raise_problems(problems, _METHOD)
    if q > _MAX_Q:
        raise SynthesisError(
            f"{_METHOD}: {model.name} has q = {q} unknown parameters; the law needs "
            f"(I_q + Sigma^T Sigma)^{{-1}} in closed form, which adaptrack forms only for "
            f"q <= {_MAX_Q} (the symbolic inverse swells)"
        )
    problems = []
    Gm = spd_matrix("Gamma", Gamma, q, problems)
    ph0 = finite_vector(
        "phat0", model.true_values if phat0 is None else phat0, model.parameter_symbols, problems
    )
    raise_problems(problems, _METHOD)
    assert Gm is not None and ph0 is not None  # checked above
    lin = linearization(plant, analysis, _METHOD)
    if model.n_inputs != len(lin.degrees):
        raise SynthesisError(
            f"{_METHOD}: {model.name} has {model.n_inputs} inputs and {len(lin.degrees)} "
            "outputs; Algorithm IV needs a square plant (sections 4.3-4.4)"
        )
    n = lin.size
    if not lin.full_degree:
        raise SynthesisError(
            f"{_METHOD}: {model.name} has (total) relative degree {n} < n = "
            f"{model.n_states}; Algorithm IV needs relative degree n (no zero dynamics)"
        )
    per_output = gains_for(lin, _METHOD, poles=poles, coefficients=coefficients, gains=gains)
    namer = Namer(set(lin.taken))
    law = tracking_law(lin, per_output, namer)
    e, Yx, Yp, A1 = law.error, lin.Y_x, lin.Y_p, law.A1_symbolic
    phat = Matrix(lin.estimates)
    ptilde = parameter_error(lin)

    sig = [[namer(f"Sigma_{i}_{j}") for j in range(1, q + 1)] for i in range(1, n + 1)]
    w = [namer(f"w_{i}") for i in range(1, n + 1)]
    eta = [namer(f"eta_{i}") for i in range(1, n + 1)]
    s = [namer(f"s_{i}") for i in range(1, n + 1)]
    gamma = gain_matrix(namer, "Gamma", Gm, upper=False)
    p = gain_matrix(namer, "P", lyapunov_solution(law.A1, np.eye(n)), upper=True)
    Sig, W, Eta, S = Matrix(sig), Matrix(w), Matrix(eta), Matrix(s)
    G, P = gamma.matrix, p.matrix

    epsilon = Sig * phat - W
    xi = e - S + Eta - epsilon
    phat_dot = G * (_inverse(Matrix(sp.eye(q) + Sig.T * Sig)) * (Sig.T * xi))
    rhs = Matrix(
        [
            *phat_dot,
            *(A1 * Sig + Yx),  # row-major, as the states
            *(A1 * W + Yx * phat),
            *(A1 * Eta + Yp * phat_dot),
            *(A1 * S),
        ]
    )
    m = xi - Sig * ptilde
    Gi = _inverse(G)
    V = (ptilde.T * Gi * ptilde)[0] + 2 * (m.T * P * m)[0]

    states = (*lin.estimates, *(v for row in sig for v in row), *w, *eta, *s)
    init = (*(float(v) for v in ph0), *([0.0] * (n * q + 3 * n)))
    # the eta rows carry Y_p phat': a robust modification of phat' rewrites them too
    eta_rows = tuple(range(q + n * q + n, q + n * q + 2 * n))
    options: dict[str, Any] = {
        "gains": [k.tolist() for k in law.gains],
        "Gamma": Gm.tolist(),
        "phat0": ph0.tolist(),
    }
    return Design.from_law(
        law,
        method=_METHOD,
        plant=lin.model,
        controller_states=tuple(states),
        controller_init=tuple(init),
        gain_symbols=(*law.gain_symbols, *gamma.symbols, *p.symbols),
        gain_values=(*law.gain_values, *gamma.values, *p.values),
        controller_rhs=rhs,
        lyapunov=V,
        estimate_slice=(0, q),
        adaptation=Adaptation(matrix=G, metric="direct", rate_filter=eta_rows),
        options=options,
        description=(
            "Algorithm IV (augmented error, sections 4.3-4.4): filters Sigma, w, eta, s; "
            "epsilon = Sigma phat - w, xi = e - s + eta - epsilon = Sigma ptilde + m; "
            "phat' = Gamma (I + Sigma^T Sigma)^{-1} Sigma^T xi; "
            "V = ptilde^T Gamma^{-1} ptilde + 2 m^T P m, V' <= -xi^T M xi - |m|^2. "
            "controller_init has s(0) = 0; augmented_error_initial_state gives s(0) = e(0)."
            + (" phat0 defaulted to the true values." if phat0 is None else "")
        ),
    )


def augmented_error_initial_state(
    design: Design,
    x0: Any,
    reference: Any,
    *,
    phat0: Any = None,
    t0: float = 0.0,
) -> np.ndarray:
    """The full controller state c0 of the thesis: s(0) = e(0) (4.3.10)-(4.3.11).

    Parameters
    ----------
    design
        An :func:`augmented_error` Design.
    x0
        Initial plant state.
    reference
        The run's :class:`Reference` (anything with ``evaluate(t, orders)``).
    phat0
        Initial estimates (default: those of ``design.controller_init``).
    t0
        Start time (default 0).

    Returns
    -------
    numpy.ndarray
        ``design.controller_init`` with phat0 applied and ``s = e(x0, phat0, r(t0))``;
        pass it as ``simulate(..., c0=...)`` (without ``phat0=``, or with the same one).

    Examples
    --------
    >>> from adaptrack import load_model
    >>> from adaptrack.synthesis import sinusoid
    >>> d = augmented_error(load_model("ex3_8_1"), gains=[-100, -50], Gamma=1.0, phat0=[2.0])
    >>> c0 = augmented_error_initial_state(d, [0.1, 0.0], sinusoid(0.25, 2))
    >>> c0[-2:].tolist()  # s(0) = e(0) = (x1 - yd, phat sin x2 - yd') = (0.1, -0.5)
    [0.1, -0.5]
    """
    if not isinstance(design, Design) or design.method != _METHOD:
        raise TypeError("augmented_error_initial_state expects an augmented_error Design")
    c = np.array(design.controller_init, dtype=float)
    lo, hi = design.estimate_slice
    if phat0 is not None:
        c[lo:hi] = np.asarray(phat0, dtype=float).reshape(hi - lo)
    x = np.asarray(x0, dtype=float).reshape(len(design.states))
    r = np.asarray(reference.evaluate(t0, design.reference_orders), dtype=float).ravel()
    vals = {
        **dict(zip(design.states, x, strict=True)),
        **dict(zip(design.controller_states, c, strict=True)),
        **dict(zip(design.reference_symbols, r, strict=True)),
        **dict(zip(design.gain_symbols, design.gain_values, strict=True)),
    }
    e0 = np.array([float(v) for v in design.error.xreplace(vals)], dtype=float)
    n = e0.size
    c[-n:] = e0
    return c


def augmented_error_signals(c: Any, e: Any, q: int) -> tuple[np.ndarray, np.ndarray]:
    """epsilon (4.3.12) and xi (4.3.17) from controller states and tracking errors.

    With the layout of :func:`augmented_error` (``c = (phat (q), Sigma (N x q,
    row-major), w (N), eta (N), s (N))``, N = len(e)):

        epsilon = Sigma phat - w,      xi = e - s + eta - epsilon.

    Parameters
    ----------
    c
        Controller states, shape ``(..., q + N q + 3 N)`` (a Trajectory's ``c``).
    e
        Tracking errors, shape ``(..., N)`` (a Trajectory's ``e``).
    q
        Number of unknown parameters.

    Returns
    -------
    (epsilon, xi)
        Two arrays of shape ``(..., N)``.

    Raises
    ------
    ValueError
        When the width of ``c`` is not ``q + N q + 3 N``.

    Examples
    --------
    >>> import numpy as np
    >>> c = np.array([2.0, 0.5, 0.1, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0])  # q = 1, N = 2
    >>> eps, xi = augmented_error_signals(c, np.zeros(2), 1)
    >>> eps.tolist()  # Sigma phat - w = (1.0 - 0.3, 0.2 - 0.0)
    [0.7, 0.2]
    """
    c, e = np.asarray(c, dtype=float), np.asarray(e, dtype=float)
    N = e.shape[-1]
    if c.shape[-1] != q + N * q + 3 * N:
        raise ValueError(
            f"augmented_error_signals: c has {c.shape[-1]} columns; the layout of "
            f"augmented_error with q = {q}, N = {N} has q + N q + 3 N = {q + N * q + 3 * N}"
        )
    ph = c[..., :q]
    Sig = c[..., q : q + N * q].reshape(*c.shape[:-1], N, q)
    at = q + N * q
    w, eta, s = c[..., at : at + N], c[..., at + N : at + 2 * N], c[..., at + 2 * N :]
    eps = np.einsum("...ij,...j->...i", Sig, ph) - w
    return eps, e - s + eta - eps


def filter_initial_state(
    design: Design, x0: np.ndarray, reference: Any, run: Mapping[str, Any]
) -> np.ndarray | None:
    """The run option ``filter_init``: None (s(0) = 0) or the c0 with s(0) = e(0).

    The registry's ``initial_state`` of augmented_error; ``run`` holds the design's
    ``filter_init`` when the scenario gives it (``"zero"``, the default, or ``"error"``).
    """
    value = run.get("filter_init", "zero")
    if value not in FILTER_INITS:
        raise OptionsError(
            "filter_init must be 'error' (the thesis's s(0) = e(0), (4.3.10)-(4.3.11)) or "
            f"'zero' (s(0) = 0, the default); got {value!r}",
            method=_METHOD,
        )
    return augmented_error_initial_state(design, x0, reference) if value == "error" else None


def _layout_matches(c: np.ndarray, e: np.ndarray, q: int) -> bool:
    N = e.shape[-1]
    return bool(c.shape[-1] == q + N * q + 3 * N)


def epsilon_signal(c: np.ndarray, e: np.ndarray, q: int) -> np.ndarray | None:
    """epsilon (4.3.12) of saved states (registry signal), None for another layout."""
    return augmented_error_signals(c, e, q)[0] if _layout_matches(c, e, q) else None


def xi_signal(c: np.ndarray, e: np.ndarray, q: int) -> np.ndarray | None:
    """xi (4.3.17) of saved states (registry signal), None for another layout."""
    return augmented_error_signals(c, e, q)[1] if _layout_matches(c, e, q) else None
