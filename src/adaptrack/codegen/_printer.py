"""Printing SymPy expressions as straight-line numba source (after CSE).

Every kernel is one Python function over flat float64 arrays. Its body is:
unpack the array entries the expressions use into locals, the common
subexpressions of ``sympy.cse(..., order="canonical")`` (computed at the cost of
the expression DAG, :mod:`._cse`) one per line, then one assignment per output
entry. The math is printed by SymPy's
``PythonCodePrinter`` (``math.sin``, ternary ``a if c else b`` for Piecewise,
both supported by numba in nopython mode) with one change: floats are printed
with ``repr`` so that every constant round-trips exactly (SymPy prints 15
significant digits, which loses the last bits of a double).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import sympy as sp
from sympy.printing.codeprinter import PrintMethodNotImplementedError
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.pycode import PythonCodePrinter

from .._errors import AdaptrackError
from ._cse import canonical_cse

__all__ = [
    "CodegenError",
    "KernelSpec",
    "NumPyExactPrinter",
    "RenderedKernel",
    "lower_kernel",
]


class CodegenError(AdaptrackError, ValueError):
    """Expressions cannot be compiled (undeclared symbols, unsupported functions, sizes)."""


class _NumbaPrinter(PythonCodePrinter):
    """``PythonCodePrinter`` with exact (round-trip) float literals."""

    def _print_Float(self, expr: sp.Float) -> str:
        return repr(float(expr))


class NumPyExactPrinter(NumPyPrinter):
    """``NumPyPrinter`` (used by ``lambdify``) with exact (round-trip) float literals."""

    def _print_Float(self, expr: sp.Float) -> str:
        return repr(float(expr))


@dataclass(frozen=True, kw_only=True)
class KernelSpec:
    """What one generated kernel computes.

    Attributes
    ----------
    name
        Python name of the function.
    args
        Argument names, in order (``t`` and array names, then the output array).
    arrays
        ``(array_name, symbols)`` pairs: entry i of the array is symbols[i].
    exprs
        The expressions, one per output entry (or a single one for a scalar kernel).
    out
        Name of the output array, or None for a kernel that returns a float.
    doc
        One-line docstring.
    time
        Symbols printed as the scalar argument ``t`` (the time symbol).
    """

    name: str
    args: tuple[str, ...]
    arrays: tuple[tuple[str, tuple[sp.Symbol, ...]], ...]
    exprs: tuple[sp.Expr, ...]
    out: str | None
    doc: str
    time: tuple[sp.Symbol, ...] = ()


def _local_name(array: str, i: int) -> str:
    return f"{array}_{i}"


@dataclass(frozen=True)
class RenderedKernel:
    """One kernel after CSE and printing, as a function and as an inlinable block.

    ``text`` is the standalone ``@_jit`` function. :meth:`inline` prints the very
    same lines (same CSE, same printed expressions, hence the same floating-point
    operations in the same order) as a block of statements for the body of another
    function, with the array reads and the output writes redirected and the local
    names prefixed so that several blocks can share one function body.
    """

    spec: KernelSpec
    text: str
    n_expr: int
    n_sub: int
    unpack: tuple[tuple[str, str, int], ...]  # (local, array, index) actually used
    body: tuple[str, ...]  # "name = expr" lines of the temporaries
    results: tuple[str, ...]  # printed output expressions (one for a scalar kernel)

    def inline(
        self,
        reads: Callable[[str, int], str],
        write: Callable[[int], str] | None,
        prefix: str,
        indent: str = "    ",
    ) -> tuple[list[str], str | None]:
        """Statements computing the kernel inside another function.

        ``reads(array, i)`` is the source text of entry i of an input array (the
        time argument stays ``t``); ``write(i)`` the assignment target of output
        entry i. Returns the lines and, for a scalar kernel (``write`` None), the
        expression of its value.
        """
        names = {local for local, _, _ in self.unpack}
        names |= {line.split(" = ", 1)[0] for line in self.body}
        if names:
            pattern = re.compile(
                r"(?<![\w.])("
                + "|".join(sorted(map(re.escape, names), key=len, reverse=True))
                + r")(?!\w)"
            )

            def rename(text: str) -> str:
                return pattern.sub(lambda m: prefix + m.group(1), text)
        else:

            def rename(text: str) -> str:
                return text

        lines = [f"{indent}{prefix}{local} = {reads(array, i)}" for local, array, i in self.unpack]
        lines += [indent + rename(line) for line in self.body]
        if self.spec.out is None:
            (value,) = self.results
            return lines, f"float({rename(value)})"
        assert write is not None
        lines += [f"{indent}{write(i)} = {rename(e)}" for i, e in enumerate(self.results)]
        return lines, None


def lower_kernel(spec: KernelSpec) -> RenderedKernel:
    """CSE and print one kernel (see :class:`RenderedKernel`).

    Raises
    ------
    CodegenError
        If an expression uses a function the printer cannot translate.
    """
    replace: dict[sp.Symbol, sp.Symbol] = {}
    comments: dict[sp.Symbol, tuple[str, int, str]] = {}
    for array, syms in spec.arrays:
        for i, s in enumerate(syms):
            local = sp.Symbol(_local_name(array, i), **s.assumptions0)
            replace[s] = local
            comments[local] = (array, i, f"{array}[{i}]  # {s}")
    for s in spec.time:
        replace[s] = sp.Symbol("t", **s.assumptions0)
    # the expressions are DAGs (LDL^T solves): substitute once per shared node. Imported
    # here: importing the synthesis package costs ~0.5 s, and a Design exists by now
    from ..synthesis._dag import free_symbols_shared, replace_shared

    memo: dict[int, tuple[sp.Basic, sp.Basic]] = {}
    exprs = [replace_shared(sp.sympify(e), replace, memo) for e in spec.exprs]
    temps, reduced = canonical_cse(exprs, "_s")
    used = free_symbols_shared([*(e for _, e in temps), *reduced])
    printer = _NumbaPrinter()

    def show(e: sp.Expr) -> str:
        try:
            return printer.doprint(e)
        except PrintMethodNotImplementedError as exc:
            raise CodegenError(
                f"kernel {spec.name}: cannot compile {e}: {str(exc).splitlines()[0]}; "
                "rewrite the expression with elementary functions"
            ) from None

    unpack = tuple(
        (str(local), array, i) for local, (array, i, _) in comments.items() if local in used
    )
    body = tuple(f"{sym} = {show(e)}" for sym, e in temps)
    results = tuple(show(e) for e in reduced)
    lines = ["@_jit", f"def {spec.name}({', '.join(spec.args)}):", f'    """{spec.doc}"""']
    for local, (_, _, text) in comments.items():
        if local in used:
            lines.append(f"    {local} = {text}")
    lines += [f"    {line}" for line in body]
    if spec.out is None:
        (value,) = results
        lines.append(f"    return float({value})")
    else:
        for i, e in enumerate(results):
            lines.append(f"    {spec.out}[{i}] = {e}")
        if not results:
            lines.append("    pass")
    text = "\n".join(lines) + "\n"
    return RenderedKernel(
        spec=spec,
        text=text,
        n_expr=len(exprs),
        n_sub=len(temps),
        unpack=unpack,
        body=body,
        results=results,
    )


def symbols_of(exprs: Sequence[sp.Expr]) -> set[sp.Symbol]:
    """Free symbols of a sequence of expressions (each shared subexpression visited once)."""
    from ..synthesis._dag import free_symbols_shared  # see lower_kernel

    return free_symbols_shared(exprs)  # type: ignore[return-value]
