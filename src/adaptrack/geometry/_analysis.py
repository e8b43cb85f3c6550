"""``analyze(plant)``: every structural property of a plant in one object.

Computation order reuses work: the relative-degree pass computes
``L_f^k h`` once; the normal form, the zero dynamics and the linearizing
transformation with estimates (3.3.9) are all built from those derivatives.
A plant with a fast subsystem (Ch. 7) is analysed through its mu = 0 design
model (7.2.10)-(7.2.11).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import sympy as sp

from ..model import Plant
from ._linearizability import Linearizability, feedback_linearizability
from ._normal_form import NormalForm, normal_form
from ._relative_degree import RelativeDegree, relative_degree
from ._structure import StructureCheck, extended_matching, pure_feedback
from ._transform import LinearizingTransformation, estimate_symbols, linearizing_transformation

__all__ = ["Analysis", "analyze"]


@dataclass(frozen=True, kw_only=True)
class Analysis:
    """Everything :func:`analyze` found about a plant.

    Attributes
    ----------
    plant
        The plant as given.
    model
        The model analysed: ``plant`` itself, or ``plant.reduce()`` when the
        plant has a fast subsystem.
    linearizability
        Input-state feedback linearizability (Theorem 2.3.4).
    relative_degree
        Strong / vector relative degree and the decoupling matrix (5.2.1, 5.4.3-5.4.4).
    normal_form
        Normal form, zero dynamics and minimum-phase verdict (None when the
        relative degree is not defined).
    pure_feedback, extended_matching
        Assumption 3.2.2 and Assumptions 4.2.1/4.2.2.
    transformation
        ``yhat(x, phat)``, its Jacobians, ``alpha_hat``, ``beta_hat``, ``Y_x``, ``Y_p``.
    seconds
        Wall time of each step, for the record.
    """

    plant: Plant
    model: Plant
    linearizability: Linearizability
    relative_degree: RelativeDegree
    normal_form: NormalForm | None
    pure_feedback: StructureCheck
    extended_matching: StructureCheck
    transformation: LinearizingTransformation | None
    seconds: dict[str, float] = field(default_factory=dict, compare=False)

    # ------------------------------------------------------------- conveniences
    @property
    def feedback_linearizable(self) -> bool | None:
        """Theorem 2.3.4 (or its multi-input form): True, False or None (undecided)."""
        return self.linearizability.linearizable

    @property
    def minimum_phase(self) -> bool | None:
        """Definition 5.2.3 verdict (None without a normal form)."""
        return self.normal_form.minimum_phase if self.normal_form else None

    @property
    def zero_dynamics(self) -> tuple[sp.Expr, ...]:
        """``z2' = Psi(0, z2)`` when written symbolically, else ()."""
        return self.normal_form.zero_dynamics if self.normal_form else ()

    def to_dict(self) -> dict:
        """The JSON contract (see the JSON section of ``docs/analysis.md``)."""
        from ._format import to_dict

        return to_dict(self)

    def to_json(self, indent: int = 2) -> str:
        """:meth:`to_dict` as JSON text.

        Parameters
        ----------
        indent
            Indentation passed to :func:`json.dumps`.
        """
        import json

        return json.dumps(self.to_dict(), indent=indent)

    def to_text(self) -> str:
        """A plain-text table of the results."""
        from ._format import to_text

        return to_text(self)

    def to_markdown(self) -> str:
        """A Markdown table of the results."""
        from ._format import to_markdown

        return to_markdown(self)

    def to_latex(self) -> str:
        """The equations, ``yhat`` and the verdicts in LaTeX."""
        from ._format import to_latex

        return to_latex(self)

    def __str__(self) -> str:
        return self.to_text()

    def _repr_markdown_(self) -> str:
        return self.to_markdown()

    def _repr_latex_(self) -> str:
        # the equations only (a notebook renders math, not the itemized verdicts of
        # to_latex): the design model, yhat and beta_hat of the transformation
        m, tr = self.model, self.transformation
        rows = [
            rf"\dot{{{sp.latex(x)}}} &= {sp.latex(e)}" for x, e in zip(m.states, m.rhs, strict=True)
        ]
        rows += [
            rf"{sp.latex(sp.Symbol(n))} &= {sp.latex(h)}"
            for n, h in zip(m.output_names, m.outputs, strict=True)
        ]
        if tr is not None:
            rows += [rf"\hat y &= {sp.latex(tr.yhat)}", rf"\hat\beta &= {sp.latex(tr.beta_hat)}"]
        return r"$\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}$"


def analyze(plant: Plant) -> Analysis:
    """Analyse a plant: linearizability, relative degree, normal form, structure.

    Parameters
    ----------
    plant
        The plant; one with a fast subsystem is analysed through
        :meth:`~adaptrack.model.Plant.reduce`.

    Returns
    -------
    Analysis

    Raises
    ------
    TypeError
        When ``plant`` is not a :class:`~adaptrack.model.Plant`.

    Examples
    --------
    >>> from adaptrack import analyze, load_model
    >>> a = analyze(load_model("ex3_8_1"))
    >>> a.relative_degree.degrees, a.feedback_linearizable
    ((2,), True)
    """
    if not isinstance(plant, Plant):
        raise TypeError(f"analyze expects a Plant; got {type(plant).__name__}")
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    model = plant.design_model()
    x = model.states
    params = dict(model.parameters)
    consts = model.constant_values
    f, g = model.f, model.g
    seconds["model"] = time.perf_counter() - t0

    t = time.perf_counter()
    lin = feedback_linearizability(
        f, g, x, parameters=params, constants=consts, operating_point=model.operating_point
    )
    seconds["linearizability"] = time.perf_counter() - t

    t = time.perf_counter()
    rd = relative_degree(
        f,
        g,
        model.outputs,
        x,
        parameters=tuple(params),
        constants=consts,
        true_values=params,
        operating_point=model.operating_point,
    )
    seconds["relative_degree"] = time.perf_counter() - t

    t = time.perf_counter()
    nf = None
    if rd.defined:
        nf = normal_form(
            f,
            g,
            x,
            rd,
            parameters=params,
            constants=consts,
            operating_point=model.operating_point,
            complementary=model.complementary_coordinates,
        )
    seconds["normal_form"] = time.perf_counter() - t

    t = time.perf_counter()
    pf = pure_feedback(f, g, model.outputs, x, parameters=tuple(params), constants=consts)
    em = extended_matching(f, g, model.psi, model.G, x, parameters=tuple(params), constants=consts)
    seconds["structure"] = time.perf_counter() - t

    t = time.perf_counter()
    tr = None
    if rd.defined:
        taken = {str(s) for s in (*x, *model.inputs, *params, *consts)}
        est = estimate_symbols(tuple(params), taken)
        tr = linearizing_transformation(
            rd.lie,
            [int(r) for r in rd.degrees if r is not None],
            rd.decoupling_matrix,
            x,
            model.inputs,
            tuple(params),
            model.psi,
            [model.psi0(j) for j in range(model.n_inputs)],
            est,
        )
    seconds["transformation"] = time.perf_counter() - t
    seconds["total"] = time.perf_counter() - t0
    return Analysis(
        plant=plant,
        model=model,
        linearizability=lin,
        relative_degree=rd,
        normal_form=nf,
        pure_feedback=pf,
        extended_matching=em,
        transformation=tr,
        seconds=seconds,
    )
