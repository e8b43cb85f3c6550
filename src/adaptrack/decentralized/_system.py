"""Interconnected systems: N subsystems with local inputs and interconnections (thesis §8.2).

Notation (thesis (8.2.1)-(8.2.4) and (8.4.1))::

    S_i:  x_i' = f_i(x_i, t) + g_i(x_i, t) u_i + H_i(x, t),     y_i = h_i(x_i, t)

The linear form (8.2.1) is the case ``f_i = A_i(t) x_i``, ``g_i = B_i(t)``, ``y_i = C_i(t) x_i``;
the nonlinear form (8.4.1) has ``f_i(x_i)``, ``g_i(x_i)`` and ``H_i(x)``. The interconnection
``H_i`` is written in the states and outputs of any subsystem (an output name stands for its
expression) and in the time symbol; each subsystem's controller sees only its own state.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import sympy as sp

from .._errors import ModelError

__all__ = ["InterconnectedSystem", "Subsystem"]

Matrix = sp.ImmutableMatrix
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def _as_symbols(value: Iterable[Any], what: str, problems: list[str]) -> tuple[sp.Symbol, ...]:
    out = []
    for v in value:
        if isinstance(v, str) and _IDENT.match(v):
            out.append(sp.Symbol(v, real=True))
        elif isinstance(v, sp.Symbol):
            out.append(v)
        else:
            problems.append(f"{what}: {v!r} is not a symbol or an identifier")
    return tuple(out)


def _number_or_expr(v: Any) -> sp.Expr | None:
    """A SymPy expression as is, a number as an exact SymPy number, anything else None (text
    is never converted here: it goes through the safe parser of a file)."""
    if isinstance(v, sp.Expr):
        return v
    if isinstance(v, bool):
        return None
    if isinstance(v, int | np.integer):
        return sp.Integer(int(v))
    if isinstance(v, float | np.floating) and np.isfinite(v):
        return sp.Rational(float(v))  # exact, and cheaper for SymPy than a Float
    return None


def _as_exprs(value: Iterable[Any], what: str, problems: list[str]) -> tuple[sp.Expr, ...]:
    out = []
    for k, v in enumerate(value):
        expr = _number_or_expr(v)
        if expr is None:
            hint = " (strings go through a file)" if isinstance(v, str) else ""
            problems.append(f"{what}[{k}]: give a SymPy expression or a number{hint}; got {v!r}")
        else:
            out.append(expr)
    return tuple(out)


def _exact_matrix(value: Any, what: str, problems: list[str]) -> sp.ImmutableMatrix:
    """A matrix of exact entries: floats become their exact rationals (exact, and far cheaper
    for SymPy's arithmetic than Floats); a symbol named ``t`` becomes the time symbol."""
    rows = value.tolist() if hasattr(value, "tolist") else value
    try:
        rows = [list(r) for r in rows]
    except TypeError:
        problems.append(f"{what}: must be a matrix (a list of rows); got {value!r}")
        return Matrix([[0]])
    t = sp.Symbol("t", real=True)  # the default time symbol of InterconnectedSystem
    out = []
    for r in rows:
        row = []
        for e in r:
            expr = _number_or_expr(e)
            if expr is None:
                problems.append(f"{what}: entry {e!r} is not a number or an expression")
                row.append(sp.S.Zero)
            elif expr.is_Float:
                row.append(sp.Rational(float(expr)))
            else:
                row.append(expr.xreplace({v: t for v in expr.free_symbols if str(v) == "t"}))
        out.append(row)
    if len({len(r) for r in out}) > 1 or not out or not out[0]:
        problems.append(f"{what}: rows of different lengths or empty")
        return Matrix([[0]])
    return Matrix(out)


def _jacobian(exprs: Iterable[sp.Expr], symbols: tuple[sp.Symbol, ...]) -> sp.ImmutableMatrix:
    # entry by entry: about three times faster than Matrix.jacobian on these small blocks,
    # which matters for designs of a thousand subsystems
    return Matrix([[e.diff(v) for v in symbols] for e in exprs])


@dataclass(frozen=True, kw_only=True)
class Subsystem:
    """One subsystem ``S_i`` of (8.2.1) / (8.4.1), with its interconnection ``H_i``.

    Parameters
    ----------
    name
        Identifier of the subsystem.
    states, inputs
        Its state ``x_i`` and input ``u_i`` symbols (or names).
    dynamics
        ``f_i(x_i, t) + g_i(x_i, t) u_i``, one expression per state, affine in ``u_i``; the
        interconnection is not part of it.
    outputs
        ``y_i``, one expression per output in ``x_i`` (and ``t``).
    output_names
        The names by which other subsystems' interconnections refer to the outputs.
    coupling
        ``H_i(x, t)`` of (8.2.1), one expression per state (``0`` where none), in any
        subsystem's states or output names and ``t``.
    """

    name: str
    states: tuple[sp.Symbol, ...]
    inputs: tuple[sp.Symbol, ...]
    dynamics: tuple[sp.Expr, ...]
    outputs: tuple[sp.Expr, ...]
    output_names: tuple[str, ...]
    coupling: tuple[sp.Expr, ...] = ()

    def __post_init__(self) -> None:
        problems: list[str] = []
        setv = object.__setattr__
        if not isinstance(self.name, str) or not _IDENT.match(self.name):
            problems.append(f"name must be an identifier; got {self.name!r}")
        setv(self, "states", _as_symbols(self.states, "states", problems))
        setv(self, "inputs", _as_symbols(self.inputs, "inputs", problems))
        setv(self, "dynamics", _as_exprs(self.dynamics, "dynamics", problems))
        setv(self, "outputs", _as_exprs(self.outputs, "outputs", problems))
        setv(self, "output_names", tuple(self.output_names))
        coupling = tuple(self.coupling) or (0,) * len(self.states)
        setv(self, "coupling", _as_exprs(coupling, "coupling", problems))
        n = len(self.states)
        if not n or not self.inputs or not self.outputs:
            problems.append("a subsystem needs at least one state, one input and one output")
        if len(self.dynamics) != n:
            problems.append(f"dynamics: {len(self.dynamics)} expressions for {n} states")
        if len(self.coupling) != n:
            problems.append(f"coupling: {len(self.coupling)} expressions for {n} states")
        if len(self.output_names) != len(self.outputs):
            problems.append(
                f"output_names: {len(self.output_names)} names for {len(self.outputs)} outputs"
            )
        bad = [o for o in self.output_names if not (isinstance(o, str) and _IDENT.match(o))]
        if bad:
            problems.append(f"output_names: {bad!r} are not identifiers")
        if not problems:
            for k, e in enumerate(self.dynamics):
                for u in self.inputs:
                    if sp.diff(e, u, 2) != 0:
                        problems.append(
                            f"dynamics[{k}] ({self.states[k]}'): not affine in {u}: {e}"
                        )
        if problems:
            raise ModelError(problems, model=getattr(self, "name", None) or None)

    @classmethod
    def linear(
        cls,
        *,
        name: str,
        A: Any,
        B: Any,
        C: Any,
        coupling: Iterable[Any] = (),
        states: Iterable[Any] | None = None,
        inputs: Iterable[Any] | None = None,
        output_names: Iterable[str] | None = None,
    ) -> Subsystem:
        """The linear form (8.2.1) from its matrices ``A_i(t)``, ``B_i(t)``, ``C_i(t)``.

        The matrices are kept as given (nothing is differentiated back out of the dynamics),
        which keeps the set-up of a thousand subsystems cheap.

        Parameters
        ----------
        name
            Identifier of the subsystem.
        A, B, C
            The matrices (nested lists, NumPy arrays or SymPy matrices; entries numbers or
            expressions in the time symbol ``t`` only).
        coupling
            ``H_i``, one expression per state (default none).
        states, inputs
            Symbols or names (default ``<name>_x1, ...`` and ``<name>_u1, ...``).
        output_names
            Names of the outputs (default ``<name>_y1, ...``).

        Examples
        --------
        >>> s = Subsystem.linear(name="S", A=[[0, 1], [0, 0]], B=[[0], [1]], C=[[1, 0]])
        >>> s.dynamics, s.is_linear
        ((S_x2, S_u1), True)
        """
        problems: list[str] = []
        mats = [_exact_matrix(m, what, problems) for m, what in ((A, "A"), (B, "B"), (C, "C"))]
        if problems:
            raise ModelError(problems, model=name)
        n, m, p = mats[0].rows, mats[1].cols, mats[2].rows
        if mats[0].shape != (n, n) or mats[1].rows != n or mats[2].cols != n:
            problems.append(f"A, B, C must be n x n, n x m, p x n; got {[x.shape for x in mats]}")
        extra = {str(v) for x in mats for v in x.free_symbols} - {"t"}
        if extra:
            problems.append(f"A, B, C may depend on t only; found {sorted(extra)}")
        if problems:
            raise ModelError(problems, model=name)
        x = tuple(states) if states is not None else tuple(f"{name}_x{k + 1}" for k in range(n))
        u = tuple(inputs) if inputs is not None else tuple(f"{name}_u{k + 1}" for k in range(m))
        ys = (
            tuple(output_names)
            if output_names is not None
            else tuple(f"{name}_y{k + 1}" for k in range(p))
        )
        xs = _as_symbols(x, "states", problems)
        us = _as_symbols(u, "inputs", problems)
        if problems or len(xs) != n or len(us) != m:
            problems.append(f"give {n} states and {m} inputs")
            raise ModelError(problems, model=name)
        A_, B_, C_ = mats
        dynamics = tuple(
            sp.Add(
                *(A_[i, j] * xs[j] for j in range(n) if A_[i, j] != 0),
                *(B_[i, k] * us[k] for k in range(m) if B_[i, k] != 0),
            )
            for i in range(n)
        )
        outputs = tuple(
            sp.Add(*(C_[i, j] * xs[j] for j in range(n) if C_[i, j] != 0)) for i in range(p)
        )
        out = cls(
            name=name,
            states=xs,
            inputs=us,
            dynamics=dynamics,
            outputs=outputs,
            output_names=ys,
            coupling=tuple(coupling),
        )
        # the cached matrices of (8.2.1), consistent with the dynamics by construction
        out.__dict__.update(A=A_, g=B_, C=C_, is_linear=True)
        return out

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    @cached_property
    def f(self) -> sp.ImmutableMatrix:
        """Drift ``f_i(x_i, t)`` (``A_i(t) x_i`` in the linear form)."""
        return Matrix([e.xreplace({u: sp.S.Zero for u in self.inputs}) for e in self.dynamics])

    @cached_property
    def g(self) -> sp.ImmutableMatrix:
        """Input matrix ``g_i(x_i, t) = d(dynamics)/du_i`` (``B_i(t)`` in the linear form)."""
        return _jacobian(self.dynamics, self.inputs)

    @cached_property
    def A(self) -> sp.ImmutableMatrix:
        """``A_i(t) = df_i/dx_i``: the matrix of (8.2.1) when :attr:`is_linear`."""
        return _jacobian(self.f, self.states)

    @cached_property
    def C(self) -> sp.ImmutableMatrix:
        """``C_i(t) = dy_i/dx_i``: the matrix of (8.2.1) when :attr:`is_linear`."""
        return _jacobian(self.outputs, self.states)

    @cached_property
    def is_linear(self) -> bool:
        """True for the linear form (8.2.1): ``f = A(t) x``, ``g = B(t)``, ``y = C(t) x``."""
        x = set(self.states)
        if self.A.free_symbols & x or self.g.free_symbols & x or self.C.free_symbols & x:
            return False
        zero = {s: sp.S.Zero for s in self.states}
        at_zero = (e.xreplace(zero) for e in (*self.f, *self.outputs))
        return all(e == 0 or sp.simplify(e) == 0 for e in at_zero)


@dataclass(frozen=True, kw_only=True)
class InterconnectedSystem:
    """N interconnected subsystems ``S = {S_1, ..., S_N}`` (8.2.4).

    Parameters
    ----------
    name
        Identifier of the system.
    subsystems
        The subsystems, in order; their state, input and output names must be distinct.
    time
        The time symbol that time-varying entries use (default ``t``).
    xi
        Optional user-given bounds ``xi_ij`` of (8.2.10), an N x N table of non-negative
        numbers: ``||h_i|| <= sum_j xi_ij ||y_j||``. Without it they are estimated.
    region
        Radius of the ball (in each subsystem's outputs or states) on which bounds are
        estimated when ``xi`` is not given (default 1).
    title, description
        Free text for reports.

    Raises
    ------
    ModelError
        With every problem: duplicate names, interconnections that use undeclared names or
        inputs.

    Examples
    --------
    >>> import sympy as sp
    >>> x1, x2, u1, u2 = sp.symbols("x1 x2 u1 u2", real=True)
    >>> s1 = Subsystem(name="S1", states=(x1,), inputs=(u1,), dynamics=(x1 + u1,),
    ...                outputs=(x1,), output_names=("y1",), coupling=(sp.sin(sp.Symbol("y2")),))
    >>> s2 = Subsystem(name="S2", states=(x2,), inputs=(u2,), dynamics=(u2,),
    ...                outputs=(x2,), output_names=("y2",))
    >>> system = InterconnectedSystem(name="pair", subsystems=(s1, s2))
    >>> system.coupling_in_states[0]
    Matrix([[sin(x2)]])
    """

    name: str
    subsystems: tuple[Subsystem, ...]
    time: sp.Symbol = field(default_factory=lambda: sp.Symbol("t", real=True))
    xi: tuple[tuple[float, ...], ...] | None = None
    region: float = 1.0
    title: str = field(default="", compare=False)
    description: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "subsystems", tuple(self.subsystems))
        problems: list[str] = []
        if not isinstance(self.name, str) or not _IDENT.match(self.name):
            problems.append(f"name must be an identifier; got {self.name!r}")
        if not self.subsystems or not all(isinstance(s, Subsystem) for s in self.subsystems):
            problems.append("subsystems: give one or more Subsystem objects")
            raise ModelError(problems, model=str(self.name))
        n = len(self.subsystems)
        if self.xi is not None:
            try:
                xi = np.asarray(self.xi, dtype=float)
            except (TypeError, ValueError):
                xi = np.full((0,), np.nan)
            if xi.shape != (n, n) or not np.all(np.isfinite(xi)) or np.any(xi < 0):
                problems.append(
                    f"xi: must be a {n} x {n} table of finite non-negative numbers; got {self.xi!r}"
                )
            else:
                object.__setattr__(self, "xi", tuple(tuple(map(float, r)) for r in xi))
        if isinstance(self.region, bool) or not (
            isinstance(self.region, int | float) and 0 < self.region < np.inf
        ):
            problems.append(f"region: must be a positive finite number; got {self.region!r}")
        seen: dict[str, str] = {}
        for s in self.subsystems:
            names = [("subsystem", s.name)]
            names += [("state", str(x)) for x in s.states]
            names += [("input", str(u)) for u in s.inputs]
            names += [("output", y) for y in s.output_names]
            for kind, label in names:
                if label == str(self.time):
                    problems.append(f"{s.name}: {kind} '{label}' is the time symbol")
                elif label in seen:
                    problems.append(f"{s.name}: {kind} '{label}' is also {seen[label]}")
                else:
                    seen[label] = f"a name in subsystem {s.name}"
        known = {str(x) for s in self.subsystems for x in s.states} | {str(self.time)}
        allowed = known | {y for r in self.subsystems for y in r.output_names}
        for s in self.subsystems:
            for e in (*s.dynamics, *s.outputs):
                extra = {str(v) for v in e.free_symbols} - {str(x) for x in s.states}
                extra -= {str(u) for u in s.inputs} | {str(self.time)}
                if extra:
                    problems.append(
                        f"{s.name}: dynamics and outputs may use only its own states, inputs and "
                        f"{self.time}; found {sorted(extra)}"
                    )
                    break
            for k, e in enumerate(s.coupling):
                extra = {str(v) for v in e.free_symbols} - allowed
                if extra:
                    problems.append(
                        f"{s.name}: coupling[{k}] uses {sorted(extra)}, which are neither states "
                        f"nor outputs nor {self.time}"
                    )
        if problems:
            raise ModelError(problems, model=self.name)

    @property
    def n_subsystems(self) -> int:
        return len(self.subsystems)

    @property
    def offsets(self) -> tuple[int, ...]:
        """Index of each subsystem's first state in the stacked state ``x`` (length N + 1)."""
        return tuple(np.cumsum([0, *(s.n_states for s in self.subsystems)]).tolist())

    @cached_property
    def states(self) -> tuple[sp.Symbol, ...]:
        """The stacked state ``x = (x_1, ..., x_N)`` of (8.2.4)."""
        return tuple(x for s in self.subsystems for x in s.states)

    @cached_property
    def output_map(self) -> dict[sp.Symbol, sp.Expr]:
        """Each output name's symbol and its expression in the states."""
        return {
            sp.Symbol(n, real=True): e
            for s in self.subsystems
            for n, e in zip(s.output_names, s.outputs, strict=True)
        }

    @cached_property
    def coupling_in_states(self) -> tuple[sp.ImmutableMatrix, ...]:
        """``H_i(x, t)`` with every output name replaced by its expression (canonical symbols)."""
        by_name = {str(v): v for v in (*self.states, self.time)}
        by_name |= {str(k): v for k, v in self.output_map.items()}
        out = []
        for s in self.subsystems:
            col = []
            for e in s.coupling:
                col.append(e.xreplace({v: by_name[str(v)] for v in e.free_symbols}))
            out.append(Matrix(col))
        return tuple(out)

    @cached_property
    def is_linear(self) -> bool:
        """True when every subsystem has the linear form (8.2.1)."""
        return all(s.is_linear for s in self.subsystems)

    @cached_property
    def is_time_varying(self) -> bool:
        """True when any subsystem matrix or interconnection depends on the time symbol."""
        for s in self.subsystems:
            for m in (s.f, s.g, Matrix(s.outputs), Matrix(s.coupling)):
                if self.time in m.free_symbols:
                    return True
        return False

    def depends_on(self, i: int) -> tuple[int, ...]:
        """The subsystems whose states enter ``H_i`` (the structure of (8.2.2)).

        Parameters
        ----------
        i
            Index of the subsystem (0-based).
        """
        used = self.coupling_in_states[i].free_symbols
        return tuple(j for j, s in enumerate(self.subsystems) if any(x in used for x in s.states))
