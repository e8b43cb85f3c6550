"""The parts of a scenario: reference, simulation settings, assumptions, sensitivity sweep.

Each part is a frozen dataclass with a ``to_dict`` (for ``config.json``) and a
``parse_*`` function that reads it from a :class:`~._schema.Fields` table,
appending one line per problem.

Limits checked here, before anything runs (``docs/scenarios.md`` lists them):
``MIN_T_FINAL <= t_final <= MAX_T_FINAL``, ``2 <= n_points <= MAX_N_POINTS``, the
estimated memory of the runs within :func:`memory_budget`, at most ``MAX_COEFFS``
polynomial coefficients and ``MAX_COMPONENTS`` sinusoids, and an ``expression``
reference whose derivatives (as many as the plant has states) are smooth (no
DiracDelta, as from ``abs`` or ``sign``), not too large, and finite and real on a
grid of the run's span.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import sympy as sp

from .._errors import AdaptrackError
from ..model import Plant
from ..model._expr import parse_expression
from ._designs import DesignSpec
from ._perturbations import parse_drift, parse_noise
from ._schema import MISSING, Fields

__all__ = [
    "MAX_COEFFS",
    "MAX_COMPONENTS",
    "MAX_N_POINTS",
    "MAX_T_FINAL",
    "MIN_T_FINAL",
    "AssumptionSpec",
    "ReferenceSpec",
    "SensitivitySpec",
    "SimulationSpec",
    "check_memory",
    "check_references",
    "memory_budget",
    "parse_assumption",
    "parse_reference",
    "parse_sensitivity",
    "parse_simulation",
]

#: Shortest and longest simulated span (s): below it the grid spacing underflows.
MIN_T_FINAL, MAX_T_FINAL = 1e-9, 1e12
#: Largest output grid of one run.
MAX_N_POINTS = 10_000_000
#: Most coefficients of a ``polynomial`` reference (degree 49) and sinusoids of a sum.
MAX_COEFFS, MAX_COMPONENTS = 50, 100
#: Default memory budget of a scenario's runs, in MiB (``ADAPTRACK_MEMORY_BUDGET_MB`` overrides).
DEFAULT_MEMORY_BUDGET_MB = 2048
#: Largest derivative of an ``expression`` reference, in SymPy nodes.
_MAX_DERIVATIVE_NODES = 50_000
_SPAN_SAMPLES = 11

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
            if isinstance(out[key], list) and len(out[key]) > MAX_COEFFS:
                f.fail(
                    f"at most {MAX_COEFFS} coefficients (degree {MAX_COEFFS - 1}); "
                    f"got {len(out[key])}",
                    key=key,
                )
        elif key == "components":
            comps = f.raw(key)
            ok = (
                isinstance(comps, list)
                and comps
                and all(
                    isinstance(c, list)
                    and len(c) in (2, 3)
                    and all(
                        isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                        for v in c
                    )
                    for c in comps
                )
            )
            if ok and len(comps) > MAX_COMPONENTS:
                f.fail(f"at most {MAX_COMPONENTS} components; got {len(comps)}", key=key)
                ok = False
            elif not ok:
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


def check_references(
    specs: list[ReferenceSpec], plant: Plant, t_final: float, problems: list[str]
) -> None:
    """Refuse an ``expression`` reference a run could not use, naming its field.

    Its derivatives up to the number of plant states (the most a design needs)
    must hold no DiracDelta (a kink, from ``abs`` or ``sign``), stay within
    ``_MAX_DERIVATIVE_NODES`` nodes, and be finite and real at ``_SPAN_SAMPLES``
    points of ``[0, t_final]`` (``1/t``, ``sqrt(t)`` and ``log(t)`` fail at t = 0).
    """
    from ..synthesis._reference import TIME

    order = plant.n_states
    for i, spec in enumerate(specs):
        if spec.kind != "expression":
            continue
        field = "reference.expression" if len(specs) == 1 else f"reference[{i}].expression"
        try:
            expr = spec.build().expressions[0]
        except (AdaptrackError, ValueError) as exc:
            problems.append(f"{field}: {exc}")
            continue
        problem = _reference_problem(expr, TIME, order, t_final)
        if problem:
            problems.append(f"{field}: {problem}")


def _reference_problem(expr: sp.Expr, t: sp.Symbol, order: int, t_final: float) -> str | None:
    times = [t_final * k / (_SPAN_SAMPLES - 1) for k in range(_SPAN_SAMPLES)]
    d = expr
    for k in range(order + 1):
        if k:
            d = sp.diff(d, t)
        what = "y_d" if k == 0 else f"derivative {k} of y_d"
        if d.has(sp.DiracDelta):
            return (
                f"not smooth: {what} holds a DiracDelta (abs and sign have kinks); "
                f"a design needs {order} derivatives"
            )
        if sum(1 for _ in sp.preorder_traversal(d)) > _MAX_DERIVATIVE_NODES:
            return f"too complex: {what} has over {_MAX_DERIVATIVE_NODES} nodes"
        for tk in times:
            try:
                value = complex(d.evalf(17, subs={t: sp.Float(tk, 17)}))
            except (TypeError, ValueError, ZeroDivisionError, OverflowError):
                value = complex(math.nan)
            if not (math.isfinite(value.real) and value.imag == 0):
                return (
                    f"{what} is not a finite real number at t = {tk:g} (the run spans "
                    f"[0, {t_final:g}]); choose a reference defined there"
                )
    return None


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
    good = [s for s in specs if s is not None]
    return good if len(good) == len(specs) else None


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
    noise: dict[str, Any] | None = None
    parameter_drift: dict[str, str] | None = None
    #: initial fast state of the full-order runs (designs with ``mu``); None: quasi-steady
    z0: tuple[float, ...] | None = None
    #: ``SimOptions.method`` (None: not given, the simulator's ``"auto"``)
    method: str | None = None

    def options(self) -> dict[str, Any]:
        """Keyword arguments of ``SimOptions`` (those that are set)."""
        from ..sim import MeasurementNoise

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
            "parameter_drift",
            "method",
        )
        out = {k: getattr(self, k) for k in keys if getattr(self, k) is not None}
        if self.noise is not None:
            out["noise"] = MeasurementNoise(**self.noise)
        return out

    def to_dict(self) -> dict[str, Any]:
        out = {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}
        # the newer keys only where given, so the config.json of earlier scenarios stays
        for key in ("noise", "parameter_drift", "method"):
            if out[key] is None:
                del out[key]
        if self.z0 is None:
            del out["z0"]  # set only for full-order runs: earlier manifests stay the same
        return out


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
        "noise",
        "parameter_drift",
        "z0",
        "method",
    )
    f.allow(keys)
    n0 = len(problems)
    kw: dict[str, Any] = {"t_final": f.number("t_final", required=True, positive=True)}
    t_final = kw["t_final"]
    if isinstance(t_final, float) and not MIN_T_FINAL <= t_final <= MAX_T_FINAL:
        f.fail(f"must be in [{MIN_T_FINAL:g}, {MAX_T_FINAL:g}] s; got {t_final!r}", key="t_final")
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
    n_points = kw.get("n_points", 2)
    if isinstance(n_points, int) and not 2 <= n_points <= MAX_N_POINTS:
        f.fail(f"must be in [2, {MAX_N_POINTS}]; got {n_points}", key="n_points")
    for key in ("u_min", "u_max"):
        v = f.numbers(key)
        if v is not MISSING:
            kw[key] = v[0] if len(v) == 1 else v
    x0 = f.numbers("x0")
    if x0 is not MISSING and x0 is not None:
        if plant is not None and len(x0) != plant.n_states:
            f.fail(
                f"must have {plant.n_states} entries (one per state: "
                f"{', '.join(map(str, plant.states))}); got {len(x0)}",
                key="x0",
            )
        elif plant is not None and plant.outside_domain(x0):
            f.fail(
                f"{x0} is outside the model's domain ({', '.join(plant.outside_domain(x0))} "
                "fails); choose x0 inside it",
                key="x0",
            )
        kw["x0"] = tuple(x0)
    elif plant is not None:
        kw["x0"] = tuple(plant.operating_point)  # the one default: the model's operating point
    z0 = f.numbers("z0")
    if z0 is not MISSING and z0 is not None:
        fast = plant.fast if plant is not None else None
        if plant is not None and fast is None:
            f.fail(f"plant {plant.name} has no fast subsystem; z0 needs one", key="z0")
        elif fast is not None and len(z0) != len(fast.states):
            f.fail(
                f"must have {len(fast.states)} entries (one per fast state: "
                f"{', '.join(map(str, fast.states))}); got {len(z0)}",
                key="z0",
            )
        kw["z0"] = tuple(z0)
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
    method = f.string("method")
    if method is not MISSING:
        _check_method(f, method, kw.get("Ts", 0.0))
        kw["method"] = method
    noise = f.table("noise")
    if noise is not None:
        kw["noise"] = parse_noise(noise, plant)
    drift = f.table("parameter_drift")
    if drift is not None:
        kw["parameter_drift"] = parse_drift(drift, plant)
    if len(problems) > n0 or kw["t_final"] is MISSING:
        return None
    return SimulationSpec(**kw)


def _check_method(f: Fields, method: Any, Ts: Any) -> None:
    """``method``: one of ``SimOptions.method``'s values; an implicit one needs ``Ts = 0``."""
    from ..sim._options import METHODS
    from ..sim._stiff import STIFF_METHODS

    if method not in METHODS:
        f.fail(
            f"unknown integration method {method!r}; expected one of {', '.join(METHODS)} "
            "(SimOptions.method)",
            key="method",
        )
    elif method in STIFF_METHODS and isinstance(Ts, float) and Ts > 0:
        f.fail(
            f"{method!r} is an implicit method for continuous control; with Ts = {Ts:g} "
            "(sampled control) choose 'auto', 'RK45' or 'DOP853', or set Ts = 0",
            key="method",
        )


