"""The method registry: records of the built-in methods, Design validation, and a new method.

The new method is the point of the registry: ``gradient`` below is one small module (the
function) plus one ``register_method`` call, written here through the public hook, and a
scenario file runs it through ``adaptrack run`` and ``adaptrack compare``. It is the
gradient law ``phat' = Gamma^{-1} Y_x^T P e`` with a constant P (``P A1 + A1^T P = -I``),
which for a plant whose ``yhat`` does not depend on phat (``Y_p = 0``) is Corollary 3.4.2
with Q = I; so the independent number it is checked against is the built-in
``mrac(variant="corollary_3_4_2", Q=1)`` run on the same plant through the API.
"""

from __future__ import annotations

import inspect
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sympy as sp

import adaptrack.synthesis as syn
from adaptrack import load_model
from adaptrack.cli import main
from adaptrack.model import Plant
from adaptrack.sim import SimOptions, simulate
from adaptrack.synthesis import Design, Method, MethodOption, SynthesisError

# ------------------------------------------------------------------ the example method
# (everything from here to the register_method call is what a new method needs)
from adaptrack.synthesis._adaptation import (
    gain_matrix,
    gamma_inverse,
    parameter_error,
    require_parameters,
)
from adaptrack.synthesis._design import Adaptation
from adaptrack.synthesis._law import Namer, gains_for, linearization, parameter_energy, tracking_law
from adaptrack.synthesis._options import adaptation_options, check_unknown, raise_problems
from adaptrack.synthesis._reference_model import lyapunov_solution


def gradient(
    plant: Plant,
    *,
    poles: Any = None,
    coefficients: Any = None,
    gains: Any = None,
    Gamma: Any = None,
    phat0: Any = None,
    analysis: Any = None,
    **unknown: Any,
) -> Design:
    """Gradient law ``phat' = Gamma^{-1} Y_x^T P e``, ``P A1 + A1^T P = -I`` (constant P)."""
    model = plant.design_model()
    problems = check_unknown(
        "gradient", unknown, ("poles", "coefficients", "gains", "Gamma", "phat0")
    )
    require_parameters(model, problems)
    opt = adaptation_options(Gamma, phat0, model, problems)
    raise_problems(problems, "gradient")
    lin = linearization(plant, analysis, "gradient")
    per_output = gains_for(lin, "gradient", poles=poles, coefficients=coefficients, gains=gains)
    namer = Namer(set(lin.taken))
    law = tracking_law(lin, per_output, namer)
    gi = gamma_inverse(namer, opt["Gamma"])
    p = gain_matrix(namer, "P", lyapunov_solution(law.A1, np.eye(lin.size)), upper=True)
    e = law.error
    energy, _ = parameter_energy(parameter_error(lin), gi.matrix, opt["Gamma"])
    return Design.from_law(
        law,
        method="gradient",
        plant=lin.model,
        controller_states=tuple(lin.estimates),
        controller_init=tuple(float(v) for v in opt["phat0"]),
        gain_symbols=(*law.gain_symbols, *gi.symbols, *p.symbols),
        gain_values=(*law.gain_values, *gi.values, *p.values),
        controller_rhs=sp.ImmutableMatrix(gi.matrix * (lin.Y_x.T * (p.matrix * e))),
        lyapunov=(e.T * p.matrix * e)[0] + energy,
        estimate_slice=(0, len(lin.estimates)),
        adaptation=Adaptation(matrix=gi.matrix, metric="inverse"),
    )


GRADIENT = Method(
    name="gradient",
    factory=gradient,
    options=(
        *(MethodOption(name=k, kind="gains") for k in ("poles", "coefficients", "gains")),
        MethodOption(name="Gamma", kind="matrix", required="the law uses Gamma^-1"),
        MethodOption(name="phat0", kind="estimate"),
    ),
    adaptive=True,
    estimate="phat0",
    metric="inverse",
    summary="gradient law with constant P (Corollary 3.4.2 with Q = I)",
)
# ------------------------------------------------------------------ end of the example


