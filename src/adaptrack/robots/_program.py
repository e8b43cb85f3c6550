"""Straight-line programs: the recursive Newton-Euler algorithm as symbolic code.

Expanding the Lagrangian of a 6-joint arm gives expressions with tens of
thousands of terms; the recursive Newton-Euler algorithm instead needs O(n)
small vector operations per pass. A :class:`Program` keeps them as such: a list
of temporaries ``t_k = e_k(inputs, t_0 .. t_{k-1})`` (each a few products and
sums) and output entries written in terms of the temporaries. Identical
subexpressions are built once (hash-consing in :class:`Builder`), which is the
common-subexpression elimination that matters here: every rotation entry,
angular velocity and acceleration component is shared by every pass that uses
it.

A program can be

* expanded into plain SymPy expressions (:meth:`Program.expand`; for display,
  symbolic checks and small n),
* differentiated along a trajectory (:meth:`Program.time_derivative`, forward
  mode through the temporaries, so ``Mdot`` costs about as much as ``M``),
* printed as Python source and compiled, with numba or as plain Python
  (:func:`compile_program`); numba modules are cached on disk under a key of
  the model's content, so a warm process skips the symbolic work too.
"""

from __future__ import annotations

import functools
import hashlib
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

__all__ = ["BACKENDS", "Builder", "Program", "compile_program"]

#: Compilation backends: numba (machine code, cached on disk) or plain Python.
BACKENDS = ("numba", "python")
_GENERATORS = (
    "_program.py",
    "_rnea.py",
    "_base.py",
    "_base_cache.py",
    "_chain.py",
    "_manipulator.py",
)


@functools.cache
def generator_hash() -> str:
    """Hash of the code that generates kernels: a change to it invalidates cached modules."""
    here = Path(__file__).parent
    digest = hashlib.sha256()
    for name in _GENERATORS:
        digest.update((here / name).read_bytes())
    return digest.hexdigest()


class Builder:
    """Collects temporaries; :meth:`let` names an expression once and reuses the name."""

    def __init__(self, prefix: str = "t") -> None:
        self.assignments: list[tuple[sp.Symbol, sp.Expr]] = []
        self._names: dict[sp.Expr, sp.Symbol] = {}
        self._prefix = prefix

    def let(self, expr: Any) -> sp.Expr:
        """A symbol standing for ``expr`` (atoms and negated atoms are kept inline)."""
        expr = sp.sympify(expr)
        if expr.is_Atom or (-expr).is_Atom:
            return expr
        name = self._names.get(expr)
        if name is None:
            name = sp.Symbol(f"{self._prefix}{len(self.assignments)}", real=True)
            self.assignments.append((name, expr))
            self._names[expr] = name
        return name

    def vector(self, exprs: Sequence[Any]) -> sp.Matrix:
        """A column of :meth:`let` symbols."""
        return sp.Matrix([self.let(e) for e in exprs])

    def program(
        self, inputs: Sequence[tuple[str, Sequence[sp.Symbol]]], outputs: sp.MatrixBase
    ) -> Program:
        """The program computing ``outputs`` from the named input vectors."""
        outputs = sp.ImmutableMatrix(outputs)
        used = set().union(*(e.free_symbols for e in outputs)) if outputs else set()
        needed = _needed(self.assignments, used)
        return Program(
            inputs=tuple((name, tuple(syms)) for name, syms in inputs),
            assignments=tuple((s, e) for s, e in self.assignments if s in needed),
            outputs=outputs,
        )


@dataclass(frozen=True, kw_only=True)
class Program:
    """Straight-line code computing a matrix from named input vectors.

    Parameters
    ----------
    inputs
        ``(argument name, symbols)`` pairs: the arguments of the compiled
        function, each a float vector in the order of its symbols.
    assignments
        ``(temporary, expression)`` in execution order.
    outputs
        The result, in terms of inputs and temporaries.
    """

    inputs: tuple[tuple[str, tuple[sp.Symbol, ...]], ...]
    assignments: tuple[tuple[sp.Symbol, sp.Expr], ...]
    outputs: sp.ImmutableMatrix

    def columns(self, columns: Sequence[int]) -> Program:
        """The program of the output columns ``columns`` only (unused temporaries dropped).

        The same program as building those columns alone with a fresh builder:
        the passes make the same temporaries in the same order either way.

        Parameters
        ----------
        columns
            Indices of the output columns to keep, in the order wanted.
        """
        outputs = sp.ImmutableMatrix(self.outputs[:, list(columns)])
        used = set().union(*(e.free_symbols for e in outputs)) if outputs else set()
        needed = _needed(self.assignments, used)
        return Program(
            inputs=self.inputs,
            assignments=tuple((s, e) for s, e in self.assignments if s in needed),
            outputs=outputs,
        )

    def expand(self) -> sp.ImmutableMatrix:
        """The outputs as expressions of the inputs only (temporaries substituted)."""
        env: dict[sp.Symbol, sp.Expr] = {}
        for s, e in self.assignments:
            env[s] = e.xreplace(env)
        return sp.ImmutableMatrix(self.outputs.xreplace(env))

    def time_derivative(
        self, rates: Mapping[sp.Symbol, sp.Expr], inputs: Sequence[tuple[str, Sequence[sp.Symbol]]]
    ) -> Program:
        """The program of ``d outputs / dt`` when input ``s`` moves at ``rates[s]``.

        Forward-mode differentiation through the temporaries: ``dt_k = sum_s
        (d e_k / d s) ds`` over the symbols ``s`` of ``e_k`` that move.
        ``inputs`` are the arguments of the new program (they must include the
        symbols of ``rates``' values).
        """
        builder = Builder(prefix="d")
        builder.assignments = list(self.assignments)
        builder._names = {e: s for s, e in self.assignments}
        dot: dict[sp.Symbol, sp.Expr] = dict(rates)

        def derivative(expr: sp.Expr) -> sp.Expr:
            return sp.Add(*(sp.diff(expr, s) * dot[s] for s in expr.free_symbols if s in dot))

        for s, e in self.assignments:
            d = derivative(e)
            if d != 0:
                dot[s] = builder.let(d)
        out = self.outputs.applyfunc(derivative)
        return builder.program(inputs, out)


