"""Cost of the symbolic analysis against the length of a strict-feedback chain.

``x1' = x2 + p sin(x1), x_i' = x_(i+1), x_n' = u, y = x1``: every Lie derivative of
h = x1 is a longer sum, so a tree-differentiating analysis swells exponentially.
For each n this times ``adaptrack.analyze`` with large expressions differentiated
in a polynomial ring (the default) and, up to ``--baseline-max`` states, with the
ring path switched off (the tree derivatives of the earlier releases), in the same
process. Also the 2-link flexible-joint arm (8 states, rational in cos(q12)).

    python benchmarks/bench_analysis.py [--n 4 6 8 10 12] [--baseline-max 8] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

import adaptrack
from adaptrack.geometry import _numeric, _polynomial
from adaptrack.model import load_model, parse_model


def chain(n: int):
    states = ", ".join(f'"x{i}"' for i in range(1, n + 1))
    rows = ['x1 = "x2 + p*sin(x1)"', *[f'x{i} = "x{i + 1}"' for i in range(2, n)], f'x{n} = "u"']
    text = "\n".join(
        [f'name = "chain{n}"', f"states = [{states}]", 'inputs = ["u"]', "[parameters]",
         "p = { value = 1.0 }", "[dynamics]", *rows, "[outputs]", 'y = "x1"']
    )  # fmt: skip
    return parse_model(text, filename=f"chain{n}.toml")


def seconds(plant, *, ring: bool) -> float:
    saved = _polynomial.LARGE_OPS
    _polynomial._jacobian.cache_clear()  # no result carried over from another run
    _numeric._compiled.cache_clear()
    _polynomial.LARGE_OPS = saved if ring else 10**12
    try:
        t = time.perf_counter()
        adaptrack.analyze(plant)
        return time.perf_counter() - t
    finally:
        _polynomial.LARGE_OPS = saved


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[4, 6, 8, 10, 12])
    ap.add_argument("--baseline-max", type=int, default=8)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = []
    for n in args.n:
        row = {"plant": f"chain{n}", "states": n, "ring_s": round(seconds(chain(n), ring=True), 2)}
        if n <= args.baseline_max:
            row["tree_s"] = round(seconds(chain(n), ring=False), 2)
            row["speedup"] = round(row["tree_s"] / row["ring_s"], 2)
        rows.append(row)
    arm = load_model("flexible_arm_2link")
    rows.append({"plant": "flexible_arm_2link", "states": 8,
                 "ring_s": round(seconds(arm, ring=True), 2)})  # fmt: skip
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    for r in rows:
        extra = f"  tree {r['tree_s']:7.2f} s  speedup {r['speedup']:.1f}x" if "tree_s" in r else ""
        print(f"{r['plant']:>20} n={r['states']:>2}  analyze {r['ring_s']:7.2f} s{extra}")


if __name__ == "__main__":
    main()
