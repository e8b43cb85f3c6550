"""The rho-mu plane of the dc motor (7.4.9) under a non-adaptive law, as a figure.

The loop with its unmodelled fast dynamics is linearized at the origin
(:func:`adaptrack.analysis.robustness_loop`) and its combined stability
robustness computed (section 7.4: rho0, mu_b, mu_c, J_b, J_c). Run:
``python docs/examples/gallery/robustness.py [OUT_DIR]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from adaptrack.analysis import combined_robustness, robustness_loop


def main(quick: bool = False, out: Path | None = None):
    loop = robustness_loop("ex7_4_2")
    result = combined_robustness(
        loop.A11, loop.A12, loop.A21, loop.A22, n_grid=61 if quick else 401
    )
    print(loop.description)
    print(f"rho0 = {result.rho0:.4g}, mu_b = {result.mu_b:.4g}, mu_c = {result.mu_c:.4g}")
    if out is not None:
        from adaptrack.report import robustness_figure

        fig = robustness_figure(result, title=loop.description)
        fig.savefig(Path(out) / "rho_mu.png", dpi=100)
    return loop, result


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--quick"]
    main(quick="--quick" in sys.argv, out=Path(args[0]) if args else None)
