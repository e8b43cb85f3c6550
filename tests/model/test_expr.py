"""Tests of the safe expression parser (adaptrack.model._expr)."""

from __future__ import annotations

import ast
import math
import pathlib
import time
import uuid
from collections.abc import Callable, Mapping

import pytest
import sympy as sp
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from adaptrack._errors import ExpressionError
from adaptrack.model import _expr
from adaptrack.model._expr import FUNCTIONS, RESERVED, parse_expression

x1, x2, p, u = sp.symbols("x1 x2 p u")
NAMES = {"x1": x1, "x2": x2, "p": p, "u": u}
FIELD = "dynamics.x2"
ALLOWED = "abs, acos, asin, atan, atan2, cos, cosh, exp, log, sign, sin, sinh, sqrt, tan, tanh"


def short(value) -> str:
    """Test id: long hostile strings would make unreadable ids."""
    return repr(value)[:40]


def parse(text, names: Mapping[str, sp.Symbol] = NAMES):
    return parse_expression(text, names, field=FIELD)


def message(text, names: Mapping[str, sp.Symbol] = NAMES) -> str:
    with pytest.raises(ExpressionError) as info:
        parse(text, names)
    return str(info.value)


# --- correct parses, against expressions built by hand -------------------------------------------


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("1.2*x1", sp.Rational(6, 5) * x1),
        ("0.1 + 0.2", sp.Rational(3, 10)),
        ("1e-3", sp.Rational(1, 1000)),
        ("2.5E2*u", 250 * u),
        ("1_000.5", sp.Rational(2001, 2)),
        ("0x1f*p", 31 * p),
        ("-x1**2", -(x1**2)),
        ("(-x1)**2", x1**2),
        ("2**-1", sp.Rational(1, 2)),
        ("x1**-2", 1 / x1**2),
        ("2**3**2", sp.Integer(512)),
        ("x1 - x2 - p", x1 - x2 - p),
        ("x1 / x2 / p", x1 / (x2 * p)),
        ("+x1", x1),
        ("--x1", x1),
        ("-+-x1", x1),
        ("atan2(x1, x2)", sp.atan2(x1, x2)),
        ("pi*x1", sp.pi * x1),
        ("sqrt(4)", sp.Integer(2)),
        ("sqrt(x1)", sp.sqrt(x1)),
        ("abs(x1) + sign(x2)", sp.Abs(x1) + sp.sign(x2)),
        ("exp(log(p))", p),
        ("x1**p", x1**p),
        ("  x1 + 1  ", x1 + 1),
        ("(x1 +\n x2)", x1 + x2),
        ("tanh(x1) + cosh(x2) - sinh(p)", sp.tanh(x1) + sp.cosh(x2) - sp.sinh(p)),
        ("tan(u)", sp.tan(u)),
        ("asin(x1) + acos(x2) + atan(p)", sp.asin(x1) + sp.acos(x2) + sp.atan(p)),
    ],
)
def test_parses_to_hand_built_expression(text, expected):
    assert sp.expand(parse(text) - expected) == 0
    assert isinstance(parse(text), sp.Expr)


def test_pendulum_example_from_model_file():
    m, g, l, inertia, k, x3 = sp.symbols("m g l I k x3")
    names = {"x1": x1, "x3": x3, "m": m, "g": g, "l": l, "I": inertia, "k": k}
    got = parse_expression("-(m*g*l/I)*sin(x1) - (k/I)*(x1 - x3)", names, field="dynamics.x2")
    # "I" is the declared symbol, not SymPy's imaginary unit.
    assert got == -(m * g * l / inertia) * sp.sin(x1) - (k / inertia) * (x1 - x3)


def test_declared_pi_wins_over_constant():
    pi_sym = sp.Symbol("pi")
    assert parse_expression("2*pi", {"pi": pi_sym}, field="f") == 2 * pi_sym
    assert parse_expression("2*pi", {}, field="f") == 2 * sp.pi


def test_literals_are_exact_rationals_not_floats():
    got = parse("0.1*x1 + 3.0")
    assert got == sp.Rational(1, 10) * x1 + 3
    assert not got.atoms(sp.Float)


def test_no_simplification_is_applied():
    assert parse("sin(x1)**2 + cos(x1)**2") == sp.sin(x1) ** 2 + sp.cos(x1) ** 2


