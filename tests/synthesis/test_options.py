"""Every documented option error, the layouts the Designs promise, and the docstrings."""

from __future__ import annotations

import inspect
import re

import numpy as np
import pytest
import sympy as sp

from adaptrack import analyze, load_model
from adaptrack.synthesis import (
    OptionsError,
    SynthesisError,
    exact,
    mrac,
    nonadaptive,
)


@pytest.fixture(scope="module")
def ex381():
    return load_model("ex3_8_1")


@pytest.fixture(scope="module")
def ex631():
    return load_model("ex6_3_1")


def _raises(func, *args, message, kind=OptionsError, **kwargs):
    with pytest.raises(kind) as info:
        func(*args, **kwargs)
    assert message in str(info.value), str(info.value)
    return info.value


def test_unknown_options_are_errors(ex381):
    err = _raises(mrac, ex381, gains=[-1, -2], gama=1.0, message="unknown option 'gama' for mrac")
    assert "did you mean 'Gamma'?" in str(err)
    assert "allowed: poles, coefficients, gains, Gamma, P0, a0, Q, phat0, variant" in str(err)
    _raises(mrac, ex381, gains=[-1, -2], gamma=1.0, message="did you mean 'Gamma'?")
    _raises(exact, ex381, gains=[-1, -2], pole=[-1], message="unknown option 'pole' for exact")
    _raises(
        nonadaptive,
        ex381,
        phat=[1],
        gains=[-1, -2],
        foo=1,
        message="unknown option 'foo' for nonadaptive",
    )


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"Gamma": [[-1.0, 0.0], [0.0, 2.0]]},
            "Gamma must be symmetric positive definite; got eigenvalues [-1.0, 2.0]",
        ),
        ({"Gamma": -0.5}, "Gamma must be symmetric positive definite; got the scalar -0.5"),
        (
            {"Gamma": [[1.0, 0.2], [0.0, 1.0]]},
            "Gamma must be symmetric; got [[1.0, 0.2], [0.0, 1.0]]",
        ),
        ({"Gamma": np.eye(3)}, "Gamma must be 2 x 2; got shape (3, 3)"),
        ({"Gamma": "big"}, "Gamma must be a number or a 2 x 2 matrix"),
        (
            {"P0": np.diag([1, 1, 1, -2.0])},
            "P0 must be symmetric positive definite; got eigenvalues [-2.0, 1.0, 1.0, 1.0]",
        ),
        ({"P0": np.eye(2)}, "P0 must be 4 x 4; got shape (2, 2)"),
        ({"a0": 0}, "a0 must be a positive number; got 0"),
        ({"a0": float("nan")}, "a0 must be a positive number; got nan"),
        ({"phat0": [1.0]}, "phat0 must have 2 entries (one per parameter); got shape (1,)"),
        ({"phat0": {"p1": 1.0}}, "phat0 must give a value for each parameter (p1, p2); missing p2"),
        ({"phat0": [1.0, np.inf]}, "phat0 must be finite"),
        ({"variant": "theorem_9"}, "unknown variant 'theorem_9' (allowed: theorem_3_4_1, "),
        ({"Q": 2.0}, "option 'Q' applies only to variant corollary_3_4_2, not theorem_3_4_1"),
        (
            {"variant": "corollary_3_4_2", "P0": 1.0},
            "option 'P0' is not used by variant corollary_3_4_2",
        ),
        (
            {"variant": "corollary_3_4_2", "Q": -1.0},
            "Q must be symmetric positive definite; got the scalar -1",
        ),
        ({"poles": [-1, -2, -3]}, "poles: need 4 poles; got 3"),
        (
            {"poles": [-1, -2, -3, 4]},
            "poles must lie in the open left half plane (Re < 0); got [4.0]",
        ),
        (
            {"poles": [-1, -1], "gains": [-1, -2]},
            "give exactly one of poles, coefficients or gains",
        ),
    ],
)
def test_mrac_option_messages(ex631, kwargs, message):
    opts = {"poles": [-10] * 4, "Gamma": 1.0}
    if kwargs.get("variant") != "corollary_3_4_2":
        opts["P0"] = 1.0
    _raises(mrac, ex631, message=message, **(opts | kwargs))


