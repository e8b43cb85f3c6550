r"""A design's closed loop with the full-order plant, linearized at an operating point.

The plant carries the fast subsystem of Example 7.2.1 (7.2.9),
``x' = F(x, z, u, p)``, ``mu z' = F2(x, z, u, p)``; the design was built on its
mu = 0 model (:meth:`~adaptrack.model.Plant.reduce`). With the control law
``u = u(x, c, r, d)`` of the design substituted, the Jacobians at the operating
point ``(x*, z*)`` are the blocks of (7.4.1)::

    A11 = dF/dx + dF/du du/dx,   A12 = dF/dz,
    A21 = dF2/dx + dF2/du du/dx, A22 = dF2/dz          (all at x*, z*, true p)

taken symbolically (SymPy ``jacobian``) and evaluated in floating point.

The adaptation states are frozen. At a regulation equilibrium the tracking
error is zero, so the adaptive law (``phat' = Gamma^{-1} Y_x^T P1^{-1} e``, ...)
vanishes for *every* phat: the adaptive loop has a continuum of equilibria
along phat, its linearization has zero eigenvalues in those directions and is
never Hurwitz, and rho(mu) would be 0 for every mu. What §7.4 measures is the
robustness of the loop at a fixed estimate: by default the true values
(``ptilde = 0``, the loop the adaptation is meant to reach, with the exact
linearizing law of the reduced model), or any given phat (the non-adaptive loop
of Fig. 7.4.1 at that estimate). Controller states other than the estimates
(P1 of Algorithm I, the filters of Algorithm IV) must not enter the control
law (they feed only the adaptation in ``mrac`` and ``augmented_error``); a law
that reads such a state is refused, since freezing it would cut a feedback
path.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp

from .._errors import AnalysisError

if TYPE_CHECKING:
    from ..model import Plant
    from ..synthesis import Design

__all__ = ["LinearizedLoop", "linearize_closed_loop"]

# the operating point must be an equilibrium of the closed loop; residuals of a
# few rounding errors of the evaluated expressions are far below this
_EQUILIBRIUM_ATOL = 1e-9


@dataclass(frozen=True, kw_only=True)
class LinearizedLoop:
    """The blocks (7.4.1) of a closed loop linearized at an operating point.

    Attributes
    ----------
    A11, A12, A21, A22 : numpy.ndarray
        Jacobians of the slow and fast right-hand sides (the fast one times mu).
    states, fast_states : tuple of str
        Names of x and z (the row order of the blocks).
    operating_point, fast_operating_point : tuple of float
        ``x*`` and the slow-manifold value ``z*`` (``F2(x*, z*, u*) = 0``).
    estimates : tuple of float
        The frozen phat (the design's own for a non-adaptive design; empty for
        the open loop).
    mu : float
        The plant's value of mu (its fast subsystem).
    description : str
        What loop this is (design, gains, estimates), for reports.
    """

    A11: np.ndarray
    A12: np.ndarray
    A21: np.ndarray
    A22: np.ndarray
    states: tuple[str, ...]
    fast_states: tuple[str, ...]
    operating_point: tuple[float, ...]
    fast_operating_point: tuple[float, ...]
    estimates: tuple[float, ...]
    mu: float
    description: str


def _floats(M: sp.MatrixBase, what: str) -> np.ndarray:
    try:
        return np.array(M.evalf(), dtype=float).reshape(M.shape)
    except TypeError as exc:
        raise AnalysisError(
            f"{what} does not evaluate to numbers at the operating point: {M.tolist()}"
        ) from exc


def _control(
    design: Design, plant: Plant, estimates: Sequence[float] | None, x_star: dict
) -> tuple[sp.Matrix, tuple[float, ...], str]:
    """The design's u as expressions in x, with every other symbol given a number."""
    if design.plant != plant.design_model():
        raise AnalysisError(
            f"design {design.method!r} was built for plant {design.plant.name!r}, not for "
            f"{plant.name!r} at mu = 0; build the design on plant.reduce() (or on plant)"
        )
    values: dict[sp.Symbol, float] = dict(zip(design.gain_symbols, design.gain_values, strict=True))
    start, stop = design.estimate_slice
    c = dict(zip(design.controller_states, design.controller_init, strict=True))
    if design.adaptive:
        phat = plant.true_values if estimates is None else tuple(float(v) for v in estimates)
        if len(phat) != stop - start:
            raise AnalysisError(
                f"estimates must have {stop - start} entries (one per parameter "
                f"{[str(s) for s in plant.parameter_symbols]}); got {list(phat)}"
            )
        c.update(zip(design.controller_states[start:stop], phat, strict=True))
        others = set(design.controller_states) - set(design.controller_states[start:stop])
        read = sorted(str(s) for s in others & design.control.free_symbols)
        if read:
            raise AnalysisError(
                f"the control law of {design.method!r} reads controller states {read} besides "
                "the estimates; freezing them would cut a feedback path, so this design cannot "
                "be linearized with frozen adaptation (use mrac or nonadaptive)"
            )
        label = f"{design.method}, estimates frozen at {list(phat)}"
    else:
        if estimates is not None:
            raise AnalysisError(
                f"design {design.method!r} is not adaptive: its estimates are fixed in the "
                "design; build it with the phat wanted instead of passing estimates"
            )
        # nonadaptive() names its fixed estimates <p>_hat among the gains
        names = {f"{p}_hat" for p in plant.parameter_symbols}
        phat = tuple(
            v
            for s, v in zip(design.gain_symbols, design.gain_values, strict=True)
            if str(s) in names
        )
        label = design.method + (f", estimates {list(phat)}" if phat else "")
    values.update(c)
    # regulation at the operating point: y_d = y(x*), every derivative of y_d zero
    k = 0
    for h, order in zip(plant.outputs, design.reference_orders, strict=True):
        values[design.reference_symbols[k]] = float(h.subs(x_star).subs(plant.constant_values))
        for j in range(1, order + 1):
            values[design.reference_symbols[k + j]] = 0.0
        k += order + 1
    u = sp.Matrix(design.control).subs(values)
    return u, phat, label


