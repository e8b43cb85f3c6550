"""``sim._plot.plot`` of several trajectories: run labels, stable colours, honest notes."""

from __future__ import annotations

import numpy as np
import pytest

from adaptrack.sim._plot import plot
from adaptrack.sim._trajectory import Status, TrajectoryError
from scenarios.fakes import trajectory


def _runs():
    return [
        trajectory("adaptive", decay=2.0, adaptive=True),
        trajectory("fixed", decay=0.0, adaptive=False, status=Status.STATE_BOUND),
    ]


def test_overlay_labels_runs_and_keeps_their_colours():
    fig = plot(_runs(), ("e1", "u", "phat"))
    e_ax, u_ax, p_ax = fig.axes
    for ax in (e_ax, u_ax):
        labels = ax.get_legend_handles_labels()[1]
        assert labels == ["adaptive", "fixed"]
    colours = {ax: {ln.get_label(): ln.get_color() for ln in ax.lines} for ax in (e_ax, u_ax)}
    assert colours[e_ax]["adaptive"] == colours[u_ax]["adaptive"] != colours[e_ax]["fixed"]
    # the adaptive run has estimates: no "not adaptive" note over its curve
    assert not p_ax.texts and p_ax.get_legend_handles_labels()[1][0] == "adaptive: p"
    # the stopped run is marked at its t_stop in its own colour, and named in the title
    marks = [ln for ln in e_ax.lines if ln.get_xdata()[0] == ln.get_xdata()[-1]]
    assert marks and marks[0].get_color() == colours[e_ax]["fixed"]
    assert "stopped early: fixed" in e_ax.get_title()


def test_overlay_note_only_where_no_run_has_the_signal():
    fixed = [trajectory(f"f{i}", decay=0.0, adaptive=False) for i in range(2)]
    fig = plot(fixed, ("e1", "phat"))
    assert [t.get_text() for t in fig.axes[1].texts] == ["no estimates (no run is adaptive)"]
    with pytest.raises(TrajectoryError, match="unknown signal"):
        plot(fixed, ("nope",))
    with pytest.raises(TrajectoryError, match="non-empty sequence"):
        plot([], ("e1",))


def test_drawing_runs_one_by_one_removes_an_earlier_note():
    runs = _runs()
    fig = runs[1].plot(("phat",))  # non-adaptive: a note
    (ax,) = fig.axes
    assert ax.texts
    runs[0].plot(("phat",), ax=ax)  # an adaptive curve on the same axis: the note goes
    assert not ax.texts and len(ax.lines) >= 1
    runs[1].plot(("phat",), ax=ax)  # and no new note over the adaptive curve
    assert not ax.texts
    assert np.isfinite(ax.get_ylim()).all()
