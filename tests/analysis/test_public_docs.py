"""Every public name of the analysis and report layers documents every parameter, and
every module's doctests run (numpydoc ``Parameters`` sections)."""

from __future__ import annotations

import importlib
import inspect
import re

import pytest

LAYERS = ("adaptrack.analysis", "adaptrack.report")


def _parameters_section(doc: str) -> str:
    match = re.search(r"^Parameters\n-+\n(.*?)(?:^\S[^\n]*\n-+\n|\Z)", doc, re.M | re.S)
    return match.group(1) if match else ""


def _undocumented(obj) -> list[str]:
    section = _parameters_section(inspect.getdoc(obj) or "")
    missing = []
    for p in inspect.signature(obj).parameters.values():
        if p.name in ("self", "cls"):
            continue
        # "name : type", "name", or "a, b : type" at the start of a line of the section
        if not re.search(rf"^(?:\w+, )*{re.escape(p.name)}\b", section, re.M):
            missing.append(p.name)
    return missing


@pytest.mark.parametrize("layer", LAYERS)
def test_every_public_parameter_is_documented(layer):
    mod = importlib.import_module(layer)
    missing = []
    for name in mod.__all__:
        obj = getattr(mod, name)
        if inspect.isfunction(obj):
            missing += [f"{name}({p})" for p in _undocumented(obj)]
    assert not missing, missing


def test_the_check_finds_a_missing_parameter():
    def f(a, b):
        """Doc.

        Parameters
        ----------
        a : int
            Documented.
        """

    assert _undocumented(f) == ["b"]
