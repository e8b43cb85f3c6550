"""The closed-loop integrator's source text, read from the files of ``_templates``.

The integrator is plain Python over flat float64 arrays, kept in real modules
(``adaptrack/codegen/_templates/*.py``, checked by ruff like any other file) and
pasted into generated modules as text: numba caches compiled code only for
functions defined in a module file, and it inlines only calls it can resolve
when it compiles. Each file's text below its :data:`MARKER` line is used.

- ``steps.py``: the step loop (Dormand-Prince 5(4) with exactly the step control of
  ``scipy.integrate.RK45``: the same tableau, the initial step of
  ``select_initial_step``, the RMS error norm of ``err / (atol + rtol max(|y|,
  |y_new|))``, SAFETY 0.9, factors clipped to [0.2, 10], exponent -1/5, no growth
  right after a rejection, the minimum step ``10 * spacing(t)``, and its quartic
  dense output), with the design's closed-loop functions as arguments and the
  sizes as the run-time array ``dims = (N_X, N_U, N_R, EST_LO, EST_HI, N_S)``;
- ``generic.py``, ``generic_batch.py``: the *generic* engine, the step loop
  compiled once per machine for numba first-class function types (its own module,
  shared by every design: a new design compiles only its own functions, ~2 s for
  Ex 6.3.1; each call through a function pointer costs ~14 ns more than an inlined
  call, ~10 % of a run);
- ``specialized.py``: the *specialized* engine, the same step loop with its
  parameters bound to the design module's own functions (:func:`bind`), which
  numba then calls directly and inlines (~4 s more compilation per design); both
  engines execute the same statements and give the same numbers bit for bit;
- ``batch.py``: N runs in parallel (``prange``) for both; ``final.py``,
  ``generic_final.py``: the same keeping only final states and metrics computed
  in the threads (``output="final"`` of ``adaptrack.sim``);
- ``dop853.py``: what DOP853 changes (its 12-stage step, error estimates and
  7th-order dense output, as ``scipy.integrate.DOP853``); :func:`dop853` makes the
  DOP853 copies of the functions written once over the method's names (the error
  norm, the grid fill, the step control and the run loop, the batch and the entry
  points), their names mapped by :data:`DOP853_NAMES`;
- ``compose.py``: the closed loop over the separate kernels (the NumPy backend,
  which executes the same text with identity decorators and ``prange = range``;
  the numba backend generates the same functions with the kernel bodies inlined,
  ``adaptrack.codegen._fused``);
- ``signals.py``: the signals at a grid point over the separate kernels (the NumPy
  backend; the numba backend inlines them as it does the composition);
  ``signatures.py``, ``header.py``.

Closed loop, ``X = [x, c]``::

    r = reference(t)
    u = sat(control(t, x, c, r, d))            (or the held sample under ZOH)
    x' = plant_rhs(t, x, u + w(t), p)          (w: input disturbance)
    c' = controller_rhs(t, x, c, u, r, d)      (the controller sees the applied,
                                                saturated u, not the disturbance)

Speed (numba): the step loop creates no array views (K is one flat array, stage q
at ``K[q n:(q + 1) n]``) and its helpers (``_ijit``) are compiled without numba's
reference counting. Every view and every array argument crossing a call otherwise
costs atomic reference-count updates, which cost more than the integrator's own
arithmetic (and, on arrays shared by a parallel batch, serialise the threads).
"""

from __future__ import annotations

import ast
import functools
from importlib import resources

__all__ = [
    "BOUND",
    "DOP853_NAMES",
    "MARKER",
    "METHODS",
    "METHOD_DEPENDENT",
    "STATUS_CODES",
    "bind",
    "dop853",
    "dop853_loop",
    "dop853_specialized",
    "functions",
    "status_lines",
    "text",
]

#: the integration methods of the step loop (``SimOptions(method=...)``)
METHODS = ("RK45", "DOP853")

