"""The terminal: ``adaptrack --version`` and the metrics table at the end of ``adaptrack run``."""

from __future__ import annotations

import json

from adaptrack import __version__
from adaptrack.cli import main
from cli.test_run import CUSTOM, FIRST_ORDER


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"adaptrack {__version__}"


def test_run_ends_with_the_metrics_table(tmp_path, capsys):
    # a user's first-order plant (NumPy backend, no compile): one adaptive run that tracks
    # and one that diverges, whose undefined numbers print as "-"
    (tmp_path / "plants").mkdir()
    (tmp_path / "plants" / "first.toml").write_text(FIRST_ORDER)
    (tmp_path / "custom.toml").write_text(CUSTOM)
    assert main(["run", str(tmp_path / "custom.toml"), "--out", str(tmp_path / "o")]) == 0
    lines = capsys.readouterr().out.rstrip("\n").splitlines()
    records = json.loads((tmp_path / "o" / "custom" / "metrics.json").read_text())["runs"]
    assert [r["status"] for r in records] == ["OK", "STATE_BOUND"]
    assert lines[-1] == f"wrote {tmp_path / 'o' / 'custom'}"
    table = lines[-2 - len(records) : -1]
    head = table[0].split()
    assert head == [
        "label", "status", "t_stop", "rms_e1_tail", "max_abs_e1_tail", "control_effort",
        "lyapunov_ok",
    ]  # fmt: skip
    for line, record in zip(table[1:], records, strict=True):
        assert line.startswith(record["label"])
        cells = line[len(record["label"]) :].split()
        want = [record["status"]] + [
            f"{record[k]:.4g}"
            for k in ("t_stop", "rms_e1_tail", "max_abs_e1_tail", "control_effort")
        ]
        ok = record["lyapunov_ok"]
        want.append("-" if ok is None else ("yes" if ok else "no"))
        assert cells == want
