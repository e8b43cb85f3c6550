"""critical_mu: the simulated stability limit in mu, against Routh-Hurwitz on a linear loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from adaptrack import AnalysisError, Plant
from adaptrack.analysis import critical_mu
from adaptrack.model import FastSubsystem
from adaptrack.synthesis import exact

K1, K2 = -20.0, -10.0


@pytest.fixture(scope="module")
def loop():
    """x1' = x2, x2' = z, mu z' = -z + u: a double integrator behind an actuator lag."""
    x1, x2, z, u = sp.symbols("x1 x2 z u", real=True)
    full = Plant(
        name="lagged_double_integrator",
        states=(x1, x2),
        inputs=(u,),
        rhs=(x2, z),
        outputs=(x1,),
        fast=FastSubsystem(states=(z,), rhs=(-z + u,), mu=0.1),
    )
    return full, exact(full.reduce(), gains=[K1, K2])


def test_bracket_holds_the_routh_hurwitz_limit(loop):
    full, design = loop
    # closed loop mu s^3 + s^2 - K2 s - K1: Routh-Hurwitz gives mu < K2 / K1 = 0.5
    mu_rh = K2 / K1
    ref = sp.ImmutableMatrix([0] * len(design.reference_symbols))
    c = critical_mu(
        design,
        full,
        reference=ref,
        t_final=60.0,
        x0=[1.0, 0.0],
        mu_low=0.1,
        mu_high=0.3,
        criterion="bounded",
        state_bound=1e3,
        rel_tol=0.01,
    )
    assert c.mu_fail / c.mu_pass - 1 <= 0.01
    assert c.mu_pass > 0.3  # the first bracket was doubled
    # a run just past the limit grows slowly (its growth rate vanishes at mu_rh): it must
    # reach the bound within t_final, so the first failing mu lies a little above mu_rh,
    # where the spectral abscissa sigma satisfies exp(sigma t_final) ~ 1e3
    assert c.mu_pass < mu_rh * 1.2 and c.mu_fail > mu_rh
    sigma = max(np.roots([c.mu_fail, 1.0, -K2, -K1]).real)
    assert sigma > 0 and sigma * 60.0 > math.log(1e3) / 10
    assert "STATE_BOUND" in c.reason and c.n_runs > 3


def test_a_stable_loop_has_an_infinite_limit(loop):
    full, _ = loop
    stable = exact(full.reduce(), gains=[-1.0, -10.0])  # limit K2/K1 = 10
    ref = sp.ImmutableMatrix([0] * len(stable.reference_symbols))
    c = critical_mu(
        stable,
        full,
        reference=ref,
        t_final=5.0,
        x0=[1.0, 0.0],
        mu_low=0.01,
        mu_high=0.02,
        max_doublings=3,
    )
    assert math.isinf(c.mu_critical) and c.mu_pass == pytest.approx(0.16)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"criterion": "stable"}, "criterion must be one of"),
        ({"mu_low": 0.3, "mu_high": 0.2}, "need 0 < mu_low < mu_high"),
        ({"mu_low": 0.6, "mu_high": 0.9}, "already fails"),
    ],
)
def test_bad_arguments(loop, kwargs, match):
    full, design = loop
    args = dict(
        reference=sp.ImmutableMatrix([0] * len(design.reference_symbols)),
        t_final=60.0,
        x0=[1.0, 0.0],
        mu_low=0.1,
        mu_high=0.3,
    )
    with pytest.raises(AnalysisError, match=match):
        critical_mu(design, full, **{**args, **kwargs})
