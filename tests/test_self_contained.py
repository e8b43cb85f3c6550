"""The project stands on its own: no shipped file points outside the repository.

Shipped files (the package, its data, the docs, the tests, the benchmarks and the
README) cite the thesis by equation, section and figure number and the project's
own ``docs/`` pages; they never name the team's design notes, the thesis's text
file or its line numbers, or a path of a particular machine. Every relative link
of a Markdown page resolves to a file of the repository.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ("src", "docs", "tests", "benchmarks", "README.md", "pyproject.toml")
# assembled from pieces so that this file does not match itself
_NOTES = "|".join(
    n + r"\.md" for n in ("MATH", "ARCHITECTURE", "PERFORMANCE", "STYLE", "DEVELOPERS")
)
FORBIDDEN = re.compile(
    rf"(?:{_NOTES})|thesis\.txt|\.\./shared|\blines? ~?\d{{3,4}}\b|(?<![\w.])/(?:work|root|home)/"
)


def _tracked() -> list[Path]:
    try:
        out = subprocess.run(
            ["git", "ls-files", *SHIPPED], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [ROOT / line for line in out.splitlines() if line]


def _text(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8")
    except (UnicodeDecodeError, OSError):
        return None


def test_no_shipped_file_names_a_file_outside_the_repository():
    me = Path(__file__).resolve()
    hits = []
    for path in _tracked():
        if path.resolve() == me:
            continue
        text = _text(path)
        if text is None:
            continue
        for number, line in enumerate(text.splitlines(), 1):
            if FORBIDDEN.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()[:120]}")
    assert not hits, "\n".join(hits)


def test_the_pattern_catches_what_it_is_for():
    # pieces joined at run time, so that no line of this file names what it forbids
    notes, text, shared, machine = "MATH" + ".md", "thesis" + ".txt", ".." + "/shared", "/" + "work"
    for bad in (
        f"see {notes} erratum 4",
        f"({text} lines 1041-1098)",
        f"{shared}/design",
        "section 4.5 (lines ~1620)",
        f"{machine}/main/src",
    ):
        assert FORBIDDEN.search(bad), bad
    for good in ("docs/errata.md L4", "(3.4.2)", "Fig. 7.4.1", "src/adaptrack/model"):
        assert not FORBIDDEN.search(good), good


_LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def test_every_relative_markdown_link_resolves():
    broken = []
    for path in _tracked():
        if path.suffix != ".md":
            continue
        for target in _LINK.findall(_text(path) or ""):
            if re.match(r"[a-z]+:", target):  # http:, https:, mailto:
                continue
            if not (path.parent / target).exists():
                broken.append(f"{path.relative_to(ROOT)} -> {target}")
    assert not broken, broken
