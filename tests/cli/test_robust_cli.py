"""The command line under misuse: one-line errors, nothing half-written, Ctrl-C, warnings."""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import pytest

import adaptrack.report
import adaptrack.scenarios
from adaptrack.cli import main
from adaptrack.scenarios._output import PARTIAL_PREFIX

MODEL = textwrap.dedent("""
    name = "div"
    states = ["x1", "x2"]
    inputs = ["u"]
    [parameters]
    p = 1.0
    [dynamics]
    x1 = "x2"
    x2 = "p/x1 + u"
    [outputs]
    y = "x1"
""")
SCENARIO = textwrap.dedent("""
    name = "sdiv"
    plant = "div.toml"
    [reference]
    kind = "sinusoid"
    amplitude = 0.25
    frequency = 2.0
    [simulation]
    t_final = 0.5
    n_points = 51
    backend = "numpy"  # no compile: keeps the test fast
    [[design]]
    label = "fixed"
    method = "nonadaptive"
    gains = [-2.0, -1.0]
    phat = 1.0
""")


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and "usage:" not in err
    assert err.startswith("adaptrack: error: ")
    return err[len("adaptrack: error: ") : -1]


@pytest.mark.parametrize(
    "argv,expected",
    [
        ([], "the following arguments are required: COMMAND (see 'adaptrack --help')"),
        (
            ["analyze"],
            "the following arguments are required: MODEL (see 'adaptrack analyze --help')",
        ),
        (["frobnicate"], "argument COMMAND: invalid choice: 'frobnicate'"),
        (["analyze", "ex3_8_1", "--format", "pdf"], "argument --format: invalid choice: 'pdf'"),
        (["run", "ex3_8_1", "--bogus"], "unrecognized arguments: --bogus"),
    ],
)
def test_usage_errors_are_one_line(argv, expected, capsys):
    assert main(argv) == 2
    assert one_line_error(capsys).startswith(expected)


def test_help_still_shows_the_usage(capsys):
    assert main(["--help"]) == 0
    assert capsys.readouterr().out.startswith("usage: adaptrack")


def test_path_kinds_and_escaped_names(tmp_path: Path, capsys):
    (tmp_path / "d.toml").mkdir()
    assert main(["analyze", str(tmp_path / "d.toml")]) == 2
    assert one_line_error(capsys) == f"{tmp_path / 'd.toml'}: a directory, not a file"
    assert main(["analyze", ""]) == 2
    assert one_line_error(capsys) == "empty path: give a model file or bundled plant"
    assert main(["analyze", str(tmp_path / "a\x1b[2Jb.toml")]) == 2
    assert one_line_error(capsys) == f"{tmp_path}/a\\x1b[2Jb.toml: no such file"


def test_analyze_out_onto_the_model_file_is_refused(tmp_path: Path, capsys):
    model = tmp_path / "m.toml"
    model.write_text(MODEL, encoding="utf-8")
    assert main(["analyze", str(model), "--out", str(model)]) == 2
    assert one_line_error(capsys) == f"--out {model} is the model file itself; choose another file"
    assert model.read_text(encoding="utf-8") == MODEL
    out = tmp_path / "analysis.txt"
    assert main(["analyze", str(model), "--out", str(out)]) == 0
    assert out.read_text(encoding="utf-8").startswith("Analysis of div\n")
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(PARTIAL_PREFIX)]


