"""Options of the robust modifications: projection, sigma-modification, dead zone.

:func:`parse_modifications` checks the ``projection=``, ``sigma=`` and
``dead_zone=`` options of any adaptive design (docs/robust.md) and returns
them normalised; :func:`adaptrack.synthesis.modify` applies them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ._options import check_unknown, positive_scalar

__all__ = ["MODIFICATION_OPTIONS", "parse_modifications"]

#: the keyword options :func:`with_modifications` adds
MODIFICATION_OPTIONS = ("projection", "sigma", "dead_zone")
_DEFAULT_LAYER = 0.1
_BOX_KEYS = ("lower", "upper", "epsilon")
_BALL_KEYS = ("center", "radius", "epsilon")


# ------------------------------------------------------------------ option parsing
def _vector(
    name: str, value: Any, params: list[str], problems: list[str], *, fill: float | None = None
) -> np.ndarray | None:
    """q floats from a number (broadcast), a list, or a mapping by parameter name.

    A mapping may leave parameters out when ``fill`` is given (their entries get it).
    """
    q = len(params)
    if isinstance(value, Mapping):
        by = {str(k): v for k, v in value.items()}
        extra = sorted(set(by) - set(params))
        if extra:
            problems.append(f"{name} names unknown parameters {extra} (parameters: {params})")
            return None
        if fill is None and set(by) != set(params):
            problems.append(f"{name} must give every parameter ({params}); got {sorted(by)}")
            return None
        value = [by.get(p, fill) for p in params]
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        problems.append(
            f"{name} must be a number, {q} numbers or a table by parameter; got {value!r}"
        )
        return None
    if arr.ndim == 0:
        arr = np.full(q, float(arr))
    if arr.shape != (q,):
        problems.append(
            f"{name} must have {q} entries (one per parameter {params}); got shape {arr.shape}"
        )
        return None
    if np.any(np.isnan(arr)):
        problems.append(f"{name} must not contain NaN; got {arr.tolist()}")
        return None
    return arr


def _finite(name: str, arr: np.ndarray | None, problems: list[str]) -> np.ndarray | None:
    if arr is not None and not np.all(np.isfinite(arr)):
        problems.append(f"{name} must be finite; got {arr.tolist()}")
        return None
    return arr


def _projection(value: Any, params: list[str], problems: list[str]) -> dict | None:
    if not isinstance(value, Mapping):
        problems.append(
            "projection must be a table: {lower=[..], upper=[..]} (box) or "
            f"{{center=[..], radius=r}} (ball), optional epsilon; got {value!r}"
        )
        return None
    keys = set(value)
    if keys & {"center", "radius"}:
        bad = check_unknown("projection (ball)", keys, _BALL_KEYS)
        if bad or not {"center", "radius"} <= keys:
            problems.extend(bad or ["projection (ball) needs both center and radius"])
            return None
        center = _finite(
            "projection.center",
            _vector("projection.center", value["center"], params, problems),
            problems,
        )
        radius = positive_scalar("projection.radius", value["radius"], problems)
        eps = positive_scalar(
            "projection.epsilon", value.get("epsilon", _DEFAULT_LAYER * (radius or 1.0)), problems
        )
        if center is None or radius is None or eps is None:
            return None
        return {"kind": "ball", "center": center, "radius": radius, "epsilon": eps}
    bad = check_unknown("projection (box)", keys, _BOX_KEYS)
    if bad or not keys & {"lower", "upper"}:
        problems.extend(
            bad or ["projection needs lower and/or upper (box) or center and radius (ball)"]
        )
        return None
    lower = _vector(
        "projection.lower", value.get("lower", -math.inf), params, problems, fill=-math.inf
    )
    upper = _vector(
        "projection.upper", value.get("upper", math.inf), params, problems, fill=math.inf
    )
    if lower is None or upper is None:
        return None
    if np.any(lower == math.inf) or np.any(upper == -math.inf):
        problems.append("projection: lower may not be +inf nor upper -inf")
        return None
    if not np.any(np.isfinite(lower)) and not np.any(np.isfinite(upper)):
        problems.append("projection bounds are all infinite; give at least one finite bound")
        return None
    if np.any(lower >= upper):
        problems.append(
            f"projection needs lower < upper; got lower {lower.tolist()}, upper {upper.tolist()}"
        )
        return None
    both = np.isfinite(lower) & np.isfinite(upper)
    with np.errstate(invalid="ignore"):
        one = np.where(np.isfinite(lower), np.abs(lower), np.abs(upper))
        one = np.where(np.isfinite(one) & (one > 0), one, 1.0)
        default = np.where(both, upper - lower, one)
    if "epsilon" in value:
        layer = _vector("projection.epsilon", value["epsilon"], params, problems)
        if layer is None:
            return None
        if not np.all(np.isfinite(layer)) or np.any(layer <= 0):
            problems.append(f"projection.epsilon must be positive; got {layer.tolist()}")
            return None
    else:
        layer = _DEFAULT_LAYER * default
    return {"kind": "box", "lower": lower, "upper": upper, "epsilon": layer}


def _sigma(value: Any, params: list[str], problems: list[str]) -> dict | None:
    center = None
    if isinstance(value, Mapping) and "sigma" in value:
        bad = check_unknown("sigma", value, ("sigma", "center"))
        if bad:
            problems.extend(bad)
            return None
        if "center" in value:
            center = _finite(
                "sigma.center", _vector("sigma.center", value["center"], params, problems), problems
            )
            if center is None:
                return None
        value = value["sigma"]
    s = _vector("sigma", value, params, problems, fill=0.0)
    if s is None:
        return None
    if not np.all(np.isfinite(s)) or np.any(s < 0) or not np.any(s > 0):
        problems.append(f"sigma must be >= 0 and > 0 for at least one parameter; got {s.tolist()}")
        return None
    return {"sigma": s, "center": center}


def _dead_zone(value: Any, problems: list[str]) -> dict | None:
    if isinstance(value, Mapping):
        bad = check_unknown("dead_zone", value, ("e0",))
        if bad or "e0" not in value:
            problems.extend(
                bad or ["dead_zone table needs e0 (the error size below which adaptation stops)"]
            )
            return None
        value = value["e0"]
    e0 = positive_scalar("dead_zone", value, problems)
    return None if e0 is None else {"e0": e0}


def parse_modifications(
    params: list[str], *, projection: Any = None, sigma: Any = None, dead_zone: Any = None
) -> tuple[dict[str, dict], list[str]]:
    """Validate the three options; ``({name: parsed}, problems)`` (None options left out)."""
    problems: list[str] = []
    out: dict[str, dict] = {}
    for name, value, fn in (
        ("projection", projection, lambda v: _projection(v, params, problems)),
        ("sigma", sigma, lambda v: _sigma(v, params, problems)),
        ("dead_zone", dead_zone, lambda v: _dead_zone(v, problems)),
    ):
        if value is None:
            continue
        if isinstance(value, bool):
            problems.append(f"{name} must be a number or a table, not a bool; got {value!r}")
            continue
        parsed = fn(value)
        if parsed is not None:
            out[name] = parsed
    return out, problems
