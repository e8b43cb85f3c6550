"""Cost of the symbolic analysis against the number of states.

``x1' = x2 + p sin(x1), x_i' = x_(i+1), x_n' = u, y = x1``: every Lie derivative of
h = x1 is a longer sum, so a tree-differentiating analysis swells exponentially.
For each n this times ``adaptrack.analyze`` (large expressions differentiated in a
polynomial ring, the default) and its JSON view (``to_dict``, which prints every
expression), per stage, and, up to ``--baseline-max`` states, the same analysis
with the ring path switched off (the tree derivatives of the earlier releases) in
the same process. Also the flexible-joint arms: one link (Example 6.3.1, 4 states)
and two links (``flexible_arm_2link``, 8 states, rational in cos(q12)).

    python benchmarks/bench_analysis.py [--n 4 6 8 10 12 16 20] [--baseline-max 8] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

import adaptrack
from adaptrack.geometry import _derivative, _lie, _numeric, _polynomial
from adaptrack.model import load_model, parse_model

ARMS = {"flexible_arm_1link": "ex6_3_1", "flexible_arm_2link": "flexible_arm_2link"}


def chain(n: int):
    states = ", ".join(f'"x{i}"' for i in range(1, n + 1))
    rows = ['x1 = "x2 + p*sin(x1)"', *[f'x{i} = "x{i + 1}"' for i in range(2, n)], f'x{n} = "u"']
    text = "\n".join(
        [f'name = "chain{n}"', f"states = [{states}]", 'inputs = ["u"]', "[parameters]",
         "p = { value = 1.0 }", "[dynamics]", *rows, "[outputs]", 'y = "x1"']
    )  # fmt: skip
    return parse_model(text, filename=f"chain{n}.toml")


def _forget() -> None:
    """No result carried over from another run (SymPy's own cache included: it keeps
    derivatives, so a second analysis of the same plant would be faster)."""
    from sympy.core.cache import clear_cache

    clear_cache()
    _polynomial._jacobian.cache_clear()
    _polynomial._ELEMENTS.clear()
    _polynomial._RINGS.clear()
    _lie._field_jacobian.cache_clear()
    _derivative._KNOWN.clear()
    _numeric._compiled.cache_clear()


def timed(plant, *, ring: bool) -> dict:
    """Seconds of ``analyze`` (with its stages) and of ``to_dict``."""
    saved = _polynomial.LARGE_OPS
    _forget()
    _polynomial.LARGE_OPS = saved if ring else 10**12
    try:
        t = time.perf_counter()
        a = adaptrack.analyze(plant)
        analyze_s = time.perf_counter() - t
        t = time.perf_counter()
        a.to_dict()
        json_s = time.perf_counter() - t
    finally:
        _polynomial.LARGE_OPS = saved
    stages = {k: round(v, 3) for k, v in a.seconds.items() if k != "total"}
    return {"analyze_s": round(analyze_s, 3), "json_s": round(json_s, 3), "stages": stages}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[4, 6, 8, 10, 12, 16, 20])
    ap.add_argument("--baseline-max", type=int, default=8)
    ap.add_argument("--no-arms", action="store_true", help="only the chain")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    plants = [(f"chain{n}", n, lambda n=n: chain(n)) for n in args.n]
    if not args.no_arms:
        plants += [(k, None, lambda v=v: load_model(v)) for k, v in ARMS.items()]
    rows = []
    for name, n, make in plants:
        plant = make()
        row = {"plant": name, "states": len(plant.states), **timed(plant, ring=True)}
        if n is None or n <= args.baseline_max:
            row["tree"] = timed(make(), ring=False)
            row["speedup"] = round(row["tree"]["analyze_s"] / row["analyze_s"], 2)
        rows.append(row)
        if not args.json:
            _print(row)
    if args.json:
        print(json.dumps(rows, indent=2))


def _print(r: dict) -> None:
    stages = " ".join(f"{k[:6]}={v:.2f}" for k, v in r["stages"].items())
    extra = ""
    if "tree" in r:
        extra = f"  | tree {r['tree']['analyze_s']:7.2f} s  speedup {r['speedup']:.1f}x"
    print(
        f"{r['plant']:>20} n={r['states']:>2}  analyze {r['analyze_s']:7.2f} s"
        f"  json {r['json_s']:6.2f} s  [{stages}]{extra}",
        flush=True,
    )


if __name__ == "__main__":
    main()
