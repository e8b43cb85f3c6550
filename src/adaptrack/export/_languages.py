"""Printing a lowered controller as C99 (one header, one source) or as one Python module.

Both files have the same interface (``docs/export.md``)::

    init()                          c = c(0), d = the design's constants
    step(x, r, h) -> u              u = u(x, c, r, d); then c advanced over h
    control(x, c, r, d) -> u        the control law, (3.3.11) / (3.5.1)
    controller_rhs(x, c, u, r, d)   c', the adaptive law and filters

``step`` holds the sampled x and r and the u it returns over the step, and
integrates ``c' = c'(x, c, u, r, d)`` with one fixed step of the chosen method.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.pycode import PythonCodePrinter

from ._lower import Lowered

__all__ = ["METHODS", "Layout", "c_files", "python_file"]

#: fixed-step methods of ``step``: name -> (order, description)
METHODS: dict[str, tuple[int, str]] = {
    "euler": (1, "explicit Euler, order 1"),
    "heun": (2, "Heun's method (explicit trapezoid), order 2"),
    "rk4": (4, "the classical Runge-Kutta method, order 4"),
}


class _CPrinter(C99CodePrinter):
    """C99 with round-trip float literals (17 significant digits where needed)."""

    def _print_Float(self, expr: sp.Float) -> str:
        return repr(float(expr))


class _PyPrinter(PythonCodePrinter):
    """Python (``math``) with round-trip float literals, as adaptrack's kernels print."""

    def _print_Float(self, expr: sp.Float) -> str:
        return repr(float(expr))


@dataclass(frozen=True, kw_only=True)
class Layout:
    """What the generated files say about the design (names, sizes, values, comments)."""

    name: str
    header: str
    x: tuple[str, ...]
    c: tuple[str, ...]
    r: tuple[str, ...]
    u: tuple[str, ...]
    d: tuple[str, ...]
    c0: tuple[float, ...]
    d0: tuple[float, ...]
    method: str
    ts: float | None


def _comment_block(text: str, lead: str) -> list[str]:
    """``text`` wrapped line by line (its own line breaks kept), each line after ``lead``."""
    out = []
    for line in text.strip().splitlines():
        out += [f"{lead}{w}".rstrip() for w in textwrap.wrap(line, 84)] or [lead.rstrip()]
    return out


def _body(low: Lowered, printer, out: str, names: Sequence[str], c_style: bool) -> list[str]:
    decl = "const double " if c_style else ""
    end = ";" if c_style else ""
    mark = "/* {} */" if c_style else "# {}"
    lines = [
        f"    {decl}{local} = {array}[{i}]{end}  {mark.format(sym)}"
        for local, array, i, sym in low.unpack
    ]
    lines += [f"    {decl}{sym} = {printer.doprint(e)}{end}" for sym, e in low.temps]
    lines += [
        f"    {out}[{i}] = {printer.doprint(e)}{end}  {mark.format(names[i])}"
        for i, e in enumerate(low.results)
    ]
    return lines


def _unused_c(low: Lowered, args: Sequence[str], out: str) -> list[str]:
    read = {array for _, array, _, _ in low.unpack}
    if low.results:
        read.add(out)
    return [f"    (void){a};" for a in (*args, out) if a not in read]


