"""A batch of runs as one table: :func:`batch_frame` (pandas) and :func:`batch_dataset` (xarray)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ._final import METRIC_NAMES, RunSummary
from ._trajectory import Trajectory, TrajectoryError

if TYPE_CHECKING:
    import pandas as pd
    import xarray as xr

__all__ = ["batch_dataset", "batch_frame"]


def _checked(runs: Sequence[Trajectory]) -> list[Trajectory]:
    runs = list(runs)
    if not runs or not all(isinstance(r, Trajectory) for r in runs):
        raise TrajectoryError(
            "expected a non-empty sequence of Trajectory (simulate_batch's result)"
        )
    first = runs[0]
    for r in runs[1:]:
        if (r.state_names, r.controller_names, r.output_names) != (
            first.state_names,
            first.controller_names,
            first.output_names,
        ):
            raise TrajectoryError(
                f"runs {first.label!r} and {r.label!r} have different states or outputs; "
                "a table needs runs of one closed loop"
            )
    return runs


def _final(values: np.ndarray) -> np.ndarray:
    """The last row reached (NaN where a run kept no sample)."""
    if values.shape[0] == 0:
        return np.full(values.shape[1:], np.nan)
    return np.asarray(values[-1], dtype=float)


def _estimate_names(run: Trajectory) -> tuple[str, ...]:
    """``phat:<parameter>`` as in ``Trajectory.to_pandas`` (``phat<i>`` otherwise)."""
    q = run.phat.shape[1]
    if len(run.parameter_names) == q:
        return tuple(f"phat:{name}" for name in run.parameter_names)
    return tuple(f"phat{i}" for i in range(q))


def _columns(run: Trajectory) -> dict[str, Any]:
    row: dict[str, Any] = {
        "label": run.label,
        "status": run.status.name,
        "reason": run.reason,
        "t_stop": float(run.t_stop),
        "complete": bool(run.ok),
        "nsteps": int(run.nsteps),
        "nfev": int(run.nfev),
    }
    groups = (
        (run.state_names, run.x),
        (_estimate_names(run), run.phat),
        (run.output_names, run.y),
    )
    for names, values in groups:
        for name, v in zip(names, _final(values), strict=True):
            row[f"{name} (final)"] = float(v)
    return row


def _summary_columns(run: RunSummary) -> dict[str, Any]:
    row: dict[str, Any] = {
        "label": run.label,
        "status": run.status.name,
        "reason": run.reason,
        "t_stop": float(run.t_stop),
        "complete": bool(run.ok),
        "nsteps": int(run.nsteps),
        "nfev": int(run.nfev),
    }
    q = run.phat.shape[0]
    phat_names = (
        tuple(f"phat:{n}" for n in run.parameter_names)
        if len(run.parameter_names) == q
        else tuple(f"phat{i}" for i in range(q))
    )
    for names, values in ((run.state_names, run.x), (phat_names, run.phat)):
        for name, v in zip(names, values, strict=True):
            row[f"{name} (final)"] = float(v)
    for name in METRIC_NAMES:
        value = run.metrics[name]
        row[name] = np.nan if value is None else value
    return row


def batch_frame(runs: Sequence[Trajectory] | Sequence[RunSummary]) -> pd.DataFrame:
    """One row per run: label, status, reason, t_stop, complete, steps, final values.

    Parameters
    ----------
    runs
        Runs of one closed loop, e.g. the result of ``simulate_batch``: Trajectories,
        or the RunSummary objects of ``SimOptions(output="final")``.

    Returns
    -------
    pandas.DataFrame
        Columns ``label``, ``status`` (the name), ``reason``, ``t_stop``,
        ``complete`` (the run reached t_final), ``nsteps``, ``nfev``, then
        ``"<name> (final)"`` for every plant state, estimate and output at the last
        grid point the run reached (NaN if it kept none). For RunSummary objects:
        the final plant states and estimates, then one column per in-loop metric
        (``rms_e1`` ... ``lyapunov_rise``, NaN where undefined).

    Raises
    ------
    TrajectoryError
        If ``runs`` is empty or mixes closed loops.

    Examples
    --------
    >>> import numpy as np
    >>> from adaptrack.sim import Status, Trajectory
    >>> t = np.linspace(0.0, 1.0, 3)
    >>> run = Trajectory(t=t, x=np.exp(-t)[:, None], c=np.empty((3, 0)), u=-np.exp(-t)[:, None],
    ...     y=np.exp(-t)[:, None], y_d=np.zeros((3, 1)), r=np.zeros((3, 1)), e=np.exp(-t)[:, None],
    ...     phat=np.empty((3, 0)), V=None, guard=np.ones(3), status=Status.OK, reason="",
    ...     t_stop=1.0, state_names=("x",), input_names=("u",), output_names=("y",),
    ...     controller_names=(), parameter_names=(), true_parameters=(), label="a",
    ...     plant="int", design="p")
    >>> frame = batch_frame([run])
    >>> frame.loc[0, "status"], round(float(frame.loc[0, "x (final)"]), 4)
    ('OK', 0.3679)
    """
    import pandas as pd

    items: list[Any] = list(runs)
    if items and all(isinstance(r, RunSummary) for r in items):
        return pd.DataFrame([_summary_columns(r) for r in items])
    return pd.DataFrame([_columns(r) for r in _checked(items)])


def batch_dataset(runs: Sequence[Trajectory]) -> xr.Dataset:
    """The table of :func:`batch_frame` as an xarray Dataset along the dimension ``run``.

    Parameters
    ----------
    runs
        Runs of one closed loop, e.g. the result of ``simulate_batch``.

    Returns
    -------
    xarray.Dataset
        Coordinate ``run`` (the labels); variables ``status``, ``reason``,
        ``t_stop``, ``complete``, ``nsteps``, ``nfev`` and ``x_final`` (run, state),
        ``phat_final`` (run, estimate), ``y_final`` (run, output).

    Raises
    ------
    TrajectoryError
        If ``runs`` is empty or mixes closed loops.

    Examples
    --------
    >>> import numpy as np
    >>> from adaptrack.sim import Status, Trajectory
    >>> t = np.linspace(0.0, 1.0, 3)
    >>> run = Trajectory(t=t, x=np.exp(-t)[:, None], c=np.empty((3, 0)), u=-np.exp(-t)[:, None],
    ...     y=np.exp(-t)[:, None], y_d=np.zeros((3, 1)), r=np.zeros((3, 1)), e=np.exp(-t)[:, None],
    ...     phat=np.empty((3, 0)), V=None, guard=np.ones(3), status=Status.OK, reason="",
    ...     t_stop=1.0, state_names=("x",), input_names=("u",), output_names=("y",),
    ...     controller_names=(), parameter_names=(), true_parameters=(), label="a",
    ...     plant="int", design="p")
    >>> ds = batch_dataset([run])
    >>> str(ds["status"].values[0]), ds["x_final"].dims
    ('OK', ('run', 'state'))
    """
    import xarray as xr

    runs = _checked(runs)
    first = runs[0]
    scalars = [_columns(r) for r in runs]
    data: dict[str, Any] = {
        key: ("run", np.array([row[key] for row in scalars]))
        for key in ("status", "reason", "t_stop", "complete", "nsteps", "nfev")
    }
    data["x_final"] = (("run", "state"), np.array([_final(r.x) for r in runs]))
    data["phat_final"] = (("run", "estimate"), np.array([_final(r.phat) for r in runs]))
    data["y_final"] = (("run", "output"), np.array([_final(r.y) for r in runs]))
    coords = {
        "run": [r.label for r in runs],
        "state": list(first.state_names),
        "estimate": list(_estimate_names(first)),
        "output": list(first.output_names),
    }
    return xr.Dataset(data, coords=coords)
