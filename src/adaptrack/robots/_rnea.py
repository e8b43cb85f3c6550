"""Symbolic recursive Newton-Euler passes, written as straight-line programs.

For a serial chain with joint transforms ``(R_i(q_i), r_i(q_i))`` (child frame
in parent frame), the forward pass gives, in each link frame, the angular
velocity w, angular acceleration al and linear acceleration a of the origin
(gravity enters as the base acceleration ``a_0 = -gravity``)::

    revolute:   w_i  = R^T w_p + s qd_i
                al_i = R^T al_p + s qdd_i + (R^T w_p) x s qd_i
                a_i  = R^T (a_p + al_p x r + w_p x (w_p x r))
    prismatic:  w_i  = R^T w_p,   al_i = R^T al_p
                a_i  = R^T (a_p + al_p x r + w_p x (w_p x r)) + 2 w_i x s qd_i + s qdd_i

(s the joint axis in the child frame). The wrench (force f, moment n about the
link origin) that link i needs is linear in its standard parameters
``(m, h = m c, I_o)``::

    f = m a + al x h + w x (w x h),      n = I_o al + w x (I_o w) + h x a

and the backward pass carries wrenches to the joints (``f_p = R f``,
``n_p = R n + r x f_p``); the joint torque is ``s . n`` (revolute) or ``s . f``
(prismatic). Keeping the 6 x 10 coefficient blocks of each link instead of the
wrench gives the regressor ``Y(q, qd, qdd)`` of (6.2.2) column by column.

With the velocity pass run at ``v`` and no acceleration or gravity the result is
``h(v) = C(q, v) v``. The Christoffel-symbol matrix ``C_ij = sum_k Gamma_ijk qd_k``
(``Gamma_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2``, symmetric in j, k)
makes ``(a, b) -> C(q, b) a`` a symmetric bilinear form whose quadratic form is
h, so polarisation gives it exactly::

    C(q, qd) z = (h(qd + z) - h(qd - z)) / 4

which is how :func:`coriolis_matrix` and the Slotine-Li regressor
``Y(q, qd, z, zd) p = M(q) zd + C(q, qd) z + g(q)`` are built. This C is the one
for which ``Mdot - 2 C`` is skew-symmetric (property (iv) after (6.2.2)).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from ._chain import Joint, Link, standard_parameters
from ._program import Builder, Program

__all__ = ["Chain", "Passes"]


@dataclass(frozen=True, kw_only=True)
class Chain:
    """What the passes need: joints, links (link i moved by joint i) and gravity."""

    joints: tuple[Joint, ...]
    links: tuple[Link, ...]
    gravity: tuple[sp.Expr, ...]


def _cross(a: sp.Matrix, b: sp.Matrix) -> sp.Matrix:
    return sp.Matrix(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _skew(a: sp.Matrix) -> sp.Matrix:
    return sp.Matrix([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def _inertia_map(v: sp.Matrix) -> sp.Matrix:
    """``L(v)`` with ``I v = L(v) (ixx, ixy, ixz, iyy, iyz, izz)``."""
    x, y, z = v
    return sp.Matrix([[x, y, z, 0, 0, 0], [0, x, 0, y, z, 0], [0, 0, x, 0, y, z]])


class Passes:
    """Builds the programs of one chain; the joint transforms are shared by all of them.

    Parameters
    ----------
    chain
        The chain.
    q, qd, qdd, z, zd
        Symbols of the joint positions, velocities, accelerations and of the
        Slotine-Li reference velocity and acceleration.
    """

    def __init__(
        self,
        chain: Chain,
        q: Sequence[sp.Symbol],
        qd: Sequence[sp.Symbol],
        qdd: Sequence[sp.Symbol],
        z: Sequence[sp.Symbol],
        zd: Sequence[sp.Symbol],
    ) -> None:
        self.chain = chain
        self.q, self.qd, self.qdd, self.z, self.zd = (
            tuple(q),
            tuple(qd),
            tuple(qdd),
            tuple(z),
            tuple(zd),
        )
        self.n = len(chain.joints)
        self.b = Builder()
        self._transforms = [self._transform(j, qi) for j, qi in zip(chain.joints, q, strict=True)]
        self._theta = [sp.Matrix(standard_parameters(link)) for link in chain.links]

    # ------------------------------------------------------------------ kinematics
    def _transform(self, joint: Joint, qi: sp.Symbol) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
        b = self.b
        r0 = sp.Matrix(joint.origin_rotation)
        s = sp.Matrix(joint.axis)
        xyz = sp.Matrix(joint.origin_xyz)
        if joint.kind == "revolute":
            c, sn = b.let(sp.cos(qi)), b.let(sp.sin(qi))
            rot = c * sp.eye(3) + sn * _skew(s) + (1 - c) * (s * s.T)
            rot = rot.applyfunc(sp.expand)  # (1 - c) * 0 -> 0 and c*1 + (1 - c)*1 -> 1
            rotation = sp.Matrix(3, 3, [b.let(e) for e in r0 * rot])
            offset = xyz
        else:
            rotation = r0
            offset = b.vector(xyz + r0 * s * qi)
        return rotation, offset, s

    def _forward(
        self, qd: Sequence[sp.Expr], qdd: Sequence[sp.Expr], gravity: Sequence[sp.Expr]
    ) -> list[tuple[sp.Matrix, sp.Matrix, sp.Matrix]]:
        b = self.b
        w = sp.zeros(3, 1)
        al = sp.zeros(3, 1)
        a = -sp.Matrix(gravity)
        out = []
        for joint, (rot, r, s), vi, ai in zip(
            self.chain.joints, self._transforms, qd, qdd, strict=True
        ):
            wp = b.vector(rot.T * w)
            # named before the rotation: rot.T * (sum) would print each sum three times
            wr = b.vector(_cross(w, r))
            a_new = rot.T * b.vector(a + _cross(al, r) + _cross(w, wr))
            if joint.kind == "revolute":
                w_new = b.vector(wp + s * vi)
                al_new = b.vector(rot.T * al + s * ai + _cross(wp, s * vi))
                a_new = b.vector(a_new)
            else:
                w_new = wp
                al_new = b.vector(rot.T * al)
                a_new = b.vector(a_new + 2 * _cross(wp, s * vi) + s * ai)
            w, al, a = w_new, al_new, a_new
            out.append((w, al, a))
        return out

    # ------------------------------------------------------------------ wrenches
    def _block(self, w: sp.Matrix, al: sp.Matrix, a: sp.Matrix) -> sp.Matrix:
        """The 6 x 10 map from a link's standard parameters to its wrench (f; n)."""
        force_h = _skew(al) + _skew(w) * _skew(w)
        moment_i = _inertia_map(al) + _skew(w) * _inertia_map(w)
        top = sp.Matrix.hstack(a, force_h, sp.zeros(3, 6))
        bottom = sp.Matrix.hstack(sp.zeros(3, 1), -_skew(a), moment_i)
        return sp.Matrix.vstack(top, bottom).applyfunc(self.b.let)

    def _to_parent(self, i: int, wrench: sp.Matrix) -> sp.Matrix:
        """Wrench columns (6 x k) of frame i carried to frame i-1 by joint i."""
        rot, r, _ = self._transforms[i]
        # f named before r x f: a numeric r would distribute over f's sums
        f = (rot * wrench[:3, :]).applyfunc(self.b.let)
        n = rot * wrench[3:, :]
        cols = [
            sp.Matrix.vstack(f[:, k], n[:, k] + _cross(r, f[:, k])) for k in range(wrench.shape[1])
        ]
        return sp.Matrix.hstack(*cols).applyfunc(self.b.let)

    def _project(self, i: int, wrench: sp.Matrix) -> sp.Matrix:
        s = sp.Matrix(self.chain.joints[i].axis)
        part = wrench[3:, :] if self.chain.joints[i].kind == "revolute" else wrench[:3, :]
        return (s.T * part).applyfunc(sp.expand)

    def _torques(self, motion: list[tuple[sp.Matrix, sp.Matrix, sp.Matrix]]) -> sp.Matrix:
        """Joint torques with the chain's own parameters (n x 1)."""
        tau = [sp.S.Zero] * self.n
        carried = sp.zeros(6, 1)
        for i in reversed(range(self.n)):
            own = self._block(*motion[i]) * self._theta[i]
            wrench = sp.Matrix([self.b.let(e) for e in own + carried])
            tau[i] = self.b.let(self._project(i, wrench)[0, 0])
            if i > 0:
                carried = self._to_parent(i, wrench)
        return sp.Matrix(tau)

    def _regressor(self, motion: list[tuple[sp.Matrix, sp.Matrix, sp.Matrix]]) -> sp.Matrix:
        """The n x 10n standard regressor of the given motion."""
        y = sp.zeros(self.n, 10 * self.n)
        for k in range(self.n):
            block = self._block(*motion[k])
            for i in reversed(range(k + 1)):
                y[i, 10 * k : 10 * k + 10] = self._project(i, block)
                if i > 0:
                    block = self._to_parent(i, block)
        return y

    # ------------------------------------------------------------------ programs
    def _zeros(self) -> tuple[sp.Expr, ...]:
        return (sp.S.Zero,) * self.n

    def _sum(self, a: Sequence[sp.Symbol], b: Sequence[sp.Symbol], sign: int) -> list[sp.Expr]:
        return [self.b.let(x + sign * y) for x, y in zip(a, b, strict=True)]

    def torque(self) -> Program:
        """``tau = M(q) qdd + C(q, qd) qd + g(q)`` (RNEA), inputs q, qd, qdd."""
        tau = self._torques(self._forward(self.qd, self.qdd, self.chain.gravity))
        return self.b.program([("q", self.q), ("qd", self.qd), ("qdd", self.qdd)], tau)

    def mass(self) -> Program:
        """``M(q)``, column j the torques of ``qdd = e_j`` with no velocity or gravity."""
        zero = self._zeros()
        cols = []
        for j in range(self.n):
            unit = tuple(sp.S.One if k == j else sp.S.Zero for k in range(self.n))
            cols.append(self._torques(self._forward(zero, unit, (0, 0, 0))))
        return self.b.program([("q", self.q)], sp.Matrix.hstack(*cols))

    def coriolis(self) -> Program:
        """``C(q, qd) qd``, inputs q, qd."""
        h = self._torques(self._forward(self.qd, self._zeros(), (0, 0, 0)))
        return self.b.program([("q", self.q), ("qd", self.qd)], h)

    def coriolis_matrix(self) -> Program:
        """The Christoffel ``C(q, qd)`` by polarisation, column j = ``C e_j``."""
        cols = []
        for j in range(self.n):
            plus = [v + (1 if k == j else 0) for k, v in enumerate(self.qd)]
            minus = [v - (1 if k == j else 0) for k, v in enumerate(self.qd)]
            hp = self._torques(
                self._forward([self.b.let(v) for v in plus], self._zeros(), (0, 0, 0))
            )
            hm = self._torques(
                self._forward([self.b.let(v) for v in minus], self._zeros(), (0, 0, 0))
            )
            cols.append(((hp - hm) / 4).applyfunc(self.b.let))
        return self.b.program([("q", self.q), ("qd", self.qd)], sp.Matrix.hstack(*cols))

    def gravity(self) -> Program:
        """``g(q)``, input q."""
        g = self._torques(self._forward(self._zeros(), self._zeros(), self.chain.gravity))
        return self.b.program([("q", self.q)], g)

    def regressor(self, columns: Sequence[int]) -> Program:
        """Columns ``columns`` of ``Y(q, qd, qdd)``, inputs q, qd, qdd."""
        y = self._regressor(self._forward(self.qd, self.qdd, self.chain.gravity))
        return self.b.program(
            [("q", self.q), ("qd", self.qd), ("qdd", self.qdd)], y[:, list(columns)]
        )

    def slotine_li(self, columns: Sequence[int]) -> Program:
        """Columns of ``Y(q, qd, z, zd)``: ``Y p = M zd + C(q, qd) z + g``, inputs q, qd, z, zd."""
        zero = self._zeros()
        plus = self._regressor(self._forward(self._sum(self.qd, self.z, 1), zero, (0, 0, 0)))
        minus = self._regressor(self._forward(self._sum(self.qd, self.z, -1), zero, (0, 0, 0)))
        rest = self._regressor(self._forward(zero, self.zd, self.chain.gravity))
        y = (plus - minus) / 4 + rest
        y = y[:, list(columns)].applyfunc(self.b.let)
        return self.b.program([("q", self.q), ("qd", self.qd), ("z", self.z), ("zd", self.zd)], y)
