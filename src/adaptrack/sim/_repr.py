"""What a :class:`~adaptrack.sim.Trajectory` shows in a notebook, and its table files.

:class:`TrajectoryViews` is a mixin of Trajectory: ``_repr_html_`` (status, a few
numbers and a small inline SVG figure of e1 and u, drawn by :meth:`Trajectory.plot`,
so matplotlib is loaded only when a notebook asks for the display) and the Parquet
and CSV writers of ``_io.py``.
"""

from __future__ import annotations

import html
import io
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["TrajectoryViews", "summary_rows"]

#: size of the inline figure (inches at 72 dpi in the SVG)
_FIGURE_INCHES = (6.4, 3.6)
_STATUS_COLOUR = {"OK": "#1a7f37"}


def _fmt(value: float | None) -> str:
    if value is None or not np.isfinite(value):
        return "undefined"
    return f"{value:.4g}"


def summary_rows(traj: Any) -> list[tuple[str, str]]:
    """``(quantity, value)`` rows of the display: how the run ended and its sizes.

    Parameters
    ----------
    traj
        A :class:`~adaptrack.sim.Trajectory`.
    """
    t = np.asarray(traj.t, dtype=float)
    e1 = np.asarray(traj.e, dtype=float)[:, 0] if traj.e.shape[1] else np.empty(0)
    u = np.asarray(traj.u, dtype=float)
    ok = np.isfinite(e1)
    rows = [
        ("status", f"{traj.status.name}" + (f": {traj.reason}" if traj.reason else "")),
        ("time", f"0 to {_fmt(float(traj.t_stop))} ({t.size} points)"),
    ]
    if e1.size and ok.any():
        rows.append(("max |e1|", _fmt(float(np.max(np.abs(e1[ok]))))))
        rows.append(("|e1| at the end", _fmt(float(abs(e1[ok][-1])))))
        rows.append(("RMS e1 (grid points)", _fmt(float(np.sqrt(np.mean(e1[ok] ** 2))))))
    if u.size and np.isfinite(u).any():
        rows.append(("max |u|", _fmt(float(np.nanmax(np.abs(u))))))
    if traj.phat.shape[1]:
        last = np.asarray(traj.phat, dtype=float)[-1]
        rows.append(
            (
                "final phat (true p)",
                ", ".join(
                    f"{n} = {_fmt(float(v))} ({_fmt(float(p))})"
                    for n, v, p in zip(
                        traj.parameter_names, last, traj.true_parameters, strict=False
                    )
                ),
            )
        )
    if traj.V is not None and len(traj.V):
        rows.append(("V(0), V(end)", f"{_fmt(float(traj.V[0]))}, {_fmt(float(traj.V[-1]))}"))
    rows.append(("solver", f"{int(traj.nsteps)} steps, {int(traj.nfev)} evaluations"))
    return rows


class TrajectoryViews:
    """Notebook display and table files of a Trajectory (see the module docstring)."""

    def _repr_html_(self) -> str:
        traj: Any = self
        title = traj.label or " / ".join(s for s in (traj.plant, traj.design) if s) or "run"
        colour = _STATUS_COLOUR.get(traj.status.name, "#cf222e")
        cells = "".join(
            f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
            f"<td style='text-align:left'>{html.escape(v)}</td></tr>"
            for k, v in summary_rows(traj)
        )
        figure = self._svg_figure()
        return (
            f"<div class='adaptrack-trajectory'><strong>{html.escape(title)}</strong> "
            f"<span style='color:{colour}'>{html.escape(traj.status.name)}</span>"
            f"<table>{cells}</table>{figure}</div>"
        )

    def _svg_figure(self) -> str:
        traj: Any = self
        if traj.t.size < 2:
            return ""
        try:
            fig = traj.plot(("e1", "u") if traj.e.shape[1] else ("x", "u"))
        except ImportError:  # matplotlib missing: the table alone
            return ""
        fig.set_size_inches(*_FIGURE_INCHES)
        buf = io.StringIO()
        fig.savefig(buf, format="svg", bbox_inches="tight")
        text = buf.getvalue()
        return text[text.index("<svg") :]

    def to_parquet(self, path: str | PathLike[str]) -> Path:
        """Write the run's table (:meth:`to_pandas`) to a Parquet file (pyarrow).

        Columns and index as :meth:`to_pandas`; the metadata (status, reason, names,
        settings, versions) is one JSON text under the schema key ``b"adaptrack"``.

        Parameters
        ----------
        path : str or path-like
            Target file, conventionally ``*.parquet``; overwritten if it exists.

        Returns
        -------
        pathlib.Path
            The path written.
        """
        from ._io import to_parquet

        return to_parquet(self, path)  # type: ignore[arg-type]

    def to_csv(self, path: str | PathLike[str]) -> Path:
        """Write the run's table (:meth:`to_pandas`) to a CSV file.

        One header row (``t`` and the column names of :meth:`to_pandas`), one row per
        time point, floats that read back exactly. CSV carries no metadata: keep the
        NetCDF (:meth:`save`) or Parquet file for that.

        Parameters
        ----------
        path : str or path-like
            Target file, conventionally ``*.csv``; overwritten if it exists.

        Returns
        -------
        pathlib.Path
            The path written.
        """
        from ._io import to_csv

        return to_csv(self, path)  # type: ignore[arg-type]
