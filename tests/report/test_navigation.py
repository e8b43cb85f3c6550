"""The report's navigation pieces, from synthetic results: claim anchors, the verdict
filter's row attributes, sortable tables and captions naming the thesis figures."""

from __future__ import annotations

import re

import pytest

from adaptrack.report._html import _CAPTIONS, figure_caption, scenario_section, table
from adaptrack.scenarios import FIGURE_NAMES, ScenarioError, parse_scenario
from scenarios.fakes import SCENARIO, fake_result


def test_every_report_figure_can_be_matched_to_a_thesis_figure():
    assert set(FIGURE_NAMES) == set(_CAPTIONS)


def test_thesis_figures_name_the_figure_in_its_caption():
    cited = SCENARIO.replace('name = "fake"', 'name = "fake"\nsource = "a thesis"', 1)
    text = cited + '\n[thesis_figures]\ne1 = "Fig. 3.6"\nphat = " Figs. 5.4-5.5 "\n'
    result = fake_result(text=text)
    assert result.scenario.thesis_figures == (("e1", "Fig. 3.6"), ("phat", "Figs. 5.4-5.5"))
    assert figure_caption(result, "e1").endswith("(redraws thesis Fig. 3.6)")
    assert "thesis" not in figure_caption(result, "u")
    uncited = fake_result(text=SCENARIO + '\n[thesis_figures]\ne1 = "Fig. 3.6"\n')
    assert "thesis" not in figure_caption(uncited, "e1")  # no source: no thesis to cite
    assert result.scenario.to_dict()["thesis_figures"] == {
        "e1": "Fig. 3.6",
        "phat": "Figs. 5.4-5.5",
    }


def test_thesis_figures_refuse_unknown_figures():
    text = SCENARIO + '\n[thesis_figures]\nerror = "Fig. 3.6"\n'
    with pytest.raises(
        ScenarioError,
        match=r"thesis_figures\.error: unknown key \(allowed: V, beta_hat, e1, e2, mhat",
    ):
        parse_scenario(text, filename="fake.toml")


def test_claim_rows_carry_anchor_and_verdict():
    result = fake_result()
    page = scenario_section(result, {})
    rows = re.findall(r'<tr id="claim-fake-([^"]+)" data-verdict="([^"]+)">', page)
    assert rows == [(c.claim.id, str(c.verdict)) for c in result.claims]
    assert page.startswith('<section class="scenario" id="fake"><details class="scenario" open>')
    assert page.rstrip().endswith("</details></section>")


def test_table_attributes_are_escaped_and_sortable_marked():
    html = table(("a",), [("x",)], sortable=True, row_attrs=[{"data-verdict": 'a"b'}])
    assert html.startswith('<table class="sortable">')
    assert '<tr data-verdict="a&quot;b">' in html
