"""The tail metrics a claim can name beyond ``Metrics``: x in the tail, sign changes of e1."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from adaptrack.analysis import extra_metrics, metrics
from scenarios.fakes import trajectory


def test_tail_metrics_match_the_closed_forms():
    # fake run: e1 = 0.15 sin(2t), x = (0.25 sin 2t + e1, cos t) on 501 points of [0, 10];
    # the tail is [8, 10]: sin(2t) changes sign once there (t = 3 pi / 2 ~ 9.42)
    # and max |x| is max |cos t| near t = 3 pi, i.e. 1 to grid accuracy
    tr = trajectory("f", decay=0.0, adaptive=False)
    extra = extra_metrics(tr, metrics(tr))
    assert extra["e1_tail_sign_changes"] == 1
    t = tr.t[tr.t >= 8.0]
    assert extra["max_abs_x_tail"] == pytest.approx(np.abs(np.cos(t)).max(), rel=1e-12)
    assert extra["max_abs_x_tail"] == pytest.approx(1.0, abs=2e-4)


def test_sign_changes_count_every_crossing_of_a_fast_error():
    tr = trajectory("f", decay=0.0, adaptive=False)
    e = np.column_stack([np.cos(2 * np.pi * tr.t), np.zeros_like(tr.t)])
    fast = dataclasses.replace(tr, e=e)
    # cos(2 pi t) crosses zero at 8.25, 8.75, 9.25, 9.75 inside [8, 10]
    assert extra_metrics(fast, metrics(fast))["e1_tail_sign_changes"] == 4
