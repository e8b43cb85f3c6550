"""Connective stability: the closed loop under structural perturbations (thesis §8.1, §8.3.3).

Each interconnection pair ``(i, j)`` gets a gain ``e_ij`` in ``[0, 1]`` (``e_ij = 0``: the
link is cut). For a separable bound (8.2.21)-(8.2.22), ``||e_ij E_ij|| <= xi_ij ||y_j||``
still holds, so the design of Theorem 8.2.1 keeps ``V' <= -2 alpha V`` for every such
perturbation. With few pairs every vertex of ``{0, 1}^m`` is run; otherwise gains are drawn
uniformly from ``[0, 1]^m`` with a recorded seed (the nominal all-ones system always runs).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from .._errors import ModelError
from ._closed_loop import closed_loop
from ._design import DecentralizedDesign
from ._simulate import DecentralizedRun, simulate_decentralized

__all__ = ["ConnectiveResult", "connective_stability"]


@dataclass(frozen=True, kw_only=True)
class ConnectiveResult:
    """The runs of a structural-perturbation study.

    Attributes
    ----------
    runs
        One :class:`DecentralizedRun` per gain vector (the nominal one first).
    enumerated
        True when every vertex of ``{0, 1}^m`` was run; False when the gains were sampled.
    seed
        Seed of the sampled gains (``None`` when enumerated).
    worst_lyapunov_rate, worst_fitted_rate
        The smallest rates over the runs (compare with ``alpha``).
    all_lyapunov_ok
        ``V' <= -2 alpha V`` held along every run.
    """

    runs: tuple[DecentralizedRun, ...]
    enumerated: bool
    seed: int | None
    worst_lyapunov_rate: float
    worst_fitted_rate: float
    all_lyapunov_ok: bool


def connective_stability(
    design: DecentralizedDesign,
    x0: np.ndarray,
    *,
    t_end: float = 10.0,
    enumerate_up_to: int = 6,
    samples: int = 32,
    seed: int = 0,
) -> ConnectiveResult:
    """Run the closed loop under structural perturbations ``e_ij`` in ``[0, 1]``.

    Parameters
    ----------
    design
        The decentralized design.
    x0
        Initial stacked state.
    t_end
        End time of every run.
    enumerate_up_to
        Enumerate all ``2^m`` vertices when the number of pairs ``m`` is at most this.
    samples
        Number of sampled gain vectors otherwise (besides the nominal one).
    seed
        Seed of the sampled gains.

    Examples
    --------
    >>> from adaptrack.decentralized import design_decentralized, load_system
    >>> d = design_decentralized(load_system("pair_sine"), alpha=1.0)
    >>> c = connective_stability(d, [0.5, 0.0, -0.5, 0.2], t_end=4.0)
    >>> len(c.runs), c.enumerated, c.all_lyapunov_ok, c.worst_lyapunov_rate >= 1.0
    (4, True, True, True)
    """
    if not isinstance(enumerate_up_to, int) or not isinstance(samples, int) or samples < 1:
        raise ModelError(
            f"enumerate_up_to and samples must be integers, samples >= 1; got "
            f"{enumerate_up_to!r}, {samples!r}"
        )
    loop = closed_loop(design)
    m = len(loop.pairs)
    nominal = np.ones(m)
    if m <= enumerate_up_to:
        vectors = [np.array(v, dtype=float) for v in itertools.product((1.0, 0.0), repeat=m)]
        used_seed = None
    else:
        rng = np.random.default_rng(seed)
        vectors = [nominal, *rng.uniform(0.0, 1.0, (samples, m))]
        used_seed = seed
    runs = tuple(
        simulate_decentralized(design, x0, t_end=t_end, gains=e, loop=loop) for e in vectors
    )
    return ConnectiveResult(
        runs=runs,
        enumerated=used_seed is None,
        seed=used_seed,
        worst_lyapunov_rate=min(r.lyapunov_rate for r in runs),
        worst_fitted_rate=float(np.nanmin([r.fitted_rate for r in runs])),
        all_lyapunov_ok=all(r.lyapunov_ok for r in runs),
    )
