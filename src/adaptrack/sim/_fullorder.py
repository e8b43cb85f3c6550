r"""A reduced-order design on a full-order plant (thesis §7.2-7.3): the closed loop built
before code generation.

The simulated plant carries the fast subsystem of Example 7.2.1 (7.2.9)::

    x' = F(x, z, u, p),        mu z' = F2(x, z, u, p)

and the design was built on its mu = 0 model (``plant.reduce()``, or any design whose
states are, by name, among the plant's slow states). The loop compiled is an ordinary
plant without a fast part, with the state

    X = [x_design, x_other, z, mu]       mu' = 0

(the design's states first, in its order; then any other slow state of the plant;
then the fast states; then mu as a constant state), so that the compiled templates
need nothing new: the control law reads only the design's states, and mu is a run-time
number (one compilation serves every mu, and a batch may give each run its own mu).
The mu column is dropped from the Trajectory; the fast states are the last columns
of ``x``, and the fast variable of (7.3.1)-(7.3.2)

    eta = z - theta,    theta = -F2_z^{-1} F2(x, 0, u, p)     (F2 affine in z)

(the quasi-steady state of z for the input the plant receives: ``u`` of the run plus
the disturbance) is the Trajectory's ``eta``. Its initial value is set by ``z0``; the
default is the quasi-steady state ``z(0) = theta(x(0), u(0))`` (``eta(0) = 0``), the
start on the slow manifold that the reduced run assumes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from .._errors import ModelError
from ._options import SimOptions, SimulationError
from ._setup import cached, kernel_array
from ._trajectory import Trajectory

if TYPE_CHECKING:
    from ..model import Plant
    from ..synthesis._design import Design

__all__ = ["FullOrderLoop", "full_order_loop", "full_order_trajectory", "initial_states"]


@dataclass(frozen=True, kw_only=True)
class FullOrderLoop:
    """The closed loop of a reduced-order design on a full-order plant.

    ``plant`` is the flat plant ``X = [x, z, mu]`` (no fast part), ``design`` the
    design re-based on it; ``n_slow``, ``n_fast`` count x and z; ``slow_order`` maps the
    columns of x (flat order) to the full plant's slow states; ``theta(x, u, p)`` is the
    quasi-steady state of z (7.3.2), vectorised over rows.
    """

    source: Plant
    plant: Plant
    design: Design
    n_slow: int
    n_fast: int
    slow_order: tuple[int, ...]
    fast_names: tuple[str, ...]
    theta: Any


def _mu_symbol(taken: set[str]) -> sp.Symbol:
    name = "mu"
    while name in taken:
        name += "_"
    return sp.Symbol(name, positive=True)


def full_order_loop(design: Design, plant: Plant) -> FullOrderLoop:
    """The flat closed loop of ``design`` on the full-order ``plant`` (cached per pair).

    Parameters
    ----------
    design
        A design built on a reduced model of ``plant``.
    plant
        The full-order plant (with a fast subsystem).

    Returns
    -------
    FullOrderLoop

    Raises
    ------
    SimulationError
        If a design state or input is missing from the plant (by name), or the fast
        subsystem is not affine in z (theta needs ``F2_z`` invertible).
    """
    return cached("full-order loop", (design, plant), lambda: _build(design, plant))


def _build(design: Design, plant: Plant) -> FullOrderLoop:
    from ..model import Plant

    assert plant.fast is not None
    fast = plant.fast
    slow_by_name = {str(s): s for s in plant.states}
    problems = []
    missing = [str(s) for s in design.states if str(s) not in slow_by_name]
    if missing:
        problems.append(
            f"design state(s) {', '.join(missing)} are not slow states of plant {plant.name} "
            f"({', '.join(slow_by_name)}); build the design on plant.reduce()"
        )
    if [str(u) for u in design.inputs] != [str(u) for u in plant.inputs]:
        problems.append(
            f"design inputs {[str(u) for u in design.inputs]} differ from plant {plant.name}'s "
            f"{[str(u) for u in plant.inputs]}; they must match in order"
        )
    if problems:
        raise SimulationError("; ".join(problems))
    # the plant's symbols become the design's (same names), so the law reads them
    rename: dict[sp.Symbol, sp.Symbol] = {slow_by_name[str(s)]: s for s in design.states}
    rename.update(dict(zip(plant.inputs, design.inputs, strict=True)))
    design_names = {str(s) for s in design.states}
    others = tuple(s for s in plant.states if str(s) not in design_names)
    slow = (*design.states, *others)
    order = {str(s): i for i, s in enumerate(plant.states)}
    taken = {str(s) for s in (*plant.states, *fast.states, *plant.inputs)}
    taken |= {str(s) for s in (*plant.parameter_symbols, *plant.constant_symbols)}
    taken |= {str(s) for s in (*design.controller_states, *design.gain_symbols)}
    taken |= {str(s) for s in design.reference_symbols}
    mu = _mu_symbol(taken)
    slow_rhs = {s: e for s, e in zip(plant.states, plant.rhs, strict=True)}
    rhs = [slow_rhs[slow_by_name[str(s)]].xreplace(rename) for s in slow]
    rhs += [e.xreplace(rename) / mu for e in fast.rhs]
    rhs.append(sp.Integer(0))
    try:
        flat = Plant(
            name=f"{plant.name}_full_order",
            states=(*slow, *fast.states, mu),
            inputs=design.inputs,
            rhs=tuple(rhs),
            outputs=tuple(h.xreplace(rename) for h in plant.outputs),
            parameters=plant.parameters,
            constants=plant.constants,
            output_names=plant.output_names,
            operating_point=(*(plant.operating_point[order[str(s)]] for s in slow),)
            + (0.0,) * len(fast.states)
            + (fast.mu,),
            domain=tuple((label, g.xreplace(rename)) for label, g in plant.domain),
            title=plant.title,
            description=plant.description,
        )
    except ModelError as exc:
        raise SimulationError(
            f"plant {plant.name}: the full-order loop is not a valid model ({exc})"
        ) from None
    F2 = sp.Matrix([e.xreplace(rename) for e in fast.rhs])
    z = sp.Matrix(fast.states)
    F2z = F2.jacobian(z)
    if F2z.free_symbols & set(fast.states):
        raise SimulationError(
            f"plant {plant.name}: the fast subsystem is not affine in {list(fast.states)}; "
            "the fast variable eta = z - theta (7.3.1)-(7.3.2) needs F2 = f2 + F2_z z + G2 u"
        )
    consts = {s: sp.Float(v) for s, v in plant.constant_values.items()}
    theta = (-F2z.LUsolve(F2.subs({zi: 0 for zi in fast.states}))).xreplace(consts)
    args = (sp.Matrix(slow), sp.Matrix(design.inputs), sp.Matrix(plant.parameter_symbols))
    theta_f = sp.lambdify(args, list(theta), modules="numpy", cse=True)
    return FullOrderLoop(
        source=plant,
        plant=flat,
        design=dataclasses.replace(design, plant=flat),
        n_slow=len(slow),
        n_fast=len(fast.states),
        slow_order=tuple(order[str(s)] for s in slow),
        fast_names=tuple(str(s) for s in fast.states),
        theta=theta_f,
    )


def _theta(loop: FullOrderLoop, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
    """theta(x, u, p) on rows of x and u (p one vector): shape (N, r)."""
    cols = loop.theta(x.T[:, :, None], u.T[:, :, None], p[:, None, None])
    return np.column_stack([np.broadcast_to(np.ravel(c), (x.shape[0],)) for c in cols])


def options_for(loop: FullOrderLoop, options: SimOptions) -> SimOptions:
    """``options`` for the flat loop: a per-state ``atol`` gets an entry for mu."""
    if isinstance(options.atol, tuple):
        n = loop.n_slow + loop.n_fast
        atol = options.atol
        return dataclasses.replace(options, atol=(*atol[:n], 1.0, *atol[n:]))
    return options


def initial_states(
    loop: FullOrderLoop,
    setup: Any,
    X0s: np.ndarray,
    z0: Any,
    mu: Any,
    p: np.ndarray,
    d: np.ndarray,
    problems: list[str],
) -> np.ndarray:
    """Rows ``[x, z, mu, c]`` of the flat loop from rows ``[x, c]`` (x in the full plant's
    order), ``z0`` ((N, r), (r,) or None: the quasi-steady state) and ``mu``."""
    X0s = np.atleast_2d(X0s)
    N = X0s.shape[0]
    n, r = loop.n_slow, loop.n_fast
    x = X0s[:, list(loop.slow_order)]
    mus = np.full(N, loop.source.fast.mu if loop.source.fast else np.nan)
    if mu is not None:
        arr = np.asarray(mu, dtype=float).reshape(-1)
        if arr.size not in (1, N) or not np.all(np.isfinite(arr) & (arr > 0)):
            problems.append(
                f"mu must be one positive finite number or one per run ({N}); got {mu!r}"
            )
        else:
            mus[:] = arr
    zs = np.zeros((N, r))
    k = setup.kernels
    if z0 is not None:
        arr = np.asarray(z0, dtype=float)
        if arr.shape[-1:] != (r,) or arr.ndim > 2 or (arr.ndim == 2 and arr.shape[0] not in (1, N)):
            problems.append(
                f"z0 must have {r} entries (fast states {', '.join(loop.fast_names)}), or one "
                f"row per run; got shape {arr.shape}"
            )
        elif not np.all(np.isfinite(arr)):
            problems.append(f"z0 must be finite; got {arr.tolist()}")
        else:
            zs[:] = arr
    if problems:
        return X0s
    out = np.concatenate([x, zs, mus[:, None], X0s[:, len(loop.slow_order) :]], axis=1)
    if z0 is None:
        # the quasi-steady state for the input at t = 0 (eta(0) = 0)
        rv = np.empty(k.n_reference)
        w = np.zeros(k.n_inputs)
        u = np.empty(k.n_inputs)
        k.reference(0.0, rv)
        if k.has_disturbance:
            k.disturbance(0.0, w)
        for i in range(N):
            X = kernel_array(out[i])
            k.control(0.0, X[: n + r + 1], X[n + r + 1 :], rv, d[min(i, len(d) - 1)], u)
            u_in = np.clip(u, setup.u_min, setup.u_max) + w
            out[i, n : n + r] = _theta(loop, x[i : i + 1], u_in[None, :], p[min(i, len(p) - 1)])
    return kernel_array(out)


def full_order_trajectory(loop: FullOrderLoop, setup: Any, traj: Trajectory) -> Trajectory:
    """The flat loop's run as a run of the full-order plant: mu dropped, eta added."""
    n, r = loop.n_slow, loop.n_fast
    k = setup.kernels
    x = traj.x[:, : n + r]
    w = np.zeros_like(traj.u)
    if k.has_disturbance:
        row = np.empty(k.n_inputs)
        for i, t in enumerate(traj.t):
            k.disturbance(float(t), row)
            w[i] = row
    p = np.asarray(traj.true_parameters, dtype=float)
    with np.errstate(all="ignore"):
        eta = x[:, n:] - _theta(loop, x[:, :n], traj.u + w, p)
    settings = dict(traj.settings)
    x0 = settings.get("x0", ())
    settings["x0"] = tuple(x0[: n + r])
    settings["full_order"] = {
        "plant": loop.source.name,
        "mu": float(x0[n + r]) if len(x0) > n + r else float("nan"),
        "z0": tuple(x0[n : n + r]),
    }
    return dataclasses.replace(
        traj,
        x=x,
        state_names=traj.state_names[: n + r],
        plant=loop.source.name,
        settings=settings,
        eta=eta,
        fast_names=loop.fast_names,
    )


