"""The combined-robustness section of the reproduction: its numbers against closed forms."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import brentq

from adaptrack.report._robustness_section import robustness_section


@pytest.fixture(scope="module")
def section(tmp_path_factory):
    out = tmp_path_factory.mktemp("robustness")
    html = robustness_section(out, quick=True)
    return out, html, json.loads((out / "robustness.json").read_text())


def _rho_748(mu):
    return (2 + 2 * mu) / (1 + 2 * mu + 2 * mu**2 + np.sqrt(1 + 4 * mu**4))


def test_ex7_4_1_numbers_match_the_closed_form(section):
    _, _, record = section
    case = record["cases"]["ex7_4_1"]
    mu_b = brentq(lambda m: _rho_748(m) - 0.9, 1e-6, 10.0, xtol=1e-14)
    assert case["rho0"] == pytest.approx(1.0, rel=1e-12)
    assert case["mu_b"] == pytest.approx(mu_b, rel=1e-9)
    assert case["mu_c"] is None and case["J_c"] is None  # infinite (erratum C5)


def test_verdicts_follow_the_numbers(section):
    out, html, record = section
    verdicts = {c["id"]: c["verdict"] for c in record["claims"]}
    assert verdicts["closed-form-7.4.8"] == "holds"
    # rho of the dc-motor loop rises above rho0 before it falls (erratum C4)
    assert verdicts["rho-decreases-ex7_4_2"] == "does not hold"
    assert verdicts["rho-decreases-ex7_4_1"] == "holds"
    theorem = record["theorem_7_3_1"]
    assert theorem["mu_bound"] < theorem["simulated"]["mu_pass"]
    assert verdicts["theorem-7.3.1"] == "holds"
    assert verdicts["theorem-covers-figures"] == "does not hold"  # 0.01 > bound
    # the linearized limit from Routh-Hurwitz: 12 mu^2 + 118.8 mu - 10 = 0
    mu_rh = (-118.8 + np.sqrt(118.8**2 + 480.0)) / 24.0
    assert theorem["linearized_mu_c"] == pytest.approx(mu_rh, rel=1e-9)
    assert theorem["simulated"]["mu_pass"] < mu_rh * 1.05
    assert 'id="robustness"' in html and html.count("<figure>") == 3
    assert sorted(p.name for p in (out / "figures").iterdir()) == [
        "rho_mu_ex7_3_1.png",
        "rho_mu_ex7_4_1.png",
        "rho_mu_ex7_4_2.png",
    ]
