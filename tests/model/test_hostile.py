"""Hostile and degenerate model files: refused with one line naming the file and field.

Each case is one class of input found by a campaign of malformed files; the
expected message is the documented one (``docs/model-files.md``, Limits).
"""

from __future__ import annotations

import textwrap

import pytest
import sympy as sp

from adaptrack import ModelError, ModelFileError, Plant, parse_model
from adaptrack._sources import MAX_TOML_DEPTH

GOOD = textwrap.dedent("""
    name = "m"
    states = ["x1", "x2"]
    inputs = ["u"]
    [parameters]
    p = 1.0
    [constants]
    c = 2.0
    [dynamics]
    x1 = "p*sin(x2)"
    x2 = "-x1**2 + u"
    [outputs]
    y = "x1"
""")


def refused(text: str) -> str:
    with pytest.raises(ModelFileError) as err:
        parse_model(text, filename="m.toml")
    message = str(err.value)
    assert "\n" not in message and message.startswith("m.toml: ")
    return message[len("m.toml: ") :]


def with_x2(expr: str) -> str:
    return GOOD.replace('x2 = "-x1**2 + u"', f"x2 = {expr!r}".replace("'", '"'))


HUGE = "1" + "0" * 309  # beyond the largest double (about 1.8e308)


@pytest.mark.parametrize(
    "text,expected",
    [
        (GOOD.replace("p = 1.0", f"p = {HUGE}"), "parameters.p: integer with 310 digits"),
        (GOOD.replace("c = 2.0", f"c = -{HUGE}"), "constants.c: integer with 310 digits"),
        (GOOD + f"[operating_point]\nx1 = {HUGE}\n", "operating_point.x1: integer with 310"),
        (GOOD.replace("p = 1.0", "p = 1" + "0" * 5000), "line 6: integer literal with over 4300"),
        (GOOD + "deep = " + "[" * 500 + "]" * 500, "nested too deeply: 500 levels"),
        (GOOD + "deep = " + "{a=" * 500 + "1" + "}" * 500, "nested too deeply: 500 levels"),
    ],
    ids=["int-parameter", "int-constant", "int-operating-point", "4300-digits", "arrays", "tables"],
)
def test_numbers_and_nesting_beyond_limits(text, expected):
    assert refused(text).startswith(expected)


def test_nesting_at_the_limit_is_read():
    # exactly MAX_TOML_DEPTH levels is still accepted by the reader (the key is then unknown)
    text = "deep = " + "[" * MAX_TOML_DEPTH + "]" * MAX_TOML_DEPTH + "\n" + GOOD
    assert refused(text) == (
        "unknown key 'deep' (allowed: constants, description, domain, dynamics, fast, inputs, "
        "name, normal_form, operating_point, outputs, parameters, source, states, title)"
    )


def test_brackets_in_strings_and_comments_do_not_count():
    text = 'title = "' + "{" * 80 + '"  # [[[[' + "[" * 80 + "\n" + GOOD
    assert parse_model(text).name == "m"


@pytest.mark.parametrize(
    "expr,expected",
    [
        ("sqrt(-1)*x1 + u", "dynamics.x2: non-real constant sqrt(-1)"),
        ("log(-1) + u", "dynamics.x2: non-real constant log(-1)"),
        ("sqrt(-c)*x1 + u", "dynamics.x2: non-real constant sqrt(-c)"),  # c = 2: known value
        ("x1/(c - 2) + u", "dynamics.x2: division by zero"),
        ("x1/(sin(x1)**2 + cos(x1)**2 - 1) + u", "dynamics.x2: division by zero: sin(x1)**2"),
        ("(x1*(cos(x2)**2 + sin(x2)**2) - x1)**-1 + u", "dynamics.x2: division by zero"),
        ("-x1**2 # + u", "dynamics.x2: invalid syntax: '#' (a comment would drop the rest)"),
        ("abs(p)*x1 + u", "equation x2': not affine in parameters p: offending term x1*Abs(p)"),
        ("sign(p) + u", "equation x2': not affine in parameters p"),
        ("abs(u)", "equation x2': not affine in inputs u: offending term Abs(u)"),
        ("+".join(["x1"] * 3300), "dynamics.x2: expression too large (over 5000 nodes)"),
    ],
)
def test_refused_expressions(expr, expected):
    assert refused(with_x2(expr)).startswith(expected)


