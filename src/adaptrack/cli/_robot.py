"""``adaptrack robot MODEL --eval "q=...;qd=...;qdd=..."``: a manipulator's dynamics at one state.

Prints ``{"joints", "M", "Cqd", "g", "tau", "Y", "theta"}`` (JSON) with
``Y theta = tau = M qdd + Cqd + g``, ``Y`` the regressor over the base
parameters and ``theta`` their values. MODEL is a ``.urdf`` file, a ``.toml``
robot file or a bundled robot name. Bad input exits 2 with a one-line error
(handled by the caller, :func:`adaptrack.cli.main`).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from .._errors import ProblemsError

__all__ = ["add_parser", "run"]

_KEYS = ("q", "qd", "qdd")


def add_parser(sub: Any) -> None:
    """Add the ``robot`` sub-command.

    Parameters
    ----------
    sub
        The sub-parsers object of the ``adaptrack`` parser.
    """
    r = sub.add_parser("robot", help="evaluate a manipulator (URDF, robot file or bundled name)")
    r.add_argument("model", metavar="MODEL", help=".urdf file, .toml robot file or bundled name")
    r.add_argument(
        "--eval",
        metavar="STATE",
        default="",
        help='joint state "q=...;qd=...;qdd=..." (comma-separated; missing parts are zero)',
    )
    r.add_argument("--format", choices=("json", "text"), default="json", help="output format")
    r.add_argument("--tip", metavar="LINK", help="URDF only: last link of the chain to model")
    r.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks on errors"
    )


def _state(text: str, n: int) -> dict[str, list[float]]:
    from ..model._expr import parse_expression

    out = {k: [0.0] * n for k in _KEYS}
    for part in filter(None, (p.strip() for p in text.split(";"))):
        key, sep, values = part.partition("=")
        key = key.strip()
        if not sep or key not in _KEYS:
            raise ProblemsError(
                f"--eval: expected 'q=...;qd=...;qdd=...'; got {part!r}", where="robot"
            )
        items = [v for v in values.replace(",", " ").split() if v]
        if len(items) != n:
            raise ProblemsError(
                f"--eval: {key} needs {n} values (one per joint); got {len(items)}", where="robot"
            )
        out[key] = [float(parse_expression(v, {}, field=f"--eval {key}")) for v in items]
    return out


def run(args: argparse.Namespace) -> int:
    """Handle ``adaptrack robot``; returns the exit code.

    Parameters
    ----------
    args
        The parsed command line.
    """
    import numpy as np

    from ..robots import from_urdf, load_robot

    if str(args.model).endswith(".urdf"):
        robot = from_urdf(args.model, tip=args.tip)
    else:
        robot = load_robot(args.model)
    state = _state(args.eval, robot.n)
    dyn = robot.compile(backend="python")
    q, qd, qdd = (np.array(state[k]) for k in _KEYS)
    mass = dyn.mass_matrix(q)
    cqd = dyn.coriolis(q, qd)
    grav = dyn.gravity(q)
    result = {
        "joints": list(robot.joint_names),
        "M": mass.tolist(),
        "Cqd": cqd.tolist(),
        "g": grav.tolist(),
        "tau": dyn.tau(q, qd, qdd).tolist(),
        "Y": dyn.regressor(q, qd, qdd).tolist(),
        "theta": dyn.theta.tolist(),
    }
    if args.format == "json":
        sys.stdout.write(json.dumps(result, indent=2) + "\n")
        return 0
    names = robot.base_parameters.names
    lines = [f"{robot.name}: {robot.n} joints ({', '.join(robot.joint_names)})"]
    for key in ("M", "Cqd", "g", "tau"):
        lines.append(f"{key:5s} {np.array2string(np.array(result[key]), precision=6)}")
    lines.append("base parameters:")
    lines += [f"  {n:10s} {v: .6g}" for n, v in zip(names, result["theta"], strict=True)]
    sys.stdout.write("\n".join(lines) + "\n")
    return 0
