"""metrics() against closed forms on hand-built trajectories.

Tolerances: the trapezoid rule on a grid of step h has error at most
``D * h**2 * max|f''| / 12``; each test states the bound it uses. Quantities
the rule integrates exactly (piecewise-linear integrands, sin^2 over whole
periods on a uniform grid, a constant ``||u||^2``) are compared at rounding
level, ``ROUNDING_RTOL``.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _tolerances import ROUNDING_RTOL
from adaptrack._errors import AnalysisError
from adaptrack.analysis import Metrics, metrics
from adaptrack.sim._trajectory import Status, Trajectory


def _traj(t, e1, *, u=None, phat=None, p=(), status=Status.OK, reason="", e_extra=None):
    t = np.asarray(t, dtype=float)
    n = t.size
    e = np.asarray(e1, dtype=float)[:, None]
    if e_extra is not None:
        e = np.column_stack([e, e_extra])
    u = np.zeros((n, 1)) if u is None else np.asarray(u, dtype=float).reshape(n, -1)
    phat = np.zeros((n, 0)) if phat is None else np.asarray(phat, dtype=float).reshape(n, -1)
    return Trajectory(
        t=t,
        x=np.zeros((n, 1)),
        c=phat.copy(),
        u=u,
        y=e[:, :1].copy(),
        y_d=np.zeros((n, 1)),
        r=np.zeros((n, 2)),
        e=e,
        phat=phat,
        V=None,
        guard=np.ones(n),
        status=status,
        reason=reason,
        t_stop=float(t[-1]),
        state_names=("x1",),
        input_names=tuple(f"u{i + 1}" for i in range(u.shape[1])),
        output_names=("y",),
        controller_names=tuple(f"c{i + 1}" for i in range(phat.shape[1])),
        parameter_names=tuple(f"p{i + 1}" for i in range(len(p))),
        true_parameters=tuple(p),
    )


def test_rms_of_sine_over_whole_periods():
    # trapezoid of sin^2 over whole periods on a uniform grid is exact:
    # sin^2 = (1 - cos 2t)/2 and the rule sums cos over full periods to zero
    t = np.linspace(0.0, 6 * np.pi, 3001)
    m = metrics(_traj(t, np.sin(t)))
    assert m.rms_e1 == pytest.approx(1 / math.sqrt(2), rel=ROUNDING_RTOL)
    assert m.ise == pytest.approx(3 * np.pi, rel=ROUNDING_RTOL)
    # the last 20 % of [0, 6 pi] is 1.2 pi: not whole periods, checked in closed form
    a, b = 4.8 * np.pi, 6 * np.pi
    exact_tail = ((b - a) / 2 - (np.sin(2 * b) - np.sin(2 * a)) / 4) / (b - a)
    h = t[1] - t[0]
    # tail window starts between samples; error <= h^2 * max|f''| / 12 with |f''| <= 2,
    # divided by the window length (> 1), plus the O(h^2) interpolation at its start
    assert m.rms_e1_tail**2 == pytest.approx(exact_tail, abs=2 * h**2)


def test_iae_ise_settling_of_exponential_on_non_uniform_grid():
    big_t = 10.0
    t = big_t * np.linspace(0.0, 1.0, 20001) ** 2  # dense near 0, coarse at the end
    e1 = np.exp(-t)
    m = metrics(_traj(t, e1))
    h_max = float(np.max(np.diff(t)))
    # trapezoid error <= T * h_max^2 * max|f''| / 12 with |f''| <= 1 (IAE), <= 4 (ISE)
    assert m.iae == pytest.approx(1 - math.exp(-big_t), abs=big_t * h_max**2 / 12)
    assert m.ise == pytest.approx((1 - math.exp(-2 * big_t)) / 2, abs=4 * big_t * h_max**2 / 12)
    assert m.rms_e1 == pytest.approx(math.sqrt(m.ise / big_t), rel=ROUNDING_RTOL)
    assert m.max_abs_e1 == 1.0
    assert m.duration == big_t
    # |e1| = exp(-t) enters the band 2 % * max|e1| = 0.02 at ln 50 and stays; the
    # linear interpolation of the crossing errs by at most h^2/8 in time there
    h = float(np.interp(math.log(50), t[1:], np.diff(t)))
    assert m.settling_time == pytest.approx(math.log(50), abs=h**2)


def test_settling_band_is_relative_to_the_peak():
    # 3 exp(-t) falls to 10 % of its peak 3 at ln 10; crossing error <= h^2 / 8
    t = np.linspace(0.0, 10.0, 10001)
    m = metrics(_traj(t, 3.0 * np.exp(-t)), settle_band=0.1)
    assert m.settling_time == pytest.approx(math.log(10), abs=(t[1] - t[0]) ** 2)


def test_tail_window_is_exactly_the_last_fraction_of_the_time_span():
    # e1 = 2 on [0, 8] and 1 on [8, 10]: a jump at the repeated grid point t = 8,
    # which is where the last 20 % of the span [0, 10] begins
    t = np.concatenate([np.linspace(0.0, 8.0, 81), np.linspace(8.0, 10.0, 21)])
    e1 = np.concatenate([np.full(81, 2.0), np.full(21, 1.0)])
    m = metrics(_traj(t, e1))
    assert m.rms_e1_tail == pytest.approx(1.0, rel=ROUNDING_RTOL)
    assert m.max_abs_e1_tail == 1.0
    assert m.max_abs_e1 == 2.0
    assert m.rms_e1 == pytest.approx(math.sqrt((4 * 8 + 1 * 2) / 10), rel=ROUNDING_RTOL)
    assert m.iae == pytest.approx(2 * 8 + 1 * 2, rel=ROUNDING_RTOL)
    # a wider window reaches back across the jump
    wide = metrics(_traj(t, e1), tail_fraction=0.3)
    assert wide.rms_e1_tail == pytest.approx(math.sqrt((4 * 1 + 1 * 2) / 3), rel=ROUNDING_RTOL)
    assert wide.max_abs_e1_tail == 2.0


def test_tail_window_starting_between_samples_interpolates_the_integrand():
    # grid 0, 3, 10 and e1 = t: the window [8, 10] starts inside [3, 10]; the
    # trapezoid rule's integrand e1^2 is linear there, 9 -> 100, so 74 at t = 8
    t = np.array([0.0, 3.0, 10.0])
    m = metrics(_traj(t, t))
    assert m.rms_e1_tail == pytest.approx(math.sqrt(2 * (74 + 100) / 2 / 2), rel=ROUNDING_RTOL)
    # e1 itself is linear on [3, 10] too: the right limit at 8 is 8, the max is 10
    assert m.max_abs_e1_tail == 10.0
    assert metrics(_traj(t, 10.0 - t)).max_abs_e1_tail == pytest.approx(2.0, rel=ROUNDING_RTOL)


def test_never_settling_error_gives_none():
    t = np.linspace(0.0, 1.0, 101)
    m = metrics(_traj(t, t))  # grows to its maximum at the end
    assert m.settling_time is None


def test_zero_error_settles_at_the_start():
    t = np.linspace(1.0, 2.0, 11)
    assert metrics(_traj(t, np.zeros_like(t))).settling_time == 1.0


def test_control_effort_uses_the_squared_euclidean_norm():
    t = np.linspace(0.0, 5.0, 501)
    u = np.column_stack([3 * np.sin(t), 3 * np.cos(t)])  # ||u||_2^2 = 9 at every sample
    m = metrics(_traj(t, np.zeros_like(t), u=u))
    assert m.control_effort == pytest.approx(9 * 5.0, rel=ROUNDING_RTOL)
    assert m.max_abs_u == pytest.approx(3.0, rel=ROUNDING_RTOL)


def test_parameter_error_and_estimates():
    t = np.linspace(0.0, 1.0, 3)
    phat = np.array([[0.0, 0.0], [0.5, 1.0], [1.0, 2.0]])
    m = metrics(_traj(t, t, phat=phat, p=(1.0, 4.0)))
    assert m.final_phat == [1.0, 2.0]
    assert m.true_p == [1.0, 4.0]
    assert m.final_parameter_error == pytest.approx(2.0, rel=ROUNDING_RTOL)


def test_non_adaptive_run_has_no_parameter_error():
    t = np.linspace(0.0, 1.0, 3)
    m = metrics(_traj(t, t, p=(1.0, 4.0)))
    assert m.final_phat == []
    assert m.true_p == [1.0, 4.0]
    assert m.final_parameter_error is None


def test_status_and_reason_are_reported():
    t = np.linspace(0.0, 1.0, 3)
    m = metrics(_traj(t, t, status=Status.SINGULAR, reason="|beta_hat| < 1e-6 at t = 1"))
    assert m.status == "SINGULAR"
    assert m.status_reason == "|beta_hat| < 1e-6 at t = 1"


def test_single_sample_has_no_rms():
    m = metrics(_traj(np.array([0.0]), np.array([0.5])))
    assert m.rms_e1 is None and m.rms_e1_tail is None
    # nothing is measured from one sample: no perfect score from an empty window
    for key in ("max_abs_e1", "max_abs_e1_tail", "iae", "ise", "control_effort", "settling_time"):
        assert getattr(m, key) is None, key
    assert m.duration == 0.0 and m.samples == 1


def test_a_run_stopped_at_its_first_sample_is_not_perfect():
    # the reported case: an Algorithm II run stopped at t = 0.0044 s keeps its t = 0 sample
    # with e1(0) = 0 and u(0) = 0; it must not read max_abs_e1 = 0, control_effort = 0
    traj = _traj(np.array([0.0]), np.array([0.0]), status=Status.SINGULAR, reason="beta_hat -> 0")
    traj = dataclasses.replace(traj, t_stop=0.0044)
    m = metrics(traj)
    assert (m.complete, m.t_stop, m.samples) == (False, 0.0044, 1)
    assert m.max_abs_e1 is None and m.control_effort is None and m.settling_time is None


def test_a_stopped_run_is_measured_on_its_part_and_flagged():
    t = np.linspace(0.0, 1.0, 101)
    e1 = np.exp(-5 * t)
    done = metrics(_traj(t, e1))
    cut = metrics(dataclasses.replace(_traj(t, e1, status=Status.STATE_BOUND), t_stop=1.0))
    assert done.complete and not cut.complete and cut.t_stop == 1.0
    # the same numbers over the same samples, except the settling time (it did not stay)
    assert cut.max_abs_e1 == done.max_abs_e1 == 1.0 and cut.iae == done.iae
    assert done.settling_time is not None and cut.settling_time is None


def test_only_the_first_error_component_counts():
    t = np.linspace(0.0, 1.0, 11)
    m = metrics(_traj(t, np.zeros_like(t), e_extra=np.ones_like(t)))
    assert m.iae == 0.0


def test_to_dict_is_json_ready_and_names_the_window():
    t = np.linspace(0.0, 2.0, 21)
    d = metrics(_traj(t, np.exp(-t), phat=np.ones((21, 1)), p=(2.0,))).to_dict()
    assert d["tail_fraction"] == 0.2 and d["settle_band"] == 0.02
    assert list(d) == [f.name for f in Metrics.__dataclass_fields__.values()]
    assert json.loads(json.dumps(d)) == d
    assert all(type(v) in (float, int, bool, str, list, type(None)) for v in d.values())


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"tail_fraction": 0.0}, r"tail_fraction must be in \(0, 1\]; got 0.0"),
        ({"tail_fraction": 1.5}, "tail_fraction"),
        ({"settle_band": 1.0}, r"settle_band must be in \(0, 1\); got 1.0"),
        ({"settle_band": float("nan")}, "settle_band"),
    ],
)
def test_bad_arguments_are_errors(kwargs, match):
    t = np.linspace(0.0, 1.0, 3)
    with pytest.raises(AnalysisError, match=match):
        metrics(_traj(t, t), **kwargs)


def test_unknown_keyword_is_rejected():
    t = np.linspace(0.0, 1.0, 3)
    with pytest.raises(TypeError):
        metrics(_traj(t, t), tail=0.1)


def test_decreasing_time_grid_is_an_error():
    with pytest.raises(AnalysisError, match="non-decreasing"):
        metrics(_traj(np.array([0.0, 2.0, 1.0]), np.zeros(3)))


@settings(max_examples=60, deadline=None, print_blob=True)
@given(
    steps=st.lists(st.floats(1e-3, 1.0), min_size=1, max_size=40),
    seed=st.integers(0, 2**32 - 1),
    fraction=st.floats(0.05, 1.0),
)
def test_tail_and_head_add_up_to_the_whole_run(steps, seed, fraction):
    t = np.concatenate([[0.0], np.cumsum(steps)])
    e1 = np.random.default_rng(seed).standard_normal(t.size)
    whole = metrics(_traj(t, e1), tail_fraction=1.0)
    assert whole.rms_e1_tail == pytest.approx(whole.rms_e1, rel=ROUNDING_RTOL)
    assert whole.max_abs_e1_tail == whole.max_abs_e1
    part = metrics(_traj(t, e1), tail_fraction=fraction)
    # the tail's share of ISE cannot exceed the whole, and its max is one of |e1|'s values
    # or an interpolated value between two of them
    window = fraction * t[-1]
    assert part.rms_e1_tail**2 * window <= whole.ise * (1 + ROUNDING_RTOL) + 1e-300
    assert part.max_abs_e1_tail <= whole.max_abs_e1
