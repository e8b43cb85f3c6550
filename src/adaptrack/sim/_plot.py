"""A quick-look figure of a Trajectory, or of several overlaid: one axis per signal.

:func:`plot` draws one run (``Trajectory.plot``) or overlays several (a sequence of
trajectories): then each run keeps one colour on every axis, the legend names the
runs, a run that stopped early is marked at its ``t_stop`` in its colour, and a note
such as "not adaptive" appears only on an axis where no run has anything to draw.

matplotlib is imported inside :func:`plot` only. The figure is built with the
object-oriented API (``matplotlib.figure.Figure``), not pyplot: no backend is
selected, no window opens, nothing is registered globally (so sweeps that plot
thousands of runs do not leak figures), and ``savefig`` renders with Agg.
"""

from __future__ import annotations

import re
import textwrap
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ._io import column_labels
from ._trajectory import Status, Trajectory, TrajectoryError

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["plot", "signal_names"]

# group key -> (array field, names field or None, stem of generated labels, axis label)
_GROUPS = {
    "x": ("x", "state_names", "x", "x"),
    "c": ("c", "controller_names", "c", "c"),
    "u": ("u", "input_names", "u", "u"),
    "y": ("y", "output_names", "y", "y, y_d"),
    "y_d": ("y_d", "output_names", "y", "y_d"),
    "r": ("r", None, "r", "r"),
    "e": ("e", None, "e", "e"),
    "phat": ("phat", "parameter_names", "p", "phat"),
}
_EMPTY_NOTE = {
    "phat": "no estimates (the design is not adaptive)",
    "V": "no Lyapunov function (the design is not adaptive)",
    "c": "no controller state (static controller)",
}
_EMPTY_OVERLAY_NOTE = {
    "phat": "no estimates (no run is adaptive)",
    "V": "no Lyapunov function (no run is adaptive)",
    "c": "no controller state (every controller is static)",
}


def _labels(traj: Trajectory, field: str, names_field: str | None, stem: str) -> list[str]:
    width = np.asarray(getattr(traj, field)).reshape(len(traj.t), -1).shape[1]
    return column_labels(getattr(traj, names_field) if names_field else None, width, stem)


def signal_names(traj: Trajectory) -> list[str]:
    """Every name :func:`plot` accepts for this run, in a stable order."""
    out = [*_GROUPS, "V", "guard"]
    out += [f"e{j + 1}" for j in range(np.asarray(traj.e).reshape(len(traj.t), -1).shape[1])]
    for key, (field, names_field, stem, _) in _GROUPS.items():
        out += [f"{key}:{label}" for label in _labels(traj, field, names_field, stem)]
    return out


def _lines(traj: Trajectory, signal: str) -> tuple[str, list[tuple[str, np.ndarray, dict]]]:
    """Axis label and ``(legend label, values, line style)`` for one signal name."""

    def cols(field: str) -> np.ndarray:
        return np.asarray(getattr(traj, field), dtype=float).reshape(len(traj.t), -1)

    if signal in ("V", "guard"):
        values = getattr(traj, signal)
        return signal, [] if values is None else [(signal, np.asarray(values, float), {})]
    if signal in _GROUPS:
        field, names_field, stem, axis_label = _GROUPS[signal]
        arr = cols(field)
        labels = _labels(traj, field, names_field, stem)
        lines: list[tuple[str, np.ndarray, dict]] = [
            (label, arr[:, j], {}) for j, label in enumerate(labels)
        ]
        if signal == "y":
            ref = cols("y_d")
            lines += [
                (f"{label} (desired)", ref[:, j], {"ls": "--"}) for j, label in enumerate(labels)
            ]
        if signal == "phat" and len(traj.true_parameters) == arr.shape[1]:
            lines += [
                (f"{label} (true)", np.full(len(traj.t), float(p)), {"ls": ":"})
                for label, p in zip(labels, traj.true_parameters, strict=True)
            ]
        return axis_label, lines
    match = re.fullmatch(r"e(\d+)", signal)
    if match and 1 <= int(match.group(1)) <= cols("e").shape[1]:
        j = int(match.group(1)) - 1
        return signal, [(signal, cols("e")[:, j], {})]
    key, sep, name = signal.partition(":")
    if sep and key in _GROUPS:
        field, names_field, stem, _ = _GROUPS[key]
        labels = _labels(traj, field, names_field, stem)
        if name in labels:
            return signal, [(signal, cols(field)[:, labels.index(name)], {})]
    raise TrajectoryError(
        f"unknown signal {signal!r}; this run has {', '.join(signal_names(traj))}"
    )


def _run_name(traj: Trajectory, i: int) -> str:
    return traj.label or " / ".join(s for s in (traj.plant, traj.design) if s) or f"run {i + 1}"


def _resolve(trajs: Sequence[Trajectory], signal: str) -> tuple[str, list[list]]:
    """Axis label and, per run, its lines; a run without the signal gets none (an
    unknown name for every run is an error)."""
    per: list[list] = []
    label, errors = None, []
    for traj in trajs:
        try:
            axis_label, lines = _lines(traj, signal)
        except TrajectoryError as exc:
            errors.append(exc)
            per.append([])
            continue
        label = label or axis_label
        per.append(lines)
    if label is None:
        raise errors[0]
    return label, per


