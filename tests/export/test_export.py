"""Controller export: the C and Python files compute the Design's u and c', and run a loop."""

from __future__ import annotations

import re

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from _tolerances import KERNEL_RTOL
from adaptrack import load_model, mrac, nonadaptive, simulate
from adaptrack.codegen import TIME, compile_kernels
from adaptrack.export import ExportError, export_controller
from adaptrack.sim import SimOptions
from export._exported import build_c, build_python


def _sinusoid(amplitude: float, omega: float, order: int) -> sp.ImmutableMatrix:
    y = amplitude * sp.sin(omega * TIME)
    return sp.ImmutableMatrix([sp.diff(y, TIME, k) for k in range(order + 1)])


def _designs():
    p381, p631 = load_model("ex3_8_1"), load_model("ex6_3_1")
    return {
        "ex3_8_1": (
            mrac(p381, gains=[-100.0, -50.0], Gamma=0.1, P0=1.0, a0=1.0, phat0=[5.0]),
            _sinusoid(0.25, 2.0, 2),
        ),
        "ex6_3_1": (
            mrac(p631, poles=[-10.0] * 4, Gamma=1.0, P0=1.0, a0=1.0, phat0=[12.0, 2.0]),
            _sinusoid(1.0, 8.0, 4),
        ),
        "ex6_3_1_nonadaptive": (
            nonadaptive(p631, poles=[-10.0] * 4, phat=[12.0, 2.0]),
            _sinusoid(1.0, 8.0, 4),
        ),
    }


DESIGNS = _designs()


@pytest.fixture(scope="module", params=["c", "python"])
def exported(request, tmp_path_factory):
    folder = tmp_path_factory.mktemp(f"export-{request.param}")
    build = build_c if request.param == "c" else build_python
    return {
        key: build(design, folder, f"ctl_{key}", ts=1e-3) for key, (design, _) in DESIGNS.items()
    }


def _random_point(design, rng):
    """Generic, non-symmetric values with P1 symmetric positive definite."""
    n, m = len(design.states), len(design.inputs)
    c = np.array(design.controller_init, dtype=float)
    lo, hi = design.estimate_slice
    c[lo:hi] *= rng.uniform(0.5, 1.5, hi - lo)
    names = [str(s) for s in design.controller_states]
    p1 = [i for i, s in enumerate(names) if s.startswith("P1_")]
    if p1:
        k = round(np.sqrt(len(p1)))
        A = rng.normal(size=(k, k))
        c[p1] = (A @ A.T + k * np.eye(k)).ravel()
    x = rng.uniform(-1.0, 1.0, n)
    r = rng.uniform(-1.0, 1.0, len(design.reference_symbols))
    d = np.array(design.gain_values, dtype=float)
    u = rng.uniform(-1.0, 1.0, m)
    return x, c, r, d, u


@pytest.mark.parametrize("key", list(DESIGNS))
def test_u_and_controller_derivative_equal_the_compiled_kernels(exported, key):
    design, ref = DESIGNS[key]
    kernels = compile_kernels(design, reference=ref)
    ctl = exported[key]
    rng = np.random.default_rng(20261217)
    for _ in range(20):
        x, c, r, d, u = _random_point(design, rng)
        want_u = np.empty(len(design.inputs))
        kernels.control(0.0, x, c, r, d, want_u)
        want_dc = np.empty(len(c))
        kernels.controller_rhs(0.0, x, c, u, r, d, want_dc)
        # 1e-12 relative to the largest entry of each vector: entries that are sums of
        # gain-sized terms (P1' of Ex 6.3.1, gains up to 1e4) cancel to far below their
        # terms, and pow() against x**2 may round differently in the last bit
        for got, want in (
            (ctl.control(x, c, r, d), want_u),
            (ctl.controller_rhs(x, c, u, r, d), want_dc),
        ):
            scale = np.max(np.abs(want), initial=0.0)
            np.testing.assert_allclose(got, want, rtol=0, atol=KERNEL_RTOL * scale)


def _zoh_run(ctl, design, ref, x0, t_final, Ts):
    """The exported step driving the plant, integrated by SciPy between samples."""
    plant = design.plant
    values = {**plant.constant_values, **dict(plant.parameters)}
    F = sp.lambdify(
        [list(plant.states), list(plant.inputs)], list(sp.Matrix(plant.rhs).xreplace(values))
    )
    r_of = sp.lambdify(TIME, list(ref))
    state = ctl.init()
    n_steps = round(t_final / Ts)
    xs, us, cs = [np.array(x0, dtype=float)], [], []
    for k in range(n_steps):
        x = xs[-1]
        cs.append(ctl.state_c(state))
        u = ctl.step(state, x, np.array(r_of(k * Ts), dtype=float), Ts)
        us.append(u.copy())
        sol = solve_ivp(
            lambda t, z, u=u: F(z, u), (k * Ts, (k + 1) * Ts), x, rtol=1e-11, atol=1e-13
        )
        xs.append(sol.y[:, -1])
    return np.array(xs[:-1]), np.array(us), np.array(cs)