def memory_budget() -> int:
    """Bytes the runs of one scenario may hold: ``ADAPTRACK_MEMORY_BUDGET_MB`` MiB when set
    to a positive number, else ``DEFAULT_MEMORY_BUDGET_MB``."""
    try:
        mb = float(os.environ.get("ADAPTRACK_MEMORY_BUDGET_MB", DEFAULT_MEMORY_BUDGET_MB))
    except ValueError:
        mb = DEFAULT_MEMORY_BUDGET_MB
    if not (math.isfinite(mb) and mb > 0):
        mb = DEFAULT_MEMORY_BUDGET_MB
    return int(mb * 2**20)


def check_memory(sim: SimulationSpec, plant: Plant, n_runs: int, f: Fields) -> None:
    """Refuse a run set whose output grids would not fit :func:`memory_budget`.

    Estimate: every run keeps ``n_points`` rows of t, x, controller states (about
    n + q), u, y, y_d, the reference vector (n + 1 per output), e, phat, V and the
    guard, as doubles, and about three working copies exist while it is saved.
    """
    n, q, m, ny = plant.n_states, plant.n_parameters, plant.n_inputs, plant.n_outputs
    columns = 4 + 3 * n + 2 * q + m + ny * (n + 3)
    need = 3 * 8 * columns * sim.n_points * max(n_runs, 1)
    budget = memory_budget()
    if need > budget:
        f.fail(
            f"{n_runs} run(s) of {sim.n_points} points need about {need / 2**30:.3g} GiB, over "
            f"the budget of {budget / 2**30:.3g} GiB: lower n_points or raise "
            "ADAPTRACK_MEMORY_BUDGET_MB",
            key="n_points",
        )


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
