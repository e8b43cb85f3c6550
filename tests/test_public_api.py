"""The public surface is documented and its examples run.

- every module of the package runs its docstring examples as doctests;
- every public function of every layer (the names in each layer's ``__all__``)
  and every public class with a hand-written constructor documents every
  parameter of its signature (numpydoc ``Parameters`` entries); frozen
  dataclasses and enums describe their fields in their own docstrings;
- the root package exports the common path, so one import serves the README
  example.
"""

from __future__ import annotations

import dataclasses
import doctest
import enum
import importlib
import inspect
import pkgutil
import re

import pytest

import adaptrack

LAYERS = [
    "model",
    "geometry",
    "synthesis",
    "codegen",
    "sim",
    "analysis",
    "scenarios",
    "report",
    "cli",
]


def _all_modules() -> list[str]:
    names = ["adaptrack"]
    for info in pkgutil.walk_packages(adaptrack.__path__, prefix="adaptrack."):
        # __main__ runs the CLI when imported
        if not info.name.endswith("__main__"):
            names.append(info.name)
    return sorted(names)


@pytest.mark.parametrize("name", _all_modules())
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    assert result.failed == 0, f"{result.failed} doctest(s) failed in {name}"


def _documented(doc: str, name: str, star: str = "") -> bool:
    label = star + name
    # "name : type", "name, other : type" or "*args"/"**kwargs" at the start of a line
    pattern = rf"^\s*(?:\w+, )*{re.escape(label)}\b|^\s*[\w, ]*, {re.escape(name)}\b"
    return re.search(pattern, doc, re.M) is not None


def _undocumented_parameters(qualname: str, obj) -> list[str]:
    doc = inspect.getdoc(obj) or ""
    target = obj
    if inspect.isclass(obj):
        if dataclasses.is_dataclass(obj) or issubclass(obj, (enum.Enum, BaseException)):
            return []
        target = obj.__init__
        if target is object.__init__:
            return []
        doc = doc + "\n" + (inspect.getdoc(target) or "")
    try:
        signature = inspect.signature(target)
    except (TypeError, ValueError):
        return []
    missing = []
    for p in signature.parameters.values():
        if p.name in ("self", "cls"):
            continue
        star = "**" if p.kind is p.VAR_KEYWORD else "*" if p.kind is p.VAR_POSITIONAL else ""
        if not _documented(doc, p.name, star):
            missing.append(f"{qualname}({star}{p.name})")
    return missing


@pytest.mark.parametrize("layer", LAYERS)
def test_every_public_parameter_is_documented(layer):
    module = importlib.import_module(f"adaptrack.{layer}")
    missing = []
    for name in getattr(module, "__all__", ()):
        obj = getattr(module, name)
        if inspect.isfunction(obj) or (
            inspect.isclass(obj) and obj.__module__.startswith("adaptrack")
        ):
            missing += _undocumented_parameters(f"{layer}.{name}", obj)
    assert not missing, missing


def test_root_exports_the_common_path():
    for name in ("Plant", "analyze", "simulate", "SimOptions", "Trajectory", "mrac", "exact"):
        assert name in adaptrack.__all__, name
        assert getattr(adaptrack, name) is not None
    from adaptrack import sim, synthesis

    assert adaptrack.simulate is sim.simulate
    assert adaptrack.mrac is synthesis.mrac
