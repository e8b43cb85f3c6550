"""The Python example of docs/decentralized.md runs and matches the bundled file it mirrors."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from adaptrack.decentralized import design_decentralized, load_system

DOC = Path(__file__).resolve().parents[2] / "docs" / "decentralized.md"


def test_docs_example_runs_and_equals_the_bundled_pair():
    block = re.search(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S).group(1)
    namespace: dict = {}
    exec(compile(block, str(DOC), "exec"), namespace)  # our own documentation, not user input
    design = namespace["design"]
    bundled = design_decentralized(load_system("pair_sine"), alpha=1.0)
    # rho_i = 1 + xi_ij^2 with xi_12 = 0.5, xi_21 = 0.4 (both sup at y -> 0)
    assert [g.rho for g in design.local] == pytest.approx([1.25, 1.16], rel=1e-7)
    for a, b in zip(design.local, bundled.local, strict=True):
        assert np.allclose(a.K, b.K, rtol=1e-9)
    assert design.bound_constant == pytest.approx(bundled.bound_constant, rel=1e-9)
