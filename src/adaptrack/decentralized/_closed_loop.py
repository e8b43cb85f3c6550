"""The closed loop of a decentralized design as a compact right-hand side.

``x' = blockdiag(A_i + B_i k_i) x + H(x, t)`` (8.2.4) with (8.2.3): the local part is a sparse
block-diagonal matrix (constant subsystems) or one small product per subsystem (time-varying
ones); the interconnection is one lambdified vector of the additive terms of every ``H_i``,
each term scattered to its state and scaled by the structural gains ``e_ij`` of the
subsystems it involves. Nothing of size ``n x n`` is ever dense.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps
import sympy as sp

from ._design import DecentralizedDesign
from ._system import InterconnectedSystem

__all__ = ["ClosedLoop", "closed_loop", "interconnection_pairs"]


@dataclass(frozen=True, kw_only=True)
class ClosedLoop:
    """The compiled closed loop of a design.

    Attributes
    ----------
    n
        Total number of states.
    pairs
        The ordered interconnection pairs ``(i, j)``, ``j != i``, whose gains ``e_ij`` the
        structural perturbations scale.
    time_varying
        True when a local loop is time-varying (then :meth:`rhs` takes one time at a time).
    """

    n: int
    pairs: tuple[tuple[int, int], ...]
    time_varying: bool
    _local: Callable[[float, np.ndarray], np.ndarray]
    _terms: Callable[[float, np.ndarray], np.ndarray]
    _target: np.ndarray
    _involved: tuple[tuple[int, ...], ...]

    def rhs(self, gains: np.ndarray | None = None) -> Callable[[float, np.ndarray], np.ndarray]:
        """The right-hand side ``f(t, x)`` with interconnection gains ``e`` (one per pair).

        ``x`` is one state (length ``n``) or, when no local loop is time-varying, a batch of
        states as columns (``n x k``) with ``t`` a scalar or ``k`` times.

        Parameters
        ----------
        gains
            ``e_ij`` in ``[0, 1]`` in the order of :attr:`pairs` (default all 1: nominal).
        """
        e = np.ones(len(self.pairs)) if gains is None else np.asarray(gains, dtype=float)
        scale = np.array([np.prod(e[list(k)]) if k else 1.0 for k in self._involved])
        terms, local, m = self._terms, self._local, len(self._target)
        if not m:
            return local
        # one sparse scatter of the scaled terms onto their states: no dense n x n anywhere
        scatter = sps.csr_matrix((scale, (self._target, np.arange(m))), shape=(self.n, m))

        def f(t: float, x: np.ndarray) -> np.ndarray:
            return local(t, x) + scatter @ terms(t, x)

        return f


def closed_loop(design: DecentralizedDesign) -> ClosedLoop:
    """Compile the closed loop ``x' = (A + B K) x + F(y, t)`` (8.2.4) of a design.

    Parameters
    ----------
    design
        The decentralized design.
    """
    system = design.system
    off = system.offsets
    n = off[-1]
    constant = [
        k
        for k, g in enumerate(design.local)
        if g.riccati is None and system.time not in system.subsystems[k].A.free_symbols
    ]
    varying = [k for k in range(system.n_subsystems) if k not in constant]
    blocks = [np.zeros((s.n_states, s.n_states)) for s in system.subsystems]
    for k in constant:
        g = design.local[k]
        blocks[k] = g.A + g.B @ g.K
    M = sps.block_diag(blocks, format="csr") if blocks else sps.csr_matrix((n, n))
    tv = []
    for k in varying:
        s, g = system.subsystems[k], design.local[k]
        A = sp.lambdify(system.time, s.A, modules="numpy")
        B = sp.lambdify(system.time, s.g, modules="numpy")
        tv.append((off[k], off[k + 1], A, B, g))

    def local(t: float, x: np.ndarray) -> np.ndarray:
        out = M @ x
        for a, b, A, B, g in tv:
            Bt = np.asarray(B(t), dtype=float)
            Kt = -0.5 * g.rho * Bt.T @ g.P_at(t)
            out[a:b] += (np.asarray(A(t), dtype=float) + Bt @ Kt) @ x[a:b]
        return out

    pair_index: dict[tuple[int, int], int] = {}
    terms, target, involved = [], [], []
    for i, r, term, js in _terms(system):
        for j in js:
            pair_index.setdefault((i, j), len(pair_index))
        terms.append(term)
        target.append(off[i] + r)
        involved.append(tuple(pair_index[(i, j)] for j in js))
    f = _vectorized(terms, system.states, system.time)
    return ClosedLoop(
        n=n,
        pairs=tuple(pair_index),
        time_varying=bool(tv),
        _local=local,
        _terms=f,
        _target=np.asarray(target, dtype=np.intp),
        _involved=tuple(involved),
    )


def _terms(system: InterconnectedSystem):
    """``(i, row, term, js)`` per additive term of every ``H_i``: ``js`` the other subsystems
    whose states it uses."""
    owner = {x: j for j, s in enumerate(system.subsystems) for x in s.states}
    for i, H in enumerate(system.coupling_in_states):
        for r in range(H.rows):
            for term in sp.Add.make_args(H[r]):
                if term != 0:
                    yield (
                        i,
                        r,
                        term,
                        sorted({owner[v] for v in term.free_symbols if v in owner} - {i}),
                    )


def interconnection_pairs(system: InterconnectedSystem) -> tuple[tuple[int, int], ...]:
    """The ordered pairs ``(i, j)``, ``j != i``, of subsystems ``S_j`` whose states enter ``H_i``.

    The order is that of :attr:`ClosedLoop.pairs` (the order of the structural gains
    ``e_ij`` of :func:`connective_stability`).

    Parameters
    ----------
    system
        The interconnected system.

    Examples
    --------
    >>> from adaptrack.decentralized import load_system
    >>> interconnection_pairs(load_system("pair_sine"))
    ((0, 1), (1, 0))
    """
    pairs: dict[tuple[int, int], None] = {}
    for i, _, _, js in _terms(system):
        pairs.update({(i, j): None for j in js})
    return tuple(pairs)


def _vectorized(
    terms: list[sp.Expr], states: tuple[sp.Symbol, ...], time: sp.Symbol
) -> Callable[[float, np.ndarray], np.ndarray]:
    """All interconnection terms as ``values(t, x)``, one NumPy call per term shape.

    Terms that differ only in which states they use and in their non-integer numbers (the
    chain's ``0.2 sin(q_3)`` and ``0.21 sin(q_7)``) share one lambdified function evaluated
    on index and coefficient arrays, so a thousand subsystems cost a few array operations
    per evaluation instead of a thousand scalar calls.
    """
    index = {x: k for k, x in enumerate(states)}
    groups: dict[sp.Expr, tuple[list[int], list[list[int]], list[list[float]]]] = {}
    for k, term in enumerate(terms):
        xs = sorted((v for v in term.free_symbols if v in index), key=index.__getitem__)
        nums = sorted(
            (a for a in term.atoms(sp.Number) if not a.is_Integer), key=lambda a: float(a)
        )
        slots = {x: sp.Symbol(f"_s{i}", real=True) for i, x in enumerate(xs)}
        params = {a: sp.Symbol(f"_p{i}", real=True) for i, a in enumerate(nums)}
        shape = term.xreplace({**slots, **params})
        pos, idx, coef = groups.setdefault(shape, ([], [], []))
        pos.append(k)
        idx.append([index[x] for x in xs])
        coef.append([float(a) for a in nums])
    compiled = []
    for shape, (pos, idx, coef) in groups.items():
        ns, npar = len(idx[0]), len(coef[0])
        args = [sp.Symbol(f"_s{i}", real=True) for i in range(ns)]
        args += [sp.Symbol(f"_p{i}", real=True) for i in range(npar)]
        fn = sp.lambdify([*args, time], shape, modules="numpy")
        compiled.append(
            (
                np.asarray(pos),
                np.asarray(idx, dtype=np.intp).reshape(len(pos), ns),
                np.asarray(coef).reshape(len(pos), npar),
                fn,
            )
        )
    m = len(terms)

    def values(t: float, x: np.ndarray) -> np.ndarray:
        out = np.empty((m, *x.shape[1:]))
        extra = (slice(None),) + (None,) * (x.ndim - 1)  # coefficients broadcast on batches
        for pos, idx, coef, fn in compiled:
            v = fn(
                *(x[idx[:, i]] for i in range(idx.shape[1])),
                *(coef[:, i][extra] for i in range(coef.shape[1])),
                t,
            )
            out[pos] = v
        return out

    return values
