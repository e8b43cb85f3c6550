"""``adaptrack robustness TARGET``: the rho-mu plane of a loop (thesis §7.4).

TARGET is a bundled case (``ex7_4_1``, ``ex7_4_2``, ``ex7_3_1``: a plant with
its design, linearized with the estimates frozen at their true values) or a
model file / bundled plant with a fast subsystem (its open loop, u = 0).
``--format json`` prints ``rho0, mu_b, mu_c, J_b, J_c, mu, rho,
stability_radius, method`` (``mu_c``, ``J_c`` and the others null when
infinite) and what was linearized; ``text`` a summary. Exit codes as for every
command (2 on bad input, one line on stderr).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from .._errors import AnalysisError

__all__ = ["add_robustness_parser", "robustness_command"]


def _mu_max(text: str | None) -> float | None:
    """Parsed here, not by argparse, so that a bad value gets the one-line error of exit 2."""
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise AnalysisError(
            f"--mu-max must be a positive finite number; got {text!r} (for example --mu-max 0.5)"
        )
    return value


def robustness_command(args: argparse.Namespace) -> int:
    """Run ``adaptrack robustness`` on parsed arguments; returns the exit code 0.

    Parameters
    ----------
    args
        ``target``, ``format`` and ``mu_max`` from the parser of
        :func:`add_robustness_parser`. Errors propagate as ``AdaptrackError``
        (exit 2 in ``main``).
    """
    from ..analysis import combined_robustness, robustness_loop

    loop = robustness_loop(args.target)
    result = combined_robustness(
        loop.A11, loop.A12, loop.A21, loop.A22, mu_max=_mu_max(args.mu_max)
    )
    if args.format == "json":
        out = result.to_dict()
        out["target"] = args.target
        out["linearization"] = {
            "description": loop.description,
            "states": list(loop.states),
            "fast_states": list(loop.fast_states),
            "operating_point": list(loop.operating_point),
            "estimates": list(loop.estimates),
            "mu_plant": loop.mu,
            "A11": loop.A11.tolist(),
            "A12": loop.A12.tolist(),
            "A21": loop.A21.tolist(),
            "A22": loop.A22.tolist(),
        }
        sys.stdout.write(json.dumps(out, indent=2) + "\n")
    else:
        sys.stdout.write(
            f"{loop.description}; plant mu = {loop.mu:g}, "
            f"rho(mu) there = {result.rho_at(loop.mu):.6g}\n" + result.to_text()
        )
    return 0


def add_robustness_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``robustness`` subcommand (handled by :func:`robustness_command`).

    Parameters
    ----------
    sub
        The subparsers object of the ``adaptrack`` parser.
    """
    r = sub.add_parser("robustness", help="the rho-mu plane of a loop (combined robustness)")
    r.add_argument(
        "target",
        metavar="TARGET",
        help="bundled case ex7_4_1, ex7_4_2 or ex7_3_1, or a model file with a fast subsystem",
    )
    r.add_argument("--format", choices=("text", "json"), default="text", help="output format")
    r.add_argument("--mu-max", default=None, metavar="M", help="end of the mu grid (mu > 0)")
    r.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks on errors"
    )
