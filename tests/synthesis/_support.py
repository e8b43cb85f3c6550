"""Shared helpers of the synthesis tests: a chain-rule evaluator.

Tolerances: ``tests/_tolerances.py``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import sympy as sp

from _tolerances import CHAIN_RTOL


def close(a, b, *, scale: float, rtol: float = CHAIN_RTOL) -> bool:
    """``|a - b| <= rtol * max(scale, 1)`` elementwise (explicit floor: a or b may be 0)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return bool(np.all(np.abs(a - b) <= rtol * max(float(scale), 1.0)))


def reference_point(ref, t: float, orders: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """``(r, r')`` of a design's reference vector at t (r' from one more derivative)."""
    full = ref.evaluate(t, [o + 1 for o in orders])
    r, rdot, at = [], [], 0
    for o in orders:
        block = full[at : at + o + 2]
        r += list(block[:-1])
        rdot += list(block[1:])
        at += o + 2
    return np.array(r), np.array(rdot)


def _jac(expr: sp.MatrixBase, syms: Sequence[sp.Symbol]) -> sp.Matrix:
    if not syms:
        return sp.zeros(expr.shape[0], 0)
    return sp.Matrix(expr).jacobian(list(syms))


class Loop:
    """A Design and its plant compiled for pointwise chain-rule checks.

    Every function takes ``(x, c, r, d, u, p)`` flat float arrays in the
    Design's symbol order.
    """

    def __init__(self, design):
        self.design = d = design
        self.args = [
            *d.states,
            *d.controller_states,
            *d.reference_symbols,
            *d.gain_symbols,
            *d.inputs,
            *d.parameters,
        ]
        consts = {s: sp.Float(v) for s, v in d.plant.constants}
        F = sp.Matrix(d.plant.rhs).xreplace(consts)
        E = sp.Matrix(d.error)
        groups = (d.states, d.controller_states, d.reference_symbols)

        def fn(expr):
            return sp.lambdify(self.args, expr, modules="numpy", cse=True)

        self._F = fn(F)
        self._u = fn(sp.Matrix(d.control))
        self._c = fn(sp.Matrix(d.controller_rhs)) if d.n_controller_states else None
        self._e = fn(E)
        self._Je = [fn(_jac(E, g)) if g else None for g in groups]
        self._V = self._JV = None
        if d.lyapunov is not None:
            V = sp.Matrix([d.lyapunov])
            self._V = fn(V)
            self._JV = [fn(_jac(V, g)) if g else None for g in groups]
        self.guard = fn(sp.Matrix([d.guard]))

    def _call(self, f, x, c, r, u):
        d = self.design
        vals = [*x, *c, *r, *d.gain_values, *u, *d.plant.true_values]
        return np.array(f(*vals), dtype=float)

    def evaluate(self, x, c, r, rdot) -> dict[str, np.ndarray]:
        """u, F, c', e and the chain-rule e' (and V, V') at one point."""
        d = self.design
        x, c, r, rdot = (np.asarray(v, dtype=float) for v in (x, c, r, rdot))
        zero_u = np.zeros(len(d.inputs))
        u = self._call(self._u, x, c, r, zero_u).ravel()
        F = self._call(self._F, x, c, r, u).ravel()
        cdot = self._call(self._c, x, c, r, u).ravel() if self._c else np.zeros(0)
        rates = (F, cdot, rdot)
        out = {"u": u, "F": F, "cdot": cdot, "e": self._call(self._e, x, c, r, u).ravel()}

        def chain(jacs):
            total = 0.0
            for J, rate in zip(jacs, rates, strict=True):
                if J is not None:
                    total = total + self._call(J, x, c, r, u) @ rate
            return np.asarray(total, dtype=float).ravel()

        out["edot"] = chain(self._Je)
        if self._V is not None:
            out["V"] = self._call(self._V, x, c, r, u).ravel()[0]
            out["Vdot"] = chain(self._JV)[0]
        return out


def random_spd(rng: np.random.Generator, n: int, scale: float = 1.0) -> np.ndarray:
    """A random symmetric positive definite matrix (eigenvalues >= 0.3 scale)."""
    B = rng.normal(size=(n, n))
    return scale * (B @ B.T / n + 0.3 * np.eye(n))
