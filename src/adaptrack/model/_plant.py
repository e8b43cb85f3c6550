"""The symbolic plant model ``x' = f(x, p) + g(x, p) u, y = h(x)``.

Notation (thesis Assumptions 3.3.1 and 3.7.1; docs/errata.md)::

    x' = F(x, u, p) = f(x, p) + g(x, p) u,      y = h(x)
    f(x, p) = f0(x) + psi(x) p                  (n x q matrix psi)
    g(x, p) = g0(x) + sum_k p_k G_k(x)          (n x m matrices G_k)
    g(x, p) - g(x, phat) = psi0(x) ptilde       (scalar u: psi0[:, k] = G_k[:, 0])

A :class:`Plant` is immutable and validated on construction: the right-hand
side must be affine in u and affine in p (a bilinear term ``p*u`` is allowed,
``p1*p2``, ``sin(p)``, ``p/(1+p)``, ``abs(p)`` and ``u**2`` are not). Affinity
is decided by differentiating twice, never by expanding the equations, so a
short non-affine text such as ``(x1 + u)**100`` is refused quickly. A plant
may declare its domain, inequalities ``g(x) > 0`` the states must satisfy.
Every problem of a model is collected and reported in one :class:`~adaptrack.ModelError` that
names the equation and the offending term.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import sympy as sp

from .._errors import ModelError
from ._affine import _MAX_TERMS_SEARCHED, _cheap, _is_zero, _not_affine
from ._fields import _domain, _exprs, _symbols, _values

__all__ = ["FastSubsystem", "Plant"]

Matrix = sp.ImmutableMatrix


@dataclass(frozen=True, kw_only=True)
class FastSubsystem:
    """Fast (unmodelled) dynamics ``mu z' = F2(x, z, u, p)`` of Example 7.2.1.

    Parameters
    ----------
    states
        The fast states z, ordered.
    rhs
        F2, one expression per fast state (the right-hand side *times* mu).
    mu
        Value of the small parameter mu > 0 used when the full-order model is
        simulated (finite).

    Raises
    ------
    ModelError
        If the sizes differ, a state is not a symbol or mu is not a positive
        finite number.

    Examples
    --------
    >>> import sympy as sp
    >>> z, u = sp.symbols("z u", real=True)
    >>> FastSubsystem(states=(z,), rhs=(-z + u,), mu=0.01).mu
    0.01
    >>> FastSubsystem(states=(z,), rhs=(-z + u,), mu=float("inf"))
    Traceback (most recent call last):
    ...
    adaptrack._errors.ModelError: mu must be finite; got inf
    """

    states: tuple[sp.Symbol, ...]
    rhs: tuple[sp.Expr, ...]
    mu: float

    def __post_init__(self) -> None:
        problems: list[str] = []
        object.__setattr__(self, "states", _symbols(self.states, "fast states", problems))
        object.__setattr__(self, "rhs", _exprs(self.rhs, "fast rhs", problems))
        if len(self.rhs) != len(self.states):
            problems.append(
                f"fast subsystem has {len(self.states)} states but {len(self.rhs)} equations"
            )
        try:
            mu = float(self.mu)
        except (TypeError, ValueError):
            problems.append(f"mu must be a number; got {self.mu!r}")
            mu = 0.0
        if not mu > 0:
            problems.append(f"mu must be positive; got {self.mu!r}")
        elif not math.isfinite(mu):
            problems.append(f"mu must be finite; got {self.mu!r}")
        object.__setattr__(self, "mu", mu)
        if problems:
            raise ModelError(problems)


@dataclass(frozen=True, kw_only=True, eq=True)
class Plant:
    """A control-affine plant ``x' = f(x,p) + g(x,p) u``, ``y = h(x)``, affine in p.

    Parameters
    ----------
    name
        Identifier of the model.
    states, inputs
        Ordered state and input symbols (or names; names become real symbols).
    rhs
        ``F(x, u, p)``, one expression per state. Split here into
        ``f0 + psi p`` and ``g0 + sum_k p_k G_k`` (Assumptions 3.3.1, 3.7.1).
    outputs
        ``h(x)``, one expression per output (functions of the states only).
    parameters
        Unknown parameters with their true values ``{p: value}`` (the true
        values are used only to simulate the real plant).
    constants
        Known constants ``{c: value}``: kept symbolic for display, substituted
        for numerics.
    fast
        Optional :class:`FastSubsystem` ``mu z' = F2(x, z, u, p)``; the slow
        right-hand side may then depend on z. :meth:`reduce` gives the
        mu = 0 design model.
    output_names
        Names of the outputs (default ``y1, y2, ...``, or ``y`` for one).
    operating_point
        Nominal state about which zero dynamics are linearized (default origin).
    complementary_coordinates
        Optional user-given z2 of the normal form (5.2.5).
    domain
        Where the model holds: ``(label, g)`` pairs, each meaning ``g(x) > 0`` (for example
        ``("x1 > 0", x1)``); g depends on states and constants only. Empty (the default)
        means the whole state space. The operating point must lie inside. A simulation
        checks x(0) against it and stops a run that leaves it.
    title, description
        Free text for reports.

    Raises
    ------
    ModelError
        With every problem found: dimensions, undeclared symbols, terms not
        affine in u or p (named with their equation).

    Examples
    --------
    >>> import sympy as sp
    >>> x1, x2, u, p = sp.symbols("x1 x2 u p", real=True)
    >>> plant = Plant(name="ex3_8_1", states=(x1, x2), inputs=(u,),
    ...               rhs=(p*sp.sin(x2), -x1**2 + u), outputs=(x1,), parameters={p: 1.0})
    >>> plant.psi
    Matrix([
    [sin(x2)],
    [      0]])
    >>> ball = Plant(name="ball", states=(x1, x2), inputs=(u,), rhs=(x2, 1 - u / x1**2),
    ...              outputs=(x1,), operating_point=(1.0, 0.0), domain=[("x1 > 0", x1)])
    >>> ball.domain
    (('x1 > 0', x1),)
    >>> ball.outside_domain([-0.5, 0.0])
    ('x1 > 0',)
    """

    name: str
    states: tuple[sp.Symbol, ...]
    inputs: tuple[sp.Symbol, ...]
    rhs: tuple[sp.Expr, ...]
    outputs: tuple[sp.Expr, ...]
    parameters: tuple[tuple[sp.Symbol, float], ...] = ()
    constants: tuple[tuple[sp.Symbol, float], ...] = ()
    fast: FastSubsystem | None = None
    output_names: tuple[str, ...] = ()
    operating_point: tuple[float, ...] = ()
    complementary_coordinates: tuple[sp.Expr, ...] | None = None
    domain: tuple[tuple[str, sp.Expr], ...] = ()
    title: str = field(default="", compare=False)
    description: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        problems: list[str] = []
        setv = object.__setattr__
        if not isinstance(self.name, str) or not self.name:
            problems.append(f"name must be a non-empty string; got {self.name!r}")
        setv(self, "states", _symbols(self.states, "states", problems))
        setv(self, "inputs", _symbols(self.inputs, "inputs", problems))
        setv(self, "rhs", _exprs(self.rhs, "rhs", problems))
        setv(self, "outputs", _exprs(self.outputs, "outputs", problems))
        setv(self, "parameters", _values(self.parameters, "parameter", problems))
        setv(self, "constants", _values(self.constants, "constant", problems))
        names = tuple(self.output_names) or (
            ("y",)
            if len(self.outputs) == 1
            else tuple(f"y{i + 1}" for i in range(len(self.outputs)))
        )
        setv(self, "output_names", names)
        op = tuple(float(v) for v in self.operating_point) or (0.0,) * len(self.states)
        setv(self, "operating_point", op)
        if self.complementary_coordinates is not None:
            setv(
                self,
                "complementary_coordinates",
                _exprs(self.complementary_coordinates, "complementary_coordinates", problems),
            )
        setv(self, "domain", _domain(self.domain, problems))
        if problems:
            raise ModelError(problems, model=self.name or None)
        self._validate(problems)
        if problems:
            raise ModelError(problems, model=self.name)

    # ---------------------------------------------------------------- validation
    def _validate(self, problems: list[str]) -> None:
        n, m = len(self.states), len(self.inputs)
        if n == 0:
            problems.append("a plant needs at least one state")
        if m == 0:
            problems.append("a plant needs at least one input")
        if len(self.rhs) != n:
            problems.append(f"{n} states but {len(self.rhs)} state equations")
        if len(self.outputs) == 0:
            problems.append("a plant needs at least one output")
        if len(self.output_names) != len(self.outputs):
            problems.append(
                f"{len(self.outputs)} outputs but {len(self.output_names)} output names"
            )
        if len(self.operating_point) != n:
            problems.append(
                f"operating point has {len(self.operating_point)} entries, expected {n}"
            )
        fast_states = self.fast.states if self.fast else ()
        declared = [
            *self.states,
            *self.inputs,
            *self.parameter_symbols,
            *self.constant_symbols,
            *fast_states,
        ]
        seen: set[sp.Symbol] = set()
        for s in declared:
            if s in seen:
                problems.append(f"name '{s}' is declared twice")
            seen.add(s)
        allowed_rhs = set(declared)
        for i, (x, e) in enumerate(zip(self.states, self.rhs, strict=False)):
            extra = e.free_symbols - allowed_rhs
            if extra:
                problems.append(f"equation {x}': undeclared symbols {_names(extra)}")
            del i
        allowed_h = set(self.states) | set(self.constant_symbols)
        for yname, h in zip(self.output_names, self.outputs, strict=False):
            extra = h.free_symbols - allowed_h
            if extra:
                problems.append(
                    f"output {yname}: may depend only on states and constants; got {_names(extra)}"
                )
        for label, g in self.domain:
            extra = g.free_symbols - allowed_h
            if extra:
                problems.append(
                    f"domain {label!r}: may depend only on states and constants; "
                    f"got {_names(extra)}"
                )
        if not problems and len(self.operating_point) == n:
            outside = self.outside_domain(self.operating_point)
            if outside:
                point = ", ".join(
                    f"{x} = {v:g}" for x, v in zip(self.states, self.operating_point, strict=True)
                )
                problems.append(
                    f"operating point ({point}) is outside the domain ({', '.join(outside)} "
                    "fails): give an operating_point inside it"
                )
        if self.fast is not None:
            allowed_fast = allowed_rhs
            for z, e in zip(self.fast.states, self.fast.rhs, strict=False):
                extra = e.free_symbols - allowed_fast
                if extra:
                    problems.append(f"fast equation {z}': undeclared symbols {_names(extra)}")
        if problems:
            return
        self._check_affine(problems)

    def _check_affine(self, problems: list[str]) -> None:
        u, p = self.inputs, self.parameter_symbols
        for x, e in zip(self.states, self.rhs, strict=True):
            for syms, what in ((u, "input"), (p, "parameter")):
                bad_pairs = [
                    (a, b) for i, a in enumerate(syms) for b in syms[i:] if _not_affine(e, a, b)
                ]
                if not bad_pairs:
                    continue
                names = _names({s for pair in bad_pairs for s in pair})
                expanded = sp.expand(e) if _cheap(e) else e
                terms = []  # the first three offending terms are shown
                for t in sp.Add.make_args(expanded)[:_MAX_TERMS_SEARCHED]:
                    if any(_not_affine(t, a, b) for a, b in bad_pairs):
                        terms.append(t)
                        if len(terms) == 3:
                            break
                shown = ", ".join(_short(t) for t in terms[:3]) or _short(e)
                problems.append(
                    f"equation {x}': not affine in {what}s {names}: offending term {shown}"
                )
        if self.fast is not None:
            for z, e in zip(self.fast.states, self.fast.rhs, strict=True):
                bad = [a for a in u if any(_not_affine(e, a, b) for b in u)]
                if bad:
                    problems.append(f"fast equation {z}': not affine in inputs {_names(set(bad))}")

    def outside_domain(self, x: Sequence[float]) -> tuple[str, ...]:
        """Labels of the :attr:`domain` inequalities that state ``x`` violates.

        Parameters
        ----------
        x : Sequence[float]
            A value of every state, in the order of :attr:`states`.

        Returns
        -------
        tuple of str
            Empty when ``x`` is inside the domain (or there is none). An inequality whose
            value at ``x`` is not a finite real number counts as violated.
        """
        point = {**self.constant_values, **dict(zip(self.states, map(float, x), strict=True))}
        out = []
        for label, g in self.domain:
            try:
                value = complex(g.evalf(17, subs=point))
            except (TypeError, ValueError, ZeroDivisionError, OverflowError):
                value = complex(float("nan"))
            if not (value.imag == 0 and value.real > 0):
                out.append(label)
        return tuple(out)

    # ------------------------------------------------------------------- symbols
    @property
    def parameter_symbols(self) -> tuple[sp.Symbol, ...]:
        """The unknown parameters p, in order."""
        return tuple(s for s, _ in self.parameters)

    @property
    def true_values(self) -> tuple[float, ...]:
        """True values of p, in the order of :attr:`parameter_symbols`."""
        return tuple(v for _, v in self.parameters)

    @property
    def constant_symbols(self) -> tuple[sp.Symbol, ...]:
        """The known constants, in order."""
        return tuple(s for s, _ in self.constants)

    @property
    def constant_values(self) -> dict[sp.Symbol, float]:
        """``{constant: value}`` for substitution."""
        return dict(self.constants)

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    @property
    def n_outputs(self) -> int:
        return len(self.outputs)

    @property
    def n_parameters(self) -> int:
        return len(self.parameters)

    @property
    def is_siso(self) -> bool:
        return self.n_inputs == 1 and self.n_outputs == 1

    @property
    def is_square(self) -> bool:
        return self.n_inputs == self.n_outputs

    # -------------------------------------------------------------------- splits
    # cached_property writes to the instance __dict__, which a frozen dataclass
    # allows; the values are pure functions of the (immutable) fields.
    @cached_property
    def f(self) -> sp.ImmutableMatrix:
        """Drift ``f(x, p) = F(x, 0, p)`` (n x 1)."""
        zero = {ui: 0 for ui in self.inputs}
        return Matrix([e.subs(zero) for e in self.rhs])

    @cached_property
    def g(self) -> sp.ImmutableMatrix:
        """Input matrix ``g(x, p) = dF/du`` (n x m); column j is g_j."""
        return Matrix(
            self.n_states, self.n_inputs, lambda i, j: sp.diff(self.rhs[i], self.inputs[j])
        )

    @cached_property
    def psi(self) -> sp.ImmutableMatrix:
        """``psi(x) = df/dp`` (n x q), so that ``f = f0 + psi p``."""
        p = self.parameter_symbols
        return Matrix(self.n_states, len(p), lambda i, k: sp.diff(self.f[i], p[k]))

    @cached_property
    def f0(self) -> sp.ImmutableMatrix:
        """``f0(x) = f(x, 0)`` (n x 1)."""
        return self.f.subs({pk: 0 for pk in self.parameter_symbols})

    @cached_property
    def g0(self) -> sp.ImmutableMatrix:
        """``g0(x) = g(x, 0)`` (n x m)."""
        return self.g.subs({pk: 0 for pk in self.parameter_symbols})

    @cached_property
    def G(self) -> tuple[sp.ImmutableMatrix, ...]:
        """``G_k(x) = dg/dp_k`` (n x m each), so that ``g = g0 + sum_k p_k G_k``."""
        return tuple(self.g.diff(pk).as_immutable() for pk in self.parameter_symbols)

    def psi0(self, j: int = 0) -> sp.ImmutableMatrix:
        """``psi0_j(x)`` (n x q) with ``g_j(x,p) - g_j(x,phat) = psi0_j(x) ptilde``.

        Column k is ``G_k[:, j]``; for a scalar input ``psi0 = psi0(0)``.
        """
        if not 0 <= j < self.n_inputs:
            raise IndexError(f"input index {j} out of range for {self.n_inputs} inputs")
        q = self.n_parameters
        return Matrix(self.n_states, q, lambda i, k: self.G[k][i, j])

    @property
    def linear_in_parameters(self) -> bool:
        """Always true for a constructed plant (validated); kept for reports."""
        return True

    def with_parameters(self, values: Mapping[sp.Symbol, Any]) -> tuple[sp.ImmutableMatrix, ...]:
        """``(f, g)`` with parameters replaced by ``values`` (symbols or numbers)."""
        return self.f.subs(values), self.g.subs(values)

    # ------------------------------------------------------------ fast subsystem
    def reduce(self) -> Plant:
        """The mu = 0 design model (7.2.10)-(7.2.11).

        With ``x' = f1 + F1 z + g1 u`` and ``mu z' = f2 + F2 z + G2 u`` (7.2.9),
        setting mu = 0 gives ``z = -F2^{-1}(f2 + G2 u)`` and
        ``x' = (f1 - F1 F2^{-1} f2) + (g1 - F1 F2^{-1} G2) u``.

        Raises
        ------
        ModelError
            If there is no fast subsystem, F2 is not affine in z, the slow
            dynamics are not affine in z, F2 is singular, or the reduced model
            is not affine in p.
        """
        if self.fast is None:
            raise ModelError("plant has no fast subsystem to reduce", model=self.name)
        z = self.fast.states
        problems = []
        for label, rows, states in (
            ("fast", self.fast.rhs, self.fast.states),
            ("slow", self.rhs, self.states),
        ):
            for s, e in zip(states, rows, strict=True):
                if any(_not_affine(e, a, b) for a in z for b in z):
                    problems.append(
                        f"{label} equation {s}': not affine in fast states "
                        f"{_names(set(z))}; cannot reduce"
                    )
        if problems:
            raise ModelError(problems, model=self.name)
        F2 = sp.Matrix(self.fast.rhs).jacobian(sp.Matrix(z))
        if _is_zero(F2.det()):
            raise ModelError(
                f"fast subsystem coefficient dF2/dz = {F2.tolist()} is singular; "
                "z cannot be eliminated at mu = 0",
                model=self.name,
            )
        rest = sp.Matrix(self.fast.rhs).subs({zi: 0 for zi in z})
        z_star = -F2.LUsolve(rest)
        subs = dict(zip(z, z_star, strict=True))
        rhs = tuple(sp.expand(e.subs(subs)) for e in self.rhs)
        return Plant(
            name=f"{self.name}_reduced",
            states=self.states,
            inputs=self.inputs,
            rhs=rhs,
            outputs=self.outputs,
            parameters=self.parameters,
            constants=self.constants,
            output_names=self.output_names,
            operating_point=self.operating_point,
            complementary_coordinates=self.complementary_coordinates,
            domain=self.domain,
            title=(self.title + " (reduced, mu = 0)") if self.title else "",
            description=self.description,
        )

    def design_model(self) -> Plant:
        """The model a design uses: :meth:`reduce` if there is a fast part, else self."""
        return self.reduce() if self.fast is not None else self

    # -------------------------------------------------------------------- identity
    @cached_property
    def content_hash(self) -> str:
        """Stable SHA-256 of the model's content (used to key compiled kernels).

        Built from ``sympy.srepr`` of every field that changes the mathematics,
        so it is the same across processes and sessions.
        """
        parts = [
            self.name,
            repr([sp.srepr(s) for s in self.states]),
            repr([sp.srepr(s) for s in self.inputs]),
            repr([sp.srepr(e) for e in self.rhs]),
            repr([sp.srepr(e) for e in self.outputs]),
            repr([(sp.srepr(s), v) for s, v in self.parameters]),
            repr([(sp.srepr(s), v) for s, v in self.constants]),
            repr(self.output_names),
            repr(self.operating_point),
        ]
        if self.fast is not None:
            parts += [
                repr([sp.srepr(s) for s in self.fast.states]),
                repr([sp.srepr(e) for e in self.fast.rhs]),
                repr(self.fast.mu),
            ]
        if self.complementary_coordinates is not None:
            parts.append(repr([sp.srepr(e) for e in self.complementary_coordinates]))
        if self.domain:  # appended only when declared: models without one keep their hash
            parts.append(repr([(label, sp.srepr(g)) for label, g in self.domain]))
        return hashlib.sha256("\x1f".join(parts).encode()).hexdigest()

    def __hash__(self) -> int:
        return hash(self.content_hash)

    # ------------------------------------------------------------------- display
    def __repr__(self) -> str:
        def names(xs: Iterable[Any]) -> str:
            return ", ".join(str(s) for s in xs)

        extra = f", fast=({names(self.fast.states)}; mu={self.fast.mu:g})" if self.fast else ""
        return (
            f"Plant({self.name!r}: x=({names(self.states)}), u=({names(self.inputs)}), "
            f"p=({names(self.parameter_symbols)}), y=({names(self.outputs)}){extra})"
        )

    def equations(self) -> list[tuple[str, sp.Expr]]:
        """``[(label, expression)]`` for display: state equations then outputs."""
        rows = [(f"{x}'", e) for x, e in zip(self.states, self.rhs, strict=True)]
        if self.fast is not None:
            rows += [(f"mu*{z}'", e) for z, e in zip(self.fast.states, self.fast.rhs, strict=True)]
        rows += [(n, h) for n, h in zip(self.output_names, self.outputs, strict=True)]
        return rows

    def _repr_latex_(self) -> str:
        lines = []
        for x, e in zip(self.states, self.rhs, strict=True):
            lines.append(rf"\dot{{{sp.latex(x)}}} &= {sp.latex(e)}")
        if self.fast is not None:
            for z, e in zip(self.fast.states, self.fast.rhs, strict=True):
                lines.append(rf"\mu \dot{{{sp.latex(z)}}} &= {sp.latex(e)}")
        for n, h in zip(self.output_names, self.outputs, strict=True):
            lines.append(rf"{sp.latex(sp.Symbol(n))} &= {sp.latex(h)}")
        return r"$\begin{aligned}" + r" \\ ".join(lines) + r"\end{aligned}$"

    def _repr_markdown_(self) -> str:
        return self.to_markdown()

    def to_markdown(self) -> str:
        """A Markdown description: equations, parameters and constants."""
        out = [f"### {self.title or self.name}", ""]
        if self.description:
            out += [self.description.strip(), ""]
        out += ["| | |", "|---|---|"]
        for label, e in self.equations():
            out.append(f"| `{label}` | `{e}` |")
        out.append("")
        if self.parameters:
            out.append(
                "Unknown parameters (true values): "
                + ", ".join(f"`{s}` = {v:g}" for s, v in self.parameters)
            )
        if self.constants:
            out.append("Known constants: " + ", ".join(f"`{s}` = {v:g}" for s, v in self.constants))
        if self.fast is not None:
            out.append(f"Fast subsystem with mu = {self.fast.mu:g}.")
        return "\n".join(out) + "\n"


def _short(expr: sp.Expr, limit: int = 80) -> str:
    text = str(expr)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _names(symbols: Iterable[sp.Symbol]) -> str:
    return ", ".join(sorted(str(s) for s in symbols))