class _Printer(PythonCodePrinter):
    """Python source with ``math`` functions (numba compiles them to machine code)."""

    def _print_Float(self, expr: sp.Float) -> str:
        return repr(float(expr))  # the shortest text that round-trips the double

    def _print_Rational(self, expr: sp.Rational) -> str:
        return repr(float(expr))

    def _print_Pow(self, expr: sp.Pow, rational: bool = False) -> str:
        base, exp = expr.args
        if exp == 2:
            b = self.parenthesize(base, 1000)
            return f"{b}*{b}"
        return super()._print_Pow(expr, rational=rational)


def signature(program: Program) -> str:
    """The numba signature of the program's function: float64 C vectors to a 2-D C array.

    Parameters
    ----------
    program
        The program (one vector argument per input).
    """
    return f"float64[:, ::1]({', '.join(['float64[::1]'] * len(program.inputs))})"


def source(program: Program, name: str, decorator: str = "") -> str:
    """The text of ``def name(args...)`` returning the outputs as a 2-D float array.

    The function first checks the length of each argument (a ValueError): the
    compiled code reads the entries without bounds checks.
    """
    printer = _Printer({"fully_qualified_modules": True, "standard": "python3"})
    args = [n for n, _ in program.inputs]
    lines = [f"{decorator}def {name}({', '.join(args)}):"]
    for arg, syms in program.inputs:
        lines.append(f"    if {arg}.shape[0] != {len(syms)}:")
        lines.append(f"        raise ValueError('{arg} must have {len(syms)} entries')")
    for arg, syms in program.inputs:
        for i, s in enumerate(syms):
            lines.append(f"    {s} = {arg}[{i}]")
    rows, cols = program.outputs.shape
    for s, e in program.assignments:
        lines.append(f"    {s} = {printer.doprint(e)}")
    # a flat buffer reshaped at the end: numba types a scalar index faster than a pair
    lines.append(f"    out = np.zeros({rows * cols})")
    for i in range(rows):
        for j in range(cols):
            e = program.outputs[i, j]
            if e != 0:
                lines.append(f"    out[{i * cols + j}] = {printer.doprint(e)}")
    lines.append(f"    return out.reshape(({rows}, {cols}))")
    return "\n".join(lines) + "\n"


def _needed(
    assignments: Sequence[tuple[sp.Symbol, sp.Expr]], used: set[sp.Symbol]
) -> set[sp.Symbol]:
    """Temporaries the outputs depend on (the others are dropped)."""
    needed = set(used)
    for s, e in reversed(assignments):
        if s in needed:
            needed |= e.free_symbols
    return needed


def compile_program(
    build: Callable[[], Program],
    name: str,
    *,
    key: str,
    backend: str = "numba",
    cache_dir: Any = None,
    constants: Callable[[], Mapping[str, tuple[float, ...]]] | None = None,
) -> Any:
    """Compile a program into a module with ``name(*inputs) -> 2-D array``.

    Parameters
    ----------
    build
        Builds the program (called only when the module is not cached).
    name
        Function name.
    key
        Identifies the program's content (model hash and program name): the
        numba module is cached under it, so a later process imports the
        compiled code without building the symbolic program again.
    backend
        ``"numba"`` (machine code, cached in ``cache_dir``) or ``"python"``
        (the same source run by the interpreter: no compile time, slow calls).
    cache_dir
        Folder of the numba module cache (default
        :func:`adaptrack.codegen.default_cache_dir`).
    constants
        Tuples of floats written into the module next to the function (with it
        in the cache), e.g. the base parameter values that go with a regressor.

    Returns
    -------
    module
        A module (numba) or namespace (python) with the function and constants.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}; got {backend!r}")

    def text(numba_decorator: bool) -> str:
        extra = "".join(
            f"{k} = {tuple(float(x) for x in v)!r}\n" for k, v in (constants or dict)().items()
        )
        program = build()
        # An explicit signature compiles the one specialisation at import and makes
        # any other argument type a TypeError (never a silent second compilation).
        decorator = f'@numba.njit("{signature(program)}", cache=True)\n' if numba_decorator else ""
        return extra + "\n\n" + source(program, name, decorator=decorator)

    if backend == "python":
        namespace: dict[str, Any] = {"math": math, "np": np}
        code = compile(text(False), f"<adaptrack.robots {name}>", "exec")
        exec(code, namespace)  # generated from the model's own program, never from file text
        return SimpleNamespace(**namespace)
    import numba

    from ..codegen import default_cache_dir
    from ..codegen._cache import import_module_file, module_key, write_atomic

    stem = "adaptrack_robot_" + module_key(key, generator_hash(), numba.__version__, np.__version__)
    path = Path(default_cache_dir() if cache_dir is None else cache_dir) / f"{stem}.py"
    if not path.is_file():
        header = "import math\n\nimport numba\nimport numpy as np\n\n"
        write_atomic(path, header + text(True))
    return import_module_file(path, stem)