def test_bundled_name_and_a_local_folder_give_a_one_line_warning(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ex3_8_1").mkdir()
    assert main(["analyze", "ex3_8_1", "--format", "json"]) == 0
    err = capsys.readouterr().err
    assert err == (
        "adaptrack: warning: 'ex3_8_1' is the bundled one; a local 'ex3_8_1' also exists: "
        "write './ex3_8_1' to use the local one\n"
    )


def test_every_run_failing_at_t0_exits_2_with_the_reason(tmp_path: Path, capsys):
    # x1 = 0 (the default x0, the operating point) divides by zero in p/x1
    (tmp_path / "div.toml").write_text(MODEL, encoding="utf-8")
    (tmp_path / "s.toml").write_text(SCENARIO, encoding="utf-8")
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("[sdiv 1/1] fixed: NON_FINITE at t = 0")
    assert err[1] == (
        "adaptrack: error: every run stopped at t = 0 (first: fixed: NON_FINITE: a NaN/inf in "
        "the closed-loop derivative at t = 0 (state at the stop: x1 = 0, x2 = 0)); check x0 "
        "and the model's domain"
    )
    assert list((tmp_path / "out").iterdir()) == []  # nothing half-written


def test_a_declared_domain_refuses_x0_before_running(tmp_path: Path, capsys):
    (tmp_path / "div.toml").write_text(MODEL + '[domain]\nx1 = "> 0"\n', encoding="utf-8")
    (tmp_path / "s.toml").write_text(SCENARIO, encoding="utf-8")
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out")]) == 2
    assert "operating point (x1 = 0, x2 = 0) is outside the domain (x1 > 0 fails)" in (
        one_line_error(capsys)
    )
    (tmp_path / "div.toml").write_text(
        MODEL + '[operating_point]\nx1 = 1.0\n[domain]\nx1 = "> 0"\n', encoding="utf-8"
    )
    (tmp_path / "s.toml").write_text(
        SCENARIO.replace('backend = "numpy"', 'backend = "numpy"\nx0 = [-1.0, 0.0]'),
        encoding="utf-8",
    )
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out")]) == 2
    assert one_line_error(capsys).endswith(
        "simulation.x0: [-1.0, 0.0] is outside the model's domain (x1 > 0 fails); choose x0 "
        "inside it"
    )


@pytest.mark.parametrize("failure", [KeyboardInterrupt, RuntimeError])
def test_a_failed_or_interrupted_run_leaves_nothing_half_written(
    failure, tmp_path: Path, monkeypatch, capsys
):
    out = tmp_path / "out"
    (out / "ex3_8_1").mkdir(parents=True)
    (out / "ex3_8_1" / "earlier.txt").write_text("kept", encoding="utf-8")

    def run_then_fail(scenario, *, out_dir, progress):
        # write a genuine part of a run folder, then fail while the report is made
        (Path(out_dir) / scenario.name).mkdir()
        (Path(out_dir) / scenario.name / "config.json").write_text("{}", encoding="utf-8")
        raise failure("stopped")

    monkeypatch.setattr(adaptrack.scenarios, "run_scenario", run_then_fail)
    code = main(["run", "ex3_8_1", "--quick", "--out", str(out)])
    err = capsys.readouterr().err
    if failure is KeyboardInterrupt:
        assert code == 130
        assert err == "adaptrack: interrupted; no half-written output was left\n"
    else:
        assert code == 3 and err.count("\n") == 1
    # the earlier folder is untouched and no temporary folder is left
    assert sorted(p.name for p in out.iterdir()) == ["ex3_8_1"]
    assert [p.name for p in (out / "ex3_8_1").iterdir()] == ["earlier.txt"]


def test_a_successful_run_replaces_the_folder_whole(tmp_path: Path, monkeypatch, capsys):
    (tmp_path / "m.toml").write_text(MODEL.replace("p/x1 + u", "p*x1 + u"), encoding="utf-8")
    (tmp_path / "s.toml").write_text(
        SCENARIO.replace("div.toml", "m.toml").replace('name = "sdiv"', 'name = "lin"'),
        encoding="utf-8",
    )
    out = tmp_path / "out"
    (out / "lin").mkdir(parents=True)
    (out / "lin" / "stale.txt").write_text("from an earlier run", encoding="utf-8")
    monkeypatch.setattr(
        adaptrack.report, "write_run_report", lambda result: Path(result.out_dir) / "report.html"
    )
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(out)]) == 0
    stdout = capsys.readouterr().out
    assert stdout.splitlines()[-1] == f"wrote {out / 'lin'}"
    names = sorted(p.name for p in (out / "lin").iterdir())
    assert names == ["claims.json", "config.json", "data", "manifest.json", "metrics.json"]
    assert sorted(p.name for p in out.iterdir()) == ["lin"]
    mode = (out / "lin").stat().st_mode & 0o777
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o777 & ~umask


def test_progress_bar_on_a_terminal(monkeypatch):
    import io
    import time

    from adaptrack.cli import _main

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    term = Terminal()
    monkeypatch.setattr(_main.sys, "stderr", term)
    with _main._Status("demo") as status:
        status.line("[demo 1/3] a: OK", 1, 3)
        deadline = time.monotonic() + 30  # the thread refreshes the bar once a second
        while term.getvalue().count("1/3") < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        status.line("[demo 2/3] b: OK", 2, 3)
    text = term.getvalue()
    assert "[demo 1/3] a: OK\n" in text and "[demo 2/3] b: OK\n" in text
    # the bar: what runs, how far, the rate in runs per second
    assert "demo (Ctrl-C stops)" in text and "2/3" in text and "run/s" in text


def test_no_status_line_when_not_a_terminal(capsys):
    from adaptrack.cli import _main

    with _main._Status("demo") as status:
        status.line("[demo 1/1] a: OK", 1, 1)
    assert capsys.readouterr().err == "[demo 1/1] a: OK\n"
