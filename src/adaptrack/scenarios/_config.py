"""Scenario files: a plant, a reference, simulation settings, designs and claims.

The format is documented in ``docs/scenarios.md``. A file is read with
``tomllib`` and checked field by field (:mod:`._schema`): unknown keys,
wrong types and wrong sizes are collected and raised once as a
:class:`~._schema.ScenarioError` whose one-line message names the file and
each field. Nothing in a file is executed: an ``expression`` reference is
parsed by the model layer's whitelisting parser with the single name ``t``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from .._errors import AdaptrackError
from .._sources import loads_toml, read_toml_source
from ..model import Plant, load_model
from ._claims import ClaimSpec, parse_claim
from ._designs import DesignSpec, parse_designs
from ._schema import MISSING, Fields, ScenarioError
from ._specs import (
    AssumptionSpec,
    ReferenceSpec,
    SensitivitySpec,
    SimulationSpec,
    check_memory,
    check_references,
    parse_assumption,
    parse_reference,
    parse_sensitivity,
    parse_simulation,
)
from ._stops import StopSpec, parse_stops

__all__ = [
    "QUICK_N_POINTS",
    "QUICK_T_FINAL",
    "Scenario",
    "bundled_scenarios",
    "load_scenario",
    "parse_scenario",
]

_TOP_KEYS = (
    "name",
    "title",
    "description",
    "source",
    "plant",
    "robot",
    "reference",
    "simulation",
    "design",
    "claim",
    "assumption",
    "sensitivity",
    "thesis_figures",
    "stop",
    "sweep",
)
#: The figures a run report draws, which ``[thesis_figures]`` may match to the source's.
FIGURE_NAMES = ("tracking", "e1", "e2", "u", "x", "beta_hat", "mhat", "phat", "V", "sensitivity")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*")  # whole name: checked with fullmatch
#: ``--quick`` runs stop at this time (or earlier when t_final is shorter) ...
QUICK_T_FINAL = 1.0
#: ... on this many output points.
QUICK_N_POINTS = 201


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A runnable scenario: everything :func:`~adaptrack.scenarios.run_scenario` needs.

    Attributes
    ----------
    name, title, description, source
        Identification; ``source`` is the thesis reference (section, figures, lines).
    plant_ref, plant, plant_file
        The plant as written in the file, the loaded :class:`~adaptrack.Plant`
        and the model file it came from (None for a bundled plant).
    reference
        One :class:`ReferenceSpec` per plant output.
    simulation
        Time span, output grid, solver and actuator settings, x(0).
    designs
        One :class:`DesignSpec` per run, after expanding lists of phat0.
    claims, assumptions, sensitivity
        The thesis's claims with their checks, the settings the thesis does
        not give (and what was chosen), and an optional sensitivity sweep.
    thesis_figures
        ``(figure, label)`` pairs: which of the source's figures a report figure
        redraws (``("e1", "Fig. 3.6")``), shown in its caption.
    stops
        The ``[[stop]]`` tables: user stop events of every run (:class:`StopSpec`).
    path
        The scenario file (None for text parsed without a file).
    quick
        True for the shortened version made by :meth:`quick_version`.
    sweep
        The ``[sweep]`` table as read (None when absent); ``adaptrack.sweep``
        checks and runs it (``docs/sweeps.md``).
    robot
        The :class:`~adaptrack.robots.Manipulator` of a robot scenario (``robot =
        ...`` in the file; ``plant`` is then its layout), else None.
    """

    name: str
    title: str
    description: str
    source: str
    plant_ref: str
    plant: Plant = field(compare=False, repr=False)
    plant_file: str | None
    reference: tuple[ReferenceSpec, ...]
    simulation: SimulationSpec
    designs: tuple[DesignSpec, ...]
    claims: tuple[ClaimSpec, ...]
    assumptions: tuple[AssumptionSpec, ...] = ()
    sensitivity: SensitivitySpec | None = None
    thesis_figures: tuple[tuple[str, str], ...] = ()
    path: str | None = None
    quick: bool = False
    stops: tuple[StopSpec, ...] = ()
    #: the ``[sweep]`` table as read, checked by ``adaptrack.sweep`` (a later layer)
    sweep: Any = field(default=None, compare=False, repr=False)
    robot: Any = field(default=None, compare=False, repr=False)

    #: ``adaptrack compare`` runs the designs of plant and robot scenarios side by side
    comparable = True

    @property
    def kind(self) -> str:
        """``"robot"`` for a robot scenario, else ``"plant"`` (:class:`~._kind.ScenarioKind`)."""
        return "plant" if self.robot is None else "robot"

    @property
    def exportable(self) -> bool:
        """``adaptrack export`` writes the controllers of plant designs (not robot laws)."""
        return self.robot is None

    def run(self, *, out_dir: str | Path | None = None, progress: Any = None) -> Any:
        """Run every design and decide every claim: :func:`~adaptrack.scenarios.run_scenario`."""
        from ._run import run_plant_scenario

        return run_plant_scenario(self, out_dir=out_dir, progress=progress)

    def events(self) -> tuple[Any, ...]:
        """The ``[[stop]]`` tables as ``adaptrack.sim.StopEvent`` objects."""
        return tuple(s.event(self.plant) for s in self.stops)

    @property
    def groups(self) -> tuple[str, ...]:
        """The design labels as written (one per ``[[design]]`` table), in order."""
        out: list[str] = []
        for d in self.designs:
            if d.group not in out:
                out.append(d.group)
        return tuple(out)

    def quick_version(self) -> Scenario:
        """A shortened copy for smoke tests (``--quick``): at most ``QUICK_T_FINAL``
        seconds on ``QUICK_N_POINTS`` points, the sweep cut to its end values."""
        sim = replace(
            self.simulation,
            t_final=min(self.simulation.t_final, QUICK_T_FINAL),
            n_points=min(self.simulation.n_points, QUICK_N_POINTS),
        )
        sens = self.sensitivity.quick_version() if self.sensitivity is not None else None
        return replace(self, simulation=sim, sensitivity=sens, quick=True)

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario as plain JSON types (written to ``config.json``)."""
        return {
            "name": self.name,
            "title": self.title,
            "description": self.description,
            "source": self.source,
            "file": self.path,
            "quick": self.quick,
            "plant": {
                "ref": self.plant_ref,
                "name": self.plant.name,
                "file": self.plant_file,
                "content_hash": self.plant.content_hash,
                "true_parameters": {
                    str(s): float(v)
                    for s, v in zip(
                        self.plant.parameter_symbols, self.plant.true_values, strict=True
                    )
                },
            },
            "reference": [r.to_dict() for r in self.reference],
            "simulation": self.simulation.to_dict(),
            "designs": [d.to_dict() for d in self.designs],
            "claims": [c.to_dict() for c in self.claims],
            "assumptions": [a.to_dict() for a in self.assumptions],
            "sensitivity": self.sensitivity.to_dict() if self.sensitivity else None,
            **({"thesis_figures": dict(self.thesis_figures)} if self.thesis_figures else {}),
            # only where given, so the config.json of earlier scenarios stays the same
            **({"stops": [s.to_dict() for s in self.stops]} if self.stops else {}),
        }


# ---------------------------------------------------------------- loading
def _bundled_root():
    return resources.files(__package__).joinpath("bundled")


def bundled_scenarios() -> list[str]:
    """Names of the scenarios shipped with adaptrack (loadable by :func:`load_scenario`)."""
    return sorted(p.name[:-5] for p in _bundled_root().iterdir() if p.name.endswith(".toml"))


def load_scenario(source: str | Path) -> Any:
    """Load a scenario from a TOML file path or the name of a bundled scenario.

    Parameters
    ----------
    source : str or Path
        A path to a ``.toml`` scenario file, or a bundled name such as
        ``"ex3_8_1"`` (see :func:`bundled_scenarios`). A bare bundled name means
        the bundled scenario even when a local file of that name exists (a
        warning says so); write a path such as ``./ex3_8_1`` for the local one.

    Returns
    -------
    ScenarioKind
        A :class:`Scenario` (plant or robot), or the scenario of another kind (a
        constrained robot, or ``kind = "decentralized"``: thesis Ch. 8,
        ``docs/decentralized.md``), as :func:`parse_scenario` reads it; every kind
        follows :class:`~._kind.ScenarioKind`.

    Raises
    ------
    ScenarioError
        If the file is missing, unreadable, not TOML, or invalid; the one-line
        message names the file and every offending field.

    Examples
    --------
    >>> s = load_scenario("ex3_8_1")
    >>> [d.label for d in s.designs]
    ['mrac phat0=2', 'mrac phat0=5', 'mrac phat0=10', 'exact']
    """
    text, filename, path = read_toml_source(
        source,
        kind="scenario file or bundled scenario",
        bundled=bundled_scenarios(),
        bundled_text=lambda name: (
            _bundled_root().joinpath(f"{name}.toml").read_text(encoding="utf-8")
        ),
        error=ScenarioError,
    )
    if path is None:
        return parse_scenario(text, filename=filename, base_dir=None)
    scenario = parse_scenario(text, filename=filename, base_dir=path.parent)
    return replace(scenario, path=str(path))


def _load_plant(ref: str, base_dir: Path | None) -> tuple[Plant, str | None]:
    looks_like_path = ref.endswith(".toml") or "/" in ref or "\\" in ref
    if not looks_like_path:
        return load_model(ref), None
    p = Path(ref)
    if not p.is_absolute():
        p = (base_dir or Path.cwd()) / p
    return load_model(p), str(p.resolve())


def parse_scenario(
    text: str, *, filename: str = "<string>", base_dir: str | Path | None = None
) -> Any:
    """Build a scenario from the text of a scenario file.

    The first kind of ``adaptrack.scenarios._kind.PARSERS`` that recognises the file
    reads it: a ``[constrained]`` table gives a constrained-robot scenario (§6.4,
    §7.6), ``kind = "decentralized"`` a
    :class:`~._decentralized_specs.DecentralizedScenario` (thesis Ch. 8), anything
    else a :class:`Scenario` (a plant, or a robot with ``robot = ...``). Every kind
    follows :class:`~._kind.ScenarioKind`.

    Parameters
    ----------
    text
        The TOML text.
    filename
        Prefix of error messages.
    base_dir
        Folder against which a relative plant path is resolved (the current
        directory when None).

    Raises
    ------
    ScenarioError
        With every problem found, on one line.
    """
    data = loads_toml(text, error=lambda problems: ScenarioError(problems, source=filename))
    from ._kind import PARSERS

    parser = next(p for p in PARSERS if p.matches(data))
    return parser.parse(data, filename=filename, base_dir=base_dir)


def parse_plant_scenario(
    data: dict[str, Any], *, filename: str, base_dir: str | Path | None
) -> Scenario:
    """The :class:`Scenario` of a plant or robot file's parsed table (see :func:`parse_scenario`).

    Parameters
    ----------
    data
        The parsed TOML table.
    filename, base_dir
        As in :func:`parse_scenario`.

    Raises
    ------
    ScenarioError
        With every problem found, on one line.
    """
    problems: list[str] = []
    top = Fields(data, "", problems)
    top.allow(_TOP_KEYS)
    name = top.string("name", required=True)
    if isinstance(name, str) and not _NAME.fullmatch(name):
        top.fail(f"must be a name of letters, digits, '_', '.', '-'; got {name!r}", key="name")
    title = top.string("title", "")
    description = top.string("description", "")
    source = top.string("source", "")

    robot = None
    if "robot" in data:  # a robot scenario (adaptrack.scenarios._robot_specs)
        from ._robot_specs import robot_plant

        plant_ref, robot, plant, plant_file = robot_plant(
            top, Path(base_dir) if base_dir else None, problems
        )
    else:
        plant_ref = top.string("plant", required=True)
        plant = plant_file = None
    if "robot" not in data and isinstance(plant_ref, str):
        try:
            plant, plant_file = _load_plant(plant_ref, Path(base_dir) if base_dir else None)
        except AdaptrackError as exc:
            problems.append(f"plant: {exc}")
    if problems and plant is None:
        raise ScenarioError(problems, source=filename)

    n_outputs = plant.n_outputs if plant is not None else 1
    reference = parse_reference(top.raw("reference", MISSING, required=True), n_outputs, problems)
    sim_fields = top.table("simulation", required=True)
    simulation = parse_simulation(sim_fields, plant, problems) if sim_fields else None
    designs = parse_designs(top.tables("design", required=True), plant, problems)
    if robot is not None and simulation is not None and simulation.method is not None:
        problems.append(
            "simulation.method: a robot scenario runs the robot closed loop's own compiled "
            "Dormand-Prince 5(4) (adaptrack.robots.simulate_robot); remove method"
        )
    if reference is not None and simulation is not None and plant is not None:
        check_references(reference, plant, simulation.t_final, problems)
    labels = {d.label for d in designs}
    groups = {d.group: [x.label for x in designs if x.group == d.group] for d in designs}
    adaptive = {d.label for d in designs if d.adaptive}
    claims = [parse_claim(c, labels, groups, adaptive) for c in top.tables("claim")]
    ids = [c.id for c in claims if c is not None]
    for dup in sorted({i for i in ids if ids.count(i) > 1}):
        problems.append(f"claim: id {dup!r} is used more than once")
    assumptions = [parse_assumption(a) for a in top.tables("assumption")]
    stops = parse_stops(top.tables("stop"), plant)
    sens_fields = top.table("sensitivity")
    sensitivity = (
        parse_sensitivity(sens_fields, designs, [c for c in claims if c is not None])
        if sens_fields is not None
        else None
    )
    thesis_figures = _parse_thesis_figures(top.table("thesis_figures"))
    if simulation is not None and plant is not None and sim_fields is not None:
        sweep = len(sensitivity.Gamma) * len(sensitivity.P0_scale) if sensitivity else 0
        check_memory(simulation, plant, len(designs) + sweep, sim_fields)
    if problems or simulation is None or reference is None or plant is None:
        raise ScenarioError(problems or ["invalid scenario"], source=filename)
    return Scenario(
        name=name,
        title=title or name,
        description=description.strip(),
        source=source,
        plant_ref=plant_ref,
        plant=plant,
        plant_file=plant_file,
        reference=tuple(reference),
        simulation=simulation,
        designs=tuple(designs),
        claims=tuple(c for c in claims if c is not None),
        assumptions=tuple(a for a in assumptions if a is not None),
        sensitivity=sensitivity,
        thesis_figures=thesis_figures,
        path=None,
        stops=stops,
        sweep=top.raw("sweep", None),
        robot=robot,
    )


def _parse_thesis_figures(f: Fields | None) -> tuple[tuple[str, str], ...]:
    """``[thesis_figures]``: report figure name = the source's figure label."""
    if f is None:
        return ()
    f.allow(FIGURE_NAMES)
    out = []
    for name in FIGURE_NAMES:
        label = f.string(name)
        if isinstance(label, str) and label.strip():
            out.append((name, label.strip()))
    return tuple(out)
