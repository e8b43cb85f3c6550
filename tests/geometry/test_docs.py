"""Every public name of ``adaptrack.geometry`` documents its parameters and fields,
and every public function has an example that runs as a doctest."""

from __future__ import annotations

import dataclasses
import doctest
import inspect
import re

import pytest

import adaptrack.geometry as geo


def _documented(doc: str, name: str) -> bool:
    # numpydoc: "name" alone or in a comma list ("f, g") at the start of a line
    return bool(re.search(rf"^(\w+, )*{re.escape(name)}(, \w+)*\s*$", doc, re.M))


@pytest.mark.parametrize("name", geo.__all__)
def test_every_parameter_and_field_is_documented(name):
    obj = getattr(geo, name)
    doc = inspect.getdoc(obj) or ""
    assert doc, f"{name} has no docstring"
    if inspect.isfunction(obj):
        assert "Parameters\n----------" in doc, f"{name}: no Parameters section"
        names = list(inspect.signature(obj).parameters)
    else:
        assert dataclasses.is_dataclass(obj), name
        assert "Attributes\n----------" in doc, f"{name}: no Attributes section"
        names = [f.name for f in dataclasses.fields(obj) if not f.name.startswith("_")]
    missing = [n for n in names if not _documented(doc, n)]
    assert not missing, f"{name}: undocumented {missing}"


@pytest.mark.parametrize("name", [n for n in geo.__all__ if inspect.isfunction(getattr(geo, n))])
def test_every_public_function_has_a_running_example(name):
    obj = getattr(geo, name)
    tests = doctest.DocTestFinder().find(obj, name, globs=vars(inspect.getmodule(obj)).copy())
    examples = [t for t in tests if t.examples]
    assert examples, f"{name} has no example"
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    for t in examples:
        runner.run(t)
    assert runner.failures == 0
