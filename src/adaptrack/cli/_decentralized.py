"""``adaptrack decentralized SYSTEM --alpha A``: local gains and the certificate of
Theorem 8.2.1 (thesis §8.2, corrected in docs/errata.md) for an interconnected system.

SYSTEM is a bundled system name or a ``.toml`` file (format: docs/decentralized.md). Text
output lists each subsystem's gain ``K``, ``rho``, ``theta``, ``delta``, the certified bound
and every check; ``--format json`` prints the same as one JSON object. Bad input exits 2 with
a one-line error (handled by :func:`adaptrack.cli.main`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from .._errors import ModelError

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``decentralized`` command on the subcommand parsers ``sub``.

    Parameters
    ----------
    sub
        The subparsers of the ``adaptrack`` parser.
    """
    d = sub.add_parser(
        "decentralized", help="decentralized gains and certificate of an interconnected system"
    )
    d.add_argument("system", metavar="SYSTEM", help="interconnected-system file or bundled name")
    d.add_argument("--alpha", required=True, help="prescribed degree of stability (> 0)")
    d.add_argument("--w", default=None, help="Riccati weight w >= N (default N)")
    d.add_argument("--horizon", default="10", help="certified interval of a time-varying system")
    d.add_argument("--seed", default="0", help="seed of the bound estimates")
    d.add_argument("--format", choices=("text", "json"), default="text", help="output format")
    d.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks on errors"
    )


def _number(text: str | None, option: str) -> float | None:
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        raise ModelError(f"{option} must be a number; got {text!r}") from None
    if not math.isfinite(value):
        raise ModelError(f"{option} must be finite; got {text!r}")
    return value


def run(args: argparse.Namespace) -> int:
    """Design, check and print; returns the exit code.

    Parameters
    ----------
    args
        The parsed command line.
    """
    from ..decentralized import design_decentralized, growth_checks, load_system

    alpha = _number(args.alpha, "--alpha")
    seed = _number(args.seed, "--seed")
    if seed is None or seed != int(seed) or seed < 0:
        raise ModelError(f"--seed must be a non-negative integer; got {args.seed!r}")
    horizon = _number(args.horizon, "--horizon")
    system = load_system(args.system)
    design = design_decentralized(
        system,
        alpha=alpha,  # type: ignore[arg-type]
        w=_number(args.w, "--w"),
        horizon=horizon,  # type: ignore[arg-type]
        seed=int(seed),
    )
    growth = growth_checks(system, design.h, horizon=horizon, seed=int(seed))  # type: ignore[arg-type]
    data = design.to_dict()
    data["checks"] += [
        {"name": c.name, "subsystem": c.subsystem, "verdict": c.verdict, "reason": c.reason}
        for c in growth
    ]
    if args.format == "json":
        sys.stdout.write(json.dumps(data, indent=2) + "\n")
        return 0
    sys.stdout.write(_text(data))
    return 0


def _matrix(m: list) -> str:
    return np.array2string(np.asarray(m), precision=4, suppress_small=True).replace("\n", "")


def _text(data: dict) -> str:
    lines = [
        f"{data['system']}: decentralized stabilization (Theorem 8.2.1), alpha = "
        f"{data['alpha']:g}, w = {data['w']:g}",
        "",
    ]
    for s in data["subsystems"]:
        lines.append(
            f"{s['name']}:  K = {_matrix(s['K'])}  rho = {s['rho']:.6g}  "
            f"theta = {s['theta']:.6g}  delta = {s['delta']:.6g}"
        )
        lines.append(f"    P = {_matrix(s['P'])}")
    lines += [""] + [f"h_{m['subsystem']} = {m['h']}" for m in data["matching"]]
    lines += [
        f"xi (8.2.10) = {_matrix(data['xi'])}",
        f"certified bound: {data['bound']}"
        + (f" on [0, {data['horizon']:g}]" if data["horizon"] is not None else ""),
        f"  theta = {data['theta']:.6g}, delta = {data['delta']:.6g}",
        "",
        "checks:",
    ]
    for c in data["checks"]:
        lines.append(f"  {c['subsystem']} {c['name']}: {c['verdict']}: {c['reason']}")
    return "\n".join(lines) + "\n"