#: status codes returned by ``integrate``: the one definition (``adaptrack.sim.Status``
#: takes its values from here; the step loop's ``ST_*`` constants are made from it)
STATUS_CODES = {
    "OK": 0,
    "STATE_BOUND": 1,
    "SINGULAR": 2,
    "NON_FINITE": 3,
    "STEP_TOO_SMALL": 4,
    "MAX_STEPS": 5,
    "EVENT": 6,
    "INTERRUPTED": 7,
}

#: the line of a template file above which it only imports names for linters
MARKER = "# ---- generated module text below ----\n"

_FILES = (
    "header",
    "signatures",
    "compose",
    "signals",
    "steps",
    "generic",
    "generic_batch",
    "batch",
    "specialized",
    "dop853",
    "final",
    "generic_final",
)


def status_lines() -> str:
    """``ST_<NAME> = <code>`` for every status code (placed before the step loop)."""
    return "".join(f"ST_{name} = {code}\n" for name, code in STATUS_CODES.items())


@functools.cache
def text(name: str) -> str:
    """The source text of template ``name`` (below its marker line).

    Examples
    --------
    >>> text("signals").lstrip().startswith("# ----")
    True
    """
    if name not in _FILES:
        raise KeyError(f"no integrator template {name!r}; expected one of {_FILES}")
    source = resources.files(__package__).joinpath("_templates", f"{name}.py").read_text()
    _, sep, body = source.partition(MARKER)
    if not sep:  # pragma: no cover - every template file has one (tested)
        raise AssertionError(f"template {name}.py has no marker line")
    if name == "steps":
        body = status_lines() + body
    return body


#: the step loop's parameters and the design-module globals :func:`bind` puts in their place
BOUND = {
    "rhs": "_rhs_into",
    "control": "_control_into",
    "guard": "_guard_at",
    "stops": "_stops_at",
    "signals": "_signals_into",
    "dims": "_DIMS",
}


class _Bind(ast.NodeTransformer):
    """Drop the :data:`BOUND` parameters and arguments; read the globals instead."""

    def visit_FunctionDef(self, node: ast.FunctionDef) -> ast.FunctionDef:
        self.generic_visit(node)
        node.args.args = [a for a in node.args.args if a.arg not in BOUND]
        return node

    def visit_Call(self, node: ast.Call) -> ast.Call:
        # the arguments first: generic_visit would rename them to the globals
        node.args = [a for a in node.args if not (isinstance(a, ast.Name) and a.id in BOUND)]
        self.generic_visit(node)
        return node

    def visit_Name(self, node: ast.Name) -> ast.Name:
        if node.id in BOUND:
            return ast.copy_location(ast.Name(id=BOUND[node.id], ctx=node.ctx), node)
        return node


def functions(name: str, *names: str) -> str:
    """The top-level functions ``names`` of template ``name``, as source (comments dropped).

    A name may also be that of a top-level assignment (``scaffold_integrate =
    _compiled(_integrate, INTEGRATE_SIG)``).

    Examples
    --------
    >>> functions("steps", "_spacing").splitlines()[:2]
    ['@_ijit', 'def _spacing(t):']
    >>> functions("generic", "scaffold_integrate").splitlines()
    ['scaffold_integrate = _compiled(_integrate, INTEGRATE_SIG)']
    """
    tree = ast.parse(text(name))
    found: dict[str, ast.stmt] = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    for n in tree.body:
        if isinstance(n, ast.Assign) and len(n.targets) == 1 and isinstance(n.targets[0], ast.Name):
            found[n.targets[0].id] = n
    missing = [n for n in names if n not in found]
    if missing:
        raise KeyError(f"template {name}.py defines no function {', '.join(missing)}")
    return "\n\n".join(ast.unparse(found[n]) for n in names) + "\n"