# The exported step holds x and r over each sample while simulate() integrates c with
# the continuous x(t) and r(t): the two sampled loops differ by O(Ts) in the controller
# state (for a static law there is none, and they are the same ZOH system). So the
# test asks (a) for the difference to shrink at least as fast as Ts (halving Ts at
# least halves it, up to 20 %), which a wrong sample, hold or step cannot do, and
# (b) for both loops to agree within 5 % at Ts = 1 ms.
CONVERGENCE = 0.6
AGREEMENT = 0.05
# both sides integrate the same ZOH system (static law) with tight tolerances
SOLVER_REL = 1e-7
# Ex 6.3.1 starts on the reference as the design's estimates see it (yhat and its
# derivatives equal y_d's at t = 0, so e(0) = 0): from the scenario's x(0) = 0
# (e4(0) = 512) the adaptation is so fast that holding x over one sample moves phat2
# by 5 %, and the run loses its guard at t = 0.045 s either way
X0 = {"ex3_8_1": [0.0, 0.0], "ex6_3_1": [0.0, 8.0, 0.0, 5.92], "ex6_3_1_nonadaptive": [0.0] * 4}


def _difference(ctl, design, ref, x0, t_final, Ts):
    xs, us, cs = _zoh_run(ctl, design, ref, x0, t_final, Ts)
    t = np.arange(xs.shape[0]) * Ts
    run = simulate(
        design,
        reference=ref,
        t_final=t_final,
        t_eval=t,
        x0=x0,
        options=SimOptions(Ts=Ts, rtol=1e-11, atol=1e-13),
    )
    assert run.status.name == "OK"
    out = []
    for ours, theirs in ((xs, run.x), (us, run.u), (cs, run.c)):
        scale = np.max(np.abs(theirs), axis=0, initial=0.0) + 1e-12
        out.append(np.max(np.abs(ours - theirs) / scale, initial=0.0))
    return np.array(out)


@pytest.mark.parametrize(
    ("key", "t_final"), [("ex3_8_1", 0.5), ("ex6_3_1", 0.2), ("ex6_3_1_nonadaptive", 0.5)]
)
def test_zoh_loop_of_the_exported_step_matches_simulate(exported, key, t_final):
    design, ref = DESIGNS[key]
    coarse = _difference(exported[key], design, ref, X0[key], t_final, 1e-3)
    if not design.controller_states:
        assert np.all(coarse < SOLVER_REL)
        return
    fine = _difference(exported[key], design, ref, X0[key], t_final, 5e-4)
    assert np.all(coarse < AGREEMENT), coarse
    assert np.all(fine <= CONVERGENCE * coarse), (coarse, fine)


def test_c_export_is_self_contained_c99():
    design, _ = DESIGNS["ex6_3_1"]
    files = export_controller(design, lang="c", name="arm").files
    source, header = files["arm.c"], files["arm.h"]
    includes = re.findall(r"#include\s*(\S+)", source + header)
    assert includes == ["<math.h>", '"arm.h"']
    for word in ("malloc", "calloc", "realloc", "free("):
        assert word not in source
    # CSE: every temporary is used, and the comments carry the thesis's equation numbers
    assert "(3.3.11)" in source and "Theorem" in source
    assert re.search(r"const double cse0 = ", source)


def test_rk4_step_has_order_four_on_the_controller_state(tmp_path):
    """One step of each method against a fine integration of c' with x, r, u held."""
    design, _ = DESIGNS["ex3_8_1"]
    rng = np.random.default_rng(7)
    x, c, r, d, _ = _random_point(design, rng)
    orders = {}
    for method in ("euler", "heun", "rk4"):
        ctl = build_python(design, tmp_path, f"m_{method}", method=method)
        u = ctl.control(x, c, r, d)

        def f(t, z, u=u, ctl=ctl):
            return ctl.controller_rhs(x, z, u, r, d)

        errors = []
        for h in (2e-3, 1e-3):
            exact = solve_ivp(f, (0, h), c, rtol=1e-13, atol=1e-15).y[:, -1]
            state = {"c": c.copy(), "d": d.copy()}
            ctl.step(state, x, r, h)
            errors.append(np.max(np.abs(state["c"] - exact)))
        # local error O(h^(p+1)): halving h divides it by 2^(p+1)
        orders[method] = np.log2(errors[0] / errors[1]) - 1
    assert orders["euler"] == pytest.approx(1, abs=0.2)
    assert orders["heun"] == pytest.approx(2, abs=0.2)
    assert orders["rk4"] == pytest.approx(4, abs=0.3)


@pytest.mark.parametrize(
    ("kw", "words"),
    [
        ({"lang": "fortran"}, "lang must be one of c, python"),
        ({"method": "rk45"}, "method must be one of euler, heun, rk4"),
        ({"name": "1abc"}, "identifier"),
        ({"ts": -1.0}, "ts must be a positive"),
        ({"c0": [1.0]}, "c0 needs 5 values"),
    ],
)
def test_bad_arguments_are_one_line_errors(kw, words):
    design, _ = DESIGNS["ex3_8_1"]
    with pytest.raises(ExportError, match=words) as info:
        export_controller(design, **kw)
    assert "\n" not in str(info.value)
