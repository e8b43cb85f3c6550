"""The parts of a scenario: reference, simulation settings, assumptions, sensitivity sweep.

Each part is a frozen dataclass with a ``to_dict`` (for ``config.json``) and a
``parse_*`` function that reads it from a :class:`~._schema.Fields` table,
appending one line per problem.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..model import Plant
from ..model._expr import parse_expression
from ._designs import DesignSpec
from ._schema import MISSING, Fields

__all__ = [
    "AssumptionSpec",
    "ReferenceSpec",
    "SensitivitySpec",
    "SimulationSpec",
    "parse_assumption",
    "parse_reference",
    "parse_sensitivity",
    "parse_simulation",
]

# kind -> (required fields, optional fields)
_REFERENCE_KINDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "constant": (("value",), ()),
    "sinusoid": (("amplitude", "frequency"), ("phase", "offset")),
    "sum_of_sinusoids": (("components",), ("offset",)),
    "polynomial": (("coeffs",), ()),
    "quintic": (("t0", "t1", "y0", "y1"), ()),
    "expression": (("expression",), ()),
}


# ------------------------------------------------------------------ reference
@dataclass(frozen=True, kw_only=True)
class ReferenceSpec:
    """One output's desired trajectory: a factory of ``adaptrack.synthesis`` and its fields."""

    kind: str
    fields: dict[str, Any]

    def build(self) -> Any:
        """The :class:`~adaptrack.synthesis.Reference` (symbolic, exact derivatives)."""
        from ..synthesis import _reference as ref

        f = self.fields
        if self.kind == "expression":
            return ref.expression(
                parse_expression(f["expression"], {"t": ref.TIME}, field="reference.expression")
            )
        if self.kind == "sum_of_sinusoids":
            return ref.sum_of_sinusoids(f["components"], offset=f.get("offset", 0))
        if self.kind == "polynomial":
            return ref.polynomial(f["coeffs"])
        return getattr(ref, self.kind)(**f)

    def describe(self) -> str:
        """``y_d(t) = ...`` as text."""
        return f"y_d(t) = {self.build().expressions[0]}"

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, **self.fields}


def _parse_one_reference(f: Fields) -> ReferenceSpec | None:
    kind = f.string("kind", required=True)
    if kind is MISSING:
        return None
    if kind not in _REFERENCE_KINDS:
        f.fail(f"unknown kind {kind!r} (allowed: {', '.join(_REFERENCE_KINDS)})", key="kind")
        return None
    required, optional = _REFERENCE_KINDS[kind]
    f.allow(("kind", *required, *optional))
    n0 = len(f.problems)
    out: dict[str, Any] = {}
    for key in (*required, *optional):
        if key not in f.data:
            if key in required:
                f.fail(f"required for kind = {kind!r}", key=key)
            continue
        if key == "expression":
            text = f.string(key)
            if isinstance(text, str):
                try:
                    from ..synthesis._reference import TIME

                    parse_expression(text, {"t": TIME}, field=f.where(key))
                except ValueError as exc:
                    f.problems.append(str(exc))
                out[key] = text
        elif key == "coeffs":
            out[key] = f.numbers(key)
        elif key == "components":
            comps = f.raw(key)
            ok = (
                isinstance(comps, list)
                and comps
                and all(
                    isinstance(c, list)
                    and len(c) in (2, 3)
                    and all(isinstance(v, int | float) and not isinstance(v, bool) for v in c)
                    for c in comps
                )
            )
            if not ok:
                f.fail(
                    "must be a list of [amplitude, frequency] or [amplitude, frequency, "
                    f"phase] lists; got {comps!r}",
                    key=key,
                )
            out[key] = [[float(v) for v in c] for c in comps] if ok else None
        else:
            out[key] = f.number(key)
    if len(f.problems) > n0:
        return None
    if kind == "quintic" and not out["t1"] > out["t0"]:
        f.fail(f"quintic needs t0 < t1; got t0 = {out['t0']}, t1 = {out['t1']}", key="t1")
        return None
    return ReferenceSpec(kind=kind, fields=out)