def test_non_affine_power_is_refused_without_expanding():
    # (x1 + x2 + u + 1)**100 expands to about 177 000 terms; the second derivative in u
    # 9900*(x1 + x2 + u + 1)**98 is non-zero at any point with the sum > 0, so it is refused
    # by the sample-point test alone
    msg = refused(with_x2("(x1+x2+u+1)**100"))
    assert msg == "equation x2': not affine in inputs u: offending term (u + x1 + x2 + 1)**100"
    msg = refused(GOOD.replace('x1 = "p*sin(x2)"', 'x1 = "(x1 + p)**60"'))
    assert msg.startswith("equation x1': not affine in parameters p: offending term (p + x1)**60")


def test_affine_expressions_that_need_expanding_still_pass():
    # d2/du2 of u*(x1 + 1)**2 - u*x1**2 - 2*u*x1 is zero (the u terms cancel to u)
    plant = parse_model(with_x2("u*(x1 + 1)**2 - u*x1**2 - 2*u*x1"))
    u = plant.inputs[0]
    assert sp.expand(plant.g[1, 0] - 1) == 0
    # a large power of a sum that cancels exactly: expansion is skipped, the relative
    # sample-point test sees the cancellation
    plant = parse_model(with_x2("u + (x1 + 1)**30*p - p*(x1 + 1)**30"))
    assert plant.g[1, 0] == 1 and u in plant.inputs


@pytest.mark.parametrize("name", ["lambda", "None", "True", "if", "not"])
def test_keyword_names_are_refused_at_declaration(name):
    text = GOOD.replace('states = ["x1", "x2"]', f'states = ["x1", "x2", "{name}"]')
    assert f"name '{name}' is reserved (a Python keyword); rename it" in refused(text)


@pytest.mark.parametrize(
    "table,expected",
    [
        ("[operating_point]\nx1 = nan\n", "operating_point.x1: must be a finite number; got nan"),
        ("[operating_point]\nx2 = -inf\n", "operating_point.x2: must be a finite number; got -inf"),
        ('[fast]\nstates = ["z"]\nmu = inf\n[fast.dynamics]\nz = "-z"\n', "fast.mu: must be a "),
    ],
)
def test_non_finite_numbers_are_refused(table, expected):
    assert refused(GOOD + table).startswith(expected)


def test_byte_order_mark_is_accepted():
    assert parse_model("\ufeff" + GOOD) == parse_model(GOOD)


def test_long_echo_is_truncated_and_control_characters_escaped():
    long_name = "q" * 9_000  # under the 10 000-character limit of an expression
    msg = refused(with_x2(f"{long_name} + u"))
    assert msg.startswith("dynamics.x2: unknown name 'qqqq")
    assert len(msg) <= 300 and msg.endswith("...")
    with pytest.raises(ModelFileError) as err:
        parse_model(GOOD.replace('name = "m"', 'name = "m\\u001b[31m"'), filename="a\x1bb.toml")
    assert "\x1b" not in str(err.value)
    assert str(err.value).startswith("a\\x1bb.toml: name: must be an identifier; got 'm\\x1b[31m'")


# ---------------------------------------------------------------------- domain
BALL = textwrap.dedent("""
    name = "ball"
    states = ["x1", "x2"]
    inputs = ["u"]
    [parameters]
    p = 1.0
    [constants]
    L = 2.0
    [dynamics]
    x1 = "x2"
    x2 = "p - u/x1**2"
    [outputs]
    y = "x1"
    [operating_point]
    x1 = 1.0
    [domain]
    x1 = ["> 0", "< L"]
    x2 = "x1 + x2 > -5"
""")


