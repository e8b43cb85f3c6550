r"""Seeded, band-limited measurement noise: :class:`MeasurementNoise`.

The controller sees ``x + n(t)`` (``SimOptions(noise=...)``); the plant evolves with the
true x. Each entry is a seeded sum of K cosines at the harmonics of ``bandwidth / K``::

    n_i(t) = std_i sqrt(2 / K) sum_{k=1..K} cos(2 pi f_k t + phi_ik),   f_k = k bandwidth / K

with phases ``phi_ik`` drawn uniformly from [0, 2 pi) by ``numpy.random.default_rng(seed)``
(state by state, in the order of the plant's states). Why a sum of sinusoids and not a
piecewise-constant sequence: the integrators take adaptive steps, so the right-hand side
must be a deterministic, smooth function of t; a sequence held over periods has a jump at
every period, where the step control rejects steps and shrinks to the jump (and a table
lookup would have to enter the compiled step loop). The sum is smooth, costs K cosines
per evaluation, and is written into the control law's expressions before code
generation, like the disturbance w(t).

Statistics: the cosines are orthogonal over the common period ``T = K / bandwidth``, so
over every window of that length (and of any whole number of them) the mean of n_i is 0
and its RMS is exactly ``std_i``; its power lies in (0, bandwidth] Hz, equally spread over
the K lines. Entries of different states are independent draws; the same seed gives the
same noise, different seeds different phases.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp

from ._options import SimulationOptionsError

__all__ = ["MAX_NOISE_COMPONENTS", "MeasurementNoise"]

#: most cosines per state (each costs one cos per right-hand-side evaluation)
MAX_NOISE_COMPONENTS = 1000


@dataclass(frozen=True, kw_only=True)
class MeasurementNoise:
    """Band-limited noise added to the state the controller measures (module docstring).

    Parameters
    ----------
    std
        RMS of the noise: one number for every state, or ``{state name: value}`` (states
        not named get none). Values >= 0.
    bandwidth
        Highest frequency in Hz (> 0); the lines are at ``k bandwidth / components``.
    seed
        Seed of the phases (an integer >= 0).
    components
        Number of cosines K per state (1 to :data:`MAX_NOISE_COMPONENTS`); the noise
        repeats with period ``components / bandwidth``.

    Raises
    ------
    SimulationOptionsError
        Listing every invalid field.

    Examples
    --------
    >>> noise = MeasurementNoise(std=0.1, bandwidth=10.0, seed=3, components=20)
    >>> t = np.linspace(0.0, noise.period, 4001)[:-1]
    >>> n = noise.evaluate(["x1"], t)[:, 0]
    >>> round(float(np.sqrt(np.mean(n**2))), 12), abs(float(np.mean(n))) < 1e-12
    (0.1, True)
    """

    std: float | Mapping[str, float]
    bandwidth: float
    seed: int
    components: int = 32

    def __post_init__(self) -> None:
        problems: list[str] = []
        std: Any = self.std
        values: list[float]
        if isinstance(std, Mapping):
            try:
                std = tuple(sorted((str(k), float(v)) for k, v in std.items()))
            except (TypeError, ValueError):
                problems.append(f"std must map state names to numbers; got {self.std!r}")
                std = ()
            values = [v for _, v in std]
        else:
            try:
                std = float(std)
            except (TypeError, ValueError):
                problems.append(f"std must be a number or {{state: number}}; got {self.std!r}")
                std = 0.0
            values = [std]
        if any(not (math.isfinite(v) and v >= 0) for v in values):
            problems.append(f"std must be finite and >= 0; got {self.std!r}")
        try:
            bandwidth = float(self.bandwidth)
        except (TypeError, ValueError):
            bandwidth = math.nan
        if not (math.isfinite(bandwidth) and bandwidth > 0):
            problems.append(f"bandwidth must be a finite number > 0 (Hz); got {self.bandwidth!r}")
        for name, low, high in (("seed", 0, 2**63 - 1), ("components", 1, MAX_NOISE_COMPONENTS)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer):
                problems.append(f"{name} must be an integer; got {value!r}")
            elif not low <= value <= high:
                problems.append(f"{name} must be in [{low}, {high}]; got {value!r}")
        if problems:
            raise SimulationOptionsError("invalid MeasurementNoise: " + "; ".join(problems))
        object.__setattr__(self, "std", std)
        object.__setattr__(self, "bandwidth", bandwidth)
        object.__setattr__(self, "seed", int(self.seed))
        object.__setattr__(self, "components", int(self.components))

    @property
    def period(self) -> float:
        """``components / bandwidth``: the noise repeats with this period."""
        return self.components / self.bandwidth

    def levels(self, states: Sequence[Any]) -> np.ndarray:
        """The RMS of each state's noise, in the order of ``states`` (names or symbols)."""
        names = [str(s) for s in states]
        spec: Any = self.std
        if isinstance(spec, tuple):
            given = dict(spec)
            unknown = sorted(set(given) - set(names))
            if unknown:
                raise SimulationOptionsError(
                    f"noise std names {', '.join(unknown)}, not states of the plant "
                    f"({', '.join(names)})"
                )
            return np.array([given.get(n, 0.0) for n in names])
        return np.full(len(names), float(spec))

    def _lines(self, n_states: int) -> tuple[np.ndarray, np.ndarray]:
        """Angular frequencies (K,) and phases (n, K), from the seed."""
        K = self.components
        omega = 2.0 * np.pi * self.bandwidth * np.arange(1, K + 1) / K
        phases = np.random.default_rng(self.seed).uniform(0.0, 2.0 * np.pi, size=(n_states, K))
        return omega, phases

    def evaluate(self, states: Sequence[Any], t: Any) -> np.ndarray:
        """``n(t)`` at the times ``t``: an array (len(t), len(states)).

        Parameters
        ----------
        states
            The plant's states (names or symbols), in order.
        t
            Times (a number or an array).

        Returns
        -------
        numpy.ndarray
        """
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        levels = self.levels(states)
        omega, phases = self._lines(len(levels))
        scale = levels * math.sqrt(2.0 / self.components)
        out = np.empty((tt.size, len(levels)))
        for i in range(len(levels)):
            out[:, i] = scale[i] * np.cos(np.outer(tt, omega) + phases[i]).sum(axis=1)
        return out

    def expressions(self, states: Sequence[Any], time: sp.Symbol) -> tuple[sp.Expr, ...]:
        """``n_i(t)`` as SymPy expressions in ``time`` (0 for a state without noise)."""
        levels = self.levels(states)
        omega, phases = self._lines(len(levels))
        scale = levels * math.sqrt(2.0 / self.components)
        out = []
        for i, level in enumerate(levels):
            if level == 0:
                out.append(sp.Integer(0))
                continue
            terms = [
                sp.cos(sp.Float(float(w)) * time + sp.Float(float(ph)))
                for w, ph in zip(omega, phases[i], strict=True)
            ]
            out.append(sp.Float(float(scale[i])) * sp.Add(*terms))
        return tuple(out)

    def as_dict(self) -> dict[str, Any]:
        """The settings as plain values (for manifests)."""
        spec: Any = self.std
        std = dict(spec) if isinstance(spec, tuple) else spec
        return {
            "std": std,
            "bandwidth": self.bandwidth,
            "seed": self.seed,
            "components": self.components,
        }