def plot(
    traj: Trajectory | Sequence[Trajectory],
    signals: Sequence[str] = ("e1", "u", "phat"),
    ax: Axes | Sequence[Axes] | None = None,
) -> Figure:
    """Draw the signals of a run, or overlay several runs, one axis per signal.

    Parameters
    ----------
    traj : Trajectory or sequence of Trajectory
        One run (as :meth:`Trajectory.plot`), or several to overlay.
    signals : sequence of str, default ("e1", "u", "phat")
        As for :meth:`Trajectory.plot`.
    ax : Axes or sequence of Axes, optional
        One per signal; a new figure when None.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    TrajectoryError
        For a signal no run has, an empty list of runs or a number of axes that does
        not match the signals.
    """
    if isinstance(signals, str):
        signals = (signals,)
    signals = tuple(signals)
    if not signals:
        raise TrajectoryError("signals is empty; name at least one, e.g. ('e1', 'u')")
    if isinstance(traj, Trajectory):
        return _plot_one(traj, signals, ax)
    trajs = list(traj)
    if not trajs or not all(isinstance(t, Trajectory) for t in trajs):
        raise TrajectoryError(
            "plot takes a Trajectory or a non-empty sequence of Trajectory objects"
        )
    if len(trajs) == 1:
        return _plot_one(trajs[0], signals, ax)
    return _overlay(trajs, signals, ax)


def _new_axes(signals: tuple[str, ...], ax: Any) -> tuple[Figure, list[Any]]:
    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(7.0, 1.4 + 1.9 * len(signals)), layout="constrained")
        return fig, list(fig.subplots(len(signals), 1, sharex=True, squeeze=False)[:, 0])
    axes = [ax] if not isinstance(ax, Sequence | np.ndarray) else list(np.ravel(ax))
    if len(axes) != len(signals):
        raise TrajectoryError(
            f"got {len(axes)} axes for {len(signals)} signals {signals}; pass one "
            "Axes per signal, or ax=None for a new figure"
        )
    return _root_figure(axes[0]), axes


_LINESTYLES = ("-", "--", ":", "-.")
#: the gid of a "nothing to draw" note, so a later curve on the same axis removes it
_NOTE_GID = "adaptrack-empty-note"


def _overlay(trajs: list[Trajectory], signals: tuple[str, ...], ax: Any) -> Figure:
    resolved = [(s, *_resolve(trajs, s)) for s in signals]
    fig, axes = _new_axes(signals, ax)
    names = [_run_name(t, i) for i, t in enumerate(trajs)]
    for a, (signal, axis_label, per_run) in zip(axes, resolved, strict=True):
        for i, (traj, lines) in enumerate(zip(trajs, per_run, strict=True)):
            color = f"C{i % 10}"  # the run's colour, the same on every axis
            t = np.asarray(traj.t, dtype=float)
            for k, (label, values, style) in enumerate(lines):
                ls = style.get("ls", _LINESTYLES[k % len(_LINESTYLES)])
                text = names[i] if len(lines) == 1 else f"{names[i]}: {label}"
                a.plot(t, values, color=color, ls=ls, label=text)
            if lines and Status(traj.status) != Status.OK:
                a.axvline(float(traj.t_stop), color=color, ls="--", lw=0.8)
        if not any(per_run):
            note = _EMPTY_OVERLAY_NOTE.get(signal.partition(":")[0], "nothing to draw")
            a.text(0.5, 0.5, note, transform=a.transAxes, ha="center", va="center")
        else:
            a.legend(loc="best", fontsize="small")
        a.set_ylabel(axis_label)
        a.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t")
    stopped = [n for n, t in zip(names, trajs, strict=True) if Status(t.status) != Status.OK]
    title = f"{len(trajs)} runs" + (f"; stopped early: {', '.join(stopped)}" if stopped else "")
    axes[0].set_title(textwrap.fill(title, width=90))
    return fig


def _plot_one(traj: Trajectory, signals: tuple[str, ...], ax: Any) -> Figure:
    resolved = [(s, *_lines(traj, s)) for s in signals]

    fig, axes = _new_axes(signals, ax)

    t = np.asarray(traj.t, dtype=float)
    stopped = Status(traj.status) != Status.OK
    for a, (signal, axis_label, lines) in zip(axes, resolved, strict=True):
        if lines:  # drawing into given axes: an earlier run's "nothing here" note goes
            for text in [x for x in a.texts if x.get_gid() == _NOTE_GID]:
                text.remove()
        for label, values, style in lines:
            a.plot(t, values, label=label, **style)
        if not lines and not a.lines:  # no note over a curve another run drew there
            note = _EMPTY_NOTE.get(signal.partition(":")[0], "nothing to draw")
            a.text(0.5, 0.5, note, transform=a.transAxes, ha="center", va="center", gid=_NOTE_GID)
        elif lines and (len(lines) > 1 or lines[0][0] != axis_label):
            a.legend(loc="best", fontsize="small")
        if stopped:
            a.axvline(float(traj.t_stop), color="tab:red", ls="--", lw=0.8)
        a.set_ylabel(axis_label)
        a.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t")
    axes[0].set_title(_title(traj))
    return fig


def _title(traj: Trajectory) -> str:
    name = traj.label or " / ".join(s for s in (traj.plant, traj.design) if s)
    status = Status(traj.status)
    if status == Status.OK:
        return name
    stop = f"{status.name} at t = {float(traj.t_stop):.4g}"
    title = f"{name}: {stop}: {traj.reason}" if name else f"{stop}: {traj.reason}"
    return textwrap.fill(title, width=90)


def _root_figure(ax: Any) -> Figure:
    try:
        return ax.get_figure(root=True)
    except TypeError:  # matplotlib < 3.10 has no root argument (and no subfigure nesting)
        return ax.get_figure()