def test_domain_from_a_file():
    plant = parse_model(BALL)
    x1, x2 = plant.states
    L = plant.constant_symbols[0]
    assert [label for label, _ in plant.domain] == ["x1 > 0", "x1 < L", "x1 + x2 > -5"]
    assert [g for _, g in plant.domain] == [x1, L - x1, x1 + x2 + 5]
    # g > 0 by hand: x1 = 0.5, x2 = 0 is inside; x1 = 3 breaks x1 < L = 2; x1 = 1, x2 = -7
    # breaks x1 + x2 > -5 (1 - 7 = -6); x1 = -1 breaks x1 > 0 (and not the others)
    assert plant.outside_domain([0.5, 0.0]) == ()
    assert plant.outside_domain([3.0, 0.0]) == ("x1 < L",)
    assert plant.outside_domain([1.0, -7.0]) == ("x1 + x2 > -5",)
    assert plant.outside_domain([-1.0, 0.0]) == ("x1 > 0",)
    # the boundary is outside (the domain is open)
    assert plant.outside_domain([0.0, 0.0]) == ("x1 > 0",)


@pytest.mark.parametrize(
    "edit,expected",
    [
        (('x2 = "x1 + x2 > -5"', 'x3 = "> 0"'), "domain.x3: not a state (states: x1, x2)"),
        (('x2 = "x1 + x2 > -5"', 'x2 = ">= 0"'), "domain.x2: expected one strict inequality"),
        (('x2 = "x1 + x2 > -5"', 'x2 = "p > 0"'), "domain.x2: unknown name 'p'"),
        (('x2 = "x1 + x2 > -5"', "x2 = 3"), "domain.x2: must be a string such as"),
        (("x1 = 1.0\n[domain]", "x1 = 3.0\n[domain]"), "operating point (x1 = 3, x2 = 0) is "),
    ],
)
def test_domain_errors(edit, expected):
    assert refused(BALL.replace(*edit)).startswith(expected)


def test_domain_from_python_and_the_content_hash():
    x1, x2, u, p = sp.symbols("x1 x2 u p", real=True)
    common = dict(
        name="ball",
        states=(x1, x2),
        inputs=(u,),
        rhs=(x2, p - u / x1**2),
        outputs=(x1,),
        parameters={p: 1.0},
        operating_point=(1.0, 0.0),
    )
    without = Plant(**common)
    assert without.domain == ()
    with_domain = Plant(**common, domain=(("x1 > 0", x1),))
    assert with_domain.domain == (("x1 > 0", x1),)
    assert with_domain.content_hash != without.content_hash
    # an empty domain leaves the hash as it was before domains existed: the same
    # fields, joined as before (a declared domain is appended only when non-empty)
    assert Plant(**common, domain=()).content_hash == without.content_hash
    with pytest.raises(ModelError, match=r"operating point .* is outside the domain"):
        Plant(**common, domain=(("x1 > 2", x1 - 2),))
    with pytest.raises(ModelError, match="may depend only on states and constants; got p"):
        Plant(**common, domain=(("p > 0", p),))


def test_content_hash_of_a_bundled_plant_is_unchanged():
    # recomputed by hand from the documented recipe: the fields joined with \x1f
    import hashlib

    from adaptrack import load_model

    plant = load_model("ex3_8_1")
    parts = [
        plant.name,
        repr([sp.srepr(s) for s in plant.states]),
        repr([sp.srepr(s) for s in plant.inputs]),
        repr([sp.srepr(e) for e in plant.rhs]),
        repr([sp.srepr(e) for e in plant.outputs]),
        repr([(sp.srepr(s), v) for s, v in plant.parameters]),
        repr([(sp.srepr(s), v) for s, v in plant.constants]),
        repr(plant.output_names),
        repr(plant.operating_point),
    ]
    assert plant.content_hash == hashlib.sha256("\x1f".join(parts).encode()).hexdigest()