def linearize_closed_loop(
    plant: Plant, design: Design | None = None, *, estimates: Sequence[float] | None = None
) -> LinearizedLoop:
    """The blocks A11, A12, A21, A22 (7.4.1) of ``design`` on the full-order ``plant``.

    Parameters
    ----------
    plant
        A plant with a fast subsystem (``plant.fast``); its true parameter
        values and constants are used, linearized at ``plant.operating_point``.
    design
        A Design built on ``plant.reduce()``; None linearizes the open loop
        with the input held at 0 (the plant as (7.4.1) writes it).
    estimates
        The frozen phat of an adaptive design (default: the true values); see
        the module docstring for why adaptation is frozen. Not allowed for a
        non-adaptive design (its estimates are part of it).

    Returns
    -------
    LinearizedLoop
        The numeric blocks and what they describe.

    Raises
    ------
    AnalysisError
        No fast subsystem; the design does not fit the plant or reads filter
        states; wrong number of estimates; the operating point is not an
        equilibrium of the closed loop.

    Examples
    --------
    The dc motor (7.4.9) in open loop: A11 = -p1, A12 = 1, A21 = -1, A22 = -1.

    >>> from adaptrack import load_model
    >>> loop = linearize_closed_loop(load_model("ex7_4_2"))
    >>> [b.tolist() for b in (loop.A11, loop.A12, loop.A21, loop.A22)]
    [[[-1.0]], [[1.0]], [[-1.0]], [[-1.0]]]
    """
    if plant.fast is None:
        raise AnalysisError(
            f"plant {plant.name!r} has no fast subsystem (mu z' = F2); add a [fast] section "
            "to its model file to analyse the combined stability robustness"
        )
    x, z, u_syms = plant.states, plant.fast.states, plant.inputs
    x_star = dict(zip(x, plant.operating_point, strict=True))
    numeric = {**dict(plant.parameters), **plant.constant_values}
    if design is None:
        if estimates is not None:
            raise AnalysisError("estimates need an adaptive design; the open loop has none")
        u = sp.Matrix([0] * len(u_syms))
        phat: tuple[float, ...] = ()
        label = "open loop, u = 0"
    else:
        u, phat, label = _control(design, plant, estimates, x_star)
    u_sub = dict(zip(u_syms, u, strict=True))
    F = sp.Matrix(plant.rhs).subs(u_sub).subs(numeric)
    F2 = sp.Matrix(plant.fast.rhs).subs(u_sub).subs(numeric)
    # z* on the slow manifold F2(x*, z*) = 0 (F2 is affine in z wherever reduce() applies)
    J22 = F2.jacobian(sp.Matrix(z))
    at_x = {**x_star, **{zi: 0 for zi in z}}
    z_star = np.linalg.solve(_floats(J22.subs(at_x), "dF2/dz"), -_floats(F2.subs(at_x), "F2"))
    point = {**x_star, **dict(zip(z, z_star.ravel().tolist(), strict=True))}
    residual = np.concatenate(
        [_floats(F.subs(point), "F").ravel(), _floats(F2.subs(point), "F2").ravel()]
    )
    if np.max(np.abs(residual)) > _EQUILIBRIUM_ATOL:
        raise AnalysisError(
            f"operating point x* = {list(plant.operating_point)}, z* = {z_star.ravel().tolist()} "
            f"is not an equilibrium of the closed loop ({label}): residual {residual.tolist()}; "
            "set the plant's operating_point to an equilibrium"
        )
    blocks = [
        _floats(M.jacobian(sp.Matrix(v)).subs(point), name)
        for M, v, name in ((F, x, "A11"), (F, z, "A12"), (F2, x, "A21"), (F2, z, "A22"))
    ]
    return LinearizedLoop(
        A11=blocks[0],
        A12=blocks[1],
        A21=blocks[2],
        A22=blocks[3],
        states=tuple(str(s) for s in x),
        fast_states=tuple(str(s) for s in z),
        operating_point=tuple(plant.operating_point),
        fast_operating_point=tuple(float(v) for v in z_star.ravel()),
        estimates=tuple(phat),
        mu=plant.fast.mu,
        description=f"{plant.name}: {label}",
    )
