"""The example gallery (docs/examples/gallery) runs, in its quick settings."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from adaptrack.scenarios import load_scenario

GALLERY = Path(__file__).resolve().parents[1] / "docs" / "examples" / "gallery"


def _example(name: str):
    spec = importlib.util.spec_from_file_location(f"gallery_{name}", GALLERY / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_own_plant(tmp_path):
    out = _example("own_plant").main(quick=True, out=tmp_path)
    # y = x1, y' = x2, y'' = -a sin x1 - b x2 + u: relative degree 2 = n, by hand
    assert out["analysis"].to_dict()["relative_degree"] == 2
    assert out["run"].status.name == "OK"
    assert out["lyapunov"].ok is True
    assert {p.name for p in tmp_path.iterdir()} == {"pendulum.h", "pendulum.c"}


def test_adaptive_against_nonadaptive(tmp_path):
    module = _example("adaptive_vs_nonadaptive")
    runs = module.main(quick=True, out=tmp_path)
    adaptive, fixed = runs["Algorithm I"], runs["non-adaptive"]
    assert adaptive.status.name == "OK" and fixed.status.name == "OK"
    assert fixed.phat.shape[1] == 0 and adaptive.phat.shape[1] == 2
    assert not np.allclose(adaptive.phat[-1], adaptive.phat[0])  # the estimates move
    e1 = fixed.e1[int(0.8 * len(fixed.e1)) :]
    assert module.tail_rms(fixed) == pytest.approx(np.sqrt(np.mean(e1**2)), rel=1e-12)
    assert (tmp_path / "adaptive_vs_nonadaptive.png").stat().st_size > 0


def test_robustness_figure(tmp_path):
    loop, result = _example("robustness").main(quick=True, out=tmp_path)
    # one slow state: A0 = A11 - A12 A22^-1 A21 is a number, whose stability radius
    # (and Patel-Toda bound, exact for a scalar) is |A0|
    A0 = loop.A11 - loop.A12 @ np.linalg.solve(loop.A22, loop.A21)
    assert A0.shape == (1, 1)
    assert result.rho0 == pytest.approx(-A0[0, 0], rel=1e-9)
    assert (tmp_path / "rho_mu.png").stat().st_size > 0


def test_comparison():
    comp = _example("comparison").main(quick=True)
    assert [r["label"] for r in comp.rows] == [d.label for d in load_scenario("sec4_2_5").designs]
    assert all(r["status"] == "OK" for r in comp.rows)
    table = comp.to_markdown()
    for c in comp.result.claims:
        assert f"| {c.claim.id} | {c.verdict} |" in table
