"""A run that used up its step budget names the entry that held its steps small.

The loops are linear with one fast mode (gain k = 1e4) living in one known state: the
closed-loop Jacobian of ``x1' = -k x1``, ``x2' = x1 - x2`` has the eigenvalue -k with
eigenvector (k - 1, 1), dominated by x1; with the roles swapped the fast state is x2.
RK45 is then stability-limited to steps of about 3.3 / k, set by that state.
"""

from __future__ import annotations

import pytest
import sympy as sp

from adaptrack import Plant
from adaptrack.sim import SimOptions, Status, simulate
from adaptrack.synthesis._design import Design

x1, x2, u, k = sp.symbols("x1 x2 u k", real=True)


def _design(fast: sp.Symbol, slow: sp.Symbol) -> Design:
    rhs = {fast: u, slow: fast - slow}
    plant = Plant(name="fastslow", states=(x1, x2), inputs=(u,), rhs=(rhs[x1], rhs[x2]),
                  outputs=(slow,))  # fmt: skip
    return Design(method="p", plant=plant, controller_states=(), controller_init=(),
        reference_symbols=(), reference_orders=(), gain_symbols=(k,), gain_values=(1e4,),
        control=sp.ImmutableMatrix([-k * fast]), controller_rhs=sp.ImmutableMatrix(0, 1, []),
        error=sp.ImmutableMatrix([slow]), lyapunov=None, guard=sp.Integer(1))  # fmt: skip


@pytest.mark.parametrize(("fast", "slow"), [(x1, x2), (x2, x1)])
def test_the_fast_state_is_named(fast, slow):
    run = simulate(_design(fast, slow), reference=None, t_final=10.0, x0=[1.0, 1.0],
                   backend="numpy", options=SimOptions(max_steps=100))  # fmt: skip
    assert run.status == Status.MAX_STEPS
    assert "max_steps = 100 was used up" in run.reason
    assert f"held small mostly by {fast} (" in run.reason and f"by {slow} " not in run.reason


def test_other_stops_are_unchanged():
    run = simulate(_design(x1, x2), reference=None, t_final=0.01, x0=[1.0, 1.0],
                   backend="numpy")  # fmt: skip
    assert run.status == Status.OK and run.reason == ""
