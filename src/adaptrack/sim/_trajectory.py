"""The result of one closed-loop run: labelled arrays plus the settings that made them."""

from __future__ import annotations

import enum
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._errors import AdaptrackError
from ..codegen import STATUS_CODES
from ._repr import TrajectoryViews

if TYPE_CHECKING:
    import pandas as pd
    import xarray as xr
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["Status", "Trajectory", "TrajectoryError"]


class TrajectoryError(AdaptrackError, ValueError):
    """A trajectory file is unreadable or foreign, or a view was asked for a signal
    the run does not have; the message names the file or lists what exists."""


class Status(enum.IntEnum):
    """How a run ended. Every non-OK status comes with a one-line reason.

    The values are the integrator's codes (``adaptrack.codegen.STATUS_CODES``);
    ``str(status)`` is the name.

    Examples
    --------
    >>> str(Status.SINGULAR), int(Status.SINGULAR)
    ('SINGULAR', 2)
    """

    OK = STATUS_CODES["OK"]
    #: the largest |x_i| or |phat_j| exceeded the bound: divergence
    STATE_BOUND = STATUS_CODES["STATE_BOUND"]
    #: |beta_hat| (or |det S_hat|) fell below the threshold or changed sign
    SINGULAR = STATUS_CODES["SINGULAR"]
    #: a NaN or inf appeared in the state, the control or the derivative
    NON_FINITE = STATUS_CODES["NON_FINITE"]
    #: the solver could not meet its tolerance (step below its minimum)
    STEP_TOO_SMALL = STATUS_CODES["STEP_TOO_SMALL"]
    #: the step budget was used up before the final time
    MAX_STEPS = STATUS_CODES["MAX_STEPS"]
    #: the state left the model's declared domain, or a user stop event happened
    EVENT = STATUS_CODES["EVENT"]
    #: the run was stopped from outside (Ctrl-C, or a progress hook asking it to stop)
    INTERRUPTED = STATUS_CODES["INTERRUPTED"]

    def __str__(self) -> str:
        return self.name

    @property
    def remedy(self) -> str:
        """What to try after a run that ended with this status (empty for OK)."""
        return {
            Status.OK: "",
            Status.STATE_BOUND: "the closed loop diverged; check gains, phat(0) and the reference",
            Status.SINGULAR: (
                "the estimated plant lost relative degree (beta_hat near 0); "
                "use parameter projection or another phat(0)"
            ),
            Status.NON_FINITE: "a NaN/inf appeared; the model is not defined at that state",
            Status.STEP_TOO_SMALL: (
                "the solver stalled; the loop is probably stiff (high gain): lower the gains "
                "or the adaptation gain, loosen rtol/atol, or sample the control (Ts > 0)"
            ),
            Status.MAX_STEPS: "raise max_steps or loosen the tolerances",
            Status.EVENT: "the run met a stop event or left the model's domain (see the reason)",
            Status.INTERRUPTED: "the run was stopped before t_final; run it again to finish it",
        }[self]


