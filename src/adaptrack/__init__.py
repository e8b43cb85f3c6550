"""adaptrack: adaptive tracking control of feedback-linearizable nonlinear systems.

The common path is exported here, so one import serves it::

    from adaptrack import Plant, analyze, mrac, simulate

The names load their layer on first use (PEP 562), so ``import adaptrack``
itself stays cheap; the layers are ``adaptrack.model``, ``geometry``,
``synthesis``, ``codegen``, ``sim``, ``analysis``, ``scenarios``, ``report``
and ``cli``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ._errors import AdaptrackError as AdaptrackError
from ._errors import AnalysisError as AnalysisError
from ._errors import ExpressionError as ExpressionError
from ._errors import ModelError as ModelError
from ._errors import ModelFileError as ModelFileError
from ._errors import ProblemsError as ProblemsError
from ._version import __version__ as __version__

if TYPE_CHECKING:
    from .geometry import Analysis as Analysis
    from .geometry import analyze as analyze
    from .model import FastSubsystem as FastSubsystem
    from .model import Plant as Plant
    from .model import bundled_names as bundled_names
    from .model import load_model as load_model
    from .model import parse_model as parse_model
    from .scenarios import Comparison as Comparison
    from .scenarios import compare as compare
    from .sim import SimOptions as SimOptions
    from .sim import Status as Status
    from .sim import Trajectory as Trajectory
    from .sim import simulate as simulate
    from .sim import simulate_batch as simulate_batch
    from .synthesis import Design as Design
    from .synthesis import augmented_error as augmented_error
    from .synthesis import exact as exact
    from .synthesis import input_output as input_output
    from .synthesis import mrac as mrac
    from .synthesis import nonadaptive as nonadaptive
    from .synthesis import pole_placement as pole_placement

# public name -> the layer that defines it; loaded on first access
_LAZY = {
    "Analysis": "geometry",
    "analyze": "geometry",
    "FastSubsystem": "model",
    "Plant": "model",
    "bundled_names": "model",
    "load_model": "model",
    "parse_model": "model",
    "Comparison": "scenarios",
    "compare": "scenarios",
    "SimOptions": "sim",
    "Status": "sim",
    "Trajectory": "sim",
    "simulate": "sim",
    "simulate_batch": "sim",
    "Design": "synthesis",
    "augmented_error": "synthesis",
    "exact": "synthesis",
    "input_output": "synthesis",
    "mrac": "synthesis",
    "nonadaptive": "synthesis",
    "pole_placement": "synthesis",
}


def __getattr__(name: str) -> Any:
    layer = _LAZY.get(name)
    if layer is None:
        raise AttributeError(f"module 'adaptrack' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{layer}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "AdaptrackError",
    "Analysis",
    "AnalysisError",
    "Comparison",
    "Design",
    "ExpressionError",
    "FastSubsystem",
    "ModelError",
    "ModelFileError",
    "Plant",
    "ProblemsError",
    "SimOptions",
    "Status",
    "Trajectory",
    "analyze",
    "augmented_error",
    "bundled_names",
    "compare",
    "exact",
    "input_output",
    "load_model",
    "mrac",
    "nonadaptive",
    "parse_model",
    "pole_placement",
    "simulate",
    "simulate_batch",
]
