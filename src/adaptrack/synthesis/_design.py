"""The Design: a controller as symbolic expressions with a fixed layout.

Every synthesis method (one module each) is a function ``Plant, options ->
Design``. A Design is the contract between synthesis and codegen: ordered
symbol tuples fix every array layout, and every expression is written in
those symbols only, so codegen can compile it without knowing the method.

Symbols and layouts
-------------------
``x``  plant states (``plant.states``), ``u`` inputs (``plant.inputs``),
``p``  true parameters (``plant.parameter_symbols``; used only by the
       Lyapunov function, through ``ptilde = p - phat``),
``c``  the controller's own state (phat, then P1 row-major, then filters),
``r``  the reference vector ``(y_d1, y_d1', ..., y_d1^(rho_1), y_d2, ...)``,
``d``  runtime design constants (gains, a0, Gamma^{-1} entries): their values
       are passed at run time, so a batch over gains compiles once.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from ..model import Plant
from ..model._digest import Memo, expression_digest
from ._options import SynthesisError

if TYPE_CHECKING:
    from ._law import TrackingLaw

__all__ = ["METRICS", "Adaptation", "Design"]

#: controller states besides the estimates that the notebook display writes out (more
#: are named only: the P1 of a fourth-order plant alone has 16 long equations)
_SHOWN_STATES = 6

#: metric of an adaptive law ``phat' = W tau`` -> what W is and the term of V it pairs with
METRICS: Mapping[str, str] = {
    "inverse": "W = Gamma^-1, V has ptilde^T Gamma ptilde",
    "direct": "W = Gamma, V has ptilde^T Gamma^-1 ptilde",
}


@dataclass(frozen=True, kw_only=True)
class Adaptation:
    """The adaptation matrix of an adaptive law and the metric its Lyapunov function uses.

    Every adaptive law here reads ``phat' = W tau`` and its V contains
    ``ptilde^T W^{-1} ptilde``; projection, sigma-modification and dead zone
    (:func:`modify`) must act in that metric (docs/robust.md).

    Parameters
    ----------
    matrix
        ``W`` as q x q runtime symbols (entries of the Design's ``gain_symbols``):
        ``Gammainv_i_j`` for Algorithms I-III, ``Gamma_i_j`` for Algorithm IV.
    metric
        ``"inverse"`` (W = Gamma^{-1}, V has ptilde^T Gamma ptilde: (3.4.2),
        (4.2.5), (5.3.12c)) or ``"direct"`` (W = Gamma, V has ptilde^T Gamma^{-1}
        ptilde: Algorithm IV); the keys of :data:`METRICS`.
    rate_filter
        Indices of the controller states whose rows are driven by ``Y_p phat'``
        (Algorithm IV's ``eta' = A1 eta + Y_p phat'``, one per error entry); a
        modification of phat' rewrites them too. Empty for the other laws.

    Examples
    --------
    >>> import sympy as sp
    >>> a = Adaptation(matrix=sp.ImmutableMatrix([[sp.Symbol("Gammainv_1_1")]]), metric="inverse")
    >>> a.text
    'W = Gamma^-1, V has ptilde^T Gamma ptilde'
    """

    matrix: sp.ImmutableMatrix
    metric: str
    rate_filter: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if self.metric not in METRICS:
            raise SynthesisError(
                f"Adaptation.metric must be one of {', '.join(METRICS)}; got {self.metric!r}"
            )
        if not isinstance(self.matrix, sp.MatrixBase) or self.matrix.rows != self.matrix.cols:
            raise SynthesisError(
                f"Adaptation.matrix must be a square matrix of symbols; got {self.matrix!r}"
            )

    @property
    def text(self) -> str:
        """What W is and the term of V it pairs with (for descriptions and records)."""
        return METRICS[self.metric]


@dataclass(frozen=True, kw_only=True)
class Design:
    """A synthesized controller (see the module docstring for the symbols).

    Construction checks the layout (lengths, shapes, the estimate slice, the
    adaptation matrix) and raises :class:`SynthesisError` naming every problem;
    it does not check which symbols the expressions use (codegen names those).

    Parameters
    ----------
    method
        Short name: ``"exact"``, ``"nonadaptive"``, ``"mrac"``, ... (the registry's
        name of the method, :func:`method`).
    plant
        The design model the controller was built for.
    controller_states, controller_init
        ``c`` and its default initial value (same length).
    reference_symbols, reference_orders
        ``r`` and, per output, the highest derivative of y_d it contains.
    gain_symbols, gain_values
        ``d`` and the values chosen by the options.
    control
        ``u(x, c, r, d)``, m x 1.
    controller_rhs
        ``c'(x, c, u, r, d)``, len(c) x 1 (empty for static controllers).
    error
        Tracking error ``e(x, c, r, d) = yhat - Y_d`` (3.3.18), N x 1.
    lyapunov
        ``V(x, c, r, d, p)`` that must not increase along runs, or None.
    guard
        ``beta_hat`` (SISO) or ``det S_hat`` (MIMO) in ``(x, c, d)``: a run
        stops when its magnitude falls below a threshold.
    estimate_slice
        ``(start, stop)`` of phat inside c (``(0, 0)`` when not adaptive).
    adaptation
        The adaptation matrix and metric of an adaptive law (:class:`Adaptation`),
        None for a static design or one whose estimates are not adapted by a law
        of that form.
    zero_dynamics
        The complementary coordinates z2 (expressions in x) of a design with zero
        dynamics (Ch. 5), so a diverging run can name them; empty otherwise.
    A1
        The error-dynamics matrix (companion form, Hurwitz), numeric.
    options
        The resolved options, for manifests.
    description
        One paragraph on the law, the theorem and the choices made.

    Examples
    --------
    >>> from adaptrack import load_model
    >>> from adaptrack.synthesis import mrac
    >>> d = mrac(load_model("ex3_8_1"), gains=[-100, -50], Gamma=0.1, P0=1.0)
    >>> d.adaptive, d.estimate_slice, d.adaptation.metric, d.n_controller_states
    (True, (0, 1), 'inverse', 5)
    """

    method: str
    plant: Plant
    controller_states: tuple[sp.Symbol, ...]
    controller_init: tuple[float, ...]
    reference_symbols: tuple[sp.Symbol, ...]
    reference_orders: tuple[int, ...]
    gain_symbols: tuple[sp.Symbol, ...]
    gain_values: tuple[float, ...]
    control: sp.ImmutableMatrix
    controller_rhs: sp.ImmutableMatrix
    error: sp.ImmutableMatrix
    lyapunov: sp.Expr | None
    guard: sp.Expr
    estimate_slice: tuple[int, int] = (0, 0)
    adaptation: Adaptation | None = field(default=None, compare=False)
    zero_dynamics: tuple[sp.Expr, ...] = field(default=(), compare=False)
    A1: np.ndarray | None = field(default=None, compare=False)
    options: Mapping[str, Any] = field(default_factory=dict, compare=False)
    description: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        problems = _layout_problems(self)
        if problems:
            raise SynthesisError(f"invalid Design of {self.method!r}: " + "; ".join(problems))

    @classmethod
    def from_law(
        cls,
        law: TrackingLaw,
        *,
        method: str,
        plant: Plant,
        control: sp.MatrixBase | None = None,
        error: sp.MatrixBase | None = None,
        A1: np.ndarray | None = None,
        **fields: Any,
    ) -> Design:
        """A Design whose six shared fields come from the linearizing law.

        ``reference_symbols``, ``reference_orders``, ``control``, ``error``,
        ``guard`` and ``A1`` are taken from ``law`` (the shared tracking law of
        (3.3.11)/(3.5.1)); a method that changes the control (state-dependent
        gains, Algorithm II), the error (augmented error E, Ex 5.6.1) or A1
        passes its own.

        Parameters
        ----------
        law
            The tracking law the method built (``_law.tracking_law``).
        method
            The method's registry name.
        plant
            The design model (``Linearization.model``).
        control, error, A1
            Replacements for the law's ``control``, ``error`` and ``A1`` (None: the law's).
        **fields
            Every other Design field (states, gains, rhs, lyapunov, ...).

        Returns
        -------
        Design

        Examples
        --------
        A static proportional law on Ex 3.8.1 (what a new method module does):

        >>> import sympy as sp
        >>> from adaptrack import load_model
        >>> from adaptrack.synthesis._law import Namer, linearization, tracking_law
        >>> lin = linearization(load_model("ex3_8_1"), None, "demo")
        >>> law = tracking_law(lin, [[-1.0, -2.0]], Namer(set(lin.taken)))
        >>> d = Design.from_law(law, method="demo", plant=lin.model, controller_states=(),
        ...     controller_init=(), gain_symbols=law.gain_symbols, gain_values=law.gain_values,
        ...     controller_rhs=sp.ImmutableMatrix.zeros(0, 1), lyapunov=None)
        >>> d.reference_symbols, d.A1.tolist()
        ((yd, yd_1, yd_2), [[0.0, 1.0], [-1.0, -2.0]])
        """
        return cls(
            method=method,
            plant=plant,
            reference_symbols=law.reference_symbols,
            reference_orders=law.reference_orders,
            control=sp.ImmutableMatrix(law.control if control is None else control),
            error=sp.ImmutableMatrix(law.error if error is None else error),
            guard=law.guard,
            A1=law.A1 if A1 is None else A1,
            **fields,
        )

    @property
    def states(self) -> tuple[sp.Symbol, ...]:
        """The plant states ``x`` (``plant.states``)."""
        return self.plant.states

    @property
    def inputs(self) -> tuple[sp.Symbol, ...]:
        """The plant inputs ``u`` (``plant.inputs``)."""
        return self.plant.inputs

    @property
    def parameters(self) -> tuple[sp.Symbol, ...]:
        """The true-parameter symbols ``p`` (``plant.parameter_symbols``)."""
        return self.plant.parameter_symbols

    @property
    def adaptive(self) -> bool:
        """True when the controller state holds estimates (a non-empty estimate slice)."""
        return self.estimate_slice[1] > self.estimate_slice[0]

    @property
    def n_controller_states(self) -> int:
        """``len(c)``."""
        return len(self.controller_states)

    def _laws_latex(self) -> str:
        """The control law and the controller's state equations as one aligned block.

        Every input's law ``u = u(x, c, r, d)`` and the estimates' adaptive law are
        shown; the other controller states (P1, filters) too when there are at most
        :data:`_SHOWN_STATES` of them, else they are named (``controller_rhs`` has them).
        """
        names = self._latex_names()

        def tex(e: Any) -> str:
            return sp.latex(e, symbol_names=names)

        rows = [rf"{tex(u)} &= {tex(e)}" for u, e in zip(self.inputs, self.control, strict=True)]
        lo, hi = self.estimate_slice
        rest = [i for i in range(self.n_controller_states) if not lo <= i < hi]
        shown = [*range(lo, hi), *(rest if len(rest) <= _SHOWN_STATES else [])]
        for i in shown:
            c, e = self.controller_states[i], self.controller_rhs[i]
            rows.append(rf"\dot{{{tex(c)}}} &= {tex(e)}")
        if len(rest) > _SHOWN_STATES:
            rows.append(
                rf"&\text{{and {len(rest)} more controller states }}"
                rf"({tex(self.controller_states[rest[0]])}, \ldots)\text{{: see controller\_rhs}}"
            )
        return r"\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}"

    def _latex_names(self) -> dict[sp.Symbol, str]:
        """Display names: ``p_hat`` as \\hat{p}, the reference entries as y_d^{(j)}."""
        out: dict[sp.Symbol, str] = {}
        for s in self.controller_states:
            base, hat, tail = str(s).partition("_hat")
            if hat and not tail:
                out[s] = rf"\hat{{{sp.latex(sp.Symbol(base))}}}"
        k = 0
        several = len(self.reference_orders) > 1
        for i, order in enumerate(self.reference_orders):
            for j in range(order + 1):
                sub = f"d,{i + 1}" if several else "d"
                out[self.reference_symbols[k]] = f"y_{{{sub}}}" + (f"^{{({j})}}" if j else "")
                k += 1
        return out

    def _repr_latex_(self) -> str:
        return f"${self._laws_latex()}$"

    def _repr_markdown_(self) -> str:
        def names(syms: tuple[sp.Symbol, ...]) -> str:
            return ", ".join(f"`{s}`" for s in syms) or "none"

        gains = ", ".join(
            f"`{s}` = {v:g}" for s, v in zip(self.gain_symbols, self.gain_values, strict=True)
        )
        out = [f"### Design `{self.method}` for plant `{self.plant.name}`", ""]
        if self.description:
            out += [self.description.strip(), ""]
        out += [
            "| | |",
            "|---|---|",
            f"| controller state c | {names(self.controller_states)} |",
            f"| reference r | {names(self.reference_symbols)} |",
            f"| constants d | {gains or 'none'} |",
            "",
            f"$${self._laws_latex()}$$",
        ]
        return "\n".join(out) + "\n"

    def content_key(self) -> str:
        """SHA-256 (hex) of every expression and layout the compiled closed loop depends on.

        Hashed: the method, the plant (:attr:`Plant.content_hash`), the symbol tuples
        ``c``, ``r``, ``d``, the reference orders, the estimate slice, the expressions
        ``control``, ``controller_rhs``, ``error``, ``lyapunov`` and ``guard``, and the
        structure of the adaptation law (W's symbols, metric, rate filter). Not hashed:
        ``controller_init`` and ``gain_values``, which are run-time arguments of the
        kernels (a batch over gains or initial states shares one key), and the records
        for reports (``options``, ``description``, ``A1``, ``zero_dynamics``).

        Each distinct subexpression is hashed once (a Merkle hash over SymPy's tree:
        a node's digest is that of its class name and its arguments' digests, a leaf's
        that of its ``srepr``, as for the kernel cache's module index), so the cost
        grows with the number of distinct nodes, not with the size of the printed
        tree: the LDL^T solves of Algorithm I share their factors many times over
        (``srepr`` of the 2-link flexible arm's mrac Design took minutes). Only names,
        ``srepr`` text and argument order (fixed by SymPy's canonical ordering) enter:
        the key is the same in every process.

        Examples
        --------
        >>> from adaptrack import load_model
        >>> from adaptrack.synthesis import mrac
        >>> plant = load_model("ex3_8_1")
        >>> a = mrac(plant, gains=[-100, -50], Gamma=0.1, P0=1.0)
        >>> b = mrac(plant, gains=[-10, -5], Gamma=0.1, P0=2.0)  # other run-time values
        >>> c = mrac(plant, gains=[-100, -50], Gamma=0.1, P0=1.0, variant="theorem_3_6_1")
        >>> len(a.content_key()), a.content_key() == b.content_key()
        (64, True)
        >>> a.content_key() == c.content_key()  # another law
        False
        """
        memo: Memo = {}
        out = hashlib.sha256()

        def put(tag: str, *items: Any) -> None:
            out.update(f"\x1e{tag}:{len(items)}".encode())
            for item in items:
                out.update(expression_digest(sp.sympify(item), memo))

        out.update(f"{self.method}\x1f{self.plant.content_hash}".encode())
        put("c", *self.controller_states)
        put("r", *self.reference_symbols)
        put("d", *self.gain_symbols)
        put("orders", *self.reference_orders)
        put("estimates", *self.estimate_slice)
        for name in ("control", "controller_rhs", "error"):
            mat = getattr(self, name)
            put(f"{name}{mat.shape}", *mat)
        put("lyapunov", *(() if self.lyapunov is None else (self.lyapunov,)))
        put("guard", self.guard)
        a = self.adaptation
        if a is not None:
            put(f"adaptation {a.metric}{a.matrix.shape}", *a.matrix, *a.rate_filter)
        return out.hexdigest()


def _layout_problems(d: Design) -> list[str]:
    """Every inconsistency of a Design's layout, as message parts (empty when valid)."""
    out: list[str] = []
    if not isinstance(d.plant, Plant):
        return [f"plant must be a Plant; got {type(d.plant).__name__}"]
    nc = len(d.controller_states)
    if len(d.controller_init) != nc:
        out.append(
            f"controller_init has {len(d.controller_init)} values for {nc} controller_states"
        )
    if len(d.gain_values) != len(d.gain_symbols):
        out.append(f"gain_values has {len(d.gain_values)} values for {len(d.gain_symbols)} gains")
    n_ref = sum(int(o) + 1 for o in d.reference_orders)
    if len(d.reference_symbols) != n_ref:
        out.append(
            f"reference_symbols has {len(d.reference_symbols)} symbols; reference_orders "
            f"{tuple(d.reference_orders)} need {n_ref}"
        )
    not_matrices = [
        f"{name} must be a SymPy matrix; got {type(getattr(d, name)).__name__}"
        for name in ("control", "controller_rhs", "error")
        if not isinstance(getattr(d, name), sp.MatrixBase)
    ]
    if not_matrices:
        return out + not_matrices
    m = len(d.plant.inputs)
    if d.control.shape != (m, 1):
        out.append(f"control has shape {d.control.shape}; the plant has {m} inputs (m x 1)")
    if d.controller_rhs.shape != (nc, 1):
        out.append(f"controller_rhs has shape {d.controller_rhs.shape}; expected ({nc}, 1)")
    if d.error.cols != 1:
        out.append(f"error must be a column; got shape {d.error.shape}")
    lo, hi = d.estimate_slice
    if not 0 <= lo <= hi <= nc:
        out.append(f"estimate_slice {d.estimate_slice} is outside the {nc} controller states")
    a = d.adaptation
    if a is not None:
        q = hi - lo
        if a.matrix.shape != (q, q):
            out.append(
                f"adaptation.matrix is {a.matrix.rows} x {a.matrix.cols}; the estimate slice "
                f"holds q = {q} estimates"
            )
        gains = set(d.gain_symbols)
        stray = sorted(str(s) for s in a.matrix if s not in gains)
        if stray:
            out.append(f"adaptation.matrix entries {stray} are not gain_symbols")
        bad = [k for k in a.rate_filter if not 0 <= k < nc]
        if bad:
            out.append(f"adaptation.rate_filter indices {bad} are not controller states")
    return out
