"""A Design's control law and controller right-hand side as CSE'd straight-line code.

Both exported languages print the same lowering: the array entries an expression
reads are unpacked into locals named as their symbols (``x1 = x[0]``), the common
subexpressions of ``sympy.cse`` (the options of the kernel printer of
``adaptrack.codegen``) come one per line, then one assignment per output entry.
Known constants of the plant are substituted as numbers.
"""

from __future__ import annotations

import keyword
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import sympy as sp

from .._errors import AdaptrackError

if TYPE_CHECKING:
    from ..synthesis import Design

__all__ = ["ExportError", "Lowered", "lower"]

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
#: names a local must not take in either language (C99 keywords, the math functions the
#: printers call, the generated functions' own arguments)
_RESERVED = {
    *keyword.kwlist,
    *"auto break case char const continue default do double else enum extern float for goto "
    "if inline int long register restrict return short signed sizeof static struct switch "
    "typedef union unsigned void volatile while".split(),
    *"sin cos tan asin acos atan atan2 sinh cosh tanh exp log sqrt pow fabs fmin fmax "
    "floor ceil copysign math np numpy".split(),
    *"x c r d u out dc h s i k1 k2 k3 k4 tmp".split(),
}


class ExportError(AdaptrackError, ValueError):
    """A design cannot be exported (an unknown language or method, a stray symbol)."""


@dataclass(frozen=True, kw_only=True)
class Lowered:
    """One function after CSE: what it unpacks, its temporaries and its outputs.

    Attributes
    ----------
    unpack
        ``(local, array, index, symbol name)`` for every array entry the body reads.
    temps
        ``(name, expression)`` of the common subexpressions, in order.
    results
        One expression per output entry, in the locals and temporaries.
    """

    unpack: tuple[tuple[str, str, int, str], ...]
    temps: tuple[tuple[sp.Symbol, sp.Expr], ...]
    results: tuple[sp.Expr, ...]


def lower(
    exprs: Sequence[sp.Expr],
    arrays: Sequence[tuple[str, Sequence[sp.Symbol]]],
    constants: dict[sp.Symbol, float],
    what: str,
) -> Lowered:
    """CSE ``exprs``, written in the symbols of ``arrays`` (and constants), for printing.

    Parameters
    ----------
    exprs
        The output expressions.
    arrays
        ``(array name, symbols)``: entry i of the array is symbols[i].
    constants
        Known constants, substituted as floating-point numbers.
    what
        Named in errors (``"control law"``).

    Raises
    ------
    ExportError
        If an expression uses a symbol that is in no array.
    """
    exprs = [sp.sympify(e).xreplace({s: sp.Float(v) for s, v in constants.items()}) for e in exprs]
    known = {s for _, syms in arrays for s in syms}
    stray = sorted({str(s) for e in exprs for s in e.free_symbols} - {str(s) for s in known})
    if stray:
        raise ExportError(f"the {what} uses symbols {stray} that the controller does not have")
    taken: set[str] = set()
    local: dict[sp.Symbol, sp.Symbol] = {}
    where: dict[sp.Symbol, tuple[str, int, str]] = {}
    for array, syms in arrays:
        for i, s in enumerate(syms):
            name = str(s)
            if not _IDENT.fullmatch(name) or name in _RESERVED or name in taken:
                name = f"{array}_{i}"
            taken.add(name)
            new = sp.Symbol(name, **s.assumptions0)
            local[s] = new
            where[new] = (array, i, str(s))
    replaced = [e.xreplace(local) for e in exprs]
    prefix = "cse"
    while any(n.startswith(prefix) for n in taken):
        prefix = "_" + prefix
    # the kernel printer's CSE: sympy.cse(order="canonical")'s output, without hashing
    # the sort keys of deep DAGs (imported here: codegen's package is not needed before)
    from ..codegen._cse import canonical_cse

    temps, reduced = canonical_cse(replaced, prefix)
    used: set[sp.Symbol] = set()
    for _, e in temps:
        used |= e.free_symbols
    for e in reduced:
        used |= sp.sympify(e).free_symbols
    unpack = tuple(
        (str(sym), *where[sym]) for sym in local.values() if sym in used and sym in where
    )
    return Lowered(
        unpack=unpack,
        temps=tuple((sym, sp.sympify(e)) for sym, e in temps),
        results=tuple(sp.sympify(e) for e in reduced),
    )


def design_functions(design: Design) -> tuple[Lowered, Lowered]:
    """The control law ``u(x, c, r, d)`` and ``c'(x, c, u, r, d)``, lowered."""
    consts = dict(design.plant.constant_values)
    x, c, r, d, u = (
        design.states,
        design.controller_states,
        design.reference_symbols,
        design.gain_symbols,
        design.inputs,
    )
    control = lower(
        list(design.control), (("x", x), ("c", c), ("r", r), ("d", d)), consts, "control law"
    )
    rhs = lower(
        list(design.controller_rhs),
        (("x", x), ("c", c), ("u", u), ("r", r), ("d", d)),
        consts,
        "controller right-hand side",
    )
    return control, rhs
