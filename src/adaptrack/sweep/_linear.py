r"""The linearized stability limit in mu of a non-adaptive loop at each point of a sweep.

For a non-adaptive design on a full-order plant, the closed loop linearized at the
operating point (:func:`adaptrack.analysis.linearize_closed_loop`, the blocks of
(7.4.1)) is

.. math:: \dot{\xi} = A(\mu) \xi, \qquad
          A(\mu) = \begin{bmatrix} A_{11} & A_{12} \\ A_{21}/\mu & A_{22}/\mu \end{bmatrix},

and its limit is the smallest mu in the sweep's bracket at which the largest real
part of the eigenvalues of ``A(mu)`` reaches 0: found on a log grid of 200 values and
refined by Brent's method to a relative 1e-10. The design's estimates and constants
are those of the sweep point (``phat0.<p>`` sets the fixed estimate ``<p>_hat``,
``gains.<k>`` a constant); other targets are not allowed here.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ..scenarios import ScenarioError
from ._plan import grid_points
from ._runner import Runner
from ._spec import SweepSpec

__all__ = ["linearized_limits", "spectral_abscissa"]

_GRID = 200


def spectral_abscissa(A11: Any, A12: Any, A21: Any, A22: Any, mu: float) -> float:
    """The largest real part of the eigenvalues of ``A(mu)`` (module docstring).

    Parameters
    ----------
    A11, A12, A21, A22
        The blocks of (7.4.1).
    mu
        The small parameter (> 0).

    Returns
    -------
    float

    Examples
    --------
    Example 7.4.1 with a = 1 (x' = -x + z, mu z' = -z): eigenvalues -1 and -1/mu.

    >>> spectral_abscissa([[-1.0]], [[1.0]], [[0.0]], [[-1.0]], 0.5)
    -1.0
    """
    top = np.hstack([np.atleast_2d(A11), np.atleast_2d(A12)])
    bottom = np.hstack([np.atleast_2d(A21), np.atleast_2d(A22)]) / mu
    return float(np.max(np.linalg.eigvals(np.vstack([top, bottom])).real))


def _limit(loop: Any, lower: float, upper: float) -> float | None:
    """The first mu in [lower, upper] with a spectral abscissa >= 0 (0.0 when unstable
    at ``lower``; None when stable on the whole bracket)."""
    from scipy.optimize import brentq

    def g(mu: float) -> float:
        return spectral_abscissa(loop.A11, loop.A12, loop.A21, loop.A22, mu)

    grid = np.geomspace(lower, upper, _GRID)
    values = [g(m) for m in grid]
    if values[0] >= 0:
        return 0.0
    for k in range(1, len(grid)):
        m0, m1, v0, v1 = grid[k - 1], grid[k], values[k - 1], values[k]
        if v0 < 0 <= v1:
            return float(brentq(g, m0, m1, rtol=1e-10)) if v1 > 0 else float(m1)
    return None


def linearized_limits(runner: Runner, spec: SweepSpec) -> list[dict[str, Any]]:
    """The linearized limit of ``runner``'s (non-adaptive) design at every point of the axes.

    Parameters
    ----------
    runner
        The design's runner (its plant must have a fast subsystem).
    spec
        The sweep (its axes and the bracket of its bisection).

    Returns
    -------
    list of dict
        ``{"design", "point", <axis targets>, "critical"}`` per point; ``critical`` is
        0.0 when the loop is unstable at the lower end, None when stable on the bracket.

    Raises
    ------
    ScenarioError
        The design is adaptive, the plant has no fast subsystem, or an axis is not a
        ``phat0`` or ``gains`` target.
    """
    from ..analysis import linearize_closed_loop

    where = runner.scenario.path or runner.scenario.name
    if runner.adaptive or runner.plant.fast is None:
        raise ScenarioError(
            f"sweep.linearized: design {runner.label!r} must be non-adaptive and its plant "
            "must have a fast subsystem",
            source=where,
        )
    assert spec.bisection is not None
    names = [str(s) for s in runner.design.gain_symbols]
    out = []
    for i, point in enumerate(grid_points(spec) if spec.axes else [{}]):
        gains = list(runner.design.gain_values)
        for target, value in point.items():
            kind, _, name = target.partition(".")
            key = f"{name}_hat" if kind == "phat0" else name
            if kind not in ("phat0", "gains") or key not in names:
                raise ScenarioError(
                    f"sweep.linearized: axis {target!r} is not a fixed estimate or constant "
                    f"of design {runner.label!r}",
                    source=where,
                )
            gains[names.index(key)] = float(value)
        design = dataclasses.replace(runner.design, gain_values=tuple(gains))
        loop = linearize_closed_loop(runner.plant, design)
        mu = _limit(loop, spec.bisection.lower, spec.bisection.upper)
        out.append({"design": runner.label, "point": i, **point, "critical": mu})
    return out