@pytest.fixture
def registered_gradient():
    from adaptrack.synthesis import _registry

    syn.register_method(GRADIENT)
    yield GRADIENT
    _registry._REGISTRY.pop("gradient", None)  # leave the registry as the other tests see it


PLANT = """
name = "grad_plant"
states = ["x1", "x2"]
inputs = ["u"]
[parameters]
a = { value = -1.5 }
b = { value = 0.7 }
[dynamics]
x1 = "x2"
x2 = "a*sin(x1) + b*x2 + u"
[outputs]
y = "x1"
"""
SCENARIO = """
name = "gradient_demo"
plant = "plants/grad_plant.toml"
[reference]
kind = "sinusoid"
amplitude = 0.5
frequency = 1.0
[simulation]
t_final = 6.0
n_points = 301
rtol = 1e-9
atol = 1e-11
backend = "numpy"
x0 = [0.2, 0.0]
[[design]]
label = "gradient"
method = "gradient"
poles = [-2.0, -3.0]
Gamma = 0.05
phat0 = [[1.0, -1.0], [-1.0, 0.0]]
[[design]]
label = "wrong"
method = "nonadaptive"
poles = [-2.0, -3.0]
phat = [1.0, -1.0]
[[claim]]
id = "lyapunov"
text = "V of the gradient law does not increase"
check = { kind = "lyapunov_ok", runs = "all-adaptive" }
"""


def _write(tmp_path: Path) -> Path:
    (tmp_path / "plants").mkdir()
    (tmp_path / "plants" / "grad_plant.toml").write_text(PLANT)
    path = tmp_path / "gradient_demo.toml"
    path.write_text(SCENARIO)
    return path


def _corollary_run(tmp_path: Path, phat0: list[float]) -> Any:
    """The same law through the built-in method: mrac, Corollary 3.4.2, Q = I."""
    plant = load_model(tmp_path / "plants" / "grad_plant.toml")
    design = syn.mrac(
        plant, poles=[-2.0, -3.0], Gamma=0.05, Q=1.0, phat0=phat0, variant="corollary_3_4_2"
    )
    return simulate(
        design,
        reference=syn.sinusoid(0.5, 1.0),
        t_final=6.0,
        t_eval=np.linspace(0.0, 6.0, 301),
        x0=[0.2, 0.0],
        options=SimOptions(rtol=1e-9, atol=1e-11),
        backend="numpy",
    )


def test_a_new_method_runs_from_a_scenario_file(tmp_path, registered_gradient, capsys):
    path = _write(tmp_path)
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 0, capsys.readouterr()
    folder = tmp_path / "o" / "gradient_demo"
    runs = {r["label"]: r for r in json.loads((folder / "metrics.json").read_text())["runs"]}
    # the phat0 list expanded into one run each (the registry's estimate option)
    assert set(runs) == {"gradient phat0=(1, -1)", "gradient phat0=(-1, 0)", "wrong"}
    for phat0 in ([1.0, -1.0], [-1.0, 0.0]):
        run = runs[f"gradient phat0=({phat0[0]:g}, {phat0[1]:g})"]
        assert run["design"] == "gradient" and run["status"] == "OK"
        assert run["lyapunov_ok"] is True
        # the same mathematics as Corollary 3.4.2 (Q = I): both runs at rtol 1e-9 on states
        # and estimates of size <= ~2 agree to ~1e-8; 1e-6 still catches any wrong term
        ref = _corollary_run(tmp_path, phat0)
        np.testing.assert_allclose(run["final_phat"], ref.phat[-1], rtol=1e-6, atol=1e-6)
    claims = {c["claim"]: c["verdict"] for c in json.loads((folder / "claims.json").read_text())}
    assert claims == {"lyapunov": "holds"}


