"""Closed forms and the error model, checked along simulated trajectories.

- Exact feedback linearization: the tracking error obeys e' = A1 e exactly, so
  e(t) = expm(A1 t) e(0). The run uses rtol = 1e-10, atol = 1e-12; the global
  error of a tolerance-controlled RK45 run is a small multiple of the
  tolerance times the solution scale, so 100 x (atol + rtol |e|max) bounds it.
- Algorithm I: along the simulated run, e' = A1 e + Y_x ptilde + Y_p ptilde'
  (3.3.20) with ptilde' = -phat'. e' is taken by central differences of the
  run's dense output (step h = 1e-5: truncation ~h^2 |e'''| ~ 1e-7 on these
  signals, rounding ~ 1e-12 / h); the right side is evaluated from the
  analysis layer's Y_x, Y_p (independent of the Design's code path) with u
  from the Trajectory. Tolerance 1e-5 relative to the size of the terms.
"""

from __future__ import annotations

import numpy as np
import sympy as sp
from scipy.linalg import expm

from adaptrack import analyze, load_model
from adaptrack.sim import SimOptions, simulate
from adaptrack.synthesis import companion_matrix, exact, mrac, sinusoid


def test_exact_fl_error_is_expm_closed_form():
    plant = load_model("ex6_3_1")
    design = exact(plant, poles=(-3.0, -4.0, -5.0, -6.0))
    A1 = np.asarray(design.A1, dtype=float)
    t_eval = np.linspace(0.0, 2.0, 41)
    rtol, atol = 1e-10, 1e-12
    tr = simulate(
        design,
        reference=sinusoid(0.5, 2.0),
        t_final=2.0,
        t_eval=t_eval,
        x0=(0.3, -0.2, 0.1, 0.0),
        options=SimOptions(rtol=rtol, atol=atol),
    )
    assert tr.ok
    e0 = tr.e[0]
    closed = np.array([expm(A1 * t) @ e0 for t in t_eval])
    bound = 100 * (atol + rtol * np.abs(tr.e).max())
    assert np.abs(tr.e - closed).max() < max(bound, 1e-8)


def test_algorithm_1_error_model_along_the_run():
    plant = load_model("ex3_8_1")
    k = (-100.0, -50.0)
    design = mrac(plant, gains=k, Gamma=0.1, P0=1.0, a0=1.0, phat0=(3.0,))
    ref = sinusoid(0.25, 2.0)
    h = 1e-5
    centers = np.linspace(0.2, 2.0, 10)
    t_eval = np.sort(np.concatenate([centers - h, centers, centers + h]))
    tr = simulate(
        design,
        reference=ref,
        t_final=2.1,
        t_eval=t_eval,
        x0=(0.05, 0.0),
        options=SimOptions(rtol=1e-11, atol=1e-13),
        backend="numpy",
    )
    assert tr.ok
    tr_idx = {round(t, 9): i for i, t in enumerate(tr.t)}

    a = analyze(plant)
    x = plant.states
    (u,) = plant.inputs
    (ph,) = a.transformation.estimates
    Yx = sp.lambdify((*x, u, ph), a.transformation.Y_x, "numpy")
    Yp = sp.lambdify((*x, ph), a.transformation.Y_p, "numpy")
    A1 = companion_matrix(np.asarray(k))
    for tc in centers:
        i0, i, i1 = (tr_idx[round(tc - h, 9)], tr_idx[round(tc, 9)], tr_idx[round(tc + h, 9)])
        de = (tr.e[i1] - tr.e[i0]) / (2 * h)
        dphat = (tr.phat[i1, 0] - tr.phat[i0, 0]) / (2 * h)
        ptilde = 1.0 - tr.phat[i, 0]
        xi = tr.x[i]
        yx = np.asarray(Yx(*xi, tr.u[i, 0], tr.phat[i, 0]), dtype=float).ravel()
        yp = np.asarray(Yp(*xi, tr.phat[i, 0]), dtype=float).ravel()
        rhs = A1 @ tr.e[i] + yx * ptilde + yp * (-dphat)
        scale = np.abs(A1 @ tr.e[i]).max() + np.abs(yx * ptilde).max() + 1.0
        assert np.abs(de - rhs).max() < 1e-5 * scale, (tc, de, rhs)