def slow_rows(loop: FullOrderLoop, x0: Any, problems: list[str]) -> np.ndarray | None:
    """x0 of the full plant's slow states: rows (N, n), default its operating point."""
    n = loop.n_slow
    value = loop.source.operating_point if x0 is None else x0
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        problems.append(f"x0 must be numbers; got {value!r}")
        return None
    if arr.shape[-1:] != (n,) or arr.ndim > 2 or not np.all(np.isfinite(arr)):
        names = ", ".join(str(s) for s in loop.source.states)
        problems.append(
            f"x0 must have {n} finite entries (the slow states {names}; the fast ones come "
            f"from z0), or one row per run; got {arr.tolist() if arr.size < 20 else arr.shape}"
        )
        return None
    return np.atleast_2d(arr)


def run_full_order(
    run: Any,
    design: Design,
    plant: Plant,
    z0: Any,
    mu: Any,
    kwargs: dict[str, Any],
    batch: bool,
) -> Any:
    """One :func:`simulate` (or, with ``batch``, :func:`simulate_batch`) call of ``design``
    on the full-order ``plant``: the flat loop's run, mapped back (``run`` is the
    function that simulates the flat loop)."""
    from ._setup import by_symbol, initial_state, setup_run

    loop = full_order_loop(design, plant)
    options = kwargs.get("options") or SimOptions()
    if not isinstance(options, SimOptions):
        raise SimulationError(f"options must be a SimOptions; got {type(options).__name__}")
    flat_options = options_for(loop, options)
    setup = setup_run(
        loop.design,
        loop.plant,
        kwargs.get("reference"),
        kwargs.get("t_final"),
        kwargs.get("t_eval"),
        flat_options,
        kwargs.get("backend", "numba"),
        kwargs.get("cache_dir"),
    )
    problems: list[str] = []
    xs = slow_rows(loop, kwargs.get("x0"), problems)
    if xs is None:
        raise SimulationError("; ".join(problems))
    c0, phat0 = kwargs.get("c0"), kwargs.get("phat0")
    if batch:
        nc = len(design.controller_states)
        cs = np.atleast_2d(np.asarray(design.controller_init if c0 is None else c0, dtype=float))
        if phat0 is not None:
            lo, hi = design.estimate_slice
            ph = np.atleast_2d(np.asarray(phat0, dtype=float))
            N = max(cs.shape[0], ph.shape[0])
            cs = np.broadcast_to(cs, (N, nc)).copy()
            cs[:, lo:hi] = ph
        p = np.atleast_2d(np.asarray(plant.true_values if kwargs.get("p") is None else kwargs["p"]))
        d = kwargs.get("gains")
        d = np.atleast_2d(np.asarray(design.gain_values if d is None else d, dtype=float))
        sizes = {a.shape[0] for a in (xs, cs, p, d)} - {1}
        z_rows = None if z0 is None else np.atleast_2d(np.asarray(z0, dtype=float))
        mu_rows = None if mu is None else np.asarray(mu, dtype=float).reshape(-1)
        sizes |= {a.shape[0] for a in (z_rows, mu_rows) if a is not None} - {1}
        if len(sizes) > 1:
            raise SimulationError(f"per-run arrays disagree about the number of runs: {sizes}")
        N = next(iter(sizes), 1)
        X0s = np.concatenate(
            [np.broadcast_to(xs, (N, xs.shape[1])), np.broadcast_to(cs, (N, cs.shape[1]))], axis=1
        )
        p = np.broadcast_to(p, (N, p.shape[1]))
        d = np.broadcast_to(d, (N, d.shape[1]))
    else:
        X0 = initial_state(design, plant, xs[0] if xs.shape[0] == 1 else xs, c0, phat0, problems)
        pv = by_symbol(kwargs.get("p"), plant.parameter_symbols, plant.true_values, "p", problems)
        dv = by_symbol(
            kwargs.get("gains"), design.gain_symbols, design.gain_values, "gains", problems
        )
        if problems:
            raise SimulationError("; ".join(problems))
        assert X0 is not None and pv is not None and dv is not None
        X0s, p, d = X0[None, :], pv[None, :], dv[None, :]
    flat = initial_states(loop, setup, X0s, z0, mu, kernel_array(p), kernel_array(d), problems)
    if problems:
        raise SimulationError("; ".join(problems))
    n_plant = loop.n_slow + loop.n_fast + 1
    call = dict(kwargs, options=flat_options, phat0=None)
    if batch:
        # a zero-width per-run array is the default (simulate_batch wants rows of width > 0)
        c_rows = flat[:, n_plant:] if flat.shape[1] > n_plant else None
        call.update(x0=flat[:, :n_plant], c0=c_rows, p=p if p.shape[1] else None)
        call.update(gains=d if d.shape[1] else None)
        runs = run(loop.design, loop.plant, **call)
        return [full_order_trajectory(loop, setup, t) for t in runs]
    call.update(x0=flat[0, :n_plant], c0=flat[0, n_plant:], p=p[0], gains=d[0])
    return full_order_trajectory(loop, setup, run(loop.design, loop.plant, **call))
