"""Commands made for plant scenarios refuse the other kinds with one line (exit 2)."""

from __future__ import annotations

import pytest

from adaptrack.cli import main


@pytest.mark.parametrize(
    ("command", "needle"),
    [
        (["compare", "ex6_4_1", "--quick"], "is a constrained scenario; compare runs"),
        (["compare", "sec8_2", "--quick"], "is a decentralized scenario; compare runs"),
        (["export", "ex6_4_1", "--lang", "c"], "is not a plant scenario"),
        (["export", "sec8_2", "--lang", "c"], "is not a plant scenario"),
        (["export", "sec6_2", "--lang", "c"], "is not a plant scenario"),
        (["sweep", "ex6_4_1"], "has no [sweep] table"),
        (["sweep", "sec8_2"], "has no [sweep] table"),
    ],
)
def test_plant_commands_refuse_other_scenario_kinds(command, needle, tmp_path, capsys):
    code = main([*command, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert needle in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
