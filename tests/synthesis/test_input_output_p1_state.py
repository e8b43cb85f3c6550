"""Algorithm III integrates P1 (5.3.12d); the earlier P1^{-1} formulation is the same solution.

The reference is built from the Design itself: its states ``P1`` become ``Pinv =
P1^{-1}`` with ``Pinv' = -(A1^T Pinv + Pinv A1 + Pinv Q1 Pinv)`` (from ``P1 Pinv = I``),
``Q1 = P1'`` at ``P1 = 0`` (P1' is ``P1 A1^T + A1 P1 + Q1``, Q1 free of P1), and phat'
and V read ``P1 = Pinv^{-1}`` (a symbolic 3 x 3 inverse). Both Designs run under the
bundled Ex 5.6.1 scenario's settings (``zero_dynamics_feedback``, P1(0) = 10 I_3, rtol
1e-8, atol 1e-10); the state and the estimate agree to ``CLOSED_FORM_FACTOR`` times the
solver tolerance, and the Lyapunov check of the P1 run holds.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import sympy as sp

from _tolerances import CLOSED_FORM_FACTOR
from adaptrack import load_model
from adaptrack.analysis import lyapunov_check
from adaptrack.sim import SimOptions, simulate
from adaptrack.synthesis import constant, input_output

RTOL, ATOL = 1e-8, 1e-10  # the scenario's [simulation]


def _pinv_design(d):
    """The same law with the state Pinv = P1^{-1} (the formulation before P1)."""
    q = d.estimate_slice[1]
    N = len(d.error)  # P1 is N x N; filter states (z2d) follow it
    P1_syms = d.controller_states[q : q + N * N]
    Pi_syms = [sp.Symbol(str(s).replace("P1_", "Pinv_"), real=True) for s in P1_syms]
    Pinv = sp.Matrix(N, N, Pi_syms)
    Pinv_sym = (Pinv + Pinv.T) / 2  # the expressions read a symmetric matrix
    P1_of = dict(zip(P1_syms, Pinv_sym.inv(), strict=True))
    rows = d.controller_rhs
    Q1 = sp.Matrix(N, N, [e.xreplace(dict.fromkeys(P1_syms, 0)) for e in rows[q : q + N * N]])
    A1 = sp.Matrix(d.A1)
    Pinv_dot = -(A1.T * Pinv_sym + Pinv_sym * A1 + Pinv_sym * Q1 * Pinv_sym)
    rhs = [
        *(e.xreplace(P1_of) for e in rows[:q]),
        *Pinv_dot,
        *(e.xreplace(P1_of) for e in rows[q + N * N :]),
    ]
    init = np.linalg.inv(np.array(d.controller_init[q : q + N * N]).reshape(N, N))
    return dataclasses.replace(
        d,
        controller_states=(*d.controller_states[:q], *Pi_syms, *d.controller_states[q + N * N :]),
        controller_init=(
            *d.controller_init[:q],
            *init.ravel().tolist(),
            *d.controller_init[q + N * N :],
        ),
        controller_rhs=sp.ImmutableMatrix(rhs),
        lyapunov=d.lyapunov.xreplace(P1_of),
    ), N


def test_p1_state_agrees_with_the_pinv_formulation_on_ex_5_6_1():
    plant = load_model("ex5_6_1")
    d = input_output(
        plant, gains=[-52.0, -14.0], zero_dynamics_feedback=[-8.0], a0=1.0, Gamma=10.0,
        P0=10.0, phat0=[0.5],
    )  # fmt: skip
    old, N = _pinv_design(d)
    assert N == 3 and [str(s) for s in old.controller_states][1] == "Pinv_1_1"
    opts = SimOptions(rtol=RTOL, atol=ATOL)
    t = np.linspace(0.0, 10.0, 2001)
    runs = [
        simulate(x, reference=constant(0.0), t_final=10.0, x0=[1.0, 0.0, 0.0], t_eval=t,
                 options=opts)
        for x in (d, old)
    ]  # fmt: skip
    new, ref = runs
    assert new.ok and ref.ok
    tol = CLOSED_FORM_FACTOR * RTOL
    scale = max(1.0, float(np.abs(ref.x).max()))
    np.testing.assert_allclose(new.x, ref.x, rtol=0, atol=tol * scale)
    np.testing.assert_allclose(new.phat, ref.phat, rtol=0, atol=tol * max(1.0, abs(ref.phat).max()))
    check = lyapunov_check(new, design=d)
    assert check.checked and check.ok
