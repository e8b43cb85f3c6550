"""``adaptation_gain``: one keyword for W of ``phat' = W tau`` in every adaptive method.

``Gamma`` keeps the thesis's meaning per method: Algorithms I-III use ``Gamma^{-1}`` in the
law, Algorithm IV uses Gamma. The independent numbers: W = 4 is Gamma = 1/4 exactly (and
4 = 1/0.25 exactly in binary), so the Design from ``adaptation_gain=4`` must be the Design
from ``Gamma=0.25`` (inverse metric) or ``Gamma=4`` (direct), bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

import adaptrack.synthesis as syn
from adaptrack import load_model
from adaptrack.scenarios import load_scenario

CASES = {
    "mrac": ("ex3_8_1", dict(gains=[-100, -50], P0=1.0, phat0=[2.0]), 0.25),
    "pole_placement": ("ex3_8_1", dict(gains=[-5, -20], phat0=[2.0]), 0.25),
    "input_output": ("ex5_6_1", dict(poles=[-6, -6], P0=10.0, phat0=[0.5]), 0.25),
    "augmented_error": ("ex3_8_1", dict(gains=[-100, -50], phat0=[2.0]), 4.0),
}


@pytest.mark.parametrize("name", list(CASES))
def test_adaptation_gain_is_w_for_every_method(name):
    model, options, Gamma = CASES[name]
    factory = syn.method(name).factory
    plant = load_model(model)
    by_gamma = factory(plant, Gamma=Gamma, **options)
    by_w = factory(plant, adaptation_gain=4.0, **options)
    assert by_w.content_key() == by_gamma.content_key()
    assert by_w.gain_values == by_gamma.gain_values
    # the effective W is recorded for reports, whichever keyword was used
    assert by_gamma.options["adaptation_gain"] == by_w.options["adaptation_gain"] == [[4.0]]
    assert by_w.options["Gamma"] == [[Gamma]]


def test_a_matrix_w_reaches_the_law_exactly():
    plant = load_model("ex6_3_1")
    W = np.array([[2.0, 0.3], [0.3, 0.7]])
    d = syn.mrac(plant, poles=[-10] * 4, adaptation_gain=W.tolist(), P0=1.0, phat0=[12, 2])
    values = dict(zip(d.gain_symbols, d.gain_values, strict=True))
    got = np.array([[values[s] for s in d.adaptation.matrix.row(i)] for i in range(2)])
    assert np.array_equal(got, W)  # exactly the given W, not inv(inv(W))
    # the thesis's Gamma of the same law is inv(W) (to rounding: a 2 x 2 inverse)
    np.testing.assert_allclose(np.array(d.options["Gamma"]) @ W, np.eye(2), atol=1e-15)


def test_adaptation_gain_refusals():
    plant = load_model("ex3_8_1")
    with pytest.raises(syn.OptionsError, match=r"give Gamma .* or adaptation_gain .*, not both"):
        syn.mrac(plant, gains=[-100, -50], Gamma=0.1, adaptation_gain=10.0, P0=1.0)
    with pytest.raises(syn.OptionsError, match="adaptation_gain must be symmetric positive"):
        syn.augmented_error(plant, gains=[-100, -50], adaptation_gain=-1.0)


def test_scenario_key_adaptation_gain():
    from importlib.resources import files

    from adaptrack.scenarios import parse_scenario

    text = (files("adaptrack.scenarios") / "bundled" / "ex3_8_1.toml").read_text()
    assert "\nGamma = 0.1\n" in text
    # no Gamma: adaptation_gain stands in for it (the record's `unless`)
    with_w = parse_scenario(text.replace("\nGamma = 0.1\n", "\nadaptation_gain = 10.0\n"))
    base = load_scenario("ex3_8_1")
    adaptive = [s for s in with_w.designs if s.method == "mrac"]
    assert adaptive and all("Gamma" not in s.options for s in adaptive)
    for spec, ref in zip(adaptive, [s for s in base.designs if s.method == "mrac"], strict=True):
        a = syn.method("mrac").synthesize(with_w.plant, **spec.options)
        b = syn.method("mrac").synthesize(base.plant, **ref.options)
        assert a.content_key() == b.content_key()
        # Gamma = 0.1 gives Gammainv = inv(0.1) and W = 10 gives exactly 10: equal to rounding
        np.testing.assert_allclose(a.gain_values, b.gain_values, rtol=1e-15)
        assert a.options["adaptation_gain"] == [[10.0]]
