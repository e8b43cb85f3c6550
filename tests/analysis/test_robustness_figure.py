"""The rho-mu plane figure (Figs. 7.4.2-7.4.4) draws what the result holds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adaptrack.analysis import combined_robustness
from adaptrack.report import robustness_figure


def test_finite_mu_c_figure(tmp_path):
    # x' = x + z, mu z' = -3 x - z: mu_c = 1 (trace 1 - 1/mu, test_robustness)
    r = combined_robustness(1.0, 1.0, -3.0, -1.0, n_grid=51)
    fig = robustness_figure(r, title="case")
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[0].startswith("rho(mu)") and labels[1] == "complex stability radius"
    assert any(s.startswith(f"mu_c = {r.mu_c:.4g}") for s in labels)
    assert any(s.startswith(f"mu_b = {r.mu_b:.4g}") for s in labels)
    assert any(f"J_c = {r.J_c:.4g}" in s for s in labels)
    # the curves are the result's arrays, unchanged
    np.testing.assert_array_equal(ax.lines[0].get_ydata(), r.rho)
    np.testing.assert_array_equal(ax.lines[1].get_ydata(), r.stability_radius)
    # Omega stops at mu_c: the shaded polygon's vertices never pass it
    omega = ax.collections[0].get_paths()[0].vertices
    assert omega[:, 0].max() <= r.mu_c
    path = tmp_path / "rho_mu.png"
    fig.savefig(path)
    assert path.stat().st_size > 1000


def test_infinite_mu_c_has_no_mu_c_line():
    r = combined_robustness(-1.0, 1.0, 0.0, -1.0, n_grid=21)
    assert math.isinf(r.mu_c)
    labels = [t.get_text() for t in robustness_figure(r).axes[0].get_legend().get_texts()]
    assert not any(s.startswith("mu_c") for s in labels)
    assert any("J_c = inf" in s for s in labels)
    assert r.mu_b == pytest.approx(0.36623250835, rel=1e-9)  # the cubic of test_robustness
