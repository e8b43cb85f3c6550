"""The chain of N identical-but-perturbed second-order subsystems (the scale example).

Chosen here (thesis §8.1 motivates large systems; it prints no example)::

    S_i:  q_i'' = -k_i q_i - c_i q_i' + u_i + a (sin y_{i-1} + sin y_{i+1}),   y_i = q_i

with ``k_i = 1 + 0.2 r_i`` and ``c_i = 0.1 + 0.1 s_i`` (``r_i``, ``s_i`` uniform in
``[-1, 1]`` from a seeded generator), one neighbour at each end. The interconnection enters
with ``u_i`` (matched, Assumption 8.2.1), and ``|sin y| <= |y|`` gives the bounds (8.2.10)
``xi_{i,i+-1} = a`` exactly, so they are given rather than estimated.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from .._errors import ModelError
from ._system import InterconnectedSystem, Subsystem

__all__ = ["chain_system"]


def chain_system(n: int, *, link: float = 0.2, seed: int = 0) -> InterconnectedSystem:
    """The chain of ``n`` perturbed second-order subsystems with given bounds ``xi = link``.

    Parameters
    ----------
    n
        Number of subsystems (>= 2).
    link
        The interconnection gain ``a`` (> 0).
    seed
        Seed of the perturbations of ``k_i`` and ``c_i``.

    Returns
    -------
    InterconnectedSystem
        Subsystems ``S0 .. S{n-1}`` with states ``(q_i, v_i)``, input ``u_i``, output
        ``y_i = q_i``.

    Examples
    --------
    >>> s = chain_system(3)
    >>> [str(e) for e in s.subsystems[1].coupling]
    ['0', 'sin(y0)/5 + sin(y2)/5']
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise ModelError(f"n must be an integer >= 2; got {n!r}")
    if isinstance(link, bool) or not isinstance(link, int | float) or not 0 < link < np.inf:
        raise ModelError(f"link must be a positive finite number; got {link!r}")
    rng = np.random.default_rng(seed)
    k = 1 + 0.2 * rng.uniform(-1, 1, n)
    c = 0.1 + 0.1 * rng.uniform(-1, 1, n)
    a = sp.Rational(repr(float(link)))  # the decimal as written: 0.2 is 1/5
    subs = []
    for i in range(n):
        h = sum(a * sp.sin(sp.Symbol(f"y{j}", real=True)) for j in (i - 1, i + 1) if 0 <= j < n)
        subs.append(
            Subsystem.linear(
                name=f"S{i}",
                A=[[0.0, 1.0], [-k[i], -c[i]]],
                B=[[0.0], [1.0]],
                C=[[1.0, 0.0]],
                coupling=(0, h),
                states=(f"q{i}", f"v{i}"),
                inputs=(f"u{i}",),
                output_names=(f"y{i}",),
            )
        )
    xi = np.zeros((n, n))
    for i in range(n - 1):
        xi[i, i + 1] = xi[i + 1, i] = float(link)
    return InterconnectedSystem(
        name=f"chain{n}",
        subsystems=tuple(subs),
        xi=tuple(map(tuple, xi)),
        title=f"Chain of {n} perturbed second-order subsystems",
    )
