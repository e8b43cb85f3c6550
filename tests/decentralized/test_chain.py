"""The scale example: the chain of N perturbed subsystems, and the locality of the design."""

from __future__ import annotations

import numpy as np
import pytest

from _tolerances import RICCATI_RTOL
from adaptrack import ModelError
from adaptrack.decentralized import (
    chain_system,
    design_decentralized,
    interconnection_pairs,
    solve_algebraic,
)


def test_chain_structure():
    s = chain_system(5, link=0.2, seed=3)
    xi = np.array(s.xi)
    assert xi == pytest.approx(0.2 * (np.eye(5, k=1) + np.eye(5, k=-1)))
    assert interconnection_pairs(s) == (
        (0, 1),
        (1, 0),
        (1, 2),
        (2, 1),
        (2, 3),
        (3, 2),
        (3, 4),
        (4, 3),
    )
    with pytest.raises(ModelError, match="n must be an integer >= 2"):
        chain_system(1)


def test_each_gain_depends_on_its_own_subsystem_only():
    # decentralized design is local: K_i from subsystem i's (A_i, B_i), rho_i and w = N alone
    s = chain_system(6, seed=1)
    d = design_decentralized(s, alpha=1.0)
    for i, g in enumerate(d.local):
        P = solve_algebraic(g.A, g.B, alpha=1.0, w=6.0)
        rho = 1 + 0.2**2 * (1 if i in (0, 5) else 2)
        assert g.rho == pytest.approx(rho)
        assert g.K == pytest.approx(-0.5 * rho * g.B.T @ P, rel=RICCATI_RTOL)