def parse_reference(raw: Any, n_outputs: int, problems: list[str]) -> list[ReferenceSpec] | None:
    """``[reference]`` (one output) or ``[[reference]]`` (one table per output)."""
    if raw is MISSING:
        return None
    tables = raw if isinstance(raw, list) else [raw]
    fields = [
        Fields(t, "reference" if len(tables) == 1 else f"reference[{i}]", problems)
        for i, t in enumerate(tables)
    ]
    if len(fields) != n_outputs:
        problems.append(
            f"reference: the plant has {n_outputs} output(s); give one reference table per "
            f"output ([[reference]] in output order); got {len(fields)}"
        )
        return None
    specs = [_parse_one_reference(f) for f in fields]
    return None if any(s is None for s in specs) else specs


# ----------------------------------------------------------------- simulation
@dataclass(frozen=True, kw_only=True)
class SimulationSpec:
    """Time span, output grid, solver tolerances, sampling, saturation and x(0)."""

    t_final: float
    n_points: int = 1001
    rtol: float = 1e-6
    atol: float = 1e-9
    max_step: float | None = None
    Ts: float = 0.0
    u_min: float | list[float] | None = None
    u_max: float | list[float] | None = None
    state_bound: float = 1e6
    guard_min: float = 1e-6
    max_steps: int | None = None
    x0: tuple[float, ...] = ()
    backend: str = "numba"
    engine: str | None = None

    def options(self) -> dict[str, Any]:
        """Keyword arguments of ``SimOptions`` (those that are set)."""
        keys = (
            "rtol",
            "atol",
            "max_step",
            "Ts",
            "u_min",
            "u_max",
            "state_bound",
            "guard_min",
            "max_steps",
            "engine",
        )
        return {k: getattr(self, k) for k in keys if getattr(self, k) is not None}

    def to_dict(self) -> dict[str, Any]:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def parse_simulation(f: Fields, plant: Plant | None, problems: list[str]) -> SimulationSpec | None:
    """``[simulation]``; ``x0`` defaults to zeros and must have one value per state."""
    keys = (
        "t_final",
        "n_points",
        "rtol",
        "atol",
        "max_step",
        "Ts",
        "u_min",
        "u_max",
        "state_bound",
        "guard_min",
        "max_steps",
        "x0",
        "backend",
        "engine",
    )
    f.allow(keys)
    n0 = len(problems)
    kw: dict[str, Any] = {"t_final": f.number("t_final", required=True, positive=True)}
    for key, how in (
        ("n_points", "int"),
        ("rtol", "pos"),
        ("atol", "pos"),
        ("max_step", "pos"),
        ("Ts", "nonneg"),
        ("state_bound", "pos"),
        ("guard_min", "nonneg"),
        ("max_steps", "int"),
    ):
        v = f.number(
            key, positive=how in ("pos", "int"), nonnegative=how == "nonneg", integer=how == "int"
        )
        if v is not MISSING:
            kw[key] = v
    if kw.get("n_points", 2) < 2:
        f.fail(f"must be at least 2; got {kw['n_points']}", key="n_points")
    for key in ("u_min", "u_max"):
        v = f.numbers(key)
        if v is not MISSING:
            kw[key] = v[0] if len(v) == 1 else v
    n = plant.n_states if plant is not None else None
    x0 = f.numbers("x0")
    if x0 is not MISSING and x0 is not None:
        if n is not None and len(x0) != n:
            f.fail(
                f"must have {n} entries (one per state: "
                f"{', '.join(map(str, plant.states))}); got {len(x0)}",
                key="x0",
            )
        kw["x0"] = tuple(x0)
    elif n is not None:
        kw["x0"] = (0.0,) * n
    backend = f.string("backend")
    if backend is not MISSING:
        if backend not in ("numba", "numpy"):
            f.fail(f"must be 'numba' or 'numpy'; got {backend!r}", key="backend")
        kw["backend"] = backend
    engine = f.string("engine")
    if engine is not MISSING:
        if engine not in ("generic", "specialized"):
            f.fail(f"must be 'generic' or 'specialized'; got {engine!r}", key="engine")
        kw["engine"] = engine
    if len(problems) > n0 or kw["t_final"] is MISSING:
        return None
    return SimulationSpec(**kw)


