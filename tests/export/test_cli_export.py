"""``adaptrack export`` and ``adaptrack --version`` through the CLI, in process."""

from __future__ import annotations

import re

from adaptrack.cli import main
from adaptrack.export import export_controller
from adaptrack.scenarios import load_scenario
from adaptrack.synthesis import method
from export._exported import build_c


def test_export_writes_the_c_files_of_the_chosen_run(tmp_path, capsys):
    out = tmp_path / "ctl"
    code = main(
        ["export", "ex3_8_1", "--out", str(out), "--design", "mrac phat0=5", "--ts", "1e-3"]
    )
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "ex3_8_1_mrac_phat0_5.c",
        "ex3_8_1_mrac_phat0_5.h",
    ]
    header = (out / "ex3_8_1_mrac_phat0_5.h").read_text()
    source = (out / "ex3_8_1_mrac_phat0_5.c").read_text()
    assert "#define EX3_8_1_MRAC_PHAT0_5_TS 0.001" in header
    assert "#define EX3_8_1_MRAC_PHAT0_5_ORDER 4" in header
    # the run's phat0 = 5 is c(0)[0]; the rest is the library's export of the same design
    assert re.search(r"s->c\[0\] = 5\.0;", source)
    scenario = load_scenario("ex3_8_1")
    spec = next(s for s in scenario.designs if s.label == "mrac phat0=5")
    design = method(spec.method).synthesize(scenario.plant, **spec.options)
    lib = export_controller(design, lang="c", ts=1e-3, name="ex3_8_1_mrac_phat0_5").files
    body = source.split("#include <math.h>", 1)[1]
    assert body == lib["ex3_8_1_mrac_phat0_5.c"].split("#include <math.h>", 1)[1]
    assert "wrote" in capsys.readouterr().out


def test_export_python_runs(tmp_path):
    code = main(
        ["export", "ex6_3_1", "--lang", "python", "--out", str(tmp_path), "--design", "nonadaptive"]
    )
    assert code == 0
    assert [p.name for p in tmp_path.iterdir()] == ["ex6_3_1_nonadaptive.py"]


def test_exported_default_design_compiles(tmp_path):
    scenario = load_scenario("ex4_3_alg4")
    spec = scenario.designs[0]
    design = method(spec.method).synthesize(scenario.plant, **spec.options)
    ctl = build_c(design, tmp_path, "alg4")
    state = ctl.init()
    u = ctl.step(state, [0.1, -0.2], [0.0] * len(design.reference_symbols), 1e-3)
    assert u.shape == (1,) and abs(u[0]) < 1e6


def test_export_errors_are_one_line_with_exit_2(tmp_path, capsys):
    for argv, words in (
        (["export", "ex3_8_1", "--out", str(tmp_path), "--design", "nope"], "choose one of"),
        (["export", "ex3_8_1", "--out", str(tmp_path), "--lang", "rust"], "lang must be one of"),
        (["export", "ex3_8_1", "--out", str(tmp_path), "--ts", "0"], "ts must be a positive"),
        (["export", "no_such_scenario", "--out", str(tmp_path)], "no_such_scenario"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert words in err and err.count("\n") == 1, err