def test_public_constants():
    assert set(FUNCTIONS) == set(ALLOWED.split(", "))
    assert FUNCTIONS["abs"] is sp.Abs and FUNCTIONS["sign"] is sp.sign
    assert FUNCTIONS["atan2"] is sp.atan2 and FUNCTIONS["sqrt"] is sp.sqrt
    # Python keywords are reserved too: a state named lambda or None could never be used
    import keyword

    assert RESERVED == frozenset(FUNCTIONS) | {"pi"} | frozenset(keyword.kwlist)
    with pytest.raises(TypeError):
        FUNCTIONS["eval"] = eval  # type: ignore[index]


# --- numeric cross-check against an independent math evaluation -----------------------------------

# Each node of the strategy is (text, reference) where reference(env) evaluates the SAME tree with
# the math module, built alongside the text (never by evaluating the text). It raises _Skip where
# the double-precision reference is not finite or is badly conditioned.
Tree = tuple[str, Callable[[Mapping[str, float]], float]]
POINTS = [{"x": 0.7318, "y": -1.2945, "p": 2.0417}, {"x": -0.4123, "y": 0.8591, "p": 1.3377}]
SYMS = {name: sp.Symbol(name) for name in "xyp"}


class _Skip(Exception):
    pass


def _checked(v: float) -> float:
    # Bounding every intermediate bounds the absolute rounding error of the reference.
    if not math.isfinite(v) or abs(v) > 1e4:
        raise _Skip
    return v


def _wrap(text: str) -> str:
    return text if text.isidentifier() or text.replace(".", "").isalnum() else f"({text})"


def _leaf(text: str, value: float | None = None) -> Tree:
    if value is None:
        return text, lambda env: env[text]
    return text, lambda env: value


def _require(ok: bool) -> None:
    if not ok:
        raise _Skip


def _binary(op: str, a: Tree, b: Tree) -> Tree:
    fa, fb = a[1], b[1]

    def ref(env):
        va, vb = fa(env), fb(env)
        if op == "/":
            _require(abs(vb) >= 1e-2)
            return _checked(va / vb)
        return _checked({"+": va + vb, "-": va - vb, "*": va * vb}[op])

    return f"{_wrap(a[0])}{op}{_wrap(b[0])}", ref


def _power(a: Tree, k: int) -> Tree:
    fa = a[1]

    def ref(env):
        va = fa(env)
        _require(k >= 0 or abs(va) >= 1e-2)
        return _checked(va**k)

    return f"{_wrap(a[0])}**{k}", ref


_GUARDS: dict[str, Callable[[float], bool]] = {
    "log": lambda v: v > 1e-2,
    "sqrt": lambda v: v > 1e-2,
    "asin": lambda v: abs(v) < 0.99,
    "acos": lambda v: abs(v) < 0.99,
    "tan": lambda v: abs(math.cos(v)) > 1e-2,
    "sign": lambda v: abs(v) > 1e-6,  # sign is discontinuous at 0
}
_MATH = {name: getattr(math, name) for name in (*_expr._SAME_NAME, "sqrt")}
_MATH.update(abs=abs, sign=lambda v: math.copysign(1.0, v))


def _function(name: str, a: Tree) -> Tree:
    fa = a[1]

    def ref(env):
        va = fa(env)
        _require(_GUARDS.get(name, lambda v: True)(va))
        return _checked(_MATH[name](va))

    return f"{name}({a[0]})", ref


def _atan2(a: Tree, b: Tree) -> Tree:
    fa, fb = a[1], b[1]

    def ref(env):
        vy, vx = fa(env), fb(env)
        _require(math.hypot(vx, vy) > 1e-2 and not (vx < 0 and abs(vy) < 1e-6))  # branch cut
        return math.atan2(vy, vx)

    return f"atan2({a[0]}, {b[0]})", ref


_NUMBERS = [
    ("1", 1.0),
    ("2", 2.0),
    ("7", 7.0),
    ("0.5", 0.5),
    ("1.25", 1.25),
    ("3e-1", 0.3),
    ("12.5E-1", 1.25),
    ("0.001", 0.001),
    ("pi", math.pi),
]
_leaves = st.sampled_from("xyp").map(_leaf) | st.sampled_from(_NUMBERS).map(lambda n: _leaf(*n))


def _extend(children):
    return st.one_of(
        children.map(lambda a: (f"-{_wrap(a[0])}", lambda env: -a[1](env))),
        children.map(lambda a: (f"+{_wrap(a[0])}", a[1])),
        st.builds(_binary, st.sampled_from("+-*/"), children, children),
        st.builds(_power, children, st.sampled_from([0, 1, 2, 3, -1, -2])),
        st.builds(_function, st.sampled_from(sorted(set(FUNCTIONS) - {"atan2"})), children),
        st.builds(_atan2, children, children),
    )