def test_a_new_method_is_compared(tmp_path, registered_gradient, capsys):
    path = _write(tmp_path)
    assert main(["compare", str(path), "--out", str(tmp_path / "o")]) == 0, capsys.readouterr()
    table = json.loads((tmp_path / "o" / "gradient_demo-compare" / "comparison.json").read_text())
    runs = {r["label"]: r for r in table["runs"]}
    assert runs["gradient phat0=(1, -1)"]["design"] == "gradient"
    ref = _corollary_run(tmp_path, [1.0, -1.0])
    t, e1 = ref.t, ref.e[:, 0]
    tail = t >= 4.8 - 1e-9  # the last 20 % of [0, 6] (a grid point of the 301 samples)
    # time-RMS of e1 over the tail (trapezoid, as the metrics): same tolerance as above
    rms = float(np.sqrt(np.trapezoid(e1[tail] ** 2, t[tail]) / 1.2))
    assert runs["gradient phat0=(1, -1)"]["rms_e1_tail"] == pytest.approx(rms, rel=1e-5, abs=1e-7)


def test_a_new_method_gets_the_registry_checks(tmp_path, registered_gradient):
    from adaptrack.scenarios import ScenarioError, load_scenario

    path = _write(tmp_path)
    original = path.read_text()
    # sigma is not one of gradient's options: the registry's option list is enforced
    path.write_text(original.replace("Gamma = 0.05\n", "Gamma = 0.05\nsigma = 0.1\n", 1))
    with pytest.raises(
        ScenarioError, match=r"design\[0\]\.sigma: unknown key \(allowed: Gamma, coeff"
    ):
        load_scenario(path)
    # required options come from the record
    path.write_text(original.replace("Gamma = 0.05\n", "", 1))
    with pytest.raises(ScenarioError, match=r"Gamma: required for method = 'gradient'"):
        load_scenario(path)
    # and modify() works on it through Design.adaptation, in its metric
    plant = load_model(tmp_path / "plants" / "grad_plant.toml")
    d = syn.modify(gradient(plant, poles=[-2, -3], Gamma=0.05), sigma=0.1)
    assert d.options["modifications"]["metric"] == "W = Gamma^-1, V has ptilde^T Gamma ptilde"


# ------------------------------------------------------------------ the built-in records
BUILTIN = ("exact", "nonadaptive", "mrac", "pole_placement", "input_output", "augmented_error")


def test_builtin_records_match_their_factories():
    assert syn.methods()[: len(BUILTIN)] == BUILTIN
    for name in BUILTIN:
        record = syn.method(name)
        keywords = {
            p.name
            for p in inspect.signature(record.factory).parameters.values()
            if p.kind is p.KEYWORD_ONLY and p.name != "analysis"
        }
        factory_options = {o.name for o in record.options if not o.run}
        assert factory_options == keywords, name
        assert record.adaptive == (record.metric is not None), name


@pytest.mark.parametrize(
    ("name", "options", "metric"),
    [
        ("exact", dict(gains=[-100, -50]), None),
        ("nonadaptive", dict(gains=[-100, -50], phat=[2.0]), None),
        ("mrac", dict(gains=[-100, -50], Gamma=0.1, P0=1.0), "inverse"),
        ("pole_placement", dict(gains=[-5, -20], Gamma=0.1), "inverse"),
        ("augmented_error", dict(gains=[-100, -50], Gamma=1.0), "direct"),
    ],
)
def test_designs_carry_the_metric_of_their_record(name, options, metric):
    record = syn.method(name)
    d = record.synthesize(load_model("ex3_8_1"), **options)
    assert record.metric == metric
    assert (d.adaptation.metric if d.adaptation else None) == metric
    assert d.adaptive == record.adaptive
    if d.adaptation is not None:
        # W is the runtime Gamma^-1 (Algorithms I-II) or Gamma (IV): value 1/Gamma or Gamma
        w = dict(zip(d.gain_symbols, d.gain_values, strict=True))[d.adaptation.matrix[0, 0]]
        assert w == pytest.approx(1 / options["Gamma"] if metric == "inverse" else options["Gamma"])


