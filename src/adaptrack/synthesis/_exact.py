"""Exact feedback linearization with the true parameters (3.3.3)-(3.3.7).

The controller knows p: with ``y = T(x, p)`` (3.3.4), ``alpha = L_f^r h``,
``beta = L_g L_f^(r-1) h`` (or the decoupling matrix S(x, p) for two outputs),

    e = y - Y_d,   v = y_d^(r) + k^T e,   u = (v - alpha(x, p)) / beta(x, p)

gives ``e' = A1 e`` exactly (3.3.5): every row but the last of each block is
``y_i' = y_(i+1)``, and the last is ``alpha + beta u = v``.
"""

from __future__ import annotations

from typing import Any

import sympy as sp

from ..geometry import Analysis
from ..model import Plant
from ._design import Design
from ._law import Namer, degree_note, exact_number, gains_for, linearization, tracking_law
from ._options import check_unknown, raise_problems

__all__ = ["OPTIONS", "exact"]

#: the options exact takes (besides ``analysis``)
OPTIONS = ("poles", "coefficients", "gains")


def exact(
    plant: Plant,
    *,
    poles: Any = None,
    coefficients: Any = None,
    gains: Any = None,
    analysis: Analysis | None = None,
    **unknown: Any,
) -> Design:
    """Exact feedback linearization (3.3.3) with the true parameter values.

    The true values are written into every expression as exact numbers (the
    controller knows p); there is no controller state. Tracking and regulation
    are the same design: regulation is the reference ``constant(0)``.

    Parameters
    ----------
    plant
        The plant (one with a fast subsystem is designed on its mu = 0 model).
    poles, coefficients, gains
        Exactly one: the error-dynamics poles, the coefficients ``(a_1, ..., a_r)``
        of ``s^r + a_1 s^(r-1) + ... + a_r``, or the gains ``(k_1, ..., k_r)``
        directly (convention of :func:`companion_gains`). For two outputs, one
        list per output, or one list used for both.
    analysis
        ``analyze(plant)`` if already computed (saves the analysis time).
    **unknown
        Rejected: any other keyword is an :class:`OptionsError`.

    Returns
    -------
    Design
        ``method = "exact"``; ``control`` is u(x, r, d) with d the gains k;
        ``controller_states`` empty; ``lyapunov`` None (a quadratic ``e^T P e``
        would depend on the runtime gains through P); ``guard`` is beta(x, p)
        or det S(x, p).

    Raises
    ------
    OptionsError
        Unknown keyword, or invalid gains.
    SynthesisError
        No relative degree, or more than two inputs.

    Examples
    --------
    >>> from adaptrack import load_model
    >>> d = exact(load_model("ex3_8_1"), poles=[-5, -20])
    >>> d.control[0]
    (k_1*(x1 - yd) + k_2*(-yd_1 + sin(x2)) + x1**2*cos(x2) + yd_2)/cos(x2)
    >>> d.gain_values
    (-100.0, -25.0)
    """
    problems = check_unknown("exact", unknown, (*OPTIONS, "analysis"))
    raise_problems(problems, "exact")
    lin = linearization(plant, analysis, "exact")
    per_output = gains_for(lin, "exact", poles=poles, coefficients=coefficients, gains=gains)
    true = {ph: exact_number(v) for ph, v in zip(lin.estimates, lin.model.true_values, strict=True)}
    law = tracking_law(lin, per_output, Namer(set(lin.taken)), estimates=true)
    return Design.from_law(
        law,
        method="exact",
        plant=lin.model,
        controller_states=(),
        controller_init=(),
        gain_symbols=law.gain_symbols,
        gain_values=law.gain_values,
        controller_rhs=sp.ImmutableMatrix.zeros(0, 1),
        lyapunov=None,
        estimate_slice=(0, 0),
        options={"gains": [k.tolist() for k in law.gains]},
        description=(
            "Exact feedback linearization (3.3.3) with the true parameters "
            f"{dict(lin.model.parameters)}: "
            "e' = A1 e." + degree_note(lin)
        ),
    )
