"""The bundled combined-robustness cases (§7.3-7.4) and how a target names a loop.

Each case is a bundled plant with a fast subsystem and the design whose closed
loop, linearized at the origin with the estimates at their true values
(:func:`~adaptrack.analysis.linearize_closed_loop`), is analysed
(``docs/robustness.md`` gives every choice):

``ex7_4_1``  Example 7.4.1 with a = 1: non-adaptive law, phat = a = 1, reduced
             pole -1. Then u = 0 and the loop is exactly (7.4.7).
``ex7_4_2``  the dc motor (7.4.9) with lambda = -p1 omega - p2 omega^3:
             non-adaptive law at the true (p1, p2) = (1, 0.1), reduced pole -4
             (twice as fast as the motor's own reduced pole -(1 + p1) = -2; the
             thesis gives no controller for this example).
``ex7_3_1``  Example 7.3.1: Algorithm I with the gains k1 = -20, k2 = -10 of the
             text (Gamma = 10, P1(0) = 10 I, phat(0) = 1.5, which do not enter
             the linearization), estimate frozen at the true p = 1.

Any other target is a model file (or bundled plant name) whose open loop, u = 0,
is analysed as (7.4.1) writes it.
"""

from __future__ import annotations

from pathlib import Path

from ..model import load_model
from ..synthesis import mrac, nonadaptive
from ._linearize import LinearizedLoop, linearize_closed_loop

__all__ = ["ROBUSTNESS_CASES", "robustness_loop"]

#: Names of the bundled cases of :func:`robustness_loop`.
ROBUSTNESS_CASES = ("ex7_4_1", "ex7_4_2", "ex7_3_1")


def robustness_loop(target: str | Path) -> LinearizedLoop:
    """The linearized loop that ``adaptrack robustness TARGET`` analyses.

    Parameters
    ----------
    target
        A name of :data:`ROBUSTNESS_CASES` (a bundled plant with its design, see
        the module docstring), or a model file path or other bundled plant
        name (its open loop, u = 0).

    Returns
    -------
    LinearizedLoop
        The blocks A11, A12, A21, A22 of (7.4.1) and what they describe.

    Raises
    ------
    ModelFileError
        No such file or bundled plant, or an invalid model file.
    AnalysisError
        The plant has no fast subsystem, or the origin is not an equilibrium.

    Examples
    --------
    >>> loop = robustness_loop("ex7_4_1")
    >>> [float(b[0, 0]) for b in (loop.A11, loop.A12, loop.A21, loop.A22)]
    [-1.0, 1.0, 0.0, -1.0]
    """
    name = str(target)
    if name == "ex7_4_1":
        plant = load_model(name)
        return linearize_closed_loop(plant, nonadaptive(plant, phat=[1.0], poles=[-1.0]))
    if name == "ex7_4_2":
        plant = load_model(name)
        return linearize_closed_loop(plant, nonadaptive(plant, phat=[1.0, 0.1], poles=[-4.0]))
    if name == "ex7_3_1":
        plant = load_model(name)
        design = mrac(plant, gains=[-20.0, -10.0], Gamma=10.0, P0=10.0, phat0=[1.5])
        return linearize_closed_loop(plant, design)
    return linearize_closed_loop(load_model(target))