def c_files(layout: Layout, control: Lowered, rhs: Lowered) -> dict[str, str]:
    """``{"<name>.h": ..., "<name>.c": ...}``: C99, no allocation, only ``<math.h>``."""
    L, N = layout, layout.name
    up = N.upper()
    nc = len(L.c)
    sizes = {
        "N_X": len(L.x),
        "N_C": nc,
        "N_R": len(L.r),
        "N_U": len(L.u),
        "N_D": len(L.d),
    }
    order, how = METHODS[L.method]
    h = [f"/* {N}.h: the exported controller {N} (C99; see {N}.c). */", ""]
    h += [f"#ifndef {up}_H", f"#define {up}_H", ""]
    h += [f"#define {up}_{k} {v}" for k, v in sizes.items()]
    h.append(f"/* step(): {how} */")
    h.append(f"#define {up}_ORDER {order}")
    if L.ts is not None:
        h.append("/* the sample period the controller was exported for (s) */")
        h.append(f"#define {up}_TS {L.ts!r}")
    h += [
        "",
        "/* The controller's memory: its state c and its constants d (change d to retune). */",
        "typedef struct {",
        f"    double c[{max(nc, 1)}];  /* {', '.join(L.c) or 'none (a static law)'} */",
        f"    double d[{max(len(L.d), 1)}];  /* {', '.join(L.d) or 'none'} */",
        f"}} {N}_state;",
        "",
        "/* c = c(0), d = the design's values. */",
        f"void {N}_init({N}_state *s);",
        "/* u = u(x, c, r, d) from the samples x, r; then c advanced over h seconds",
        " * (x, r and u held). */",
        f"void {N}_step({N}_state *s, const double *x, const double *r, double h, double *u);",
        "/* The control law u(x, c, r, d). */",
        f"void {N}_control(const double *x, const double *c, const double *r, const double *d,",
        "    double *u);",
        "/* The controller's state derivative dc = c'(x, c, u, r, d). */",
        f"void {N}_controller_rhs(const double *x, const double *c, const double *u,",
        "    const double *r, const double *d, double *dc);",
        "",
        f"#endif /* {up}_H */",
        "",
    ]
    p = _CPrinter()
    s = ["/*"]
    s += _comment_block(L.header, " * ")
    s += [" */", "", "#include <math.h>", "", f'#include "{N}.h"', ""]
    s += [
        "/* u = u(x, c, r, d): the linearizing tracking law with the estimates, (3.3.11) for",
        " * one input, (3.5.1) for several. */",
        f"void {N}_control(const double *x, const double *c, const double *r, const double *d,",
        "    double *u)",
        "{",
        *_unused_c(control, ("x", "c", "r", "d"), "u"),
        *_body(control, p, "u", L.u, True),
        "}",
        "",
        "/* dc = c'(x, c, u, r, d): the adaptive law and its companions (P1, filters). */",
        f"void {N}_controller_rhs(const double *x, const double *c, const double *u,",
        "    const double *r, const double *d, double *dc)",
        "{",
        *_unused_c(rhs, ("x", "c", "u", "r", "d"), "dc"),
        *_body(rhs, p, "dc", [f"{n}'" for n in L.c], True),
        "}",
        "",
        f"void {N}_init({N}_state *s)",
        "{",
    ]
    s += [
        f"    s->c[{i}] = {v!r};  /* {n} */" for i, (n, v) in enumerate(zip(L.c, L.c0, strict=True))
    ]
    s += [
        f"    s->d[{i}] = {v!r};  /* {n} */" for i, (n, v) in enumerate(zip(L.d, L.d0, strict=True))
    ]
    if not nc and not L.d:
        s.append("    (void)s;")
    s += ["}", ""]
    s += [
        f"void {N}_step({N}_state *s, const double *x, const double *r, double h, double *u)",
        "{",
        f"    {N}_control(x, s->c, r, s->d, u);",
    ]
    if nc:
        s += _c_method(N, L.method, nc)
    else:
        s.append("    (void)h;  /* a static law: nothing to advance */")
    s += ["}", ""]
    return {f"{N}.h": "\n".join(h), f"{N}.c": "\n".join(s)}