def test_mrac_requires_gamma_and_p0(ex631):
    err = _raises(mrac, ex631, poles=[-10] * 4, message="2 problems")
    assert err.problems == [
        "option 'P0' is required: P1(0) > 0, n x n or a scalar times I",
        "option 'Gamma' is required: the adaptation gain, q x q SPD or a scalar",
    ]
    # corollary 3.4.2 has no P1: only Gamma
    _raises(
        mrac,
        ex631,
        poles=[-10] * 4,
        variant="corollary_3_4_2",
        message="mrac: option 'Gamma' is required",
    )


def test_problems_are_collected_and_raised_once(ex631):
    err = _raises(
        mrac, ex631, poles=[-10] * 4, Gamma=-1, P0=1, a0=-1, phat0=[1], message="3 problems"
    )
    assert len(err.problems) == 3 and err.method == "mrac"
    assert isinstance(err, ValueError)


def test_gains_messages(ex381):
    _raises(exact, ex381, message="exact: give exactly one of poles, coefficients or gains")
    _raises(
        exact,
        ex381,
        gains=[1, -2],
        message="exact: gains: gains [1.0, -2.0] give A1 the eigenvalues",
    )
    _raises(exact, ex381, coefficients=[-1, 2], message="not all in the open left half plane")
    _raises(exact, ex381, poles=[-1 + 1j, -2], message="complex poles must come in conjugate pairs")


def test_nonadaptive_needs_phat(ex381):
    _raises(nonadaptive, ex381, gains=[-1, -2], message="option 'phat' is required")
    _raises(
        nonadaptive,
        ex381,
        gains=[-1, -2],
        phat={"q": 1},
        message="phat must give a value for each parameter (p); missing p; unknown q",
    )
    d = nonadaptive(ex381, gains=[-1, -2], phat={"p": 3})
    assert d.gain_values[-1] == 3.0


def test_refusals():
    _raises(
        mrac,
        load_model("ex5_6_1"),
        poles=[-6, -6],
        Gamma=1,
        P0=1,
        kind=SynthesisError,
        message="total relative degree 2 < n = 3",
    )
    x, u = sp.symbols("x u", real=True)
    from adaptrack.model import Plant

    known = Plant(name="known", states=(x,), inputs=(u,), rhs=(-x + u,), outputs=(x,))
    _raises(mrac, known, poles=[-1], message="no unknown parameters; nothing to adapt")
    _raises(nonadaptive, known, poles=[-1], phat=[], message="no unknown parameters")
    d = exact(known, poles=[-1])  # u = (v - alpha) / beta = yd' + k_1 (x - yd) + x
    yd, yd_1, k_1 = d.reference_symbols + d.gain_symbols
    assert sp.expand(d.control[0] - (yd_1 + k_1 * (x - yd) + x)) == 0
    ex381 = load_model("ex3_8_1")
    _raises(
        mrac,
        ex381,
        gains=[-1, -2],
        Gamma=1,
        P0=1,
        variant="corollary_3_4_1",
        kind=SynthesisError,
        message="assumes Y_p = 0 (yhat independent of phat), but Y_p[2, 1] = -sin(x2)",
    )
    _raises(
        mrac,
        ex381,
        gains=[-1, -2],
        Gamma=1,
        P0=1,
        analysis=analyze(load_model("ex6_3_1")),
        message="analysis must be analyze(plant) of this plant",
    )
    with pytest.raises(TypeError, match="mrac expects a Plant"):
        mrac("ex3_8_1", gains=[-1, -2])


