"""A Design as a self-contained controller for deployment: :func:`export_controller`."""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from .._version import __version__
from ._languages import METHODS, Layout, c_files, python_file
from ._lower import ExportError, design_functions

if TYPE_CHECKING:
    from ..synthesis import Design

__all__ = ["LANGUAGES", "ExportedController", "export_controller"]

#: the languages of :func:`export_controller`
LANGUAGES = ("c", "python")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


@dataclass(frozen=True, kw_only=True)
class ExportedController:
    """The generated files of one exported controller.

    Attributes
    ----------
    name
        The C prefix / Python module name.
    lang
        ``"c"`` or ``"python"``.
    method
        The fixed-step method of ``step`` (a key of ``METHODS``) and its ``order``.
    order
        The order of ``method``.
    files
        ``{file name: text}``: ``<name>.h`` and ``<name>.c``, or ``<name>.py``.
    """

    name: str
    lang: str
    method: str
    order: int
    files: Mapping[str, str] = field(repr=False)

    def write(self, out_dir: str | os.PathLike[str]) -> list[Path]:
        """Write the files into ``out_dir`` (created if missing); returns their paths.

        Parameters
        ----------
        out_dir
            The folder.
        """
        folder = Path(out_dir)
        folder.mkdir(parents=True, exist_ok=True)
        paths = []
        for fname, text in self.files.items():
            path = folder / fname
            path.write_text(text, encoding="utf-8")
            paths.append(path)
        return paths


def _floats(values: Sequence[float] | None, default: Sequence[float], what: str) -> tuple:
    vals = tuple(default if values is None else values)
    if len(vals) != len(default):
        raise ExportError(f"{what} needs {len(default)} values; got {len(vals)}")
    out = []
    for v in vals:
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ExportError(f"{what} must be numbers; got {v!r}") from None
        if not math.isfinite(f):
            raise ExportError(f"{what} must be finite; got {v!r}")
        out.append(f)
    return tuple(out)


def export_controller(
    design: Design,
    *,
    lang: str = "c",
    method: str = "rk4",
    ts: float | None = None,
    name: str | None = None,
    c0: Sequence[float] | None = None,
    gains: Sequence[float] | None = None,
    source: str = "",
) -> ExportedController:
    """Generate a controller a user can drop into firmware (C99) or a script (Python).

    The files (``docs/export.md``) hold the control law ``u(x, c, r, d)`` ((3.3.11),
    (3.5.1)) and the controller's state derivative ``c'(x, c, u, r, d)`` (the adaptive
    law, P1, filters) of the Design, as straight-line code after common-subexpression
    elimination, plus ``init`` and ``step(x, r, h) -> u``: u from the samples, then the
    controller state advanced over ``h`` by one step of ``method`` with x, r and u held.
    C: one header and one source, C99, no dynamic allocation, only ``<math.h>``.
    Python: one module that needs only NumPy.

    Parameters
    ----------
    design
        The controller (a :class:`~adaptrack.synthesis.Design`).
    lang
        ``"c"`` or ``"python"`` (:data:`LANGUAGES`).
    method
        ``"euler"`` (order 1), ``"heun"`` (order 2) or ``"rk4"`` (order 4, default).
    ts
        The sample period the controller is meant for (recorded as ``TS``; ``step``
        takes the step it is given). None: not recorded.
    name
        C prefix and Python module name (default ``<plant>_<method>``), an identifier.
    c0
        The controller's initial state (default ``design.controller_init``).
    gains
        The constants d (default ``design.gain_values``).
    source
        One line on where the design came from (a scenario and design label), for
        the header.

    Returns
    -------
    ExportedController
        The file texts; :meth:`ExportedController.write` puts them in a folder.

    Raises
    ------
    ExportError
        An unknown language or method, a name that is not an identifier, a ts that is
        not positive, wrong sizes of c0 or gains, or an expression using a symbol the
        controller does not have.

    Examples
    --------
    >>> from adaptrack import load_model, mrac
    >>> design = mrac(load_model("ex3_8_1"), gains=[-100, -50], Gamma=0.1, P0=1.0)
    >>> out = export_controller(design, lang="c", ts=0.001)
    >>> sorted(out.files), out.order
    (['ex3_8_1_mrac.c', 'ex3_8_1_mrac.h'], 4)
    """
    problems = []
    if lang not in LANGUAGES:
        problems.append(f"lang must be one of {', '.join(LANGUAGES)}; got {lang!r}")
    if method not in METHODS:
        problems.append(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    label = name if name is not None else f"{design.plant.name}_{design.method}"
    label = label if name is not None else re.sub(r"\W+", "_", label)
    if not _NAME.fullmatch(label):
        problems.append(f"name must be a C and Python identifier; got {label!r}")
    if ts is not None and not (isinstance(ts, int | float) and math.isfinite(ts) and ts > 0):
        problems.append(f"ts must be a positive number of seconds (or None); got {ts!r}")
    if problems:
        raise ExportError("; ".join(problems))
    c_init = _floats(c0, design.controller_init, "c0")
    d_init = _floats(gains, design.gain_values, "gains")
    control, rhs = design_functions(design)
    order, how = METHODS[method]
    names = {
        "x": tuple(str(s) for s in design.states),
        "c": tuple(str(s) for s in design.controller_states),
        "r": tuple(str(s) for s in design.reference_symbols),
        "u": tuple(str(s) for s in design.inputs),
        "d": tuple(str(s) for s in design.gain_symbols),
    }
    layout_lines = "\n".join(
        f"{k} = ({', '.join(v)})" if v else f"{k} = () (none)" for k, v in names.items()
    )
    header = (
        f"{label}: controller {design.method!r} for plant {design.plant.name!r}, exported by "
        f"adaptrack {__version__}{f' from {source}' if source else ''}. Generated: edit the "
        "design, not this file.\n\n"
        f"{' '.join(design.description.split())}\n\n"
        "Layout (arrays of doubles in this order): x the measured plant state; c the "
        "controller state (estimates phat, then P1 row-major, then filters); r the "
        "reference vector (y_d and its derivatives, output by output); u the inputs; d the "
        "design constants (gains, a0, Gamma^-1 entries):\n"
        f"{layout_lines}\n\n"
        f"step(x, r, h): u = u(x, c, r, d) from the samples; then c' = c'(x, c, u, r, d) is "
        f"integrated over h with x, r and u held, by one step of {how}. The sampled "
        "loop differs from continuous control by O(h) (the hold), whatever the order."
    )
    layout = Layout(
        name=label,
        header=header,
        x=names["x"],
        c=names["c"],
        r=names["r"],
        u=names["u"],
        d=names["d"],
        c0=c_init,
        d0=d_init,
        method=method,
        ts=None if ts is None else float(ts),
    )
    files = c_files(layout, control, rhs) if lang == "c" else python_file(layout, control, rhs)
    return ExportedController(name=label, lang=lang, method=method, order=order, files=files)