def _trees(depth: int):
    # Explicit depth (rather than st.recursive, which mostly draws tiny trees): up to 6 levels.
    if depth == 0:
        return _leaves
    return st.one_of(_extend(_trees(depth - 1)), _leaves)


trees = _trees(6)


@settings(max_examples=300, deadline=None)
@given(trees)
def test_numeric_value_matches_independent_math_evaluation(tree):
    text, reference = tree
    checked = 0
    for point in POINTS:
        try:
            expected = reference(point)
        except (_Skip, ValueError, ZeroDivisionError, OverflowError):
            continue  # reference undefined, not finite or ill-conditioned here
        got = complex(
            parse_expression(text, SYMS, field="f").evalf(
                30, subs={SYMS[n]: sp.Rational(v) for n, v in point.items()}
            )
        )
        # The SymPy side is exact then evaluated to 30 digits; the reference is a few dozen
        # double-precision operations whose intermediates stay below 1e4 in magnitude and whose
        # conditioning is bounded by the guards above, so its error is far below 1e-9 (relative,
        # or absolute for values near 0), while any wrong operator, precedence, literal or
        # function gives an O(1) difference.
        assert math.isclose(got.real, expected, rel_tol=1e-9, abs_tol=1e-9), (text, point)
        assert abs(got.imag) <= 1e-9, (text, point)
        checked += 1
    assume(checked > 0)


# --- hostile input: only ExpressionError, quickly, and nothing runs ------------------------------

HOSTILE = [
    "__import__('os').system('echo hi')",
    "().__class__.__bases__[0].__subclasses__()",
    "x1.real",
    "lambda: 1",
    "[i for i in x1]",
    "{x1}",
    "x1 if x2 else p",
    "x1 < x2",
    "x1 and x2",
    "'abc'",
    "f'{x1}'",
    "x1[0]",
    "sin(x1=1)",
    "sin(*x1)",
    "(x1 := 1)",
    "x1 // x2",
    "x1 % x2",
    "x1 @ x2",
    "~x1",
    "x1 ^ x2",
    "x1 | x2",
    "x1 & x2",
    "x1 << 2",
    "not x1",
    "2**1000000",
    "2**(3*40)",
    "9**9**9",
    "((9**99)**99)**99",
    "((x1*10**99)**9)**9",
    "exp(exp(100))",
    "abs(sin(exp(exp(exp(100)))))",
    "sign(sin(exp(exp(100))))",
    "(" * 5000 + "x1" + ")" * 5000,
    "(" * 300 + "x1" + ")" * 300,
    "-" * 100000 + "x1",
    "-" * 5000 + "x1",
    "x1+" * 20000 + "x1",
    "x1+" * 3000 + "x1",
    "9" * 200,
    "1e999",
    "1e-999",
    "",
    "   ",
    None,
    3,
    b"x1",
    "exec",
    "eval('1')",
    "open('f')",
    "getattr(x1,'y')",
    "yield x1",
    "await x1",
    "α",
    "ｘ1",
    "x1\0",
    "1j",
    "True",
    "None",
    "...",
    "[x1]",
    "(x1, x2)",
    "{1: 2}",
    "sin",
    "p(x1)",
    "sin(x1)(x2)",
    "1/0",
    "x1/(2-2)",
    "log(0)",
    "0**-1",
    "tan(pi/2)",
    "atan2(0, 0)",
    "*x1",
    "x1 = 1",
    "import os",
    "x1; x2",
]


@pytest.mark.parametrize("text", HOSTILE, ids=short)
def test_hostile_input_is_refused_quickly(text):
    start = time.perf_counter()
    with pytest.raises(ExpressionError):
        parse(text)
    assert time.perf_counter() - start < 1.0  # a guard against hangs, not a benchmark


def test_nothing_from_the_text_is_executed(tmp_path: pathlib.Path):
    marker = tmp_path / f"pwned_{uuid.uuid4().hex}"
    attacks = [
        f"__import__('os').system('touch {marker}')",
        f"open('{marker}', 'w')",
        f"exec(\"open('{marker}', 'w')\")",
        f"[c for c in ().__class__.__base__.__subclasses__()][0]('{marker}')",
        f"sin(__import__('os').system('touch {marker}'))",
    ]
    for attack in attacks:
        with pytest.raises(ExpressionError):
            parse(attack)
    assert not marker.exists()