# ------------------------------------------------------------------ what a path is
def test_paths_that_are_not_regular_files(tmp_path, monkeypatch):
    import os

    from adaptrack import load_model

    monkeypatch.chdir(tmp_path)
    (tmp_path / "folder.toml").mkdir()
    os.mkfifo(tmp_path / "pipe.toml")
    os.symlink("loop_b.toml", tmp_path / "loop_a.toml")
    os.symlink("loop_a.toml", tmp_path / "loop_b.toml")
    os.symlink("missing.toml", tmp_path / "dangling.toml")
    cases = {
        "folder.toml": "folder.toml: a directory, not a file",
        "pipe.toml": "pipe.toml: a named pipe (FIFO), not a regular file",
        "loop_a.toml": "loop_a.toml: a symbolic link loop",
        "dangling.toml": "dangling.toml: a broken symbolic link (to 'missing.toml')",
        "/dev/null": "/dev/null: a character device, not a regular file",
        "": "empty path: give a model file or bundled plant",
        "none.toml": "none.toml: no such file",
        "n" * 5000 + ".toml": "n" * 297 + "...",  # a problem line is cut at 300
    }
    for source, expected in cases.items():
        with pytest.raises(ModelFileError) as err:
            load_model(source)
        assert str(err.value) == expected
    with pytest.raises(ModelFileError) as err:
        load_model("n" * 5000)  # a bare name too long for the file system
    assert str(err.value).endswith("...") and len(str(err.value)) <= 300


def test_bundled_name_wins_over_a_local_folder_with_a_warning(tmp_path, monkeypatch):
    from adaptrack import load_model

    monkeypatch.chdir(tmp_path)
    (tmp_path / "ex3_8_1").mkdir()
    with pytest.warns(UserWarning, match=r"write './ex3_8_1' to use the local one"):
        plant = load_model("ex3_8_1")
    assert plant.name == "ex3_8_1"
    with pytest.raises(ModelFileError, match=r"ex3_8_1: a directory, not a file"):
        load_model("./ex3_8_1")


def test_bom_in_a_file(tmp_path):
    from adaptrack import load_model

    path = tmp_path / "m.toml"
    path.write_bytes(b"\xef\xbb\xbf" + GOOD.encode())
    assert load_model(path) == parse_model(GOOD)


# ------------------------------------------------------------------ slow paths
def test_deep_chain_rule_is_decided_without_a_symbolic_second_derivative():
    # d2/dp2 of sin(sin(...(x1 + p))) is non-zero (95 levels; SymPy takes minutes to build
    # it), so the equation is refused; with p multiplying u instead it is affine
    nested = "sin(" * 95 + "x1 + p" + ")" * 95
    msg = refused(with_x2(nested + " + u"))
    assert msg.startswith("equation x2': not affine in parameters p: offending term sin(sin(")
    plant = parse_model(with_x2("sin(" * 95 + "x1" + ")" * 95 + " + p*u"))
    assert plant.psi0()[1, 0] == 1


def test_a_long_sum_is_built_in_one_step_and_equals_the_sum_term_by_term():
    import functools
    import operator

    from adaptrack.model._expr import parse_expression

    x, p = sp.symbols("x p", real=True)
    terms = [sp.sin(k * x) * (p + x) ** 2 for k in range(1, 301)]
    text = " + ".join(f"sin({k}*x)*(p + x)**2" for k in range(1, 301)) + " - x"
    expected = functools.reduce(operator.add, terms) - x  # the old, one-by-one order
    assert parse_expression(text, {"x": x, "p": p}, field="f") == expected


def test_second_differences_of_affine_and_non_affine_functions():
    from adaptrack.model._affine import _second_difference_vanishes

    x, u, p, q = sp.symbols("x u p q", real=True)
    # affine in u and in p, bilinear p*u: every second difference in (u, u), (p, p) is zero
    f = sp.exp(x) * u + p * u + sp.sin(x) * p + x**7
    assert _second_difference_vanishes(f, u, u) is True
    assert _second_difference_vanishes(f, p, p) is True
    assert _second_difference_vanishes(f, p, u) is False  # d2/dp du = 1
    assert _second_difference_vanishes(p * q, p, q) is False
    assert _second_difference_vanishes(1e-30 * p**2, p, p) is False  # tiny is not zero
    # cannot be evaluated (a function the evaluator does not know): undecided
    g = sp.Function("g")
    assert _second_difference_vanishes(g(p), p, p) is None


def test_a_bundled_name_given_as_a_path_object(tmp_path, monkeypatch):
    from pathlib import Path

    from adaptrack import load_model

    monkeypatch.chdir(tmp_path)
    assert load_model(Path("ex3_8_1")) == load_model("ex3_8_1")
