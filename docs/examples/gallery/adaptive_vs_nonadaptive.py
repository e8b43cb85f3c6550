"""Algorithm I against the non-adaptive law with the same wrong estimates.

Both laws start from phat = (5, 1) on the pendulum of ``pendulum.toml`` (true
a = 9.81, b = 0.5); the adaptive one corrects its estimates, the other keeps them.
Run: ``python docs/examples/gallery/adaptive_vs_nonadaptive.py [--quick] [OUT_DIR]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import sympy as sp

from adaptrack import load_model, mrac, nonadaptive, simulate

HERE = Path(__file__).parent


def tail_rms(run, fraction: float = 0.2) -> float:
    """RMS of e1 over the last ``fraction`` of the grid."""
    e1 = run.e1[int(len(run.e1) * (1 - fraction)) :]
    return float(np.sqrt(np.mean(e1**2)))


def main(quick: bool = False, out: Path | None = None) -> dict:
    plant = load_model(HERE / "pendulum.toml")
    wrong = [5.0, 1.0]
    designs = {
        "Algorithm I": mrac(plant, poles=[-4.0, -4.0], Gamma=0.1, P0=1.0, phat0=wrong),
        "non-adaptive": nonadaptive(plant, poles=[-4.0, -4.0], phat=wrong),
    }
    t = sp.Symbol("t", real=True)
    y_d = 0.5 * sp.sin(t)
    reference = sp.ImmutableMatrix([sp.diff(y_d, t, k) for k in range(3)])
    runs = {
        label: simulate(
            design,
            reference=reference,
            t_final=4.0 if quick else 20.0,
            x0=[0.0, 0.0],
            backend="numpy" if quick else "numba",
            label=label,
        )
        for label, design in designs.items()
    }
    for label, run in runs.items():
        print(f"{label:14s} {run.status}  tail RMS e1 = {tail_rms(run):.3g}")
    if out is not None:
        first, second = runs.values()
        fig = first.plot(("e1", "u"))
        second.plot(("e1", "u"), ax=fig.axes)  # overlay into the same axes
        fig.savefig(Path(out) / "adaptive_vs_nonadaptive.png", dpi=100)
    return runs


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--quick"]
    main(quick="--quick" in sys.argv, out=Path(args[0]) if args else None)
