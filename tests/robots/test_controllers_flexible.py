"""Algorithm I on the 2-link flexible-joint arm (Example 6.3.1 generalised, Theorem 6.3.1).

The plant is ``Manipulator.with_flexible_joints`` of the bundled arm (K = 100 I,
Jm = I, the values of Example 7.6.1) with the gravity-only base parameters mx1_r,
my1 unknown (the inertia parameters enter through M^-1 and keep the plant affine
only when known). Its linearizing outputs are the link angles (relative degree
(4, 4), no zero dynamics). Synthesis and the numba compilation of this design take
minutes, so the check is heavy: outside the default suite, run it with
``pytest -m heavy tests/robots/test_controllers_flexible.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from adaptrack import analyze
from adaptrack.analysis import lyapunov_check
from adaptrack.robots import load_robot
from adaptrack.sim import SimOptions, simulate
from adaptrack.synthesis import Reference, mrac, sinusoid


@pytest.mark.slow
@pytest.mark.heavy
def test_algorithm_i_on_the_two_link_flexible_arm():
    arm = load_robot("arm2_ex6_4_1")
    plant = arm.with_flexible_joints(100, 1, unknown=["mx1_r", "my1"])
    analysis = analyze(plant)
    assert analysis.relative_degree.degrees == (4, 4)  # 4 + 4 = 8 states: full linearization
    design = mrac(plant, analysis=analysis, poles=[[-10] * 4] * 2, Gamma=1.0, P0=1.0, a0=1.0)
    # at rest in the static equilibrium of q1 = 0: qm = q1 + K^-1 g(q1)
    g0 = arm.compile(backend="python").gravity([0.0, 0.0]) / 100.0
    x0 = np.array([0, 0, 0, 0, g0[0], g0[1], 0, 0])
    ref = Reference.stack([sinusoid(0.5, 1.0), sinusoid(0.4, 1.5)])
    run = simulate(
        design,
        reference=ref,
        t_final=10.0,
        x0=x0,
        phat0=[5.0, 0.5],
        options=SimOptions(rtol=1e-8, atol=1e-10),
    )
    assert run.ok
    check = lyapunov_check(run, design=design)
    assert check.checked and check.ok
    # tracking, slowly (Theorem 6.3.1 is asymptotic): at 10 s the link-angle errors of the
    # last 20 % are below a fifth of the reference amplitudes (0.5, 0.4 rad) and the gravity
    # estimate mx1_r has moved most of the way from 5 to its true 6.6
    tail = run.t >= 8.0
    assert np.abs(run.e[tail, 0]).max() < 0.1 and np.abs(run.e[tail, 4]).max() < 0.08
    assert abs(run.phat[-1, 0] - 6.6) < 0.25 * abs(5.0 - 6.6)
