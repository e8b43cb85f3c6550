"""Every design of a bundled scenario on one plant: the comparison table and its folder.

Section 4.2.5 runs the exact, the non-adaptive, the Algorithm I and the Algorithm II
(pole placement) laws on the plant of Example 3.8.1. Run:
``python docs/examples/gallery/comparison.py [--quick] [OUT_DIR]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from adaptrack import compare


def main(quick: bool = False, out: Path | None = None):
    comp = compare("sec4_2_5", quick=quick, out_dir=out)
    print(comp.to_markdown())
    if out is not None:
        from adaptrack.report import write_comparison

        write_comparison(comp)
        print("comparison written to", comp.out_dir)
    return comp


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--quick"]
    main(quick="--quick" in sys.argv, out=Path(args[0]) if args else None)
