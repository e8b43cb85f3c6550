"""The scenario-kind protocol: every kind implements it, and dispatch goes through it."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import pytest

from adaptrack.report._reproduce import KIND_REPORTS
from adaptrack.scenarios import (
    ScenarioKind,
    _kind,
    load_scenario,
    parse_scenario,
    run_scenario,
)

# one bundled scenario of each kind (and one with a [sweep]), with the capabilities its
# file declares; the pinned-verdicts test runs every bundled one through the protocol
EXPECTED = {
    "ex3_8_1": ("plant", True, True, False),
    "fig7_4_1": ("plant", True, True, True),
    "sec6_2": ("robot", True, False, False),
    "ex6_4_1": ("constrained", False, False, False),
    "sec8_2": ("decentralized", False, False, False),
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_each_kind_declares_its_capabilities(name):
    s = load_scenario(name)
    kind, comparable, exportable, has_sweep = EXPECTED[name]
    assert isinstance(s, ScenarioKind)
    assert (s.kind, s.comparable, s.exportable, s.sweep is not None) == (
        kind,
        comparable,
        exportable,
        has_sweep,
    )
    assert s.kind in KIND_REPORTS and isinstance(s.thesis_figures, tuple) and s.claims
    quick = s.quick_version()
    assert quick.quick and quick.kind == kind and isinstance(quick, ScenarioKind)


def test_the_parser_of_a_kind_reads_its_files(monkeypatch):
    # a new kind is one more entry of PARSERS: parse_scenario and run_scenario then serve
    # it through the protocol alone
    @dataclass(frozen=True, kw_only=True)
    class Echo:
        name: str
        title: str = "echo"
        description: str = ""
        source: str = ""
        path: str | None = None
        quick: bool = False
        claims: tuple = ()
        assumptions: tuple = ()
        sweep = None
        sensitivity = None
        thesis_figures = ()
        comparable = False
        exportable = False

        @property
        def kind(self) -> str:
            return "echo"

        def quick_version(self) -> Any:
            return replace(self, quick=True)

        def to_dict(self) -> dict[str, Any]:
            return {"name": self.name}

        def run(self, *, out_dir=None, progress=None) -> Any:
            return ("ran", self.name, out_dir)

    echo = _kind.KindParser(
        name="echo",
        matches=lambda data: data.get("kind") == "echo",
        parse=lambda data, *, filename, base_dir: Echo(name=data["name"]),
    )
    monkeypatch.setattr(_kind, "PARSERS", (echo, *_kind.PARSERS))
    s = parse_scenario('kind = "echo"\nname = "e1"')
    assert isinstance(s, ScenarioKind) and s.kind == "echo"
    assert run_scenario(s, out_dir="somewhere") == ("ran", "e1", "somewhere")
    # the bundled kinds are still read by their own parsers
    assert (
        parse_scenario('kind = "echo"\nname = "e2"').name == "e2"
        and load_scenario("sec8_2").kind == "decentralized"
    )
