"""The maglev example of docs/examples/maglev runs end to end and prints what its
README documents.

The quick scenario runs through ``adaptrack run`` (the command line, from the scenario
file with its declared domain and ``[[stop]]`` events); its output must equal the
README's quick-run block line for line. The README's Python snippets run as doctests
(trim, linearization, the designs). The full five-second run is checked the same way
against the full-run block, marked slow.
"""

from __future__ import annotations

import doctest
import re
from pathlib import Path

import pytest

from adaptrack.cli import main

ROOT = Path(__file__).resolve().parents[2]
FOLDER = ROOT / "docs" / "examples" / "maglev"
README = FOLDER / "README.md"


def _block(marker: str) -> list[str]:
    text = README.read_text(encoding="utf-8")
    found = re.search(rf"<!-- {marker} -->\n```text\n(.*?)```", text, re.S)
    assert found, f"no {marker} block in {README}"
    return found.group(1).splitlines()


def _printed(capsys, *args: str, out: Path) -> list[str]:
    assert main(["run", str(FOLDER / "scenario.toml"), *args, "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1] == f"wrote {out / 'maglev'}"
    return lines[:-1]


def test_quick_run_prints_the_documented_lines(tmp_path: Path, capsys):
    assert _printed(capsys, "--quick", out=tmp_path) == _block("quick-run")
    # the run folder records the stops; the report shows the gains the run printed
    config = (tmp_path / "maglev" / "config.json").read_text()
    assert "ball falls out of range" in config and "x1 >= 0.05" in config
    page = (tmp_path / "maglev" / "report.html").read_text()
    assert "<h4>Adaptation gains</h4>" in page
    assert "<td>algorithm II, suggested W</td><td>p_hat</td><td>[[10]]</td>" in page


def test_readme_python_snippets(monkeypatch):
    monkeypatch.chdir(ROOT)  # the snippets load the model by its path from the root
    result = doctest.testfile(str(README), module_relative=False, verbose=False)
    assert result.attempted >= 10 and result.failed == 0


@pytest.mark.slow
def test_full_run_prints_the_documented_lines(tmp_path: Path, capsys):
    assert _printed(capsys, out=tmp_path) == _block("full-run")
