"""Safe parser for the expressions written in model files.

Model files hold expressions as strings, for example
``"-(m*g*l/I)*sin(x1) - (k/I)*(x1 - x3)"``. The text comes from users, so it is never given to
``eval``, ``exec``, ``compile``, ``sympy.sympify`` or ``sympy.parse_expr``: all of them run
arbitrary code or can be made to. Instead :func:`ast.parse` (``mode="eval"``) only builds a syntax
tree, and the tree is converted node by node against a whitelist:

* int and float literals, converted exactly from their source text (``1.2`` is ``6/5``);
* declared names (the ``names`` mapping) and the constant ``pi`` (a declared ``pi`` wins);
* binary ``+ - * / **``, unary ``-`` and ``+``, parentheses;
* calls by plain name, positional arguments only, of the functions in :data:`FUNCTIONS`.

Everything else raises :class:`~adaptrack._errors.ExpressionError`, whose message names the field
and the construct that was refused. A ``#`` is refused (in Python it would start a comment and
silently drop the rest of the text).

Hostile text must be refused quickly, hence limits: at most 10 000 characters, 5 000 expression
nodes, nesting depth 100 (measured iteratively before the conversion, which then recurses at
most that deep; a flat chain ``a + b - c ...`` or ``a * b / c ...`` counts as one level and is
converted by a loop, so long sums are fine), numeric literals of at most 100 characters, numeric
exponents of magnitude at most 100. The node count is estimated from the tokens before
:func:`ast.parse` runs (whose own recursion would otherwise fail first on a flat sum of a few
thousand terms), and the SymPy result may have at most 20 000 nodes. SymPy evaluates numbers
eagerly, so more guards keep it from huge work: no exact numerator or denominator may need over
2 048 bits (a power checks its base times its exponent before it is built), and every numeric
subexpression has a double-precision complex twin which must stay finite (``exp(exp(100))`` is
refused instead of letting SymPy's ``evalf`` build astronomically large integers). Division by
an exact zero and ``nan``/``zoo``/``oo`` are refused, and so is a constant subexpression that is
not real (``sqrt(-1)``, ``log(-1)``; compiled code computes in real arithmetic) and a divisor
that vanishes identically (``x1/(sin(x1)**2 + cos(x1)**2 - 1)``: it is evaluated at three seeded
random points, where the declared numeric values are known they are used).
"""

from __future__ import annotations

import ast
import cmath
import functools
import io
import keyword
import math
import operator
import tokenize
import types
from collections.abc import Callable, Mapping
from decimal import Decimal

import sympy

from .._errors import ExpressionError
from ._evaluate import _SAME_NAME, _vanishes

__all__ = ["FUNCTIONS", "RESERVED", "parse_expression"]

MAX_LENGTH = 10_000
MAX_NODES = 5_000
MAX_DEPTH = 100
MAX_LITERAL = 100
MAX_EXPONENT = 100
MAX_BITS = 2_048
MAX_RESULT_NODES = 20_000

#: The callable functions (read-only), by the name used in model files.
FUNCTIONS: Mapping[str, Callable[..., sympy.Expr]] = types.MappingProxyType(
    {
        **{name: getattr(sympy, name) for name in _SAME_NAME},
        "abs": sympy.Abs,
        "atan2": sympy.atan2,
        "sign": sympy.sign,
        "sqrt": sympy.sqrt,
    }
)
#: Names a model may not declare: they would shadow a function or ``pi``, or are Python
#: keywords (``lambda``, ``None``, ...) that the expression syntax cannot use as names.
RESERVED = frozenset(FUNCTIONS) | {"pi"} | frozenset(keyword.kwlist)

_ARITY = {"atan2": 2}  # every other function takes exactly one argument


def _sign(z: complex) -> complex:
    return z / abs(z) if z else 0j


def _atan2(y: complex, x: complex) -> complex:
    if y.imag == 0 and x.imag == 0:
        return complex(math.atan2(y.real, x.real))
    return -1j * cmath.log((x + 1j * y) / cmath.sqrt(x * x + y * y))


