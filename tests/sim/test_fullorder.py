"""A reduced-order design on a full-order plant (thesis §7.2-7.3): simulate(design, plant=full).

The independent check types the closed loop of Ex 7.3.1 (7.3.21) with the law
(7.3.24)-(7.3.26) by hand and solves it with SciPy; the mu -> 0 check measures the
O(mu) distance of the full-order run from the reduced one (Tikhonov's theorem).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from _tolerances import BATCH_ATOL, CLOSED_FORM_FACTOR, ROUNDING_ATOL
from adaptrack import load_model
from adaptrack.sim import SimOptions, SimulationError, Trajectory, simulate, simulate_batch
from adaptrack.synthesis import mrac, nonadaptive

RTOL, ATOL = 1e-9, 1e-11
OPTIONS = SimOptions(rtol=RTOL, atol=ATOL)
K1, K2, PHAT = -20.0, -10.0, 1.5


@pytest.fixture(scope="module")
def full():
    return load_model("ex7_3_1")


@pytest.fixture(scope="module")
def fixed(full):
    return nonadaptive(full.reduce(), phat=[PHAT], gains=[K1, K2])


def _zero_reference(design):
    return sp.ImmutableMatrix([0] * len(design.reference_symbols))


def _law(x1, x2, phat=PHAT):
    """(7.3.24)-(7.3.26) with y_d = 0, typed from the thesis."""
    y1 = np.exp(x1) + x1 - 1
    y2 = -x2 * (1 + np.exp(x1))
    alpha = x2**2 * np.exp(x1) - phat * (np.exp(x1) + 1) * (1.2 * x1 + 10 * x2 - x2**3)
    beta = -(1 + np.exp(x1))
    return (K1 * y1 + K2 * y2 - alpha) / beta


def _hand_loop(mu, p=1.0):
    def rhs(t, s):
        x1, x2, z = s
        u = _law(x1, x2)
        return [-x2, p * (1.2 * x1 + 10 * x2 - x2**3) + z, (-z + u) / mu]

    return rhs


def test_eta_against_an_independent_solve_ivp(full, fixed):
    mu, x0, z0 = 0.05, [0.3, -0.2], [0.0]
    t = np.linspace(0.0, 3.0, 301)
    run = simulate(
        fixed,
        full,
        reference=_zero_reference(fixed),
        t_final=3.0,
        t_eval=t,
        x0=x0,
        z0=z0,
        mu=mu,
        options=OPTIONS,
    )
    assert run.ok, run.reason
    ref = solve_ivp(
        _hand_loop(mu), (0, 3), [*x0, *z0], t_eval=t, method="Radau", rtol=1e-12, atol=1e-14
    )
    eta = ref.y[2] - _law(ref.y[0], ref.y[1])  # theta = u (F2 = -z + u), (7.3.2)
    assert run.state_names == ("x1", "x2", "z") and run.fast_names == ("z",)
    tol = CLOSED_FORM_FACTOR * RTOL * np.abs(ref.y).max() + CLOSED_FORM_FACTOR * ATOL
    np.testing.assert_allclose(run.x, ref.y.T, rtol=0, atol=tol)
    # eta = z - u(x): the law's sensitivity to x is of the order of the gains
    np.testing.assert_allclose(run.eta[:, 0], eta, rtol=0, atol=2 * abs(K1) * tol)
    assert abs(run.eta[0, 0] - (0.0 - _law(0.3, -0.2))) < ROUNDING_ATOL * 1e3
    assert run.settings["full_order"] == {"plant": "ex7_3_1", "mu": mu, "z0": (0.0,)}


def test_default_z0_is_the_quasi_steady_state(full, fixed):
    run = simulate(
        fixed, full, reference=_zero_reference(fixed), t_final=0.5, x0=[0.3, -0.2], options=OPTIONS
    )
    assert run.x[0, 2] == pytest.approx(_law(0.3, -0.2), rel=1e-12)
    assert abs(run.eta[0, 0]) <= ROUNDING_ATOL


def test_full_order_run_approaches_the_reduced_run_as_mu_goes_to_zero(full):
    design = mrac(full.reduce(), gains=[K1, K2], Gamma=10.0, P0=10.0, a0=1.0, phat0=[PHAT])
    kw = dict(reference=_zero_reference(design), t_final=5.0, x0=[0.5, 0.0], options=OPTIONS)
    reduced = simulate(design, **kw)
    errors = {}
    for mu in (1e-2, 1e-3):
        run = simulate(design, full, mu=mu, **kw)
        assert run.ok, run.reason
        errors[mu] = np.abs(run.x[:, :2] - reduced.x).max()
        # eta = O(mu) as well: mu eta' = -eta - mu theta' (7.3.3)
        assert np.abs(run.eta).max() < 1e3 * mu
    ratio = errors[1e-3] / errors[1e-2]
    assert 0.05 < ratio < 0.2, errors  # first order in mu: a tenfold smaller mu, ~tenfold
    assert errors[1e-2] < 10 * 1e-2


def test_batch_equals_single_runs_with_per_run_mu(full, fixed):
    kw = dict(reference=_zero_reference(fixed), t_final=1.0, options=OPTIONS)
    runs = simulate_batch(
        fixed, full, x0=[[0.3, -0.2], [0.1, 0.0]], mu=[0.01, 0.05], z0=[[0.0], [1.0]], **kw
    )
    for run, x0, mu, z0 in zip(
        runs, ([0.3, -0.2], [0.1, 0.0]), (0.01, 0.05), (0.0, 1.0), strict=True
    ):
        one = simulate(fixed, full, x0=x0, mu=mu, z0=[z0], **kw)
        np.testing.assert_allclose(run.x, one.x, rtol=0, atol=BATCH_ATOL)
        np.testing.assert_allclose(run.eta, one.eta, rtol=0, atol=BATCH_ATOL)
        assert run.settings["full_order"]["mu"] == mu


def test_eta_survives_save_and_load(full, fixed, tmp_path):
    run = simulate(
        fixed, full, reference=_zero_reference(fixed), t_final=0.2, x0=[0.3, -0.2], options=OPTIONS
    )
    back = Trajectory.load(run.save(tmp_path / "run.nc"))
    assert back == run
    assert "eta:z" in run.to_pandas().columns


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"z0": [0.0, 1.0]}, "z0 must have 1 entries"),
        ({"mu": -0.1}, "mu must be one positive"),
        ({"x0": [0.1, 0.2, 0.3]}, "x0 must have 2 finite entries"),
    ],
)
def test_bad_full_order_arguments(full, fixed, kwargs, match):
    with pytest.raises(SimulationError, match=match):
        simulate(fixed, full, reference=_zero_reference(fixed), t_final=0.1, **kwargs)


def test_a_design_state_missing_from_the_plant_is_refused(fixed):
    other = load_model("ex7_4_2")  # states omega, not x1, x2
    with pytest.raises(SimulationError, match="design state"):
        simulate(fixed, other, reference=_zero_reference(fixed), t_final=0.1)


def test_z0_without_a_fast_subsystem_is_refused(fixed):
    with pytest.raises(SimulationError, match="only to a plant with a fast subsystem"):
        simulate(fixed, reference=_zero_reference(fixed), t_final=0.1, z0=[0.0])
