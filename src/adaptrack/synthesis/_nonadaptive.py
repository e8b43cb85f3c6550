"""Certainty equivalence with fixed estimates (3.3.11), no adaptation.

The law of Algorithm I with ``phat`` held constant:

    e = yhat(x, phat) - Y_d,   u = (v - alpha_hat(x, phat)) / beta_hat(x, phat)

so ``e' = A1 e + Y_x ptilde`` ((3.3.20) with ``ptilde' = 0``): the tracking
error is driven by the parameter error and does not vanish in general
(Ex 6.3.1, Figs. 6.3.2 and 6.3.4, with phat = (12, 2)). The estimates are
runtime design constants (in ``gain_symbols``), so a batch over phat compiles once.
"""

from __future__ import annotations

from typing import Any

import sympy as sp

from ..geometry import Analysis
from ..model import Plant
from ._design import Design
from ._law import Namer, degree_note, gains_for, linearization, tracking_law
from ._options import OptionsError, check_unknown, finite_vector, raise_problems

__all__ = ["OPTIONS", "nonadaptive"]

#: the options nonadaptive takes (besides ``analysis``)
OPTIONS = ("phat", "poles", "coefficients", "gains")


def nonadaptive(
    plant: Plant,
    *,
    phat: Any = None,
    poles: Any = None,
    coefficients: Any = None,
    gains: Any = None,
    analysis: Analysis | None = None,
    **unknown: Any,
) -> Design:
    """The linearizing law (3.3.11) with constant parameter estimates.

    Parameters
    ----------
    plant
        The plant (one with a fast subsystem is designed on its mu = 0 model).
    phat
        Required: the fixed estimates, one per parameter, as a sequence in the
        order of ``plant.parameter_symbols`` or a mapping ``{name: value}``.
    poles, coefficients, gains
        Exactly one (see :func:`exact`).
    analysis
        ``analyze(plant)`` if already computed.
    **unknown
        Rejected: any other keyword is an :class:`OptionsError`.

    Returns
    -------
    Design
        ``method = "nonadaptive"``; ``gain_symbols`` are the gains k then the
        estimate symbols ``<p>_hat`` (values: ``phat``); no controller state;
        ``lyapunov`` None; ``guard`` is beta_hat(x, phat) (or det S_hat).

    Raises
    ------
    OptionsError
        Unknown keyword, ``phat`` missing or of the wrong size, invalid gains.
    SynthesisError
        No relative degree, or more than two inputs.

    Examples
    --------
    >>> from adaptrack import load_model
    >>> d = nonadaptive(load_model("ex6_3_1"), phat=[12, 2], poles=[-10] * 4)
    >>> [str(s) for s in d.gain_symbols], d.gain_values[4:]
    (['k_1', 'k_2', 'k_3', 'k_4', 'p1_hat', 'p2_hat'], (12.0, 2.0))
    """
    problems = check_unknown("nonadaptive", unknown, (*OPTIONS, "analysis"))
    model = plant.design_model() if isinstance(plant, Plant) else None
    values = None
    if phat is None:
        problems.append("option 'phat' is required: the fixed estimates, one per parameter")
    elif model is not None:
        values = finite_vector("phat", phat, model.parameter_symbols, problems)
    raise_problems(problems, "nonadaptive")
    lin = linearization(plant, analysis, "nonadaptive")
    assert values is not None  # phat was given and checked against the Plant above
    if not lin.estimates:
        raise OptionsError(
            "the plant has no unknown parameters: nonadaptive is exact(); use exact()",
            method="nonadaptive",
        )
    per_output = gains_for(lin, "nonadaptive", poles=poles, coefficients=coefficients, gains=gains)
    law = tracking_law(lin, per_output, Namer(set(lin.taken)))
    return Design.from_law(
        law,
        method="nonadaptive",
        plant=lin.model,
        controller_states=(),
        controller_init=(),
        gain_symbols=(*law.gain_symbols, *lin.estimates),
        gain_values=(*law.gain_values, *(float(v) for v in values)),
        controller_rhs=sp.ImmutableMatrix.zeros(0, 1),
        lyapunov=None,
        estimate_slice=(0, 0),
        options={"gains": [k.tolist() for k in law.gains], "phat": values.tolist()},
        description=(
            "Certainty-equivalence linearizing control (3.3.11) with fixed estimates "
            f"phat = {values.tolist()} (no adaptation): e' = A1 e + Y_x ptilde." + degree_note(lin)
        ),
    )
