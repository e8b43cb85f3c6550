"""``adaptrack`` command line. Thin: parse, make one library call, print.

Commands
--------
``analyze MODEL``      analyse a plant (text, Markdown, JSON or LaTeX)
``list``               list the bundled plants and scenarios
``run SCENARIO``       run a scenario (bundled name or file) into ``--out/<name>/``; ends with a
                       table of each run's status and metrics, then the folder written
``compare SCENARIO``   run every design of a scenario, compare them in ``--out/<name>-compare/``
``reproduce``          run every bundled scenario: one HTML report, claims.json, plants.md
``sweep SCENARIO``     run or resume a scenario's ``[sweep]`` into ``--out/<name>/`` (Parquet)
``export SCENARIO``    write a scenario's controller as C99 or Python code (``--lang``, ``--out``)
``warmup``             compile the shared step loop into the kernel cache (once, after install)

Progress (one line per simulated run) goes to stderr, results to stdout; when
stderr is a terminal a progress bar (tqdm) also shows the runs done, their rate and
the elapsed time. Every error is one line on stderr (usage errors too; the usage text is
shown by ``--help``); warnings are one line each, ``adaptrack: warning: ...``.
Output folders are written into a temporary folder and moved into place at the
end, so a failed or interrupted command leaves no half-written results.

Exit codes
----------
0
    success
2
    bad input: an invalid model file or name, a bad option, a scenario whose
    every run stopped at t = 0 (one-line error on stderr; ``--debug`` adds the
    traceback)
3
    an unexpected internal error (a bug: please report it with ``--debug`` output)
130
    interrupted (Ctrl-C); nothing half-written is left
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import threading
import traceback
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NoReturn

from .._errors import AdaptrackError, one_line
from .._version import __version__
from . import _decentralized, _export, _robot
from ._robustness import add_robustness_parser, robustness_command
from ._sweep import add_sweep_parser, sweep_command

EXIT_OK, EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 2, 3, 130
_FORMATS = ("text", "markdown", "json", "latex")
#: Longest error message printed (one line); longer ones end in "...".
_MAX_MESSAGE = 2000


class UsageError(AdaptrackError, ValueError):
    """A command line that does not parse (unknown option, missing argument, ...)."""


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are exceptions, printed as one line by :func:`main`."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{message} (see '{self.prog} --help')")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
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
    _robot.add_parser(sub)
    _decentralized.add_parser(sub)
    add_robustness_parser(sub)
    add_sweep_parser(sub)
    _export.add_parser(sub)
    w = sub.add_parser("warmup", help="compile the shared step loop (once per machine, ~10 s)")
    w.add_argument(
        "--all", action="store_true", help="also DOP853 and the parallel batches (minutes)"
    )
    w.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks on errors"
    )
    return p


def _out_options(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--out", metavar="DIR", default="results", help=f"{what} (default: results)")
    p.add_argument("--quick", action="store_true", help="shortened runs (a smoke test)")
    p.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks on errors"
    )


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return Path(a).resolve() == Path(b).resolve()


def _analyze(args: argparse.Namespace) -> int:
    from ..geometry import analyze
    from ..model import load_model

    if args.out and os.path.lexists(args.model) and _same_file(args.out, args.model):
        raise UsageError(f"--out {args.out} is the model file itself; choose another file")
    if args.out and Path(args.out).is_dir():
        raise UsageError(f"--out {args.out} is a folder; give a file name")
    a = analyze(load_model(args.model))
    text = {"text": a.to_text, "markdown": a.to_markdown, "json": a.to_json, "latex": a.to_latex}[
        args.format
    ]()
    text = text if text.endswith("\n") else text + "\n"
    if args.out:
        out = Path(args.out)
        # write a sibling and rename it, so the file is never half-written
        fd, tmp = tempfile.mkstemp(prefix=".adaptrack-partial-", dir=out.parent or ".")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
            os.chmod(tmp, 0o666 & ~_umask())
            os.replace(tmp, out)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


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


class _Status:
    """Progress on stderr: one line per finished run, and on a terminal a progress bar
    (tqdm) of the runs of the scenario in progress, with the elapsed time refreshed
    every second by a thread; nothing but the lines when stderr is not a terminal."""

    def __init__(self, what: str) -> None:
        self.what = what
        self.tty = sys.stderr.isatty()
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._tick, daemon=True)
        self.bar: Any = None

    def _tick(self) -> None:
        while not self.stop.wait(1.0):
            with self.lock:
                if self.bar is not None:
                    self.bar.refresh()

    def line(self, text: str, done: int = 0, total: int = 0) -> None:
        with self.lock:
            if self.bar is None:
                print(text, file=sys.stderr, flush=True)
                return
            self.bar.write(text, file=sys.stderr)
            if total and self.bar.total != total:
                self.bar.reset(total=total)
            self.bar.n = done
            self.bar.refresh()

    def __enter__(self) -> _Status:
        if self.tty:
            from tqdm import tqdm

            self.bar = tqdm(
                desc=f"{self.what} (Ctrl-C stops)", unit="run", file=sys.stderr, leave=False
            )
            self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        if self.thread.is_alive():
            self.thread.join()
        if self.bar is not None:
            self.bar.close()


@contextmanager
def _output(out: str) -> Iterator[Path]:
    """The staging folder of :func:`adaptrack.scenarios._output.staged` for ``--out``."""
    from ..scenarios._output import staged

    if Path(out).exists() and not Path(out).is_dir():
        raise UsageError(f"--out {out} exists and is not a folder")
    with staged(out) as tmp:
        yield tmp


def _final(path: Path, staging: Path, out: str) -> Path:
    """Where ``path`` (inside the staging folder) lies once moved into ``out``."""
    return Path(out) / path.relative_to(staging)


def _refuse_if_all_failed_at_start(runs: Sequence[Any]) -> None:
    """A run set where every run stopped at its first time point is an error, with the reason."""
    stopped = [r for r in runs if not r.ok and r.trajectory.t_stop <= r.trajectory.t[0]]
    if runs and len(stopped) == len(runs):
        first = stopped[0]
        reason = f"{first.metrics.status}: {first.metrics.status_reason}"
        raise AdaptrackError(
            f"every run stopped at t = {first.trajectory.t[0]:g} (first: {first.label}: "
            f"{reason}); check x0 and the model's domain"
        )


def _run_line(prefix: str, i: int, total: int, run) -> str:
    m = run.metrics
    tail = "undefined" if m.rms_e1_tail is None else f"{m.rms_e1_tail:.3g}"
    status = m.status if run.ok else f"{m.status} at t = {run.trajectory.t_stop:.4g}"
    return (
        f"[{prefix}{i + 1}/{total}] {run.label}: {status}, rms_e1_tail {tail}, {run.seconds:.2f} s"
    )


def _print_guidance(runs: Sequence[Any]) -> None:
    """The effective adaptation gain and the suggested starting gain of each adaptive run."""
    for run in runs:
        if run.guidance is not None:  # adaptive plant runs (robot and Ch. 8 runs: None)
            for line in run.guidance.lines():
                print(f"{run.label}: {line}")


def _run(args: argparse.Namespace) -> int:
    from ..report import write_run_report
    from ..scenarios import load_scenario, run_scenario

    scenario = load_scenario(args.scenario)
    if args.quick:
        scenario = scenario.quick_version()
    with _Status(scenario.name) as status, _output(args.out) as staging:

        def progress(i: int, total: int, run) -> None:
            status.line(_run_line(f"{scenario.name} ", i, total, run), i + 1, total)

        result = run_scenario(scenario, out_dir=staging, progress=progress)
        _refuse_if_all_failed_at_start(result.runs)
        path = _final(write_run_report(result), staging, args.out)
    _print_guidance(result.runs)
    for c in result.claims:
        print(f"{c.claim.id}: {c.verdict}")
    print()
    print(_metrics_table(result.metrics_json()["runs"]))
    # the folder stays the last line (scripts read it)
    print(f"wrote {path.parent}")
    return EXIT_OK


#: the columns of the summary table of ``adaptrack run`` (keys of metrics.json records)
_SUMMARY_COLUMNS = (
    "label",
    "status",
    "t_stop",
    "rms_e1_tail",
    "max_abs_e1_tail",
    "control_effort",
    "lyapunov_ok",
)


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _metrics_table(records: Sequence[dict[str, Any]]) -> str:
    """The runs' metrics.json records as an aligned text table (``-``: not defined)."""
    rows = [list(_SUMMARY_COLUMNS)] + [[_cell(r.get(k)) for k in _SUMMARY_COLUMNS] for r in records]
    widths = [max(len(row[j]) for row in rows) for j in range(len(_SUMMARY_COLUMNS))]
    return "\n".join(
        "  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip()
        for row in rows
    )


