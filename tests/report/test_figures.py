"""Figures that cope: NaN, inf and huge values, hundreds of runs, stable colours."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from adaptrack.report import write_run_report
from adaptrack.report._figures import CLIP, LEGEND_MAX, plottable, run_figures, scenario_figures
from adaptrack.scenarios import load_scenario, parse_scenario, run_scenario
from adaptrack.sim._trajectory import Status
from scenarios.fakes import SCENARIO, fake_result, run_result, trajectory


def _hostile(traj):
    """The run as a divergence leaves it: 1e154, 1e300, inf and NaN in every signal."""
    bad = np.array([1e154, 1e300, np.inf, np.nan])

    def spoil(a):
        a = np.array(a, dtype=float, copy=True)
        a[-4:] = bad[:, None] if a.ndim == 2 else bad
        return a

    return dataclasses.replace(
        traj,
        x=spoil(traj.x),
        u=spoil(traj.u),
        y=spoil(traj.y),
        y_d=spoil(traj.y_d),  # a reference singular at t = 0 (1/t, log t) gives inf/NaN
        e=spoil(traj.e),
        phat=spoil(traj.phat) if traj.phat.shape[1] else traj.phat,
        V=None if traj.V is None else spoil(traj.V),
        guard=spoil(traj.guard),
        status=Status.NON_FINITE,
        reason="a NaN/inf in the state",
    )


def test_plottable_marks_what_it_changes():
    v, note = plottable([0.5, -1e20, np.nan, np.inf])
    assert v[0] == 0.5 and v[1] == -CLIP and np.isnan(v[2:]).all()
    assert "2 samples not finite" in note and "clipped at ±1e+12" in note
    assert plottable([1.0, 2.0])[1] == ""


def test_report_is_written_for_non_finite_and_huge_runs(tmp_path: Path):
    base = fake_result()
    runs = tuple(dataclasses.replace(r, trajectory=_hostile(r.trajectory)) for r in base.runs)
    result = dataclasses.replace(base, runs=runs, out_dir=tmp_path / "fake")
    figs = scenario_figures(result)
    assert {"tracking", "e1", "u", "x", "beta_hat", "phat", "V"} <= set(figs)
    for fig in figs.values():  # every axis has finite limits and says what it changed
        for ax in fig.axes:
            assert np.isfinite(ax.get_ylim()).all() and np.isfinite(ax.get_xlim()).all()
    notes = [t.get_text() for t in figs["x"].axes[0].texts]
    assert any("not finite" in n and "clipped" in n for n in notes)
    page = write_run_report(result).read_text()
    assert page.count('src="data:image/png;base64,') == len(figs)


def test_a_run_from_x0_1e154_has_a_report(tmp_path: Path):
    text = (
        'name = "huge"\nplant = "ex3_8_1"\n[reference]\nkind = "sinusoid"\namplitude = 0.25\n'
        "frequency = 2.0\n[simulation]\nt_final = 1.0\nx0 = [1e154, 0.0]\n"
        '[[design]]\nlabel = "exact"\nmethod = "exact"\ngains = [-100.0, -50.0]\n'
    )
    result = run_scenario(parse_scenario(text), out_dir=tmp_path)
    (run,) = result.runs
    assert not run.ok and run.metrics.complete is False and run.metrics.max_abs_e1 is None
    path = write_run_report(result)
    assert path.is_file() and "STATE_BOUND" in path.read_text()


def test_many_runs_make_summary_figures():
    s = parse_scenario(SCENARIO)
    spec = s.designs[0]
    runs = []
    for i in range(LEGEND_MAX + 20):
        status = Status.STATE_BOUND if i % 7 == 0 else Status.OK
        traj = trajectory(f"r{i}", decay=1.0 + i / 50, adaptive=True, status=status)
        runs.append(run_result(dataclasses.replace(spec, label=f"r{i}"), traj))
    figs = run_figures(runs, "many")
    labels = figs["e1"].axes[0].get_legend_handles_labels()[1]
    stopped = sum(not r.ok for r in runs)
    assert sorted(labels) == sorted(
        [f"{len(runs) - stopped} runs that finished", f"{stopped} runs that stopped early"]
    )
    assert len(figs["e1"].axes[0].lines) == len(runs)


def test_each_run_keeps_its_colour_in_every_figure():
    result = fake_result()
    figs = run_figures(result.runs, "fake")
    colour = {}
    for name in ("e1", "u", "x"):
        for line in figs[name].axes[0].lines:
            if line.get_label().startswith("_"):
                continue
            colour.setdefault(line.get_label(), set()).add(line.get_color())
    assert colour and all(len(c) == 1 for c in colour.values()), colour
    # the estimates figure draws only the adaptive runs, in their colours from the others
    phat = {ln.get_label(): ln.get_color() for ln in figs["phat"].axes[0].lines}
    for label, c in phat.items():
        if label in colour:
            assert {c} == colour[label]


@pytest.mark.parametrize("name", ["ex3_8_1"])
def test_bundled_figures_have_finite_limits(name):
    result = run_scenario(load_scenario(name).quick_version())
    for fig in scenario_figures(result).values():
        for ax in fig.axes:
            assert np.isfinite(ax.get_ylim()).all()
