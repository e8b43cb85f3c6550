r"""Robust modifications of every adaptive law: projection, sigma-modification, dead zone.

A Design -> Design transform that rewrites the estimate rows ``phat'`` of
``controller_rhs`` (``design.estimate_slice``), plus :func:`with_modifications`, the
wrapper that gives every adaptive method the keyword options ``projection=``,
``sigma=`` and ``dead_zone=``. Motivation: §4.3.1 (Ex 4.3.1) and §4.5 -- beta_hat
contains the factor b1hat, so u = (v - alpha_hat) / beta_hat blows up when b1hat
passes near zero; "this can be achieved by constraining the parameter estimates in
the given intervals (-inf, -delta) and (delta, inf)" (§4.5).

The metric. Every adaptive law here has the form ``phat'_0 = W tau`` with W the
design's adaptation matrix, and its Lyapunov function contains ``ptilde^T W^{-1} ptilde``:

- ``mrac``, ``pole_placement``, ``input_output``: ``W = Gamma^{-1}`` (runtime symbols
  ``Gammainv_i_j``), ``V = ... + ptilde^T Gamma ptilde`` ((3.4.2), (4.2.5), (5.3.12c));
- ``augmented_error``: ``W = Gamma`` (symbols ``Gamma_i_j``), ``V = ptilde^T Gamma^{-1}
  ptilde + 2 m^T P m`` (docs/augmented-error.md).

With ``ptilde' = -phat'``, a change ``phat' = phat'_0 + Delta`` adds to V' the term

    dV'_p = -2 ptilde^T W^{-1} Delta                                               (R.1)

and, where the tracking error depends on phat (``J = d e / d phat = -Y_p`` != 0), the
error model ``e' = A1 e + Y_x ptilde + Y_p ptilde'`` (3.3.20) gets ``-Y_p Delta`` that the
design's compensation (D in (3.4.1), the gain (4.2.13), Z_p in (5.3.12)) did not see:

    dV'_e = 2 e^T P J Delta    (P = Pinv, P2; the e-weight of V)                    (R.2)

``augmented_error`` has no (R.2): its filter ``eta' = A1 eta + Y_p phat'`` is driven by
the modified phat' (the transform rewrites those rows too), so ``m' = A1 m`` still holds.
For the other methods the transform tests ``J W g == 0`` symbolically (at the design's
numeric W) for every direction g the modification uses, and records the outcome in
``design.options["modifications"]["lyapunov"]["guaranteed"]`` with the reason.

Projection (smooth, Pomet-Praly type)
-------------------------------------
Convex set ``Pi = {theta : f_k(theta) <= 0 for all k}`` with a boundary layer of width
epsilon outside it. With ``c_k = min(1, max(0, f_k(phat) / f_k^eps))`` (0 inside Pi, 1 on
the outer edge of the layer) and ``g_k = grad f_k(phat)``:

    phat' = rate - sum_k c_k max(0, g_k^T rate) W g_k / (g_k^T W g_k)              (R.3)

(rate = the law after sigma and dead zone). Where every ``c_k = 0`` (inside Pi) this is
the law unchanged. Then (R.1) is

    dV'_p = 2 sum_k c_k max(0, g_k^T rate) / (g_k^T W g_k) * g_k^T ptilde <= 0,

because W^{-1} W = I (this is why the projection must use the same W as V: in another
metric the cross term ``ptilde^T W^{-1} N g_k`` has no sign) and, f_k convex,
``g_k^T (p - phat) <= f_k(p) - f_k(phat) < 0`` whenever ``c_k > 0`` and the true p is in
Pi. So V' <= V'_original <= 0: V stays non-increasing (when (R.2) vanishes). Invariance:
on the outer edge (c_k = 1) ``g_k^T phat' = g_k^T rate - max(0, g_k^T rate) <= 0`` when
constraint k is the only active one or the active gradients are W-orthogonal (a box
with diagonal W; a ball), so phat stays in Pi + layer. Sets:

- box ``{lower=[..], upper=[..]}``: per coordinate i, ``f = (phat_i - upper_i)`` and
  ``f = (lower_i - phat_i)``, layer width ``epsilon_i`` (default 0.1 (upper_i - lower_i),
  or 0.1 |bound| for a one-sided coordinate, 0.1 for a bound 0); g = +-e_i, so (R.3) needs only
  ``W_ii``. Infinite or missing bounds leave a side free; a mapping
  ``{b1 = 0.5}`` bounds only the named parameters.
- ball ``{center=[..], radius=R}``: ``f = |phat - center|^2 - R^2``, layer to radius
  ``R + epsilon`` (``f^eps = 2 R epsilon + epsilon^2``, default epsilon = 0.1 R),
  ``g = 2 (phat - center)``.

Sigma-modification
------------------
``phat' = rate - W S (phat - center)``, ``S = diag(sigma_i) >= 0`` (``sigma = s`` means
``s`` for every parameter; default center = phat0, the prior estimate, so leakage does not
pull b1hat towards 0). By (R.1), ``dV'_p = 2 ptilde^T S (phat - center)``; with
``phat - center = (p - center) - ptilde`` and ``2 a^T S b <= a^T S a + b^T S b``:

    V' <= V'_original - ptilde^T S ptilde + (p - center)^T S (p - center)
       <= r := sum_i sigma_i (p_i - center_i)^2                                     (R.4)

so ``V(t) - r t`` is non-increasing (the form the Lyapunov check uses); V itself may rise.

Dead zone
---------
``phat' = phi(e) rate``, ``phi = min(1, max(0, |e| / e0 - 1))`` (Euclidean norm of the
design's error): 0 for ``|e| <= e0``, 1 for ``|e| >= 2 e0``, continuous in between (no
switching for the RK45 step control). Where ``phi = 1`` the law is unchanged, so V' <= 0
while ``|e| >= 2 e0``; inside the zone the cross term ``2 (1 - phi) e^T P Y_x ptilde``
is no longer cancelled and V may rise. For ``augmented_error`` V' = -2 phi xi^T M xi
+ 2 phi m^T M xi - 2 |m|^2 <= 0 for every phi in [0, 1] (its V has no e-part).

Order. ``rate = phi (phat'_0) - W S (phat - center)`` first, the projection last (so that
it also limits the leakage).
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import math
import re
from collections.abc import Callable
from typing import Any, TypeAlias

import numpy as np
import sympy as sp

from ..geometry import is_generically_zero
from ._design import Design
from ._options import (
    OptionsError,
    SynthesisError,
    check_unknown,
    raise_problems,
)

__all__ = ["MODIFICATION_OPTIONS", "modify", "with_modifications"]

from ._robust_options import MODIFICATION_OPTIONS, parse_modifications

Matrix: TypeAlias = sp.ImmutableMatrix


# ------------------------------------------------------------------ the transform
def _adaptation_matrix(design: Design) -> tuple[Matrix, np.ndarray, str]:
    """W (the design's runtime symbols), its numeric value, and the metric text."""
    a = design.adaptation
    if a is None:
        raise SynthesisError(
            "robust modifications apply to the adaptive methods (a Design with an "
            f"adaptation law: mrac, pole_placement, input_output, augmented_error); got a "
            f"{design.method!r} design"
        )
    value = dict(zip(design.gain_symbols, design.gain_values, strict=True))
    W_num = np.array([[float(value[s]) for s in a.matrix.row(i)] for i in range(a.matrix.rows)])
    return Matrix(a.matrix), W_num, a.text


def _clip01(z: sp.Expr) -> sp.Expr:
    return sp.Min(1, sp.Max(0, z))


def _project(rate: Matrix, phat: Matrix, W: Matrix, proj: dict) -> Matrix:
    """(R.3) for a box (one term per finite face) or a ball."""
    q = len(phat)
    if proj["kind"] == "ball":
        d = phat - Matrix([sp.Float(v) for v in proj["center"]])
        R, eps = proj["radius"], proj["epsilon"]
        f = (d.T * d)[0] - sp.Float(R**2)
        c = _clip01(f / sp.Float(2 * R * eps + eps**2))
        g = 2 * d
        Wg = W * g
        coef = c * sp.Max(0, (g.T * rate)[0]) / (g.T * Wg)[0]
        # f > 0 keeps g != 0 where the term is evaluated (g = 0 at the center, inside)
        return Matrix([rate[i] - sp.Piecewise((coef * Wg[i], f > 0), (0, True)) for i in range(q)])
    out = list(rate)
    for i in range(q):
        terms = sp.Integer(0)
        eps = sp.Float(proj["epsilon"][i])
        if math.isfinite(proj["upper"][i]):
            c_up = _clip01((phat[i] - sp.Float(proj["upper"][i])) / eps)
            terms += c_up * sp.Max(0, rate[i])
        if math.isfinite(proj["lower"][i]):
            c_lo = _clip01((sp.Float(proj["lower"][i]) - phat[i]) / eps)
            terms -= c_lo * sp.Max(0, -rate[i])
        if terms == 0:
            continue
        lam = terms / W[i, i]
        for j in range(q):
            out[j] = out[j] - lam * W[j, i]
    return Matrix(out)


def _directions(mods: dict, q: int, sig: np.ndarray | None) -> tuple[set[int], bool]:
    """Coordinates whose W-columns the modifications move, and whether all are moved."""
    cols: set[int] = set()
    everything = False
    proj = mods.get("projection")
    if proj is not None:
        if proj["kind"] == "ball":
            everything = True
        else:
            cols |= {
                i
                for i in range(q)
                if math.isfinite(proj["lower"][i]) or math.isfinite(proj["upper"][i])
            }
    if sig is not None:
        cols |= {i for i in range(q) if sig[i] > 0}
    if "dead_zone" in mods:
        everything = True
    return cols, everything


def _lyapunov_record(
    design: Design, mods: dict, J: Matrix, W_num: np.ndarray, sig: dict | None
) -> dict[str, Any]:
    lo, hi = design.estimate_slice
    q = hi - lo
    p_true = np.array(design.plant.true_values, dtype=float)
    reasons: list[str] = []
    guaranteed = True
    proj = mods.get("projection")
    if proj is not None:
        if proj["kind"] == "box":
            inside = bool(np.all(p_true >= proj["lower"]) and np.all(p_true <= proj["upper"]))
        else:
            inside = float(np.linalg.norm(p_true - proj["center"])) <= proj["radius"]
        if not inside:
            guaranteed = False
            reasons.append(
                "the plant's true p lies outside the projection set, so the "
                "convexity argument does not apply"
            )
    if not design.adaptation or not design.adaptation.rate_filter:
        cols, everything = _directions(
            {k: v for k, v in mods.items() if k != "dead_zone"},
            q,
            None if sig is None else sig["sigma"],
        )
        free = sorted({s for e in J for s in e.free_symbols}, key=str)
        zero_cols = [
            all(is_generically_zero(J[i, j], free) for i in range(J.rows)) for j in range(q)
        ]
        needed = (
            range(q)
            if everything
            else sorted({j for i in cols for j in range(q) if W_num[j, i] != 0})
        )
        bad = [str(design.controller_states[lo + j]) for j in needed if not zero_cols[j]]
        if bad:
            guaranteed = False
            reasons.append(
                "the error depends on the estimates " + ", ".join(bad) + " that the "
                "modification moves (J W g != 0 in (R.2)); the design's compensation of "
                "Y_p phat' assumes the unmodified law"
            )
    form = "non_increasing"
    rate_bound = None
    if sig is not None:
        form = "rate_bound"
        center = sig["center"]
        rate_bound = float(np.sum(sig["sigma"] * (p_true - center) ** 2))
    dz = mods.get("dead_zone")
    check_outside = None
    if dz is not None and not (design.adaptation and design.adaptation.rate_filter):
        check_outside = 2.0 * dz["e0"]
    return {
        "form": form,
        "rate_bound": rate_bound,
        "sigma": None if sig is None else sig["sigma"].tolist(),
        "center": None if sig is None else sig["center"].tolist(),
        "check_where_error_norm_at_least": check_outside,
        "guaranteed": guaranteed,
        "reason": "; ".join(reasons),
    }


def _jsonable(mods: dict) -> dict[str, Any]:
    def conv(v: Any) -> Any:
        if isinstance(v, np.ndarray):
            return [float(x) if math.isfinite(x) else None for x in v]
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        return v

    return {k: conv(v) for k, v in mods.items()}


def modify(design: Design, **options: Any) -> Design:
    """Apply projection / sigma-modification / dead zone to an adaptive Design.

    Parameters
    ----------
    design
        A Design of ``mrac``, ``pole_placement``, ``input_output`` or ``augmented_error``.
    **options
        ``projection``, ``sigma``, ``dead_zone`` (module docstring for the forms).

    Returns
    -------
    Design
        The same Design with the ``phat'`` rows (and, for ``augmented_error``, the eta
        rows) rewritten, ``options["modifications"]`` recording the resolved options,
        the metric and the Lyapunov form the proof gives, and one more sentence in
        ``description``. With no option given, ``design`` itself.

    Raises
    ------
    OptionsError
        An unknown or malformed option, or phat0 outside the projection set + layer.
    SynthesisError
        A design without an adaptation law (``design.adaptation`` is None).

    Examples
    --------
    >>> from adaptrack import load_model
    >>> from adaptrack.synthesis import mrac
    >>> base = mrac(load_model("ex3_8_1"), gains=[-100, -50], Gamma=0.1, P0=1.0, phat0=[2.0])
    >>> d = modify(base, sigma=0.5)
    >>> d.options["modifications"]["metric"], d.options["modifications"]["lyapunov"]["form"]
    ('W = Gamma^-1, V has ptilde^T Gamma ptilde', 'rate_bound')
    """
    bad = check_unknown(design.method, options, MODIFICATION_OPTIONS)
    raise_problems(bad, design.method)
    if all(options.get(k) is None for k in MODIFICATION_OPTIONS):
        return design
    W, W_num, metric = _adaptation_matrix(design)
    lo, hi = design.estimate_slice
    phat = Matrix(design.controller_states[lo:hi])
    params = [str(p) for p in design.parameters]
    mods, problems = parse_modifications(params, **options)
    raise_problems(problems, design.method)
    phat0 = np.array(design.controller_init[lo:hi], dtype=float)
    proj = mods.get("projection")
    if proj is not None:
        if proj["kind"] == "box":
            outside = bool(
                np.any(phat0 < proj["lower"] - proj["epsilon"])
                or np.any(phat0 > proj["upper"] + proj["epsilon"])
            )
        else:
            outside = float(np.linalg.norm(phat0 - proj["center"])) > (
                proj["radius"] + proj["epsilon"]
            )
        if outside:
            raise OptionsError(
                f"projection: phat0 = {phat0.tolist()} lies outside the set and its boundary "
                "layer; start the estimates inside (or widen the set)",
                method=design.method,
            )
    sig = mods.get("sigma")
    if sig is not None and sig["center"] is None:
        sig["center"] = phat0.copy()

    rate0 = Matrix(design.controller_rhs[lo:hi])
    rate = rate0
    e = Matrix(design.error)
    if "dead_zone" in mods:
        norm = sp.sqrt(sum((ei**2 for ei in e), sp.Integer(0)))
        phi = _clip01(norm / sp.Float(mods["dead_zone"]["e0"]) - 1)
        rate = Matrix([phi * r for r in rate])
    if sig is not None:
        S = sp.diag(*[sp.Float(v) for v in sig["sigma"]])
        center = Matrix([sp.Float(v) for v in sig["center"]])
        rate = Matrix(rate - W * S * (phat - center))
    if proj is not None:
        rate = _project(rate, phat, W, proj)
    rows = list(design.controller_rhs)
    rows[lo:hi] = list(rate)
    J = e.jacobian(list(phat))
    eta_rows = design.adaptation.rate_filter if design.adaptation else ()
    if eta_rows:
        if len(eta_rows) != e.rows:
            raise SynthesisError(
                f"{design.method}: expected {e.rows} eta filter states, found {len(eta_rows)}"
            )
        delta = Matrix(rate - rate0)
        # eta' = A1 eta + Y_p phat' with Y_p = -J: add Y_p Delta for the modified phat'
        corr = -(J * delta)
        for i, k in enumerate(eta_rows):
            rows[k] = rows[k] + corr[i]
    record = _lyapunov_record(design, mods, J, W_num, sig)
    resolved = {**_jsonable(mods), "metric": metric, "lyapunov": record}
    options_out = {**dict(design.options), "modifications": resolved}
    return dataclasses.replace(
        design,
        controller_rhs=Matrix(rows),
        options=options_out,
        description=(design.description + " " + _sentence(mods, record, metric)).strip(),
    )


def _sentence(mods: dict, record: dict, metric: str) -> str:
    bits = []
    if "dead_zone" in mods:
        bits.append(
            f"dead zone |e| <= {mods['dead_zone']['e0']:g} (factor min(1, max(0, |e|/e0 - 1)))"
        )
    if "sigma" in mods:
        bits.append(f"sigma-modification (V' <= {record['rate_bound']:.6g} at the true p)")
    if "projection" in mods:
        bits.append(f"smooth {mods['projection']['kind']} projection in the metric of V ({metric})")
    text = "Robust modifications: " + ", ".join(bits) + "."
    if not record["guaranteed"]:
        text += " The Lyapunov bound is not guaranteed: " + record["reason"] + "."
    return text


# ------------------------------------------------------------------ the wrapper
_DOC = """\
projection
    Robust option (``adaptrack.synthesis._robust``): smooth projection of phat onto a
    box ``{lower=[..], upper=[..]}`` (or a table by parameter name; inf = free) or a
    ball ``{center=[..], radius=r}``, boundary-layer width ``epsilon`` (default 0.1 of
    the size), in the metric of V; keeps V non-increasing when the true p is inside.
sigma
    Robust option: sigma-modification ``phat' -= sigma W (phat - center)``; a number,
    one per parameter, or ``{sigma=.., center=[..]}`` (center defaults to phat0).
    V' <= sum sigma_i (p_i - center_i)^2.
dead_zone
    Robust option: ``e0 > 0`` (or ``{e0=..}``): adaptation scaled by
    ``min(1, max(0, |e|/e0 - 1))``, off while ``|e| <= e0``.
"""


def with_modifications(method: Callable[..., Design]) -> Callable[..., Design]:
    """Give an adaptive synthesis method the options ``projection``, ``sigma``, ``dead_zone``.

    The wrapper pops the three options, validates them (one :class:`OptionsError` naming
    the option), calls ``method``, and applies :func:`modify`. Without them the Design is
    exactly the method's.

    Parameters
    ----------
    method
        ``Plant, options -> Design`` of an adaptive method.

    Returns
    -------
    callable
        The wrapped method, with the three keywords in its signature and docstring.

    Examples
    --------
    >>> import inspect
    >>> from adaptrack.synthesis import _pole_placement
    >>> wrapped = with_modifications(_pole_placement.pole_placement)
    >>> [p for p in inspect.signature(wrapped).parameters][-4:]
    ['projection', 'sigma', 'dead_zone', 'unknown']
    """
    name = method.__name__

    @functools.wraps(method)
    def wrapped(
        plant: Any,
        *args: Any,
        projection: Any = None,
        sigma: Any = None,
        dead_zone: Any = None,
        **kwargs: Any,
    ) -> Design:
        given = {"projection": projection, "sigma": sigma, "dead_zone": dead_zone}
        if all(v is None for v in given.values()):
            return method(plant, *args, **kwargs)
        model = plant.design_model() if hasattr(plant, "design_model") else None
        if model is not None:
            _, problems = parse_modifications([str(p) for p in model.parameter_symbols], **given)
            raise_problems(problems, name)
        return modify(method(plant, *args, **kwargs), **given)

    sig = inspect.signature(method)
    ps = list(sig.parameters.values())
    extra = [
        inspect.Parameter(k, inspect.Parameter.KEYWORD_ONLY, default=None)
        for k in MODIFICATION_OPTIONS
    ]
    at = next((i for i, p in enumerate(ps) if p.kind is p.VAR_KEYWORD), len(ps))
    # functools' _Wrapped type does not declare __signature__, which inspect reads
    wrapped.__signature__ = sig.replace(  # type: ignore[attr-defined]
        parameters=[*ps[:at], *extra, *ps[at:]]
    )
    doc = method.__doc__ or ""
    indent = "    "
    block = "".join(indent + line + "\n" if line else "\n" for line in _DOC.splitlines())
    marker = re.search(r"^ *\*\*unknown", doc, re.M)
    if marker:
        doc = doc[: marker.start()] + block + doc[marker.start() :]
    else:
        doc = doc + "\n" + block
    wrapped.__doc__ = doc
    return wrapped