def _compare(args: argparse.Namespace) -> int:
    from ..report import write_comparison
    from ..scenarios import compare, load_scenario

    scenario = load_scenario(args.scenario)
    with _Status(scenario.name) as status, _output(args.out) as staging:

        def progress(i: int, total: int, run) -> None:
            status.line(_run_line(f"{scenario.name} ", i, total, run), i + 1, total)

        comp = compare(scenario, out_dir=staging, quick=args.quick, progress=progress)
        _refuse_if_all_failed_at_start(comp.result.runs)
        if comp.out_dir:
            write_comparison(comp)
        out_dir = _final(comp.out_dir, staging, args.out) if comp.out_dir else None
    for r in comp.rows:
        tail = "undefined" if r["max_abs_e1_tail"] is None else f"{r['max_abs_e1_tail']:.3g}"
        print(f"{r['label']}: {r['status']}, max_abs_e1_tail {tail}")
    _print_guidance(comp.result.runs)
    for c in comp.result.claims:
        print(f"{c.claim.id}: {c.verdict}")
    print(f"wrote {out_dir}")
    return EXIT_OK


def _reproduce(args: argparse.Namespace) -> int:
    from ..report import reproduce

    with _Status("reproduce") as status, _output(args.out) as staging:

        def analysing(name: str, i: int, total: int) -> None:
            status.line(f"[{i + 1}/{total}] analysing {name}")

        def progress(scenario: str, i: int, total: int, run) -> None:
            status.line(_run_line(f"{scenario} ", i, total, run), i + 1, total)

        made = reproduce(staging, quick=args.quick, progress=progress, analysis_progress=analysing)
        claims = json.loads((made.parent / "claims.json").read_text(encoding="utf-8"))
        path = _final(made, staging, args.out)
    for c in claims:
        print(f"{c['scenario']}/{c['claim']}: {c['verdict']}")
    print(f"wrote {path}")
    return EXIT_OK