def test_module_never_calls_code_running_functions():
    tree = ast.parse(pathlib.Path(_expr.__file__).read_text(encoding="utf-8"))
    forbidden = {"eval", "exec", "compile", "sympify", "parse_expr", "__import__"}
    used = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    used |= {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
    assert not used & forbidden


PYTHONISH = [
    "x",
    "p",
    "(",
    ")",
    "+",
    "-",
    "*",
    "/",
    "**",
    "sin",
    "__import__",
    ".",
    "[",
    "]",
    "lambda",
    ":",
    "1e308",
    "9",
    "'",
    ",",
    "=",
    " ",
]


@settings(max_examples=300, deadline=None)
@given(st.text() | st.lists(st.sampled_from(PYTHONISH), max_size=60).map("".join))
def test_arbitrary_text_gives_expression_or_expression_error(text):
    start = time.perf_counter()
    try:
        result = parse_expression(text, {"x": sp.Symbol("x"), "p": sp.Symbol("p")}, field="f")
    except ExpressionError:
        pass
    else:
        assert isinstance(result, sp.Expr)
    assert time.perf_counter() - start < 1.0  # a guard against hangs, not a benchmark


EXTREME = ["0", "1", "2", "100", "1e308", "1e-300", "9" * 99, "0x" + "f" * 98, "pi", "x", "p"]


def _hostile_extend(children):
    return st.one_of(
        st.builds(
            "({1}){0}({2})".format, st.sampled_from(["+", "-", "*", "/", "**"]), children, children
        ),
        st.builds("{}({})".format, st.sampled_from(sorted(set(FUNCTIONS) - {"atan2"})), children),
        st.builds("atan2({}, {})".format, children, children),
        children.map("-({})".format),
    )


@settings(max_examples=300, deadline=None)
@given(st.recursive(st.sampled_from(EXTREME), _hostile_extend, max_leaves=20))
def test_wellformed_text_with_extreme_numbers_is_safe(text):
    # Valid syntax throughout, so this probes the numeric guards: SymPy must never be left to
    # evaluate something huge, and nothing but ExpressionError may escape.
    start = time.perf_counter()
    try:
        result = parse_expression(text, {"x": sp.Symbol("x"), "p": sp.Symbol("p")}, field="f")
    except ExpressionError:
        pass
    else:
        assert isinstance(result, sp.Expr)
    assert time.perf_counter() - start < 1.0  # a guard against hangs, not a benchmark


# --- error messages, exactly ----------------------------------------------------------------------


def test_unknown_name_message():
    assert message("x1 + q3") == "dynamics.x2: unknown name 'q3' (declared: x1, x2, p, u)"
    assert message("q", {}) == "dynamics.x2: unknown name 'q' (declared: none)"


def test_unicode_names_are_looked_up_as_written():
    # Python would normalise the fullwidth letter to "x1"; the parser must not.
    assert message("ｘ1") == "dynamics.x2: unknown name 'ｘ1' (declared: x1, x2, p, u)"
    assert message("α") == "dynamics.x2: unknown name 'α' (declared: x1, x2, p, u)"
    alpha = sp.Symbol("alpha")
    assert parse_expression("2*α", {"α": alpha}, field="f") == 2 * alpha


def test_unknown_function_message():
    assert message("foo(x1)") == f"dynamics.x2: unknown function 'foo' (allowed: {ALLOWED})"
    assert message("eval('1')") == f"dynamics.x2: unknown function 'eval' (allowed: {ALLOWED})"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("x1 +* 2", "invalid syntax: invalid syntax at column 5"),
        ("   x1 +* 2", "invalid syntax: invalid syntax at column 8"),
        ("x1 + (", "invalid syntax: '(' was never closed at column 6"),
        ("(x1 +\n +* 2)", "invalid syntax: invalid syntax at line 2, column 3"),
        ("x1\0", "invalid syntax: null character at column 3"),
    ],
    ids=short,
)
def test_syntax_error_message(text, expected):
    assert message(text) == f"{FIELD}: {expected}"