# ---------------------------------------------------------------- assumptions
@dataclass(frozen=True, kw_only=True)
class AssumptionSpec:
    """A setting the thesis does not give, the value chosen, and why."""

    setting: str
    value: str
    reason: str

    def to_dict(self) -> dict[str, Any]:
        return {"setting": self.setting, "value": self.value, "reason": self.reason}


def parse_assumption(f: Fields) -> AssumptionSpec | None:
    f.allow(("setting", "value", "reason"))
    setting = f.string("setting", required=True)
    value = f.raw("value", required=True)
    reason = f.string("reason", required=True)
    if MISSING in (setting, value, reason) or not isinstance(reason, str):
        return None
    return AssumptionSpec(setting=setting, value=str(value), reason=reason)


# ---------------------------------------------------------------- sensitivity
@dataclass(frozen=True, kw_only=True)
class SensitivitySpec:
    """A grid over Gamma and a scale of P0 for one adaptive design.

    Each grid point re-runs ``design`` with ``Gamma = value`` (a number means
    that multiple of I) and ``P0 = scale * P0`` of the design (I when it gives
    none); the claims in ``claims`` are re-evaluated on it.
    """

    design: str
    Gamma: tuple[float, ...]
    P0_scale: tuple[float, ...]
    claims: tuple[str, ...]

    def quick_version(self) -> SensitivitySpec:
        def ends(v: tuple[float, ...]) -> tuple[float, ...]:
            return v if len(v) <= 2 else (v[0], v[-1])

        return SensitivitySpec(
            design=self.design,
            Gamma=ends(self.Gamma),
            P0_scale=ends(self.P0_scale)[:1],
            claims=self.claims,
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "design": self.design,
            "Gamma": list(self.Gamma),
            "P0_scale": list(self.P0_scale),
            "claims": list(self.claims),
        }


def parse_sensitivity(f: Fields, designs: list[DesignSpec], claims: list[Any]) -> Any:
    f.allow(("design", "Gamma", "P0_scale", "claims"))
    n0 = len(f.problems)
    design = f.string("design", required=True)
    runs = [d for d in designs if d.group == design]
    if isinstance(design, str) and not runs:
        f.fail(f"no [[design]] labelled {design!r}", key="design")
    elif runs and not all(d.adaptive for d in runs):
        f.fail(f"design {design!r} is not adaptive (method = 'mrac' is needed)", key="design")
    elif len(runs) > 1:
        f.fail(f"design {design!r} expands to {len(runs)} runs; sweep a single run", key="design")
    gamma = f.numbers("Gamma", None)
    scales = f.numbers("P0_scale", [1.0])
    for key, vals in (("Gamma", gamma), ("P0_scale", scales)):
        if vals and any(v <= 0 for v in vals):
            f.fail(f"values must be > 0; got {vals}", key=key)
    ids = [c.id for c in claims]
    wanted = f.raw("claims", MISSING)
    if wanted is MISSING:
        wanted = [c.id for c in claims if c.kind != "manual" and design in c.groups]
    elif not isinstance(wanted, list) or any(w not in ids for w in wanted):
        f.fail(
            f"must be a list of claim ids (known: {', '.join(ids)}); got {wanted!r}", key="claims"
        )
    if len(f.problems) > n0:
        return None
    if gamma is None:
        gamma = (
            [float(runs[0].options["Gamma"])]
            if not isinstance(runs[0].options["Gamma"], list)
            else [1.0]
        )
    return SensitivitySpec(
        design=design, Gamma=tuple(gamma), P0_scale=tuple(scales), claims=tuple(wanted)
    )