def test_input_output_record_and_zero_dynamics():
    record = syn.method("input_output")
    assert record.option("variant").choices == ("A", "B")
    d = record.synthesize(load_model("ex5_6_1"), poles=[-6, -6], Gamma=0.1, P0=10.0)
    assert d.adaptation.metric == record.metric == "inverse"
    assert [str(z) for z in d.zero_dynamics] == d.options["zero_dynamics"]["z2"] == ["x3"]


def test_augmented_error_run_option_and_signals():
    record = syn.method("augmented_error")
    assert [o.name for o in record.options if o.run] == ["filter_init"]
    plant = load_model("ex3_8_1")
    d = record.synthesize(plant, gains=[-100, -50], Gamma=1.0, phat0=[2.0], filter_init="error")
    ref = syn.sinusoid(0.25, 2)
    # "zero" (the default) keeps controller_init; "error" sets s(0) = e(0) = (0.1, -0.5) here:
    # e = (x1 - yd, phat sin x2 - yd') at x0 = (0.1, 0), yd(0) = 0, yd'(0) = 0.5
    assert record.initial(d, np.array([0.1, 0.0]), ref, {"filter_init": "zero"}) is None
    c0 = record.initial(d, np.array([0.1, 0.0]), ref, {"filter_init": "error"})
    np.testing.assert_allclose(c0[-2:], [0.1, -0.5], atol=1e-15)
    with pytest.raises(syn.OptionsError, match="filter_init must be 'error'"):
        record.initial(d, np.array([0.1, 0.0]), ref, {"filter_init": "half"})
    # signals: epsilon = Sigma phat - w for q = 1, N = 2 (layout phat, Sigma, w, eta, s)
    c = np.array([[2.0, 0.5, 0.1, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0]])
    np.testing.assert_allclose(record.signals["epsilon"](c, np.zeros((1, 2)), 1), [[0.7, 0.2]])
    assert record.signals["xi"](c[:, :5], np.zeros((1, 2)), 1) is None  # another layout


def test_registry_refusals():
    with pytest.raises(SynthesisError, match=r"unknown method 'magic' \(registered: exact, "):
        syn.method("magic")
    clash = Method(name="mrac", factory=syn.exact, options=(), adaptive=False)
    with pytest.raises(SynthesisError, match="already registered"):
        syn.register_method(clash)
    assert syn.register_method(syn.method("mrac")) is syn.method("mrac")  # same record: no-op
    with pytest.raises(SynthesisError, match="needs a metric"):
        Method(name="x", factory=syn.exact, options=(), adaptive=True)
    with pytest.raises(SynthesisError, match="estimate 'phat0' is not one of its options"):
        Method(name="x", factory=syn.exact, options=(), adaptive=False, estimate="phat0")
    with pytest.raises(SynthesisError, match="kind must be one of"):
        MethodOption(name="x", kind="tensor")


# ------------------------------------------------------------------ Design validation
def test_design_validates_its_layout():
    good = syn.exact(load_model("ex3_8_1"), gains=[-100, -50])
    import dataclasses

    with pytest.raises(SynthesisError) as info:
        dataclasses.replace(
            good,
            gain_values=(1.0,),
            controller_init=(0.0,),
            control=sp.ImmutableMatrix([1, 2]),
            estimate_slice=(0, 3),
        )
    text = str(info.value)
    for part in (
        "controller_init has 1 values for 0 controller_states",
        "gain_values has 1 values for 2 gains",
        "control has shape (2, 1); the plant has 1 inputs",
        "estimate_slice (0, 3) is outside the 0 controller states",
    ):
        assert part in text, text
    mrac = syn.mrac(load_model("ex3_8_1"), gains=[-100, -50], Gamma=0.1, P0=1.0)
    stranger = syn.Adaptation(matrix=sp.ImmutableMatrix([[sp.Symbol("W")]]), metric="inverse")
    with pytest.raises(SynthesisError, match=r"adaptation.matrix entries \['W'\] are not gain"):
        dataclasses.replace(mrac, adaptation=stranger)
    with pytest.raises(SynthesisError, match="metric must be one of inverse, direct"):
        syn.Adaptation(matrix=sp.ImmutableMatrix([[sp.Symbol("W")]]), metric="euclid")