@pytest.mark.parametrize(
    ("text", "what"),
    [
        ("x1.real", "attribute access"),
        ("lambda: 1", "lambda"),
        ("[i for i in x1]", "comprehension"),
        ("x1[0]", "subscript"),
        ("sin(x1=1)", "keyword argument"),
        ("x1 < x2", "comparison"),
        ("x1 or x2", "boolean operator"),
        ("x1 if x2 else p", "conditional expression"),
        ("'abc'", "string literal"),
        ("sin(x1)(x2)", "call of a non-name"),
        ("__import__('os').system('x')", "call of a non-name"),
        ("sin(*x1)", "starred argument"),
        ("(x1 := 1)", "walrus"),
        ("f'{x1}'", "f-string"),
        ("x1 // x2", "floor division //"),
        ("x1 % x2", "modulo %"),
        ("x1 @ x2", "matrix multiplication @"),
        ("x1 & x2", "bitwise and &"),
        ("x1 | x2", "bitwise or |"),
        ("x1 ^ x2", "bitwise xor ^ (use ** for powers)"),
        ("x1 << 1", "shift <<"),
        ("x1 >> 1", "shift >>"),
        ("~x1", "bitwise not ~"),
        ("not x1", "boolean not"),
        ("{x1}", "set display"),
        ("[x1]", "list display"),
        ("(x1, x2)", "tuple"),
        ("{1: 2}", "dict display"),
        ("await x1", "await"),
        ("1j", "complex literal"),
        ("True", "boolean literal"),
        ("None", "None"),
        ("b'x'", "bytes literal"),
        ("...", "Ellipsis"),
        ("x1[1:2]", "subscript"),
    ],
)
def test_unsupported_syntax_message(text, what):
    assert message(text) == f"{FIELD}: unsupported syntax: {what}"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("atan2(x1)", "function 'atan2' takes 2 arguments, got 1"),
        ("atan2(x1, x2, p)", "function 'atan2' takes 2 arguments, got 3"),
        ("sin(x1, x2)", "function 'sin' takes 1 argument, got 2"),
        ("sqrt()", "function 'sqrt' takes 1 argument, got 0"),
        ("sin", "function 'sin' used without a call"),
        ("", "empty expression"),
        (" \t\n ", "empty expression"),
        ("x" * 12000, "expression too long (12000 characters, limit 10000)"),
        ("-" * 101 + "x1", "expression nested too deeply (limit 100)"),
        ("(" * 201 + "x1" + ")" * 201, "expression nested too deeply (limit 100)"),
        ("+".join(["x1*x2"] * 1400), "expression too large (over 5000 nodes)"),
        ("2**1000000", "exponent 1000000 too large (limit 100)"),
        ("2**(3*40)", "exponent 120 too large (limit 100)"),
        ("x1**-101", "exponent -101 too large (limit 100)"),
        ("2**(40*pi)", "exponent 40*pi too large (limit 100)"),
        ("9" * 101, "numeric literal too long (101 characters, limit 100)"),
        ("1e999", "numeric literal out of range: 1e999"),
        ("1/0", "division by zero"),
        ("x1/(2-2)", "division by zero"),
        ("x1/(x2-x2)", "division by zero"),
        ("log(0)", "expression is not finite"),
        ("0**-1", "expression is not finite"),
        ("atan2(0, 0)", "expression is not finite"),
        ("1/log(0)", "expression is not finite"),
        ("exp(exp(100))", "numeric value out of range: exp(exp(100))"),
        ("(x1*10**99)**21", "power too large (about 6909 bits, limit 2048)"),
    ],
    ids=short,
)
def test_other_messages(text, expected):
    assert message(text) == f"{FIELD}: {expected}"


@pytest.mark.parametrize(("value", "kind"), [(None, "NoneType"), (3, "int"), (b"x", "bytes")])
def test_non_string_message(value, kind):
    assert message(value) == f"{FIELD}: expected a string, got {kind}"


def test_node_limit_message():
    # Balanced products keep the depth low, so the node count is what refuses this one.
    term = "x1*x2*p*u*x1*x2*p*u"
    text = "+".join("(" + "+".join([term] * 40) + ")" for _ in range(8))
    assert len(text) <= 10_000
    assert message(text) == f"{FIELD}: expression too large (over 5000 nodes)"


def test_limits_are_inclusive():
    assert parse("-" * 99 + "x1") == -x1
    assert parse("x1**100") == x1**100
    assert parse("x1**-100") == x1**-100
    assert parse("9" * 100) == sp.Integer("9" * 100)


def test_long_flat_sums_and_products_parse():
    # a left-deep chain counts as one nesting level and is converted without recursion:
    # 700 terms (beyond MAX_DEPTH) parse, and the result equals the sum built by hand
    x = sp.Symbol("x")
    text = " + ".join(f"{i}*x**{i % 7}" for i in range(1, 700))
    expected = sum(i * x ** (i % 7) for i in range(1, 700))
    assert sp.expand(parse_expression(text, {"x": x}, field="f") - expected) == 0
    assert parse_expression(" * ".join(["x"] * 90) + " / x / x", {"x": x}, field="f") == x**88
    assert parse_expression("1 - 2 - 3 + x/2/3", {"x": x}, field="f") == x / 6 - 4