def _warmup(args: argparse.Namespace) -> int:
    import time

    from ..codegen import default_cache_dir, warmup

    start = time.perf_counter()
    files = warmup(everything=args.all)
    for f in files:
        print(f"ready: {f}")
    print(f"kernel cache {default_cache_dir()} ready in {time.perf_counter() - start:.1f} s")
    return EXIT_OK


def _one_line_warnings(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"adaptrack: warning: {one_line(message, _MAX_MESSAGE)}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``adaptrack`` console script; returns the exit code.

    Parameters
    ----------
    argv : Sequence[str], optional
        The arguments after the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code (module docstring).
    """
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warnings
        return _main(argv)


def _main(argv: Sequence[str] | None) -> int:
    parser = _parser()
    debug = "--debug" in (sys.argv[1:] if argv is None else argv)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help and --version exit 0 after printing
        return int(exc.code or 0)
    except UsageError as exc:
        if debug:
            traceback.print_exc()
        print(f"adaptrack: error: {one_line(exc, _MAX_MESSAGE)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("adaptrack: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    handlers: dict[str, Callable[[argparse.Namespace], int]] = {
        "analyze": _analyze,
        "list": _list,
        "run": _run,
        "compare": _compare,
        "reproduce": _reproduce,
        "robot": _robot.run,
        "decentralized": _decentralized.run,
        "robustness": robustness_command,
        "sweep": sweep_command,
        "export": _export.run,
        "warmup": _warmup,
    }
    handler = handlers[args.command]
    try:
        return handler(args)
    except KeyboardInterrupt:
        if args.debug:
            traceback.print_exc()
        print("adaptrack: interrupted; no half-written output was left", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (AdaptrackError, OSError) as exc:
        if args.debug:
            traceback.print_exc()
        print(f"adaptrack: error: {one_line(exc, _MAX_MESSAGE)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # a bug: say so in one line, traceback with --debug
        if args.debug:
            traceback.print_exc()
        text = one_line(f"{type(exc).__name__}: {exc}", _MAX_MESSAGE)
        print(
            f"adaptrack: internal error: {text} (rerun with --debug for the traceback)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
