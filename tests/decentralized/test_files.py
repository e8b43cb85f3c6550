"""Interconnected-system files: inline blocks, plant references, refusals."""

from __future__ import annotations

import pytest
import sympy as sp

from adaptrack import ModelFileError
from adaptrack.decentralized import bundled_systems, design_decentralized, load_system, parse_system

INLINE = """
name = "two"
[constants]
k = 0.25
[[subsystem]]
name = "A"
states = ["a1", "a2"]
inputs = ["ua"]
dynamics = { a1 = "a2", a2 = "-a1 + ua" }
outputs = { ya = "a1" }
coupling = { a2 = "k*sin(yb) + 0.1*b2" }
[[subsystem]]
name = "B"
states = ["b1", "b2"]
inputs = ["ub"]
dynamics = { b1 = "b2", b2 = "ub" }
outputs = { yb = "b1" }
"""

PLANT = """
name = "lin"
states = ["x1", "x2"]
inputs = ["u"]
[parameters]
a = { value = -0.5 }
[dynamics]
x1 = "x2"
x2 = "a*x1 + u"
[outputs]
y = "x1"
"""


def test_bundled_systems_load():
    assert {"pair_sine", "triple_tv"} <= set(bundled_systems())
    for name in bundled_systems():
        assert load_system(name).n_subsystems >= 2


def test_inline_file_with_outputs_and_states_in_the_coupling():
    s = parse_system(INLINE)
    a2, b1, b2 = (sp.Symbol(n, real=True) for n in ("a2", "b1", "b2"))
    H = s.coupling_in_states[0]
    assert sp.simplify(H[1] - (sp.sin(b1) / 4 + b2 / 10)) == 0 and H[0] == 0
    assert s.depends_on(0) == (1,) and s.depends_on(1) == ()
    d = design_decentralized(s, alpha=1.0)
    # the state b2 is used directly: the bound is in ||x_B||, |0.25 sin b1 + 0.1 b2| <= ...
    assert d.bounds.in_states[0, 1]
    assert d.bounds.xi[0, 1] == pytest.approx((0.25**2 + 0.1**2) ** 0.5, rel=1e-7)
    del a2


def test_plant_reference_with_prefix(tmp_path):
    (tmp_path / "lin.toml").write_text(PLANT)
    text = f"""
name = "refs"
[[subsystem]]
name = "L"
plant = "lin.toml"
prefix = "l_"
coupling = {{ l_x2 = "0.2*sin(m_y)" }}
[[subsystem]]
name = "M"
plant = "{tmp_path / "lin.toml"}"
prefix = "m_"
"""
    (tmp_path / "refs.toml").write_text(text)
    s = load_system(tmp_path / "refs.toml")
    sub = s.subsystems[0]
    assert [str(x) for x in sub.states] == ["l_x1", "l_x2"]
    assert sub.A.tolist() == [[0, 1], [sp.Rational(-1, 2), 0]]  # parameter at its true value
    d = design_decentralized(s, alpha=0.5)
    assert d.bounds.xi[0, 1] == pytest.approx(0.2, rel=1e-7)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (INLINE.replace('a2 = "-a1 + ua"', 'a2 = "__import__(1)"'), "unknown function"),
        (INLINE.replace("k*sin(yb)", "k*sin(zz)"), "unknown name 'zz'"),
        (INLINE.replace('name = "B"', 'name = "B"\ncolour = 1'), "unknown key 'colour'"),
        (INLINE.replace('"ub"', '"ua"'), "input 'ua' is also a name in subsystem A"),
        (INLINE.replace("coupling = { a2", "coupling = { q9"), "q9: not a state of A"),
        (INLINE + "\n[bounds]\nxi = [[0, 1]]\n", "xi: must be a 2 x 2 table"),
        ("name = 'x'\n", r"one or more \[\[subsystem\]\] blocks"),
        ("not toml = = 1", "not valid TOML"),
    ],
)
def test_bad_files_are_refused_in_one_line(text, message):
    with pytest.raises(ModelFileError, match=message) as info:
        parse_system(text, filename="bad.toml")
    assert "\n" not in str(info.value) and str(info.value).startswith("bad.toml")


def test_missing_and_unknown_sources():
    with pytest.raises(ModelFileError, match="no interconnected-system file or bundled system"):
        load_system("no_such_system")
    with pytest.raises(ModelFileError, match="no such file"):
        load_system("/nonexistent/x.toml")