# Double-precision twins of FUNCTIONS (sqrt goes through the power code).
_SHADOW: dict[str, Callable[..., complex]] = {
    **{name: getattr(cmath, name) for name in _SAME_NAME},
    "abs": lambda z: complex(abs(z)),
    "atan2": _atan2,
    "sign": _sign,
}
_ARITHMETIC: dict[type, Callable] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
_UNSUPPORTED = {
    ast.Attribute: "attribute access",
    ast.Subscript: "subscript",
    ast.Slice: "slice",
    ast.Lambda: "lambda",
    ast.ListComp: "comprehension",
    ast.SetComp: "comprehension",
    ast.DictComp: "comprehension",
    ast.GeneratorExp: "comprehension",
    ast.Compare: "comparison",
    ast.BoolOp: "boolean operator",
    ast.IfExp: "conditional expression",
    ast.NamedExpr: "walrus",
    ast.JoinedStr: "f-string",
    ast.FormattedValue: "f-string",
    ast.List: "list display",
    ast.Tuple: "tuple",
    ast.Set: "set display",
    ast.Dict: "dict display",
    ast.Starred: "starred expression",
    ast.Await: "await",
    ast.Yield: "yield",
    ast.YieldFrom: "yield",
    # operators
    ast.FloorDiv: "floor division //",
    ast.Mod: "modulo %",
    ast.MatMult: "matrix multiplication @",
    ast.BitAnd: "bitwise and &",
    ast.BitOr: "bitwise or |",
    ast.BitXor: "bitwise xor ^ (use ** for powers)",
    ast.LShift: "shift <<",
    ast.RShift: "shift >>",
    ast.Invert: "bitwise not ~",
    ast.Not: "boolean not",
    # constants, by the type of their value
    str: "string literal",
    bytes: "bytes literal",
    bool: "boolean literal",
    type(None): "None",
    type(...): "Ellipsis",
    complex: "complex literal",
}
# Leaf nodes that carry no expression: not counted towards the size and depth limits.
_NOT_COUNTED = (ast.expr_context, ast.operator, ast.unaryop, ast.boolop, ast.cmpop)
_NONFINITE = (sympy.nan, sympy.zoo, sympy.oo, -sympy.oo)


def parse_expression(
    text: str,
    names: Mapping[str, sympy.Expr],
    *,
    field: str,
    values: Mapping[str, float] | None = None,
) -> sympy.Expr:
    """Turn the text of a model-file expression into a SymPy expression, safely.

    Parameters
    ----------
    text : str
        The expression, in Python syntax restricted to the whitelist of the module docstring.
    names : Mapping[str, sympy.Symbol]
        Every declared name (states, inputs, parameters, constants, ...) and its symbol. The
        order of the mapping is the order used in error messages.
    field : str
        Where the text comes from, for example ``"dynamics.x2"``; it prefixes error messages.
    values : Mapping[str, float], optional
        Numeric values of some declared names (a model's known constants). They are used only
        for the checks: a constant subexpression must stay finite and real with them
        (``sqrt(-c)`` with ``c = 1`` is refused), and a divisor must not vanish identically.
        The result keeps the symbols.

    Returns
    -------
    sympy.Expr
        The expression as SymPy builds it (no simplification). Literals are exact rationals.

    Raises
    ------
    ExpressionError
        For anything outside the whitelist or beyond a limit; nothing else is raised for any
        string ``text``.

    Examples
    --------
    >>> import sympy as sp; x = sp.Symbol("x")
    >>> parse_expression("2*sin(x)**2", {"x": x}, field="dynamics.x")
    2*sin(x)**2
    >>> parse_expression("1.2*x - 1e-3", {"x": x}, field="dynamics.x")
    6*x/5 - 1/1000
    >>> parse_expression("sqrt(-1)*x", {"x": x}, field="dynamics.x")
    Traceback (most recent call last):
    ...
    adaptrack._errors.ExpressionError: dynamics.x: non-real constant sqrt(-1): expressions must ...
    """
    if not isinstance(text, str):
        raise ExpressionError(f"expected a string, got {type(text).__name__}", field=field)
    if len(text) > MAX_LENGTH:
        message = f"expression too long ({len(text)} characters, limit {MAX_LENGTH})"
        raise ExpressionError(message, field=field)
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    src = text.strip()
    if not src:
        raise ExpressionError("empty expression", field=field)
    lead = text[: len(text) - len(text.lstrip())]

    def where(line: int, column: int) -> str:
        if line == 1:
            column += len(lead) - lead.rfind("\n") - 1
        line += lead.count("\n")
        return f"at line {line}, column {column}" if "\n" in text else f"at column {column}"

    nested = ExpressionError(f"expression nested too deeply (limit {MAX_DEPTH})", field=field)
    for bad, why in (("\0", "null character"), ("#", "'#' (a comment would drop the rest)")):
        if bad in src:
            before = src[: src.index(bad)]
            line, column = before.count("\n") + 1, len(before) - before.rfind("\n")
            raise ExpressionError(f"invalid syntax: {why} {where(line, column)}", field=field)
    size = _token_count(src)
    if size > MAX_NODES:
        raise ExpressionError(f"expression too large (over {MAX_NODES} nodes)", field=field)
    try:
        tree = ast.parse(src, mode="eval")
    except SyntaxError as exc:
        if "too many nested parentheses" in str(exc.msg):
            raise nested from None
        reason = where(exc.lineno or 1, exc.offset or 1)
        raise ExpressionError(f"invalid syntax: {exc.msg} {reason}", field=field) from None
    except (RecursionError, MemoryError):
        raise nested from None

    stack: list[tuple[ast.AST, int]] = [(tree.body, 1)]
    count = 0
    while stack:
        node, depth = stack.pop()
        count += 1
        if count > MAX_NODES:
            raise ExpressionError(f"expression too large (over {MAX_NODES} nodes)", field=field)
        if depth > MAX_DEPTH:
            raise nested
        for child in ast.iter_child_nodes(node):
            if isinstance(child, _NOT_COUNTED):
                continue
            # the left operand continuing a + / - or * / / chain stays on the same level
            chained = (
                isinstance(node, ast.BinOp) and child is node.left and _same_family(child, node.op)
            )
            stack.append((child, depth if chained else depth + 1))

    value, _ = _Converter(src, names, field, values or {}).convert(tree.body)
    result_nodes = _sympy_size(value, MAX_RESULT_NODES)
    if result_nodes > MAX_RESULT_NODES:
        message = f"expression too large after parsing (over {MAX_RESULT_NODES} nodes)"
        raise ExpressionError(message, field=field)
    if value.has(*_NONFINITE):
        raise ExpressionError("expression is not finite", field=field)
    if _bits(value) > MAX_BITS:
        message = f"number too large ({_bits(value)} bits, limit {MAX_BITS})"
        raise ExpressionError(message, field=field)
    return value


