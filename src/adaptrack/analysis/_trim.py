r"""Equilibria for a given output (:func:`trim`) and linear models at them (:func:`linearize`).

A trim point of ``x' = F(x, u, p)``, ``y = h(x)`` for the output value ``y*`` is a pair
``(x*, u*)`` with::

    F(x*, u*, p) = 0,    h(x*) = y*

``n + m`` unknowns, ``n + ny`` equations: square for a plant with as many outputs as
inputs (every plant a design accepts). The equations are solved by Newton's method
with the exact Jacobian (``scipy.optimize.root``, Powell's hybrid method), started from
the operating point and ``u = 0`` (or a given guess); a point is accepted only when
every residual is below :data:`TRIM_ATOL`.

At a trim point, :func:`linearize` gives the plant's ``A = dF/dx``, ``B = dF/du``,
``C = dh/dx``, ``D = 0``, or for a Design the closed loop with its control law
substituted (the design's regulation at ``y_d = h(x*)``, every derivative of y_d zero,
adaptation frozen at the true values unless ``estimates`` are given, as
:func:`~adaptrack.analysis.linearize_closed_loop`): ``A = dF/dx + dF/du du/dx``, and
the input of the closed loop is an input disturbance w added to u at the plant (as
``SimOptions.disturbance``), so ``B = dF/du``, ``C = dh/dx``, ``D = 0``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from .._errors import AnalysisError

if TYPE_CHECKING:
    import control

    from ..model import Plant
    from ..synthesis import Design

__all__ = ["TRIM_ATOL", "LinearModel", "TrimPoint", "linearize", "trim"]

#: largest residual |F(x*, u*)|, |h(x*) - y*| accepted as a trim point: far above the
#: rounding of a converged Newton iteration (~1e-15 relative), far below any physical scale
TRIM_ATOL = 1e-9


@dataclass(frozen=True, kw_only=True)
class TrimPoint:
    """An equilibrium ``(x*, u*)`` of a plant with ``h(x*) = y*``.

    Attributes
    ----------
    x, u, y : tuple of float
        The state, the input and the output value.
    p : tuple of float
        The parameter values used.
    residual : float
        ``max(|F(x*, u*, p)|, |h(x*) - y*|)``.
    plant : str
        The plant's name.
    state_names, input_names, output_names : tuple of str
        Names of the entries.
    """

    x: tuple[float, ...]
    u: tuple[float, ...]
    y: tuple[float, ...]
    p: tuple[float, ...]
    residual: float
    plant: str
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]


@dataclass(frozen=True, kw_only=True)
class LinearModel:
    """``dx = A dx + B du``, ``dy = C dx + D du`` about a trim point.

    Attributes
    ----------
    A, B, C, D : numpy.ndarray
        The matrices (n x n, n x m, ny x n, ny x m).
    x, u : tuple of float
        The point linearized about.
    state_names, input_names, output_names : tuple of str
        Names of the rows and columns.
    description : str
        What was linearized (the plant, or the closed loop of which design).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    x: tuple[float, ...]
    u: tuple[float, ...]
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    description: str

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues of A, sorted by real part."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.argsort(ev.real, kind="stable")]

    def to_control(self) -> control.StateSpace:
        """The model as a python-control ``StateSpace`` (imported here, when called).

        Returns
        -------
        control.StateSpace
            With the state, input and output names.

        Raises
        ------
        AnalysisError
            If python-control is not installed.
        """
        try:
            import control
        except ImportError:
            raise AnalysisError(
                "to_control() needs python-control; install it with pip install control"
            ) from None
        return control.ss(
            self.A,
            self.B,
            self.C,
            self.D,
            states=list(self.state_names),
            inputs=list(self.input_names),
            outputs=list(self.output_names),
        )


