"""A Design as python-control systems (:func:`to_control`), and back (:func:`from_control`).

The controller becomes a ``control.NonlinearIOSystem`` with the layout of the
Design (``adaptrack.synthesis``): inputs the measured state ``x`` and the
reference vector ``r = (y_d1, y_d1', ..., y_d2, ...)``, states the controller
state ``c`` (phat, P1 row-major, filters), outputs ``u``::

    u  = u(x, c, r, d)                 the control law, (3.3.11)/(3.5.1)
    c' = c'(x, c, u, r, d)             the adaptive law and filters, e.g. (3.4.3)

The plant is ``x' = F(x, u, p)`` with its true parameters, output the state
(the controller measures x). The closed loop connects them by signal name, as
``control.interconnect`` does, plus (when a reference is given) a stateless
system that produces ``r(t)``. Gains ``d`` and true parameters ``p`` are
python-control parameters named as their symbols, so
``input_output_response(..., params={"k_1": -50.0})`` changes a gain without
exporting again. The functions are the compiled kernels of
:func:`adaptrack.codegen.compile_kernels`, the ones :func:`adaptrack.simulate`
integrates. python-control is imported when a function here is called.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import sympy as sp

from .._errors import AdaptrackError, ModelError

if TYPE_CHECKING:
    from ..model import Plant
    from ..synthesis import Design

__all__ = ["ControlSystems", "InteropError", "from_control", "to_control"]


class InteropError(AdaptrackError, ValueError):
    """A system cannot be converted (python-control missing, not affine, not symbolic)."""


class ControlSystems(NamedTuple):
    """The python-control systems of one Design (:func:`to_control`).

    Attributes
    ----------
    controller
        ``NonlinearIOSystem`` named ``"controller"``: inputs x and r, states c, outputs u.
    plant
        ``NonlinearIOSystem`` named ``"plant"``: inputs u, states x, outputs x.
    closed_loop
        ``InterconnectedSystem`` named ``"closed_loop"``: states ``[x, c]`` (plant first,
        as ``adaptrack.simulate`` orders them), inputs r (none when the reference was
        given), outputs x then u.
    """

    controller: Any
    plant: Any
    closed_loop: Any


def _control_module() -> Any:
    try:
        import control
    except ImportError:  # pragma: no cover - the interop extra installs it
        raise InteropError(
            "python-control is not installed; install it with "
            "'pip install adaptrack[interop]' (or 'pip install control')"
        ) from None
    return control


def _names(symbols: Sequence[sp.Symbol]) -> list[str]:
    return [str(s) for s in symbols]


def _vector(params: Mapping[str, Any], names: Sequence[str], defaults: Sequence[float]):
    return np.array([float(params.get(n, v)) for n, v in zip(names, defaults, strict=True)])


def to_control(
    design: Design,
    plant: Plant | None = None,
    *,
    reference: Any = None,
    backend: str = "numba",
    cache_dir: str | None = None,
) -> ControlSystems:
    """The controller, the plant and their closed loop as python-control systems.

    Parameters
    ----------
    design
        The controller (a :class:`~adaptrack.synthesis.Design`).
    plant
        The simulated (true) plant; default ``design.plant``. Same states and inputs
        as the design's, in order; its true parameters are the default ``params``.
    reference
        Optional ``r(t)``: a SymPy column in ``t = sympy.Symbol("t", real=True)`` or an
        object with ``.vector(orders)`` (as :func:`adaptrack.simulate` takes). When
        given, the closed loop contains a system ``"reference"`` producing it and has
        no inputs; otherwise r is the closed loop's input.
    backend
        ``"numba"`` (compiled, default) or ``"numpy"``, as :func:`adaptrack.simulate`.
    cache_dir
        Folder of the kernel cache (default as :func:`adaptrack.simulate`).

    Returns
    -------
    ControlSystems
        ``(controller, plant, closed_loop)``.

    Raises
    ------
    InteropError
        If python-control is not installed.
    adaptrack.codegen.CodegenError
        If the design and the plant do not fit together.

    Examples
    --------
    >>> from adaptrack import load_model, mrac
    >>> design = mrac(load_model("ex3_8_1"), gains=[-100, -50], Gamma=0.1, P0=1.0)
    >>> systems = to_control(design, backend="numpy")
    >>> systems.closed_loop.input_labels
    ['yd', 'yd_1', 'yd_2']
    """
    from ..codegen import compile_kernels

    ct = _control_module()
    plant = design.plant if plant is None else plant
    ref = reference
    if ref is not None and hasattr(ref, "vector"):
        ref = ref.vector(design.reference_orders)
    # without a reference r is an input; the compiled reference kernel is then unused
    placeholder = sp.ImmutableMatrix.zeros(len(design.reference_symbols), 1)
    k = compile_kernels(
        design, plant, placeholder if ref is None else ref, backend=backend, cache_dir=cache_dir
    )
    xs, us, cs = _names(plant.states), _names(plant.inputs), _names(design.controller_states)
    rs, ds, ps = (
        _names(design.reference_symbols),
        _names(design.gain_symbols),
        _names(plant.parameter_symbols),
    )
    n, m, nc, nr = len(xs), len(us), len(cs), len(rs)
    d0, p0 = tuple(design.gain_values), tuple(plant.true_values)

    def law(t: float, c: np.ndarray, inputs: np.ndarray, params: Mapping[str, Any]):
        inputs = np.ascontiguousarray(inputs, dtype=float)
        x, r = np.ascontiguousarray(inputs[:n]), np.ascontiguousarray(inputs[n : n + nr])
        d = _vector(params, ds, d0)
        u = np.empty(m)
        k.control(t, x, c, r, d, u)
        return x, r, d, u

    def controller_update(t, c, inputs, params):
        c = np.ascontiguousarray(c, dtype=float)
        x, r, d, u = law(t, c, inputs, params)
        out = np.empty(nc)
        k.controller_rhs(t, x, c, u, r, d, out)
        return out

    def controller_output(t, c, inputs, params):
        return law(t, np.ascontiguousarray(c, dtype=float), inputs, params)[3]

    controller = ct.nlsys(
        controller_update if nc else None,
        controller_output,
        inputs=xs + rs,
        outputs=us,
        states=cs if nc else None,
        params={**dict(zip(ds, d0, strict=True))},
        name="controller",
    )

    def plant_update(t, x, u, params):
        out = np.empty(n)
        p = _vector(params, ps, p0)
        k.plant_rhs(
            t, np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(u, dtype=float), p, out
        )
        return out

    def plant_output(t, x, u, params):
        return np.array(x, dtype=float)

    true_plant = ct.nlsys(
        plant_update,
        plant_output,
        inputs=us,
        outputs=xs,
        states=xs,
        params=dict(zip(ps, p0, strict=True)),
        name="plant",
    )
    systems = [true_plant, controller]
    inplist: list[str] = rs
    if ref is not None and nr:

        def reference_output(t, x, u, params):
            out = np.empty(nr)
            k.reference(float(t), out)
            return out

        systems.append(ct.nlsys(None, reference_output, inputs=0, outputs=rs, name="reference"))
        inplist = []
    closed = ct.interconnect(
        systems,
        inplist=inplist,
        outlist=xs + us,
        inputs=inplist,
        outputs=xs + us,
        name="closed_loop",
    )
    return ControlSystems(controller=controller, plant=true_plant, closed_loop=closed)


# ---------------------------------------------------------------- from_control
_UFUNCS: dict[str, Any] = {
    "add": lambda a, b: a + b,
    "subtract": lambda a, b: a - b,
    "multiply": lambda a, b: a * b,
    "true_divide": lambda a, b: a / b,
    "divide": lambda a, b: a / b,
    "power": lambda a, b: a**b,
    "negative": lambda a: -a,
    "positive": lambda a: a,
    "square": lambda a: a**2,
    "sqrt": sp.sqrt,
    "absolute": sp.Abs,
    "sin": sp.sin,
    "cos": sp.cos,
    "tan": sp.tan,
    "arcsin": sp.asin,
    "arccos": sp.acos,
    "arctan": sp.atan,
    "arctan2": sp.atan2,
    "sinh": sp.sinh,
    "cosh": sp.cosh,
    "tanh": sp.tanh,
    "exp": sp.exp,
    "log": sp.log,
}


def _sym(value: Any) -> Any:
    return value.expr if isinstance(value, _Symbolic) else value


class _Symbolic:
    """A SymPy expression that NumPy ufuncs and arithmetic keep symbolic.

    ``np.sin(x[0])`` in a python-control update function calls ``__array_ufunc__``
    (or, inside an object array, the method ``sin``); both map to SymPy.
    """

    __slots__ = ("expr",)

    def __init__(self, expr: Any) -> None:
        self.expr = sp.sympify(expr)

    def _sympy_(self) -> sp.Expr:
        return self.expr

    def __array_ufunc__(self, ufunc: Any, method: str, *inputs: Any, **kwargs: Any) -> Any:
        fn = _UFUNCS.get(ufunc.__name__)
        if method != "__call__" or fn is None or kwargs:
            return NotImplemented
        if any(isinstance(v, np.ndarray) for v in inputs):
            # an array with a symbol (A * x[0]): as an object array, numpy loops over
            # the entries and calls their operators and methods
            return ufunc(*(np.asarray(v, dtype=object) for v in inputs))
        return _Symbolic(fn(*(_sym(v) for v in inputs)))

    def __float__(self) -> float:
        raise TypeError(
            f"{self.expr} is symbolic: the function converts it to a float (math.* or float())"
        )

    def __bool__(self) -> bool:
        raise TypeError(f"the function branches on the symbolic value {self.expr}")


def _binary(op: Any, reflected: bool = False) -> Any:
    def method(self: _Symbolic, other: Any) -> Any:
        if isinstance(other, np.ndarray):
            return NotImplemented
        a, b = (other, self.expr) if reflected else (self.expr, other)
        return _Symbolic(op(_sym(a), _sym(b)))

    return method


def _unary(fn: Any) -> Any:
    # the object-array loop of a ufunc (np.sin(x) for an array x) calls the entries'
    # method of the ufunc's name
    def method(self: _Symbolic) -> _Symbolic:
        return _Symbolic(fn(self.expr))

    return method


#: Python operators -> the ufunc they compute
_OPERATORS = {
    "add": "add",
    "sub": "subtract",
    "mul": "multiply",
    "truediv": "true_divide",
    "pow": "power",
}
for _dunder, _ufunc in _OPERATORS.items():
    setattr(_Symbolic, f"__{_dunder}__", _binary(_UFUNCS[_ufunc]))
    setattr(_Symbolic, f"__r{_dunder}__", _binary(_UFUNCS[_ufunc], reflected=True))
for _dunder, _ufunc in (("neg", "negative"), ("pos", "positive"), ("abs", "absolute")):
    setattr(_Symbolic, f"__{_dunder}__", _unary(_UFUNCS[_ufunc]))
for _ufunc, _fn in _UFUNCS.items():
    if _ufunc not in (*_OPERATORS.values(), "divide"):
        setattr(_Symbolic, _ufunc, _unary(_fn))


_IDENT = re.compile(r"\W+")


def _symbol(label: str) -> sp.Symbol:
    # python-control's default labels are "x[0]"; the model layer wants plain names
    name = _IDENT.sub("_", label).strip("_") or "s"
    return sp.Symbol(name if not name[0].isdigit() else f"s{name}", real=True)


def _evaluate(fn: Any, what: str, name: str, args: tuple) -> list[sp.Expr]:
    try:
        value = fn(*args)
    except Exception as exc:  # user code: any failure means it is not symbolic
        raise InteropError(
            f"cannot evaluate the {what} function of {name!r} with SymPy symbols "
            f"({type(exc).__name__}: {exc}); write it with NumPy ufuncs (np.sin, ...) or SymPy "
            "functions, without math.* calls or branches on the state"
        ) from None
    entries = np.atleast_1d(np.asarray(value, dtype=object)).ravel().tolist()
    out = []
    for e in entries:
        try:
            out.append(sp.sympify(_sym(e), strict=True))
        except (sp.SympifyError, TypeError):
            raise InteropError(
                f"the {what} function of {name!r} returned {e!r}, not a symbolic expression"
            ) from None
    return out


def from_control(sys: Any, *, parameters: Sequence[str] = (), name: str | None = None) -> Plant:
    """A :class:`~adaptrack.Plant` from a python-control nonlinear system affine in u.

    The update function is called once with SymPy symbols for the time, the
    states, the inputs and the parameters (``sys.params``); NumPy ufuncs
    (``np.sin``, ...), arithmetic and SymPy functions stay symbolic. The result
    must be ``x' = f(x, p) + g(x, p) u``, affine in the unknown parameters, and
    time-invariant.

    Parameters
    ----------
    sys
        A ``control.NonlinearIOSystem`` (continuous time).
    parameters
        Names of entries of ``sys.params`` that are unknown to the controller
        (the Plant's parameters, their values the true ones); the other entries are
        known constants.
    name
        The Plant's name (default ``sys.name``).

    Returns
    -------
    Plant
        States, inputs and outputs named by the system's labels (``x[0]`` becomes ``x_0``);
        outputs from the output function (the states when the system has none).

    Raises
    ------
    InteropError
        Not a continuous-time nonlinear system; a parameter not in ``sys.params``; the
        functions cannot be evaluated with symbols; the result depends on time or is not
        affine in u or in the unknown parameters.

    Examples
    --------
    >>> import numpy as np, control
    >>> sys = control.nlsys(lambda t, x, u, params: np.array([params["p"] * np.sin(x[1]),
    ...     -x[0] ** 2 + u[0]]), lambda t, x, u, params: x[0], states=["x1", "x2"],
    ...     inputs=["u"], outputs=["y"], params={"p": 1.0}, name="ex3_8_1")
    >>> from_control(sys, parameters=["p"]).rhs
    (p*sin(x2), u - x1**2)
    """
    from ..model import Plant

    ct = _control_module()
    if not isinstance(sys, ct.NonlinearIOSystem) or isinstance(sys, ct.InterconnectedSystem):
        raise InteropError(
            f"from_control needs a control.NonlinearIOSystem (nlsys); got {type(sys).__name__}"
        )
    label = name or sys.name
    if not ct.isctime(sys):
        raise InteropError(
            f"system {label!r} is discrete-time (dt = {sys.dt}); give a continuous one"
        )
    params = dict(sys.params)
    unknown = [p for p in parameters if p not in params]
    if unknown:
        raise InteropError(
            f"parameters {unknown} are not in the system's params {sorted(params)}; name "
            "entries of sys.params"
        )
    t = sp.Symbol("t", real=True)
    x = [_symbol(s) for s in sys.state_labels]
    u = [_symbol(s) for s in sys.input_labels]
    psyms = {k: _symbol(k) for k in params}
    args_x = np.array([_Symbolic(s) for s in x], dtype=object)
    args_u = np.array([_Symbolic(s) for s in u], dtype=object)
    args_p = {k: _Symbolic(s) for k, s in psyms.items()}
    rhs = _evaluate(sys.updfcn, "update", label, (_Symbolic(t), args_x, args_u, args_p))
    if sys.noutputs and sys.output_index != sys.state_index:
        outputs = _evaluate(sys.outfcn, "output", label, (_Symbolic(t), args_x, args_u, args_p))
    else:
        outputs = list(x)
    if any(t in e.free_symbols for e in [*rhs, *outputs]):
        raise InteropError(
            f"system {label!r} is time-varying (its functions use t); adaptrack plants are "
            "time-invariant"
        )
    try:
        return Plant(
            name=_IDENT.sub("_", label),
            states=tuple(x),
            inputs=tuple(u),
            rhs=tuple(rhs),
            outputs=tuple(outputs),
            parameters=tuple((psyms[k], float(params[k])) for k in parameters),
            constants=tuple((psyms[k], float(v)) for k, v in params.items() if k not in parameters),
            output_names=tuple(_symbol(s).name for s in sys.output_labels)
            if sys.noutputs and len(outputs) == sys.noutputs
            else (),
            description=f"converted from the python-control system {sys.name!r}",
        )
    except ModelError as exc:
        raise InteropError(f"system {label!r} is not a model adaptrack accepts: {exc}") from None