_FAMILIES = ({ast.Add, ast.Sub}, {ast.Mult, ast.Div})
_OPERATORS = {"+", "-", "*", "/", "**", "%", "//", "@", "&", "|", "^", "~", "<<", ">>"}


def _token_count(src: str) -> int:
    """Lower bound of the number of syntax-tree nodes: names, numbers and operators.

    Each of them makes exactly one node, so the count is known before :func:`ast.parse`
    runs. Text that does not tokenize gives the count so far; the parser reports it.
    """
    count = 0
    try:
        for tok in tokenize.generate_tokens(io.StringIO(src).readline):
            if tok.type in (tokenize.NAME, tokenize.NUMBER):
                count += 1
            elif tok.type == tokenize.OP and tok.string in _OPERATORS:
                count += 1
    except (tokenize.TokenError, SyntaxError):
        pass
    return count


def _sympy_size(expr: sympy.Basic, limit: int) -> int:
    """Number of nodes of a SymPy tree, counted iteratively up to just past ``limit``."""
    stack, count = [expr], 0
    while stack and count <= limit:
        node = stack.pop()
        count += 1
        stack.extend(node.args)
    return count


def _same_family(child: ast.AST, op: ast.operator) -> bool:
    """True when ``child`` is a BinOp whose operator chains with ``op`` (+/- or *//)."""
    if not isinstance(child, ast.BinOp):
        return False
    return any(type(op) in fam and type(child.op) in fam for fam in _FAMILIES)


def _bits(expr: sympy.Expr) -> int:
    """Size in bits of the largest numerator or denominator in ``expr``."""
    atoms = expr.atoms(sympy.Rational) if isinstance(expr, sympy.Basic) else ()
    return max((max(abs(r.p).bit_length(), r.q.bit_length()) for r in atoms), default=0)


