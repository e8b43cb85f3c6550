"""Trajectory views: pandas, xarray, NetCDF round trip, plot; heavy imports stay lazy."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from adaptrack.sim._trajectory import Status, Trajectory, TrajectoryError


def _traj(*, adaptive=True, status=Status.OK, reason="", settings=None):
    rng = np.random.default_rng(7)
    t = np.concatenate([np.linspace(0.0, 1.0, 11), [1.0], np.geomspace(1.1, 5.0, 9)])
    n = t.size
    q = 2 if adaptive else 0
    return Trajectory(
        t=t,
        x=rng.standard_normal((n, 2)),
        c=rng.standard_normal((n, q + 1)),
        u=rng.standard_normal((n, 1)),
        y=rng.standard_normal((n, 1)),
        y_d=np.sin(t)[:, None],
        r=np.column_stack([np.sin(t), np.cos(t), -np.sin(t)]),
        e=rng.standard_normal((n, 2)),
        phat=rng.standard_normal((n, q)),
        V=np.exp(-t) if adaptive else None,
        guard=1.0 + t,
        status=status,
        reason=reason,
        t_stop=float(t[-1]),
        state_names=("x1", "θ"),
        input_names=("tau",),
        output_names=("y",),
        controller_names=(*(f"phat{i + 1}" for i in range(q)), "filter"),
        parameter_names=("a", "b"),
        true_parameters=(1.5, -0.25),
        label="ex3.2.1 mrac",
        plant="ex3_2_1",
        design="mrac" if adaptive else "nonadaptive",
        nfev=1234,
        nsteps=456,
        settings=settings
        if settings is not None
        else {"rtol": 1e-8, "atol": 1e-10, "solver": "RK45", "x0": [0.1, 0.0], "Ts": None},
    )


@pytest.mark.parametrize("adaptive", [True, False])
def test_netcdf_round_trip_is_exact(tmp_path, adaptive):
    traj = _traj(adaptive=adaptive, status=Status.SINGULAR, reason="|β̂| < 1e-6 at t = 5")
    path = traj.save(tmp_path / "run.nc")
    back = Trajectory.load(path)
    assert back == traj
    for name in ("t", "x", "c", "u", "y", "y_d", "r", "e", "phat", "guard"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name), err_msg=name)
        assert getattr(back, name).shape == getattr(traj, name).shape
    if adaptive:
        np.testing.assert_array_equal(back.V, traj.V)
    else:
        assert back.V is None
    assert back.status is Status.SINGULAR and back.reason == traj.reason
    assert back.state_names == ("x1", "θ") and back.parameter_names == ("a", "b")
    assert back.true_parameters == (1.5, -0.25)
    assert dict(back.settings) == dict(traj.settings)
    assert (back.nfev, back.nsteps, back.label, back.t_stop) == (1234, 456, "ex3.2.1 mrac", 5.0)


def test_settings_round_trip_through_json(tmp_path):
    settings = {"gains": np.array([1.0, 2.0]), "k": np.float64(0.5), "flag": True, "reference": len}
    back = Trajectory.load(_traj(settings=settings).save(tmp_path / "s.nc"))
    assert back.settings == {
        "gains": [1.0, 2.0],
        "k": 0.5,
        "flag": True,
        "reference": "<built-in function len>",
    }
    assert back == _traj(settings=settings)  # equality compares the JSON form of settings


def test_equality_sees_a_changed_sample():
    a = _traj()
    x = a.x.copy()
    x[3, 1] += 1e-15
    b = Trajectory(**{**{f: getattr(a, f) for f in a.__dataclass_fields__}, "x": x})
    assert a == a and a != b


def test_load_refuses_a_foreign_file(tmp_path):
    import xarray as xr

    path = tmp_path / "other.nc"
    xr.Dataset({"v": ("k", np.arange(3.0))}).to_netcdf(path, engine="scipy")
    with pytest.raises(TrajectoryError, match="not an adaptrack trajectory"):
        Trajectory.load(path)
    with pytest.raises(TrajectoryError, match="no such file"):
        Trajectory.load(tmp_path / "missing.nc")
    (tmp_path / "junk.nc").write_text("not netcdf")
    with pytest.raises(TrajectoryError, match="not a readable NetCDF3 file"):
        Trajectory.load(tmp_path / "junk.nc")


def test_pandas_columns_and_attrs():
    traj = _traj()
    df = traj.to_pandas()
    assert df.index.name == "t"
    np.testing.assert_array_equal(df.index.to_numpy(), traj.t)
    assert list(df.columns) == [
        "x:x1", "x:θ", "c:phat1", "c:phat2", "c:filter", "u:tau", "y:y", "y_d:y",
        "r:r1", "r:r2", "r:r3", "e:e1", "e:e2", "phat:a", "phat:b", "p_true:a", "p_true:b",
        "V", "guard",
    ]  # fmt: skip
    np.testing.assert_array_equal(df["p_true:b"].to_numpy(), np.full(traj.t.size, -0.25))
    np.testing.assert_array_equal(df["phat:b"].to_numpy(), traj.phat[:, 1])
    np.testing.assert_array_equal(df["e:e1"].to_numpy(), traj.e1)
    assert df.attrs["status"] == "OK" and df.attrs["nfev"] == 1234
    assert df.attrs["settings"]["solver"] == "RK45"


def test_pandas_without_estimates_or_v():
    df = _traj(adaptive=False).to_pandas()
    assert "V" not in df.columns and not any(c.startswith("phat:") for c in df.columns)


def test_xarray_dims_coords_and_attrs():
    import json

    ds = _traj().to_xarray()
    assert dict(ds.sizes) == {
        "time": 21,
        "state": 2,
        "controller": 3,
        "input": 1,
        "output": 1,
        "reference": 3,
        "error": 2,
        "parameter": 2,
    }
    assert list(ds["state"].values) == ["x1", "θ"]
    assert list(ds["parameter"].values) == ["a", "b"]
    assert ds["x"].dims == ("time", "state")
    for key in (
        "status",
        "reason",
        "t_stop",
        "label",
        "plant",
        "design",
        "nfev",
        "nsteps",
        "adaptrack_version",
        "numpy_version",
        "sympy_version",
    ):
        assert key in ds.attrs, key
    assert json.loads(ds.attrs["settings"])["x0"] == [0.1, 0.0]


def test_plot_returns_a_figure_with_one_axis_per_signal(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = _traj().plot()
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    assert [a.get_ylabel() for a in fig.axes] == ["e1", "u", "phat"]
    assert fig.axes[0].get_title() == "ex3.2.1 mrac"
    fig.savefig(tmp_path / "run.png")

    stopped = _traj(status=Status.STATE_BOUND, reason="||x|| > 1e6").plot(("x", "y", "V"))
    assert len(stopped.axes) == 3
    assert "STATE_BOUND" in stopped.axes[0].get_title()
    assert "||x|| > 1e6" in stopped.axes[0].get_title()


def test_plot_of_a_non_adaptive_run_and_into_given_axes():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure()
    axes = fig.subplots(2)
    assert _traj(adaptive=False).plot(("phat", "x:θ"), ax=axes) is fig
    with pytest.raises(TrajectoryError, match="got 2 axes for 1 signals"):
        _traj().plot(("e1",), ax=axes)
    with pytest.raises(TrajectoryError, match=r"unknown signal 'z'.*e1"):
        _traj().plot(("z",))


def test_heavy_libraries_load_lazily():
    code = (
        "import sys, adaptrack, adaptrack.sim._trajectory, adaptrack.analysis; "
        "print(sorted(m for m in ('matplotlib', 'pandas', 'xarray') if m in sys.modules))"
    )
    import adaptrack

    src = str(Path(adaptrack.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env
    )
    assert out.stdout.strip() == "[]"