def _c_method(N: str, method: str, nc: int) -> list[str]:
    up = N.upper()
    f = f"{N}_controller_rhs(x, {{c}}, u, r, s->d, {{k}});"
    loop = f"    for (i = 0; i < {up}_N_C; ++i) "
    out = ["    int i;", f"    double k1[{up}_N_C];"]
    if method == "euler":
        out += [
            "    " + f.format(c="s->c", k="k1"),
            loop + "s->c[i] += h * k1[i];",
        ]
    elif method == "heun":
        out += [
            f"    double k2[{up}_N_C], tmp[{up}_N_C];",
            "    " + f.format(c="s->c", k="k1"),
            loop + "tmp[i] = s->c[i] + h * k1[i];",
            "    " + f.format(c="tmp", k="k2"),
            loop + "s->c[i] += 0.5 * h * (k1[i] + k2[i]);",
        ]
    else:
        out += [
            f"    double k2[{up}_N_C], k3[{up}_N_C], k4[{up}_N_C], tmp[{up}_N_C];",
            "    " + f.format(c="s->c", k="k1"),
            loop + "tmp[i] = s->c[i] + 0.5 * h * k1[i];",
            "    " + f.format(c="tmp", k="k2"),
            loop + "tmp[i] = s->c[i] + 0.5 * h * k2[i];",
            "    " + f.format(c="tmp", k="k3"),
            loop + "tmp[i] = s->c[i] + h * k3[i];",
            "    " + f.format(c="tmp", k="k4"),
            loop + "s->c[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);",
        ]
    return out


def python_file(layout: Layout, control: Lowered, rhs: Lowered) -> dict[str, str]:
    """``{"<name>.py": ...}``: one module that needs only NumPy."""
    L = layout
    order, how = METHODS[L.method]
    p = _PyPrinter()
    out = ['"""']
    out += _comment_block(L.header, "")
    out += ['"""', "", "import math", "", "import numpy as np", ""]
    out += [
        f"N_X, N_C, N_R, N_U, N_D = {len(L.x)}, {len(L.c)}, {len(L.r)}, {len(L.u)}, {len(L.d)}",
        f"#: step(): {how}",
        f"ORDER = {order}",
        "#: the sample period the controller was exported for (s), or None",
        f"TS = {L.ts!r}",
        f"#: c(0): {', '.join(L.c) or 'none (a static law)'}",
        f"C0 = np.array({list(L.c0)!r}, dtype=float)",
        f"#: d: {', '.join(L.d) or 'none'}",
        f"D0 = np.array({list(L.d0)!r}, dtype=float)",
        "",
        "",
        "def control(x, c, r, d, u=None):",
        '    """u = u(x, c, r, d): the linearizing tracking law with the estimates, (3.3.11)',
        '    for one input, (3.5.1) for several."""',
        "    u = np.empty(N_U) if u is None else u",
        *_body(control, p, "u", L.u, False),
        "    return u",
        "",
        "",
        "def controller_rhs(x, c, u, r, d, dc=None):",
        '    """dc = c\'(x, c, u, r, d): the adaptive law and its companions (P1, filters)."""',
        "    dc = np.empty(N_C) if dc is None else dc",
        *_body(rhs, p, "dc", [f"{n}'" for n in L.c], False),
        "    return dc",
        "",
        "",
        "def init():",
        '    """The controller\'s memory ``{"c": c(0), "d": the design\'s constants}``."""',
        '    return {"c": C0.copy(), "d": D0.copy()}',
        "",
        "",
        "def step(state, x, r, h):",
        '    """u = u(x, c, r, d) from the samples x, r; then c advanced over h (x, r, u held)."""',
        '    c, d = state["c"], state["d"]',
        "    u = control(x, c, r, d)",
    ]
    if L.c:
        f = "controller_rhs(x, {}, u, r, d)"
        if L.method == "euler":
            out += [f"    k1 = {f.format('c')}", "    c += h * k1"]
        elif L.method == "heun":
            out += [
                f"    k1 = {f.format('c')}",
                f"    k2 = {f.format('c + h * k1')}",
                "    c += 0.5 * h * (k1 + k2)",
            ]
        else:
            out += [
                f"    k1 = {f.format('c')}",
                f"    k2 = {f.format('c + 0.5 * h * k1')}",
                f"    k3 = {f.format('c + 0.5 * h * k2')}",
                f"    k4 = {f.format('c + h * k3')}",
                "    c += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)",
            ]
    out += ["    return u", ""]
    return {f"{L.name}.py": "\n".join(out)}