def test_mrac_layout_ex_6_3_1(ex631):
    Gamma = np.array([[0.5, 0.1], [0.1, 2.0]])
    P0 = np.diag([1.0, 2.0, 4.0, 5.0])
    d = mrac(ex631, poles=[-10] * 4, Gamma=Gamma, P0=P0, a0=2.0, phat0=[12, 2])
    names = [str(s) for s in d.controller_states]
    assert names[:3] == ["p1_hat", "p2_hat", "P1_1_1"] and names[-1] == "P1_4_4"
    assert len(names) == 2 + 16 and d.estimate_slice == (0, 2)
    assert [str(s) for s in d.reference_symbols] == ["yd", "yd_1", "yd_2", "yd_3", "yd_4"]
    assert d.reference_orders == (4,)
    assert [str(s) for s in d.gain_symbols] == [
        "k_1",
        "k_2",
        "k_3",
        "k_4",
        "a0",
        "Gammainv_1_1",
        "Gammainv_1_2",
        "Gammainv_2_1",
        "Gammainv_2_2",
    ]
    Gi = np.linalg.inv(Gamma)
    assert np.allclose(d.gain_values, [-10000, -4000, -600, -40, 2.0, *Gi.ravel()], rtol=1e-14)
    assert np.allclose(d.controller_init, [12, 2, *P0.ravel()], rtol=1e-14)  # P1(0) = P0
    allowed = {*d.states, *d.controller_states, *d.reference_symbols, *d.gain_symbols}
    assert d.control.free_symbols <= allowed
    assert d.controller_rhs.free_symbols <= allowed | set(d.inputs)  # u enters through Y_x
    assert d.error.free_symbols <= allowed
    assert d.lyapunov.free_symbols <= allowed | set(d.parameters)
    assert d.guard.free_symbols <= {*d.states, *d.controller_states}
    assert d.options["variant"] == "theorem_3_4_1" and d.options["phat0"] == [12.0, 2.0]
    assert len(d.content_key()) > 0


def test_symbol_clashes_get_a_trailing_underscore():
    from adaptrack.model import Plant

    x, yd, k_1, u, a0 = sp.symbols("x yd k_1 u a0", real=True)
    plant = Plant(
        name="clash",
        states=(x, yd),
        inputs=(u,),
        rhs=(a0 * yd, k_1 * u),
        outputs=(x,),
        parameters={a0: 1.0},
        constants={k_1: 2.0},
    )
    d = mrac(plant, poles=[-1, -2], Gamma=1, P0=1)
    names = [str(s) for s in (*d.reference_symbols, *d.gain_symbols)]
    assert names[:3] == ["yd_", "yd_1", "yd_2"] and "k_1_" in names and "a0_" in names


# ---------------------------------------------------------------- docstrings
def _public_callables():
    import adaptrack.synthesis as syn

    for name in syn.__all__:
        obj = getattr(syn, name)
        if inspect.isfunction(obj):
            yield name, obj, obj
        elif inspect.isclass(obj) and not issubclass(obj, Exception):
            # a dataclass documents its fields as the parameters of its constructor
            yield name, obj, obj
            for attr, member in vars(obj).items():
                fn = member.__func__ if isinstance(member, classmethod | staticmethod) else member
                if inspect.isfunction(fn) and not attr.startswith("_"):
                    yield f"{name}.{attr}", fn, fn


def test_every_public_parameter_is_documented():
    missing = []
    for name, obj, target in _public_callables():
        doc = inspect.getdoc(obj) or ""
        for p in inspect.signature(target).parameters.values():
            if p.name in ("self", "cls"):
                continue
            label = "**" + p.name if p.kind is p.VAR_KEYWORD else p.name
            if not re.search(rf"^{re.escape(label)}\b|[ ,]{re.escape(p.name)}\b", doc, re.M):
                missing.append(f"{name}({p.name})")
    assert not missing, missing


def test_every_public_function_and_class_has_an_example():
    # the examples run as doctests (test_docstring_examples_run); a public name whose
    # docstring has none is listed here
    without = [
        name
        for name, obj, _ in _public_callables()
        if "." not in name and ">>>" not in (inspect.getdoc(obj) or "")
    ]
    assert not without, without
