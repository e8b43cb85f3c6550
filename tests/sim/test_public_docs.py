"""Every public name of codegen and sim documents its parameters; doctests run."""

from __future__ import annotations

import dataclasses
import enum
import inspect
import re

import adaptrack.codegen
import adaptrack.sim

LAYERS = [adaptrack.codegen, adaptrack.sim]


def _parameters(obj):
    if inspect.isclass(obj):
        if issubclass(obj, (BaseException, enum.Enum)) or not dataclasses.is_dataclass(obj):
            return []
        return [f.name for f in dataclasses.fields(obj) if f.init]
    if inspect.isfunction(obj):
        out = []
        for p in inspect.signature(obj).parameters.values():
            out.append("**" + p.name if p.kind is p.VAR_KEYWORD else p.name)
        return out
    return []


def test_every_public_parameter_is_documented():
    missing = []
    for layer in LAYERS:
        for name in layer.__all__:
            obj = getattr(layer, name)
            doc = inspect.getdoc(obj) or ""
            for label in _parameters(obj):
                bare = label.lstrip("*")
                if not re.search(rf"^{re.escape(label)}\b|[ ,]{re.escape(bare)}\b", doc, re.M):
                    missing.append(f"{layer.__name__}.{name}({label})")
    assert not missing, missing


def test_every_public_function_and_class_has_an_example():
    without = [
        f"{layer.__name__}.{name}"
        for layer in LAYERS
        for name in layer.__all__
        if (
            inspect.isfunction(getattr(layer, name))
            or dataclasses.is_dataclass(getattr(layer, name))
        )
        and ">>>" not in (inspect.getdoc(getattr(layer, name)) or "")
    ]
    assert not without, without