@dataclass(frozen=True, kw_only=True)
class Trajectory(TrajectoryViews):
    """One closed-loop run, on the output time grid (up to where it stopped).

    Attributes
    ----------
    t : (N,)
    x : (N, n) plant states           (names in ``state_names``)
    c : (N, nc) controller states     (names in ``controller_names``)
    u : (N, m) applied input (after saturation and hold)
    y : (N, ny) outputs h(x)
    y_d : (N, ny) desired outputs
    r : (N, nr) the reference vector (y_d and its derivatives)
    e : (N, ne) tracking error yhat - Y_d
    phat : (N, q) parameter estimates (q = 0 when the design is not adaptive)
    V : (N,) Lyapunov function, or None for non-adaptive designs
    guard : (N,) beta_hat or det S_hat
    status, reason : how the run ended
    t_stop : time at which it ended (the last grid point if OK)
    settings : everything that made the run (solver, Ts, saturation, x0, phat0, gains, p)
    state_names, input_names, output_names, controller_names : names of the columns
        of x, u, y and c
    parameter_names, true_parameters : the simulated plant's parameters and values
    label, plant, design : names for reports
    nfev, nsteps : solver work
    eta : (N, r) fast variable ``eta = z - theta`` (7.3.1)-(7.3.2) of a run of a
        reduced-order design on a full-order plant, or None (names in ``fast_names``;
        the fast states z themselves are the last r columns of x)
    fast_names : names of the fast states (the columns of eta)

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 1.0, 3)
    >>> run = Trajectory(t=t, x=np.exp(-t)[:, None], c=np.empty((3, 0)), u=-np.exp(-t)[:, None],
    ...     y=np.exp(-t)[:, None], y_d=np.zeros((3, 1)), r=np.zeros((3, 1)), e=np.exp(-t)[:, None],
    ...     phat=np.empty((3, 0)), V=None, guard=np.ones(3), status=Status.OK, reason="",
    ...     t_stop=1.0, state_names=("x",), input_names=("u",), output_names=("y",),
    ...     controller_names=(), parameter_names=(), true_parameters=())
    >>> run.ok, run.x.shape
    (True, (3, 1))
    """

    t: np.ndarray
    x: np.ndarray
    c: np.ndarray
    u: np.ndarray
    y: np.ndarray
    y_d: np.ndarray
    r: np.ndarray
    e: np.ndarray
    phat: np.ndarray
    V: np.ndarray | None
    guard: np.ndarray
    status: Status
    reason: str
    t_stop: float
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    controller_names: tuple[str, ...]
    parameter_names: tuple[str, ...]
    true_parameters: tuple[float, ...]
    label: str = ""
    plant: str = ""
    design: str = ""
    nfev: int = 0
    nsteps: int = 0
    settings: Mapping[str, Any] = field(default_factory=dict)
    eta: np.ndarray | None = None
    fast_names: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return self.status == Status.OK

    @property
    def e1(self) -> np.ndarray:
        """First tracking error e_1 = y - y_d (first output)."""
        return self.e[:, 0]

    # --- views and persistence (implemented in _io.py and _plot.py; pandas,
    # xarray and matplotlib are imported there lazily, only when called) ---

    def __eq__(self, other: object) -> bool:
        """Exact equality of every field: arrays by value and shape (NaN equals
        NaN), settings through their JSON form (an array setting equals the list
        a loaded file gives back)."""
        if not isinstance(other, Trajectory):
            return NotImplemented
        from ._io import jsonable

        for name in self.__dataclass_fields__:
            a, b = getattr(self, name), getattr(other, name)
            if name == "settings":
                if jsonable(a) != jsonable(b):
                    return False
            elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                if a is None or b is None:
                    return False
                a, b = np.asarray(a), np.asarray(b)
                if a.shape != b.shape or not np.array_equal(a, b, equal_nan=True):
                    return False
            elif a != b:
                return False
        return True

    def to_pandas(self) -> pd.DataFrame:
        """The run as a DataFrame indexed by time ``t``, one column per signal.

        Columns are ``"<array>:<name>"``: ``x:<state>``, ``c:<controller state>``,
        ``u:<input>``, ``y:<output>``, ``y_d:<output>``, ``r:r1..``, ``e:e1..``,
        ``phat:<parameter>``, ``p_true:<parameter>`` (the simulated plant's value of
        each estimated parameter at every time: the constant true value, or p(t) under
        ``SimOptions.parameter_drift``; absent when the run has no estimates), then
        ``V`` (absent when None) and ``guard``. Where
        a names tuple does not label every column, ``<stem>1, <stem>2, ...``
        are used. ``df.attrs`` holds status (name), reason, t_stop, label,
        plant, design, nfev, nsteps, true_parameters, names and settings.

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> df = traj.to_pandas()  # doctest: +SKIP
        >>> df["e:e1"].abs().max()  # doctest: +SKIP
        """
        from ._io import to_pandas

        return to_pandas(self)

    def to_xarray(self) -> xr.Dataset:
        """The run as an xarray Dataset with labelled dimensions.

        Dimensions ``time, state, input, output, controller, parameter, error,
        reference`` with the names as coordinates (``e1..``, ``r1..`` for the
        error and reference vectors); variables ``x, c, u, y, y_d, r, e, phat,
        V`` (absent when None) and ``guard``. Attributes: status (name), reason,
        t_stop, label, plant, design, nfev, nsteps, ``true_parameters``,
        ``names`` and ``settings`` as JSON strings, ``adaptrack_version``,
        ``numpy_version``, ``sympy_version``, ``format`` and ``format_version``.

        Returns
        -------
        xarray.Dataset
        """
        from ._io import to_xarray

        return to_xarray(self)

    def save(self, path: str | PathLike[str]) -> Path:
        """Write the run to a NetCDF3 file (xarray, ``engine="scipy"``).

        Settings are stored as JSON: arrays and tuples come back as lists,
        NumPy scalars as Python numbers, values JSON cannot hold as their repr.
        Zero-width arrays and a missing V are left out of the file and rebuilt
        on :meth:`load`.

        Parameters
        ----------
        path : str or path-like
            Target file, conventionally ``*.nc``; overwritten if it exists.

        Returns
        -------
        pathlib.Path
            The path written.
        """
        from ._io import save

        return save(self, path)

    @classmethod
    def load(cls, path: str | PathLike[str]) -> Trajectory:
        """Read a file written by :meth:`save`; the result equals the saved run.

        Parameters
        ----------
        path : str or path-like

        Returns
        -------
        Trajectory

        Raises
        ------
        TrajectoryError
            When the file is missing, not NetCDF, or not a trajectory file.
        """
        from ._io import load

        return load(path)

    def plot(
        self,
        signals: Sequence[str] = ("e1", "u", "phat"),
        ax: Axes | Sequence[Axes] | None = None,
    ) -> Figure:
        """Plot signals against time, one axis per signal.

        The figure is a ``matplotlib.figure.Figure`` made without pyplot: no
        window opens and nothing global is touched; save it with
        ``fig.savefig`` (rendered by Agg), or show it in a notebook by returning
        it. To draw into a pyplot window, pass its axes:
        ``fig, axs = plt.subplots(3); traj.plot(ax=axs); plt.show()``.

        Parameters
        ----------
        signals : sequence of str, default ("e1", "u", "phat")
            Groups ``x``, ``c``, ``u``, ``y`` (with y_d dashed), ``y_d``, ``r``,
            ``e``, ``phat`` (with the true values dotted), ``V``, ``guard``;
            single errors ``e1``, ``e2``, ...; or single columns ``"x:x1"``,
            ``"u:tau"``. A group this run does not have (phat of a
            non-adaptive design) gets an axis with a note.
        ax : Axes or sequence of Axes, optional
            Axes to draw into, one per signal; a new figure when None.

        Returns
        -------
        matplotlib.figure.Figure
            The title carries the label and, when the run did not end OK, the
            status, stop time and reason; a red dashed line marks ``t_stop``.

        Raises
        ------
        TrajectoryError
            For an unknown signal (the message lists the known ones) or a
            number of axes that does not match the signals.
        """
        from ._plot import plot

        return plot(self, signals, ax)
