"""Your own plant from a model file: analyse it, design Algorithm I, simulate, export.

Run: ``python docs/examples/gallery/own_plant.py [--quick] [OUT_DIR]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import sympy as sp

from adaptrack import analyze, load_model, mrac, simulate
from adaptrack.analysis import lyapunov_check
from adaptrack.export import export_controller

HERE = Path(__file__).parent


def main(quick: bool = False, out: Path | None = None) -> dict:
    plant = load_model(HERE / "pendulum.toml")
    analysis = analyze(plant)
    print(analysis.to_text())
    # error poles at -4 (s^2 + 8 s + 16), Gamma = 0.1 I (adaptation gain 10, as in
    # Example 3.8.1), P1(0) = I, estimates (5, 1) against the true (9.81, 0.5)
    design = mrac(plant, poles=[-4.0, -4.0], Gamma=0.1, P0=1.0, phat0=[5.0, 1.0])
    t = sp.Symbol("t", real=True)
    y_d = 0.5 * sp.sin(t)
    reference = sp.ImmutableMatrix([sp.diff(y_d, t, k) for k in range(3)])
    run = simulate(
        design,
        reference=reference,
        t_final=2.0 if quick else 20.0,
        x0=[0.0, 0.0],
        backend="numpy" if quick else "numba",
        label="pendulum, Algorithm I",
    )
    check = lyapunov_check(run, design=design)
    print(f"{run.status}: |e1(end)| = {abs(run.e1[-1]):.3g}, V non-increasing: {check.ok}")
    print("final estimates", dict(zip(run.parameter_names, run.phat[-1], strict=True)))
    if out is not None:
        files = export_controller(design, lang="c", ts=1e-3, name="pendulum").write(out)
        print("controller written to", ", ".join(str(f) for f in files))
    return {"analysis": analysis, "design": design, "run": run, "lyapunov": check}


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--quick"]
    main(quick="--quick" in sys.argv, out=Path(args[0]) if args else None)
