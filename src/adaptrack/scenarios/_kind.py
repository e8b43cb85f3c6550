"""The scenario-kind protocol: what every kind of scenario file offers (:class:`ScenarioKind`).

Scenario files come in kinds: a plant (``plant = ...``, thesis Ch. 3-7), a rigid
robot (``robot = ...``, §6.2), a robot on a constraint (``robot`` and a
``[constrained]`` table, §6.4, §7.6) and a decentralized problem (``kind =
"decentralized"``, Ch. 8). Each is its own frozen dataclass with its own parser and
runner; what the rest of adaptrack needs from any of them is this protocol: how a
file of the kind is recognised and parsed (:data:`PARSERS`), how it runs
(:meth:`ScenarioKind.run`), its claims, and its optional capabilities as declared
attributes with defaults, read without ``isinstance`` or ``getattr``:

- ``sweep``: the ``[sweep]`` table (None: the kind has none);
- ``sensitivity``: the ``[sensitivity]`` sweep over Gamma and P1(0) (None: none);
- ``thesis_figures``: which report figures redraw the source's figures (``()``);
- ``comparable``: ``adaptrack compare`` can run its designs side by side;
- ``exportable``: ``adaptrack export`` can write its controllers as code.

The report section of a kind lives in the report layer (a later layer), keyed by
``kind`` (``adaptrack.report._reproduce``). ``docs/scenarios.md`` ("Adding a scenario
kind") lists the steps.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from ._claims import ClaimSpec

__all__ = ["PARSERS", "KindParser", "ScenarioKind"]

#: ``progress(index, total, run)`` after each run of a scenario
Progress = Callable[[int, int, Any], None]


@runtime_checkable
class ScenarioKind(Protocol):
    """A loaded scenario of any kind: identification, claims, capabilities and its runner.

    Attributes
    ----------
    kind
        ``"plant"``, ``"robot"``, ``"constrained"`` or ``"decentralized"``: the report
        layer draws a kind's section by this name.
    name, title, description, source
        Identification; ``source`` cites the thesis.
    path, quick
        The scenario file (None for text), and whether this is the ``--quick`` copy.
    claims, assumptions
        The claims with their checks; the settings the thesis does not give.
    sweep, sensitivity, thesis_figures, comparable, exportable
        The optional capabilities (module docstring); a kind without one declares its
        default (None, ``()`` or False).

    Parameters
    ----------
    *args
        Unused: a protocol is not instantiated; each kind's class implements it.
    **kwargs
        Unused, as ``*args``.

    Examples
    --------
    >>> from adaptrack.scenarios import load_scenario
    >>> s = load_scenario("sec8_2")
    >>> isinstance(s, ScenarioKind), s.kind, s.comparable, s.sweep
    (True, 'decentralized', False, None)
    """

    @property
    def kind(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def title(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def path(self) -> str | None: ...
    @property
    def quick(self) -> bool: ...
    @property
    def claims(self) -> tuple[ClaimSpec, ...]: ...
    @property
    def assumptions(self) -> tuple[Any, ...]: ...
    @property
    def sweep(self) -> Any: ...
    @property
    def sensitivity(self) -> Any: ...
    @property
    def thesis_figures(self) -> tuple[tuple[str, str], ...]: ...
    @property
    def comparable(self) -> bool: ...
    @property
    def exportable(self) -> bool: ...

    def quick_version(self) -> Any:
        """A shortened copy for smoke tests (``--quick``)."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario as plain JSON types (``config.json``)."""
        ...

    def run(self, *, out_dir: str | Path | None = None, progress: Progress | None = None) -> Any:
        """Run every design, measure the runs and decide every claim (``run_scenario``)."""
        ...


@dataclass(frozen=True, kw_only=True)
class KindParser:
    """How the files of one scenario kind are recognised and read.

    Attributes
    ----------
    name
        The kind (``ScenarioKind.kind``; the plant parser also reads robot files).
    matches
        ``matches(data)``: whether a parsed TOML table is a file of this kind.
    parse
        ``parse(data, filename=..., base_dir=...)``: the scenario, or a
        ``ScenarioError`` with every problem.
    """

    name: str
    matches: Callable[[dict[str, Any]], bool]
    parse: Callable[..., Any]


def _constrained(data: dict[str, Any]) -> bool:
    from ._constrained_specs import is_constrained

    return is_constrained(data)


def _parse_constrained(data: dict[str, Any], *, filename: str, base_dir: Any) -> Any:
    from ._constrained_specs import parse_constrained

    return parse_constrained(data, filename=filename, base_dir=Path(base_dir) if base_dir else None)


def _parse_decentralized(data: dict[str, Any], *, filename: str, base_dir: Any) -> Any:
    from ._decentralized_run import run_labels
    from ._decentralized_specs import parse_decentralized

    return parse_decentralized(data, filename=filename, base_dir=base_dir, run_labels=run_labels)


def _parse_plant(data: dict[str, Any], *, filename: str, base_dir: Any) -> Any:
    from ._config import parse_plant_scenario

    return parse_plant_scenario(data, filename=filename, base_dir=base_dir)


#: the kinds in the order they are tried; the last (plant and robot files) takes the rest
PARSERS: tuple[KindParser, ...] = (
    KindParser(name="constrained", matches=_constrained, parse=_parse_constrained),
    KindParser(
        name="decentralized",
        matches=lambda data: data.get("kind") == "decentralized",
        parse=_parse_decentralized,
    ),
    KindParser(name="plant", matches=lambda data: True, parse=_parse_plant),
)
