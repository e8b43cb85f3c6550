"""``adaptrack`` command line. Thin: parse, make one library call, print.

Commands
--------
``analyze MODEL``      analyse a plant (text, Markdown, JSON or LaTeX)
``list``               list the bundled plants and scenarios
``run SCENARIO``       run a scenario (bundled name or file) into ``--out/<name>/``
``compare SCENARIO``   run every design of a scenario, compare them in ``--out/<name>-compare/``
``reproduce``          run every bundled scenario: one HTML report, claims.json, plants.md

Progress (one line per simulated run) goes to stderr, results to stdout.

Exit codes
----------
0
    success
2
    bad input: an invalid model file or name, a bad option (one-line error on
    stderr; ``--debug`` adds the traceback)
3
    an unexpected internal error (a bug: please report it with ``--debug`` output)
"""

from __future__ import annotations

import argparse
import json
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

from .._errors import AdaptrackError
from .._version import __version__
from ._robustness import add_robustness_parser, robustness_command

EXIT_OK, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 2, 3
_FORMATS = ("text", "markdown", "json", "latex")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="adaptrack",
        description="Adaptive tracking control of feedback-linearizable nonlinear systems.",
    )
    p.add_argument("--version", action="version", version=f"adaptrack {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    a = sub.add_parser("analyze", help="analyse a plant (model file or bundled name)")
    a.add_argument("model", metavar="MODEL", help="path to a .toml model file or a bundled name")
    a.add_argument("--format", choices=_FORMATS, default="text", help="output format")
    a.add_argument("--out", metavar="FILE", help="write to FILE instead of standard output")
    a.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks on errors"
    )

    sub.add_parser("list", help="list the bundled plants and scenarios")

    run = sub.add_parser("run", help="run a scenario (bundled name or .toml file)")
    run.add_argument("scenario", metavar="SCENARIO", help="scenario file or bundled name")
    _out_options(run, "write the run folder DIR/<scenario name>/")

    c = sub.add_parser("compare", help="compare every design of a scenario (table, overlays)")
    c.add_argument("scenario", metavar="SCENARIO", help="scenario file or bundled name")
    _out_options(c, "write the comparison folder DIR/<scenario name>-compare/")

    r = sub.add_parser("reproduce", help="write the thesis reproduction report")
    _out_options(r, "output folder")
    add_robustness_parser(sub)
    return p


def _out_options(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--out", metavar="DIR", default="results", help=f"{what} (default: results)")
    p.add_argument("--quick", action="store_true", help="shortened runs (a smoke test)")
    p.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks on errors"
    )


def _analyze(args: argparse.Namespace) -> int:
    from ..geometry import analyze
    from ..model import load_model

    a = analyze(load_model(args.model))
    text = {"text": a.to_text, "markdown": a.to_markdown, "json": a.to_json, "latex": a.to_latex}[
        args.format
    ]()
    if args.out:
        Path(args.out).write_text(text if text.endswith("\n") else text + "\n", encoding="utf-8")
    else:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    return EXIT_OK


def _list(args: argparse.Namespace) -> int:
    from ..model import bundled_names, load_model

    for name in bundled_names():
        plant = load_model(name)
        print(f"{name:22s} {plant.title}")
    from ..scenarios import bundled_scenarios, load_scenario

    print("\nscenarios (adaptrack run NAME):")
    for name in bundled_scenarios():
        print(f"{name:22s} {load_scenario(name).title}")
    return EXIT_OK


def _run_line(prefix: str, i: int, total: int, run) -> str:
    m = run.metrics
    tail = "undefined" if m.rms_e1_tail is None else f"{m.rms_e1_tail:.3g}"
    status = m.status if run.ok else f"{m.status} at t = {run.trajectory.t_stop:.4g}"
    return (
        f"[{prefix}{i + 1}/{total}] {run.label}: {status}, rms_e1_tail {tail}, {run.seconds:.2f} s"
    )


def _run(args: argparse.Namespace) -> int:
    from ..report import write_run_report
    from ..scenarios import load_scenario, run_scenario

    scenario = load_scenario(args.scenario)
    if args.quick:
        scenario = scenario.quick_version()

    def progress(i: int, total: int, run) -> None:
        print(_run_line(f"{scenario.name} ", i, total, run), file=sys.stderr, flush=True)

    result = run_scenario(scenario, out_dir=args.out, progress=progress)
    path = write_run_report(result)
    for c in result.claims:
        print(f"{c.claim.id}: {c.verdict}")
    print(f"wrote {path.parent}")
    return EXIT_OK


def _compare(args: argparse.Namespace) -> int:
    from ..scenarios import compare, load_scenario

    scenario = load_scenario(args.scenario)

    def progress(i: int, total: int, run) -> None:
        print(_run_line(f"{scenario.name} ", i, total, run), file=sys.stderr, flush=True)

    comp = compare(scenario, out_dir=args.out, quick=args.quick, progress=progress)
    for r in comp.rows:
        tail = "undefined" if r["max_abs_e1_tail"] is None else f"{r['max_abs_e1_tail']:.3g}"
        print(f"{r['label']}: {r['status']}, max_abs_e1_tail {tail}")
    for c in comp.result.claims:
        print(f"{c.claim.id}: {c.verdict}")
    print(f"wrote {comp.out_dir}")
    return EXIT_OK


def _reproduce(args: argparse.Namespace) -> int:
    from ..report import reproduce

    def analysing(name: str, i: int, total: int) -> None:
        print(f"[{i + 1}/{total}] analysing {name}", file=sys.stderr, flush=True)

    def progress(scenario: str, i: int, total: int, run) -> None:
        print(_run_line(f"{scenario} ", i, total, run), file=sys.stderr, flush=True)

    path = reproduce(args.out, quick=args.quick, progress=progress, analysis_progress=analysing)
    claims = json.loads((path.parent / "claims.json").read_text(encoding="utf-8"))
    for c in claims:
        print(f"{c['scenario']}/{c['claim']}: {c['verdict']}")
    print(f"wrote {path}")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``adaptrack`` console script; returns the exit code."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits 2 on usage errors, 0 on --help
        return int(exc.code or 0)
    handlers = {
        "analyze": _analyze,
        "list": _list,
        "run": _run,
        "compare": _compare,
        "reproduce": _reproduce,
        "robustness": robustness_command,
    }
    handler = handlers[args.command]
    try:
        return handler(args)
    except AdaptrackError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"adaptrack: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"adaptrack: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # a bug: say so in one line, traceback with --debug
        if args.debug:
            traceback.print_exc()
        print(
            f"adaptrack: internal error: {type(exc).__name__}: {exc} "
            "(rerun with --debug for the traceback)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
