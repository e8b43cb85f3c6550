"""The pinned verdicts of every bundled scenario: collect them, compare them, write them.

``tests/scenarios/pinned_verdicts.json`` holds, per bundled scenario, each claim's role,
verdict and every number its evidence was decided on (the leaves of
``ClaimVerdict.values``), and each sensitivity point's status, tail metrics and claim
verdicts. ``test_pinned_verdicts.py`` runs every scenario and asserts all of it; it never
writes the file. Regenerating is a deliberate act, after a reviewed change of a result::

    PYTHONPATH=src python tests/scenarios/pin_verdicts.py      # rewrites the JSON file

then review ``git diff tests/scenarios/pinned_verdicts.json`` and update
``docs/reproduction.md`` to match.
"""

from __future__ import annotations

import functools
import json
import math
import sys
from pathlib import Path
from typing import Any

PINNED = Path(__file__).with_name("pinned_verdicts.json")


def _leaves(value: Any, prefix: str = "") -> dict[str, Any]:
    """Flatten nested dicts and lists to ``{"a/b/0": leaf}`` (numbers, str, bool, None)."""
    if isinstance(value, dict):
        out: dict[str, Any] = {}
        for k, v in value.items():
            out.update(_leaves(v, f"{prefix}/{k}" if prefix else str(k)))
        return out
    if isinstance(value, list | tuple):
        out = {}
        for i, v in enumerate(value):
            out.update(_leaves(v, f"{prefix}/{i}"))
        return out
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return {prefix: value if not isinstance(value, str) else str(value)}
    return {prefix: float(value)}


@functools.cache
def scenario_result(name: str) -> Any:
    """``run_scenario`` of a bundled scenario, once per test session (tests share it), with
    the claims its ``[sweep]`` decides (as ``adaptrack reproduce`` adds them)."""
    import dataclasses
    import tempfile

    from adaptrack.scenarios import load_scenario, run_scenario

    result = run_scenario(load_scenario(name))
    if result.scenario.sweep is not None:  # plant scenarios only
        from adaptrack.sweep import run_sweep

        with tempfile.TemporaryDirectory() as tmp:
            sweep = run_sweep(name, tmp, progress=False)
        result = dataclasses.replace(result, claims=result.claims + sweep.verdicts)
    return result


def collect(names: list[str] | None = None) -> dict[str, Any]:
    """Run the bundled scenarios (every one by default) and gather what is pinned."""
    from adaptrack.scenarios import bundled_scenarios

    out: dict[str, Any] = {}
    for name in names or bundled_scenarios():
        result = scenario_result(name)
        claims = {
            c.claim.id: {
                "role": str(c.claim.role),
                "verdict": str(c.verdict),
                "numbers": _leaves(c.values),
            }
            for c in result.claims
        }
        sweep = [
            {
                "Gamma": p.Gamma,
                "P0_scale": p.P0_scale,
                "status": p.run.status,
                "complete": p.run.metrics.complete,
                "rms_e1_tail": p.run.metrics.rms_e1_tail,
                "max_abs_e1_tail": p.run.metrics.max_abs_e1_tail,
                "verdicts": {k: str(v) for k, v in p.verdicts.items()},
            }
            for p in result.sensitivity
        ]
        out[name] = {"claims": claims, "sensitivity": sweep}
    return out


def close(a: Any, b: Any, *, rel: float, abs_: float) -> bool:
    """Numbers within ``rel * |b| + abs_`` (inf equals inf, NaN equals NaN); others exact."""
    if isinstance(b, float) and isinstance(a, int | float) and not isinstance(a, bool):
        if math.isnan(b) or math.isinf(b):
            return (math.isnan(a) and math.isnan(b)) or a == b
        return abs(a - b) <= rel * abs(b) + abs_
    return a == b


def main() -> int:
    from _tolerances import PINNED_ABS, PINNED_REL, PINNED_UNFINISHED_REL

    data = {
        "comment": "written by tests/scenarios/pin_verdicts.py; review every change",
        "tolerance": {
            "rel": PINNED_REL,
            "abs": PINNED_ABS,
            "rel_unfinished_runs": PINNED_UNFINISHED_REL,
        },
        "scenarios": collect(),
    }
    PINNED.write_text(json.dumps(data, indent=1, sort_keys=False) + "\n", encoding="utf-8")
    print(f"wrote {PINNED}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # for _tolerances
    raise SystemExit(main())
