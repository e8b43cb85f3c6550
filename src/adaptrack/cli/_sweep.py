"""``adaptrack sweep SCENARIO --out DIR [--scheduler ADDRESS] [--quick]``.

Runs (or resumes) the ``[sweep]`` of a scenario into ``DIR/<name>/``
(``DIR/<name>-quick/`` with ``--quick``): on this machine's cores, or on a running
``dask.distributed`` cluster with ``--scheduler``. A progress bar on stderr (when it
is a terminal) shows runs done / total and the rate; stdout gets one line per
critical value (bisection) or per design and criterion (grid, Monte Carlo).
Interrupted (Ctrl-C, exit 130) or killed, the same command resumes it.
"""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["add_sweep_parser", "sweep_command"]


def add_sweep_parser(sub: Any) -> None:
    """Add the ``sweep`` subcommand to the ``adaptrack`` parser's subparsers.

    Parameters
    ----------
    sub
        The object ``ArgumentParser.add_subparsers`` returned.
    """
    s = sub.add_parser("sweep", help="run or resume a scenario's [sweep] (docs/sweeps.md)")
    s.add_argument("scenario", metavar="SCENARIO", help="scenario file or bundled name")
    s.add_argument(
        "--out",
        metavar="DIR",
        default="results",
        help="write DIR/<scenario name>/ (default: results)",
    )
    s.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="address of a running dask.distributed scheduler (default: local cores)",
    )
    s.add_argument("--quick", action="store_true", help="the reduced sweep (a smoke test)")
    s.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks on errors"
    )


def _fmt(v: Any) -> str:
    return "-" if v is None else f"{v:.4g}"


def summary_lines(summary: dict[str, Any]) -> list[str]:
    """The lines ``adaptrack sweep`` prints for a ``summary.json``.

    Parameters
    ----------
    summary
        From :func:`adaptrack.sweep.run_sweep` (``SweepResult.summary``).

    Returns
    -------
    list of str
    """
    lines = []
    if "critical" in summary:
        axes = summary["axes"]
        for rec in summary["critical"]:
            where = ", ".join(f"{a} = {rec[a]:.4g}" for a in axes) or "-"
            value = {
                "passes_at_upper": f"> {_fmt(rec['largest_passing'])}",
                "fails_at_lower": f"< {_fmt(rec['smallest_failing'])}",
            }.get(rec["state"], _fmt(rec["critical"]))
            lines.append(
                f"{rec['design']} [{rec['criterion']}] {where}: critical {summary['target']} "
                f"{value} ({rec['state']})"
            )
        return lines
    for design, rec in summary["designs"].items():
        for kind in summary["criteria"]:
            rate = rec[f"success_rate_{kind}"]
            lines.append(
                f"{design} [{kind}]: {rec[f'success_{kind}']}/{rec['runs']} succeeded "
                f"({_fmt(None if rate is None else 100 * rate)} %)"
            )
    return lines


def sweep_command(args: argparse.Namespace) -> int:
    """Run ``adaptrack sweep`` on parsed arguments; returns the exit code 0.

    Parameters
    ----------
    args
        ``scenario``, ``out``, ``scheduler`` and ``quick`` from the parser of
        :func:`add_sweep_parser`. Errors propagate as ``AdaptrackError`` (exit 2 in
        ``main``); Ctrl-C as ``KeyboardInterrupt`` (exit 130; finished tasks are kept).
    """
    from ..sweep import run_sweep

    result = run_sweep(args.scenario, args.out, scheduler=args.scheduler, quick=args.quick)
    for line in summary_lines(result.summary):
        print(line)
    print(
        f"{result.computed} run(s) computed, {result.resumed} found finished, "
        f"{result.seconds:.1f} s; wrote {result.folder}"
    )
    return 0