def _numbers(value: Any, size: int, what: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise AnalysisError(f"{what} must be numbers; got {value!r}") from None
    if arr.size != size or not np.all(np.isfinite(arr)):
        raise AnalysisError(f"{what} must be {size} finite number(s); got {value!r}")
    return arr


def _parameters(plant: Plant, p: Sequence[float] | Mapping[Any, float] | None) -> dict:
    values = dict(zip(plant.parameter_symbols, plant.true_values, strict=True))
    if isinstance(p, Mapping):
        names = {str(s): s for s in plant.parameter_symbols}
        for key, v in p.items():
            s = names.get(str(key))
            if s is None:
                raise AnalysisError(
                    f"p: unknown parameter {key!s}; expected one of {', '.join(names) or 'none'}"
                )
            values[s] = float(v)
    elif p is not None:
        arr = _numbers(p, plant.n_parameters, "p")
        values = dict(zip(plant.parameter_symbols, arr.tolist(), strict=True))
    return {**values, **plant.constant_values}


def trim(
    plant: Plant,
    *,
    y: float | Sequence[float],
    p: Sequence[float] | Mapping[Any, float] | None = None,
    x_guess: Sequence[float] | None = None,
    u_guess: Sequence[float] | None = None,
) -> TrimPoint:
    """An equilibrium ``(x*, u*)`` with output ``h(x*) = y`` (see the module docstring).

    Parameters
    ----------
    plant
        The plant (its design model when it has a fast subsystem).
    y
        The output value, one number per output.
    p
        Parameter values (a sequence in the order of ``plant.parameter_symbols`` or a
        mapping by name); default ``plant.true_values``.
    x_guess, u_guess
        Where Newton's method starts; default the operating point and ``u = 0``.

    Returns
    -------
    TrimPoint

    Raises
    ------
    AnalysisError
        If the plant has more outputs than inputs or fewer, an argument has the wrong
        size, or no trim point is found from the guess (the message gives the smallest
        residual reached and how to help: another guess, a reachable y).

    Examples
    --------
    A pendulum ``x1' = x2``, ``x2' = -sin(x1) - x2 + u`` held at ``x1 = 0.5``:
    ``u* = sin(0.5)``.

    >>> import sympy as sp
    >>> from adaptrack import Plant
    >>> x1, x2, u = sp.symbols("x1 x2 u", real=True)
    >>> pend = Plant(name="pend", states=(x1, x2), inputs=(u,),
    ...              rhs=(x2, -sp.sin(x1) - x2 + u), outputs=(x1,))
    >>> point = trim(pend, y=0.5)
    >>> [round(v, 6) for v in point.x], round(point.u[0], 6)
    ([0.5, 0.0], 0.479426)
    """
    from scipy.optimize import root

    plant = plant.design_model()
    n, m, ny = plant.n_states, plant.n_inputs, plant.n_outputs
    if ny != m:
        raise AnalysisError(
            f"trim needs as many outputs as inputs (a square problem); plant {plant.name!r} "
            f"has {ny} output(s) and {m} input(s)"
        )
    target = _numbers(y, ny, "y")
    values = _parameters(plant, p)
    x0 = _numbers(plant.operating_point if x_guess is None else x_guess, n, "x_guess")
    u0 = _numbers(np.zeros(m) if u_guess is None else u_guess, m, "u_guess")
    unknowns = sp.Matrix([*plant.states, *plant.inputs])
    ys = sp.symbols(f"_ystar0:{ny}", real=True)
    eqs = sp.Matrix(
        [
            *(sp.sympify(f).xreplace(values) for f in plant.rhs),
            *(sp.sympify(h).xreplace(values) - ys[i] for i, h in enumerate(plant.outputs)),
        ]
    )
    args = (*unknowns, *ys)
    fun = sp.lambdify(args, eqs, modules="numpy")
    jac = sp.lambdify(args, eqs.jacobian(unknowns), modules="numpy")

    def residual(z: np.ndarray) -> np.ndarray:
        return np.asarray(fun(*z, *target), dtype=float).reshape(-1)

    def jacobian(z: np.ndarray) -> np.ndarray:
        return np.asarray(jac(*z, *target), dtype=float).reshape(n + m, n + m)

    with np.errstate(all="ignore"):
        sol = root(residual, np.concatenate([x0, u0]), jac=jacobian, method="hybr")
        z = np.asarray(sol.x, dtype=float)
        res = residual(z)
    worst = float(np.max(np.abs(res))) if np.all(np.isfinite(res)) else np.inf
    if not worst <= TRIM_ATOL:
        raise AnalysisError(
            f"no trim point of plant {plant.name!r} with y = {target.tolist()} found from "
            f"x = {x0.tolist()}, u = {u0.tolist()} (smallest residual {worst:.3g}, need <= "
            f"{TRIM_ATOL:g}); the output value may not be reachable at rest, or give "
            "x_guess/u_guess nearer to one"
        )
    return TrimPoint(
        x=tuple(float(v) for v in z[:n]),
        u=tuple(float(v) for v in z[n:]),
        y=tuple(float(v) for v in target),
        p=tuple(float(values[s]) for s in plant.parameter_symbols),
        residual=worst,
        plant=plant.name,
        state_names=tuple(str(s) for s in plant.states),
        input_names=tuple(str(s) for s in plant.inputs),
        output_names=tuple(plant.output_names),
    )


def _floats(M: sp.MatrixBase, what: str) -> np.ndarray:
    try:
        return np.array(M.evalf(), dtype=float).reshape(M.shape)
    except TypeError:
        raise AnalysisError(
            f"{what} does not evaluate to numbers at the point: {M.tolist()}"
        ) from None


def linearize(
    system: Plant | Design,
    x: Sequence[float] | TrimPoint,
    u: Sequence[float] | None = None,
    *,
    p: Sequence[float] | Mapping[Any, float] | None = None,
    estimates: Sequence[float] | None = None,
) -> LinearModel:
    """The plant, or a design's closed loop, linearized at ``(x, u)`` (module docstring).

    Parameters
    ----------
    system
        A Plant (open loop) or a Design (closed loop on its design plant).
    x
        The state, or a :class:`TrimPoint` (which gives x, u and p).
    u
        The input of a plant linearization (default: the trim point's); not used for a
        Design, whose law gives u.
    p
        Parameter values (default: the trim point's, else ``plant.true_values``).
    estimates
        The frozen phat of an adaptive design (default the true values).

    Returns
    -------
    LinearModel
        ``A, B, C, D``; :meth:`LinearModel.to_control` converts it.

    Raises
    ------
    AnalysisError
        Wrong sizes, a point that is not an equilibrium of the closed loop, a design
        whose law reads controller states other than the estimates.

    Examples
    --------
    >>> import sympy as sp
    >>> from adaptrack import Plant
    >>> x1, x2, u = sp.symbols("x1 x2 u", real=True)
    >>> pend = Plant(name="pend", states=(x1, x2), inputs=(u,),
    ...              rhs=(x2, -sp.sin(x1) - x2 + u), outputs=(x1,))
    >>> lin = linearize(pend, trim(pend, y=0.0))
    >>> lin.A.tolist(), lin.B.tolist()
    ([[0.0, 1.0], [-1.0, -1.0]], [[0.0], [1.0]])
    """
    from ..model import Plant

    design = None if isinstance(system, Plant) else system
    plant = system.design_model() if isinstance(system, Plant) else system.plant
    if isinstance(x, TrimPoint):
        point = x
        x = point.x
        u = point.u if u is None else u
        p = point.p if p is None else p
    n, m = plant.n_states, plant.n_inputs
    xv = _numbers(x, n, "x")
    values = _parameters(plant, p)
    x_star = dict(zip(plant.states, xv.tolist(), strict=True))
    F = sp.Matrix([sp.sympify(f).xreplace(values) for f in plant.rhs])
    H = sp.Matrix([sp.sympify(h).xreplace(values) for h in plant.outputs])
    X, U = sp.Matrix(plant.states), sp.Matrix(plant.inputs)
    if design is None:
        uv = _numbers(np.zeros(m) if u is None else u, m, "u")
        at = {**x_star, **dict(zip(plant.inputs, uv.tolist(), strict=True))}
        A = _floats(F.jacobian(X).subs(at), "dF/dx")
        description = f"plant {plant.name} at x = {xv.tolist()}, u = {uv.tolist()}"
    else:
        from ._linearize import _control

        law, phat, label = _control(design, plant, estimates, x_star)
        law = sp.Matrix(law).xreplace(values)
        uv = _floats(law.subs(x_star), "the control law").reshape(m)
        at = {**x_star, **dict(zip(plant.inputs, uv.tolist(), strict=True))}
        closed = F.xreplace(dict(zip(plant.inputs, law, strict=True)))
        residual = _floats(closed.subs(x_star), "the closed loop").ravel()
        if np.max(np.abs(residual), initial=0.0) > TRIM_ATOL:
            raise AnalysisError(
                f"x = {xv.tolist()} is not an equilibrium of the closed loop ({label}): "
                f"x' = {residual.tolist()}; linearize at a trim point of the plant"
            )
        A = _floats(closed.jacobian(X).subs(x_star), "the closed loop's Jacobian")
        description = f"closed loop of {label} on {plant.name} at x = {xv.tolist()}"
        del phat
    B = _floats(F.jacobian(U).subs(at), "dF/du")
    C = _floats(H.jacobian(X).subs(at), "dh/dx")
    return LinearModel(
        A=A,
        B=B,
        C=C,
        D=np.zeros((plant.n_outputs, m)),
        x=tuple(float(v) for v in xv),
        u=tuple(float(v) for v in uv),
        state_names=tuple(str(s) for s in plant.states),
        input_names=tuple(str(s) for s in plant.inputs),
        output_names=tuple(plant.output_names),
        description=description,
    )
