"""``adaptrack export SCENARIO --lang c|python --out DIR``: a scenario's design as code.

Synthesizes one design of a scenario (``--design LABEL``: a label of the scenario file,
``mrac``, or of one expanded run, ``"mrac phat0=5"``; default the first) and writes the
controller of :func:`adaptrack.export.export_controller` into DIR: ``<name>.h`` and
``<name>.c`` (C99) or ``<name>.py`` (NumPy), ``<name>`` being
``<scenario>_<design label>``. The initial controller state is the run's (its phat0,
and filter states the method initializes from x(0)). Bad input exits 2 with a
one-line error (handled by the caller, :func:`adaptrack.cli.main`).
"""

from __future__ import annotations

import argparse
import re
from typing import Any

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> None:
    """Add the ``export`` sub-command.

    Parameters
    ----------
    sub
        The sub-parsers object of the ``adaptrack`` parser.
    """
    # the choices are checked by export_controller (one-line error): listing them here
    # would import the export layer (and SymPy) whenever the CLI starts
    e = sub.add_parser("export", help="write a scenario's controller as C99 or Python code")
    e.add_argument("scenario", metavar="SCENARIO", help="scenario file or bundled name")
    e.add_argument("--lang", default="c", help="c or python (default: c)")
    e.add_argument("--out", metavar="DIR", required=True, help="folder for the files")
    e.add_argument(
        "--ts", metavar="TS", type=float, help="sample period to record in the files (s)"
    )
    e.add_argument("--design", metavar="LABEL", help="which design (default: the first)")
    e.add_argument(
        "--method",
        default="rk4",
        help="fixed-step method advancing the controller state: euler (order 1), heun (2) "
        "or rk4 (4, default)",
    )
    e.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks on errors"
    )


def run(args: argparse.Namespace) -> int:
    """Run ``adaptrack export``; returns the exit code (0).

    Parameters
    ----------
    args
        The parsed command line.
    """
    import numpy as np

    from ..export import ExportError, export_controller
    from ..scenarios import load_scenario
    from ..synthesis import Reference, method

    scenario = load_scenario(args.scenario)
    if not scenario.exportable:
        raise ExportError(
            f"scenario {scenario.name!r} is not a plant scenario (a robot, constrained or "
            "decentralized one): export writes the controllers of plant designs "
            "(exact, nonadaptive, mrac, pole_placement, input_output, augmented_error)"
        )
    specs = scenario.designs
    if args.design is None:
        spec = specs[0]
    else:
        chosen = [s for s in specs if args.design in (s.label, s.group)]
        if not chosen:
            labels = sorted({s.group for s in specs} | {s.label for s in specs})
            raise ExportError(
                f"--design {args.design!r} is not a design of scenario {scenario.name!r}; "
                f"choose one of {', '.join(repr(x) for x in labels)}"
            )
        spec = chosen[0]
    record = method(spec.method)
    design = record.synthesize(scenario.plant, **spec.options)
    refs = [r.build() for r in scenario.reference]
    reference = refs[0] if len(refs) == 1 else Reference.stack(refs)
    x0 = np.asarray(scenario.simulation.x0, dtype=float)
    c0 = record.initial(design, x0, reference, spec.options)
    ts = args.ts
    if ts is None and scenario.simulation.Ts:
        ts = float(scenario.simulation.Ts)
    name = re.sub(r"\W+", "_", f"{scenario.name}_{spec.slug}").strip("_")
    out = export_controller(
        design,
        lang=args.lang,
        method=args.method,
        ts=ts,
        name=name,
        c0=None if c0 is None else list(c0),
        source=f"scenario {scenario.name!r}, design {spec.label!r}",
    )
    for path in out.write(args.out):
        print(f"wrote {path}")
    return 0