class _Converter:
    """Converts a checked tree; each node gives (SymPy value, complex shadow or None)."""

    def __init__(
        self, src: str, names: Mapping[str, sympy.Expr], field: str, values: Mapping[str, float]
    ):
        self.src, self.names, self.field = src, names, field
        self.values = values
        self.by_symbol = {names[k]: float(v) for k, v in values.items() if k in names}
        self.ascii = src.isascii()
        self.lines = [line.encode() for line in src.split("\n")]

    def fail(self, message: str) -> ExpressionError:
        return ExpressionError(message, field=self.field)

    def segment(self, node: ast.expr) -> str:
        """Source text of a one-line node (column offsets are UTF-8 byte offsets)."""
        return self.lines[node.lineno - 1][node.col_offset : node.end_col_offset].decode()

    def snippet(self, node: ast.expr) -> str:
        text = ast.get_source_segment(self.src, node) or ""
        return text if len(text) <= 60 else text[:57] + "..."

    def build(self, node: ast.expr, make: Callable, *args) -> sympy.Expr:
        """Call SymPy; its own failures on odd numeric input become ExpressionError."""
        try:
            return make(*args)
        except Exception as exc:
            raise self.fail(f"cannot evaluate {self.snippet(node)} ({type(exc).__name__})") from exc

    def numeric(self, node: ast.expr, compute: Callable[[], complex], zero: str) -> complex:
        """Evaluate a shadow value; refuse it if undefined or outside double range."""
        try:
            z = complex(compute())
        except ZeroDivisionError:
            raise self.fail(zero) from None
        except ValueError:
            raise self.fail("expression is not finite") from None
        except OverflowError:
            z = complex(math.inf)
        if not cmath.isfinite(z):
            raise self.fail(f"numeric value out of range: {self.snippet(node)}")
        return z

    def convert(self, node: ast.expr) -> tuple[sympy.Expr, complex | None]:
        value, shadow = self.convert_node(node)
        # compiled code computes in real arithmetic: a non-real constant cannot be run
        if shadow is not None and shadow.imag and abs(shadow.imag) > 1e-12 * abs(shadow):
            if value.is_extended_real is not True:
                raise self.fail(
                    f"non-real constant {self.snippet(node)}: expressions must be real "
                    "(compiled code computes in real arithmetic)"
                )
        return value, shadow

    def convert_node(self, node: ast.expr) -> tuple[sympy.Expr, complex | None]:
        if isinstance(node, ast.Constant):
            return self.constant(node)
        if isinstance(node, ast.Name):
            return self.name(node)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.UAdd | ast.USub):
            value, shadow = self.convert(node.operand)
            if isinstance(node.op, ast.UAdd):
                return value, shadow
            return -value, None if shadow is None else -shadow
        if isinstance(node, ast.BinOp) and type(node.op) in _ARITHMETIC:
            return self.binop(node)
        if isinstance(node, ast.Call):
            return self.call(node)
        kind = type(node.op) if isinstance(node, ast.BinOp | ast.UnaryOp) else type(node)
        raise self.fail(f"unsupported syntax: {_UNSUPPORTED.get(kind, kind.__name__)}")

    def constant(self, node: ast.Constant) -> tuple[sympy.Expr, complex]:
        value = node.value
        if isinstance(value, bool) or not isinstance(value, int | float):
            kind = type(value)
            raise self.fail(f"unsupported syntax: {_UNSUPPORTED.get(kind, kind.__name__)}")
        literal = self.segment(node)
        if len(literal) > MAX_LITERAL:
            message = f"numeric literal too long ({len(literal)} characters, limit {MAX_LITERAL})"
            raise self.fail(message)
        out_of_range = self.fail(f"numeric literal out of range: {literal}")
        if isinstance(value, int):
            number = sympy.Integer(value)
        else:
            exact = Decimal(literal.replace("_", ""))
            if not math.isfinite(value) or (value == 0) != (exact == 0):
                raise out_of_range  # also keeps 10**exponent below about 10**425
            number = sympy.Integer(0) if exact == 0 else sympy.Rational(*exact.as_integer_ratio())
        try:
            return number, complex(value)
        except OverflowError:
            raise out_of_range from None

    def name(self, node: ast.Name) -> tuple[sympy.Expr, complex | None]:
        # Python NFKC-normalises identifiers; look up what was written, not the normal form.
        ident = node.id if self.ascii else self.segment(node)
        if ident in self.names:
            value = self.names[ident]
            if ident in self.values:  # a declared value (a constant) is checked like a literal
                return value, complex(self.values[ident])
            try:  # a name declared as a number gets a shadow like a literal
                return value, None if value.free_symbols else complex(value)
            except (AttributeError, TypeError, OverflowError):
                return value, None
        if ident == "pi":
            return sympy.pi, complex(math.pi)
        if ident in FUNCTIONS:
            raise self.fail(f"function '{ident}' used without a call")
        declared = ", ".join(self.names) or "none"
        raise self.fail(f"unknown name '{ident}' (declared: {declared})")

    def binop(self, node: ast.BinOp) -> tuple[sympy.Expr, complex | None]:
        if isinstance(node.op, ast.Pow):
            return self.power(node, self.convert(node.left), self.convert(node.right))
        # A left-deep chain a + b - c + ... (or a * b / c ...) is walked iteratively, so a
        # long flat sum costs no recursion (the depth check counts such a chain as one level).
        chain = [node]
        while isinstance(left := chain[-1].left, ast.BinOp) and _same_family(left, chain[-1].op):
            chain.append(left)
        acc = self.convert(chain[-1].left)
        if isinstance(node.op, ast.Add | ast.Sub):
            # one Add of all terms: adding them one by one re-flattens the growing sum at
            # every step (quadratic); SymPy's Add is canonical, so the result is the same
            terms, shadow = [acc[0]], acc[1]
            for level in reversed(chain):
                right, rs = self.convert(level.right)
                plus = isinstance(level.op, ast.Add)
                terms.append(right if plus else self.build(level, operator.neg, right))
                if shadow is not None and rs is not None:
                    step = functools.partial(operator.add if plus else operator.sub, shadow, rs)
                    shadow = self.numeric(level, step, "expression is not finite")
                else:
                    shadow = None
            return self.build(node, sympy.Add, *terms), shadow
        for level in reversed(chain):
            acc = self.apply(level, acc, self.convert(level.right))
        return acc

    def apply(self, node: ast.BinOp, left_pair, right_pair) -> tuple[sympy.Expr, complex | None]:
        """One arithmetic step of ``node`` on converted operands."""
        (left, ls), (right, rs) = left_pair, right_pair
        if isinstance(node.op, ast.Div) and (right == 0 or rs == 0):
            raise self.fail("division by zero")
        if isinstance(node.op, ast.Div) and rs is None:
            self.check_divisor(node.right, right)
        op, shadow = _ARITHMETIC[type(node.op)], None
        if ls is not None and rs is not None:
            shadow = self.numeric(node, lambda: op(ls, rs), "division by zero")
        return self.build(node, op, left, right), shadow  # SymPy's operators (Pow: see power)

    def power(self, node, base_pair, exp_pair) -> tuple[sympy.Expr, complex | None]:
        (base, bs), (exp, es) = base_pair, exp_pair
        if not exp.free_symbols:  # a number: bound it before SymPy evaluates anything
            size = abs(exp) if exp.is_Rational else abs(es if es is not None else 0)
            if size > MAX_EXPONENT:
                raise self.fail(f"exponent {exp} too large (limit {MAX_EXPONENT})")
            bits = int(_bits(base) * max(float(size), 1.0))
            if bits > MAX_BITS:
                raise self.fail(f"power too large (about {bits} bits, limit {MAX_BITS})")
        shadow = None
        if bs is not None and es is not None:
            shadow = self.numeric(node, lambda: bs**es, "expression is not finite")
        elif bs is None and es is not None and es.real < 0:
            self.check_divisor(node.left, base)
        value = self.build(node, sympy.Pow, base, exp)
        if value.has(*_NONFINITE):
            raise self.fail("expression is not finite")
        return value, shadow

    def check_divisor(self, node: ast.expr, divisor: sympy.Expr) -> None:
        """Refuse a divisor (or base of a negative power) that is identically zero."""
        if _sympy_size(divisor, MAX_NODES) <= MAX_NODES and _vanishes(divisor, self.by_symbol):
            raise self.fail(f"division by zero: {self.snippet(node)} is identically zero")

    def call(self, node: ast.Call) -> tuple[sympy.Expr, complex | None]:
        if not isinstance(node.func, ast.Name):
            raise self.fail("unsupported syntax: call of a non-name")
        name = node.func.id if self.ascii else self.segment(node.func)
        if name not in FUNCTIONS:
            raise self.fail(f"unknown function '{name}' (allowed: {', '.join(sorted(FUNCTIONS))})")
        if node.keywords:
            raise self.fail("unsupported syntax: keyword argument")
        if any(isinstance(arg, ast.Starred) for arg in node.args):
            raise self.fail("unsupported syntax: starred argument")
        arity = _ARITY.get(name, 1)
        if len(node.args) != arity:
            noun = "argument" if arity == 1 else "arguments"
            raise self.fail(f"function '{name}' takes {arity} {noun}, got {len(node.args)}")
        args = [self.convert(arg) for arg in node.args]
        if name == "sqrt":
            return self.power(node, args[0], (sympy.S.Half, 0.5 + 0j))
        shadow = None
        if all(s is not None for _, s in args):
            shadows = [s for _, s in args if s is not None]
            if name == "atan2" and any(s.imag for s in shadows):  # SymPy can take minutes on it
                raise self.fail("function 'atan2' takes real arguments")
            shadow = self.numeric(node, lambda: _SHADOW[name](*shadows), "expression is not finite")
        value = self.build(node, FUNCTIONS[name], *(v for v, _ in args))
        if value.has(*_NONFINITE):
            raise self.fail("expression is not finite")
        return value, shadow
