"""Property: ``analyze`` gives a complete answer on every plant that parses.

Random polynomial / trigonometric plants (1-3 states, 1-2 inputs, an unknown
parameter whose true value may be 0, random operating points) must analyse
without an exception, serialize to JSON, and ``adaptrack analyze --format
json`` must never exit 3 (internal error). Seeded (``derandomize``) so every
run draws the same plants; a failure prints the falsifying model text.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from adaptrack import analyze, parse_model
from adaptrack.cli import main

_ATOMS = ("{x}", "{x}**2", "{x}**3", "{x}*{y}", "sin({x})", "cos({x})", "1")
_COEFFS = ("1", "-1", "2", "p")


@st.composite
def _terms(draw, states: list[str], most: int, coeffs: tuple[str, ...] = _COEFFS) -> str:
    k = draw(st.integers(0, most))
    parts = []
    for _ in range(k):
        atom = draw(st.sampled_from(_ATOMS)).format(
            x=draw(st.sampled_from(states)), y=draw(st.sampled_from(states))
        )
        parts.append(f"{draw(st.sampled_from(coeffs))}*{atom}")
    return " + ".join(parts) or "0"


@st.composite
def plants(draw) -> str:
    n = draw(st.integers(1, 3))
    m = draw(st.integers(1, min(2, n)))
    xs = [f"x{i + 1}" for i in range(n)]
    us = [f"u{j + 1}" for j in range(m)]
    dynamics = []
    for x in xs:
        rhs = draw(_terms(xs, 2))
        for u in us:
            if draw(st.booleans()):
                rhs += f" + ({draw(_terms(xs, 1))} + {draw(st.sampled_from(_COEFFS))})*{u}"
        dynamics.append(f'{x} = "{rhs}"')
    # outputs may not depend on the parameters: numeric coefficients only
    n_out = draw(st.sampled_from([1, m]))
    outputs = [f'y{j + 1} = "{draw(_terms(xs, 2, _COEFFS[:3]))}"' for j in range(n_out)]
    point = [f"{x} = {draw(st.sampled_from([0.0, 0.5, -1.0]))}" for x in xs]
    p = draw(st.sampled_from([0.0, 0.5, 2.0]))
    return "\n".join(
        [
            'name = "random_plant"',
            f"states = {json.dumps(xs)}",
            f"inputs = {json.dumps(us)}",
            "[parameters]",
            f"p = {p}",
            "[dynamics]",
            *dynamics,
            "[outputs]",
            *outputs,
            "[operating_point]",
            *point,
        ]
    )


@settings(
    max_examples=30,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(text=plants())
def test_every_parsed_plant_gets_a_complete_analysis(text):
    plant = parse_model(text, filename="random_plant.toml")
    a = analyze(plant)
    d = json.loads(a.to_json())
    assert d["relative_degree_defined"] in (True, False)
    assert d["feedback_linearizable"] in (True, False, None)
    if d["minimum_phase"] is None and d["normal_form"] is not None:
        assert d["minimum_phase_reason"]  # undecided always says why
    if d["normal_form"] is not None and d["normal_form"]["z2_source"] != "none":
        assert bool(d["zero_dynamics"]) != bool(d["zero_dynamics_reason"])
    assert a.to_text() and a.to_markdown() and a.to_latex()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "random_plant.toml"
        path.write_text(text + "\n", encoding="utf-8")
        out = Path(tmp) / "out.json"
        code = main(["analyze", str(path), "--format", "json", "--out", str(out)])
        assert code != 3
        assert code == 0
        assert json.loads(out.read_text(encoding="utf-8"))["name"] == "random_plant"