#: the names of the RK45 step loop and the DOP853 ones :func:`dop853` puts in their place
DOP853_NAMES = {
    "_rk_step": "_rk_step_d8",
    "_error_norm": "_error_norm_d8",
    "_fill": "_fill_d8",
    "_dense_coefficients": "_dense_coefficients_d8",
    "_dense_state": "_dense_state_d8",
    "_step": "_step_d8",
    "_start": "_start_d8",
    "_advance": "_advance_d8",
    "_integrate": "_integrate_d8",
    "_run_batch": "_run_batch_d8",
    "_run_batch_final": "_run_batch_final_d8",
    "scaffold_integrate_batch_final": "scaffold_integrate_batch_final_d8",
    "integrate_batch_final": "integrate_batch_final_d8",
    "_ERROR_EXPONENT": "_D8_ERROR_EXPONENT",
    "_RK_ROWS": "_D8_ROWS",
    "_RK_LAST": "_D8_LAST",
    "_RK_DENSE": "_D8_DENSE",
    "_RK_STAGE_EVALS": "_D8_STAGE_EVALS",
    "_RK_DENSE_EVALS": "_D8_DENSE_EVALS",
    "_RK_INITIAL_EXPONENT": "_D8_INITIAL_EXPONENT",
    "_RK_E": "_D8_E5",
    "_RK_E3": "_D8_E3",
    "_RK_ERROR_ROWS": "_D8_ERROR_ROWS",
    "_RK_TWO_ESTIMATES": "_D8_TWO_ESTIMATES",
    "scaffold_integrate": "scaffold_integrate_d8",
    "scaffold_integrate_batch": "scaffold_integrate_batch_d8",
    "integrate": "integrate_d8",
    "integrate_batch": "integrate_batch_d8",
}


class _Rename(ast.NodeTransformer):
    def __init__(self, names: dict[str, str]):
        self.names = names

    def visit_FunctionDef(self, node: ast.FunctionDef) -> ast.FunctionDef:
        self.generic_visit(node)
        node.name = self.names.get(node.name, node.name)
        return node

    def visit_Name(self, node: ast.Name) -> ast.Name:
        if node.id in self.names:
            return ast.copy_location(ast.Name(id=self.names[node.id], ctx=node.ctx), node)
        return node


def dop853(source: str) -> str:
    r"""``source`` (RK45 step-loop text) with the names of :data:`DOP853_NAMES` mapped.

    The method-independent functions (``_step``, ``_integrate``, the batch, the entry
    points) call the method's functions by these names, so their copy runs DOP853.

    Parameters
    ----------
    source
        Template text (e.g. :func:`functions` of ``steps``).

    Examples
    --------
    >>> print(dop853("def _step(K, n):\n    return _rk_step(K, _RK_ROWS * n)\n"), end="")
    def _step_d8(K, n):
        return _rk_step_d8(K, _D8_ROWS * n)
    """
    return ast.unparse(_Rename(DOP853_NAMES).visit(ast.parse(source))) + "\n"


#: the functions of ``steps.py`` that call a method's functions or read its constants
#: (the DOP853 step loop holds copies of them, :func:`dop853_loop`)
METHOD_DEPENDENT = ("_error_norm", "_fill", "_step", "_start", "_advance", "_integrate")


def dop853_loop() -> str:
    """DOP853's step loop: ``dop853.py`` and the DOP853 copies of :data:`METHOD_DEPENDENT`.

    Placed after the text of ``steps.py`` (whose shared helpers it calls).
    """
    return text("dop853") + dop853(functions("steps", *METHOD_DEPENDENT))


def dop853_specialized() -> str:
    """The DOP853 part of a design module's specialized engine (before :func:`bind`):
    the step loop, the batches and the entry points, after the RK45 text."""
    return dop853_loop() + dop853(
        text("batch")
        + functions("final", "_run_batch_final")
        + functions("specialized", "integrate", "integrate_batch", "integrate_batch_final")
    )


def bind(source: str) -> str:
    r"""The step loop of ``source`` with its function parameters bound to module globals.

    Numba compiles a call to a global function as a direct call (and inlines it);
    a function passed as a value would be a pointer, neither inlined nor cacheable.
    The transformation is on the syntax tree (the same statements; comments dropped).

    Parameters
    ----------
    source
        Template text written over the parameters ``rhs, control, guard, stops,
        signals, dims``.

    Examples
    --------
    >>> print(bind("def f(rhs, dims, t):\n    return rhs(t, dims[0])\n"), end="")
    def f(t):
        return _rhs_into(t, _DIMS[0])
    """
    return ast.unparse(_Bind().visit(ast.parse(source))) + "\n"
