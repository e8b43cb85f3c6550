"""Adaptive motion and force control of a constrained manipulator (§6.4, as corrected).

The law of (6.4.15)-(6.4.25) in the form for which the proof of Theorem 6.4.1
holds (``docs/errata.md``, group K): with ``x = X(q)`` and ``T_m`` of
:class:`~adaptrack.robots.Constraint`, ``x_d = (0, x_2d(t))``,

    e_m = x - x_d,        e_f' = A_f e_f + F^T (lambda - lambda_d),   F = J T_m (its block a),
    v_r = x_d' - Lambda1 e_m + Lambda2 e_f,     r1 = x' - v_r,
    w_r = T_m v_r,        a_r = T_m v_r' + T_m' v_r,
    u = Mhat a_r + Chat w_r + ghat - T_m^-T k_d r1 + u_force,
    phat' = -Gamma^-1 Ybar^T r1,     Ybar = T_m^T Y(q, q', w_r, a_r) A,

(e_f lives in the m constrained directions, the block a of the joint-ordered
reduced coordinates). ``Mhat a_r + Chat w_r + ghat = Y(q, q', w_r, a_r) A phat``
is the Slotine-Li regressor of the model over the base parameters, with
``theta = A p`` a linear map to the parameters adapted (A = I: the base
parameters themselves; Example 6.4.1 adapts the lumped p of (6.4.49)-(6.4.52)).

``force``:

- ``"cancel"`` (the corrected law): ``u_force = -J^T lambda_meas`` cancels the
  measured contact force; then ``Mbar r1' + Cbar r1 + k_d r1 = Ybar ptilde``
  (ptilde = phat - p) and ``V1 = 1/2 r1^T Mbar r1 + 1/2 ptilde^T Gamma ptilde``
  has ``V1' = -r1^T k_d r1`` (6.4.26)-(6.4.27).
- ``"feedforward"``: ``u_force = -J^T lambda_d``; on the constraint
  ``r1_a = -Lambda2 e_f`` and ``V = V1 + 1/2 e_f^T Lambda2 e_f`` has
  ``V' = -r1^T k_d r1 + e_f^T Lambda2 A_f e_f <= 0``.

``adaptation``:

- ``"gradient"``: (6.4.25) as above.
- ``"least_squares"``: (6.4.42)-(6.4.43) need ``eps = -Y ptilde``, which holds the
  unknown p. It is replaced by the torque prediction error with the measured
  joint acceleration, ``eps = T_m^T (Y(q, q', q'') A phat - u - J^T lambda) =
  Y_a ptilde``, in the composite form ``phat' = -P3 (Ybar^T r1 + sigma Y_a^T eps)``,
  ``P3' = -sigma P3 Y_a^T Y_a P3``, ``P3(0) = sigma0 I``; then
  ``V3 = 1/2 r1^T Mbar r1 + 1/2 ptilde^T P3^-1 ptilde`` has
  ``V3' = -r1^T k_d r1 - sigma/2 |eps|^2`` exactly, with no condition on sigma.

u depends on the measured lambda through v_r' (it holds e_f'): the law is
evaluated as ``u = u0 + B lambda_meas`` (:meth:`ConstrainedLaw.command`), so a
simulator can solve the loop jointly with the constraint.

For the flexible-joint robot of §7.6 the rigid model is (7.6.13),
``(M + Jm) q'' + C q' + g = J^T lambda + u_r``: ``jm`` adds the known motor
inertia, ``Jm a_r``; the correction control ``u = u_r + Jm K2 (q1' - q2')`` (7.6.6)
is added by the simulator (:mod:`._correction`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .._errors import ModelError

if TYPE_CHECKING:
    from ._constraint import Constraint
    from ._dynamics import Dynamics

__all__ = ["ADAPTATIONS", "FORCE_MODES", "ConstrainedLaw", "QuinticReference"]

FORCE_MODES = ("cancel", "feedforward")
ADAPTATIONS = ("gradient", "least_squares", "none")


@dataclass(frozen=True, kw_only=True)
class QuinticReference:
    """``x_2d(t)``: fifth-order polynomials from ``start`` to ``end`` over ``[0, t1]``
    with zero velocity and acceleration at both ends, constant afterwards.

    Parameters
    ----------
    start, end
        The free joint positions q_b at t = 0 and t = t1 (n - m numbers each).
    t1
        Motion time (s).

    Examples
    --------
    >>> ref = QuinticReference(start=(0.0,), end=(1.0,), t1=2.0)
    >>> [float(v[0]) for v in ref(1.0)]
    [0.5, 0.9375, 0.0]
    """

    start: tuple[float, ...]
    end: tuple[float, ...]
    t1: float

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x_2d, x_2d', x_2d'')`` at time t."""
        a, b = np.asarray(self.start, float), np.asarray(self.end, float)
        s = min(max(t / self.t1, 0.0), 1.0)
        inside = 0.0 < t / self.t1 < 1.0
        pos = 10 * s**3 - 15 * s**4 + 6 * s**5
        vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / self.t1 if inside else 0.0
        acc = (60 * s - 180 * s**2 + 120 * s**3) / self.t1**2 if inside else 0.0
        d = b - a
        return a + pos * d, vel * d, acc * d


def _diag(value: Any, n: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return float(arr) * np.eye(n)
    if arr.shape == (n,):
        return np.diag(arr)
    if arr.shape == (n, n):
        return arr
    raise ModelError(f"{name} must be a number, {n} numbers or an {n} x {n} matrix; got {value!r}")


@dataclass(frozen=True, kw_only=True)
class Command:
    """One evaluation of the law before the force is known: ``u = u0 + B lambda``."""

    u0: np.ndarray
    B: np.ndarray
    parts: dict[str, Any] = field(repr=False)


@dataclass(frozen=True, kw_only=True)
class ConstrainedLaw:
    """The adaptive motion and force law of §6.4 (see the module docstring).

    Parameters
    ----------
    constraint
        The constraint (its robot is the controller's model structure).
    dynamics
        The compiled model (:meth:`Manipulator.compile`) whose regressors are used.
    reference
        ``x_2d(t)`` (:class:`QuinticReference`).
    lambda_d
        Desired contact force (m numbers; newtons for a surface constraint).
    kd, Lambda1, Lambda2
        ``k_d``, ``Lambda1``, ``Lambda2`` (a number: that multiple of I; n numbers: diagonal).
    A_f
        Force filter matrix (m x m, Hurwitz; a number: that multiple of I).
    Gamma
        ``Gamma`` of (6.4.25) (r x r or a number; the adaptation gain is Gamma^-1).
    phat0
        Initial estimates (r numbers).
    lumped
        The matrix A of ``theta = A p`` (base parameters x adapted), default I.
    force
        ``"cancel"`` or ``"feedforward"``.
    adaptation
        ``"gradient"``, ``"least_squares"`` or ``"none"`` (fixed estimates).
    sigma, sigma0
        Least squares gain and ``P3(0) = sigma0 I``.
    jm
        Known motor inertia added to the model (§7.6; n numbers or one), default none.
    """

    constraint: Constraint = field(repr=False)
    dynamics: Dynamics = field(repr=False)
    reference: QuinticReference
    lambda_d: tuple[float, ...]
    kd: Any = 100.0
    Lambda1: Any = 10.0
    Lambda2: Any = 0.1
    A_f: Any = -1.0
    Gamma: Any = 1.0
    phat0: tuple[float, ...] = ()
    lumped: Any = None
    force: str = "cancel"
    adaptation: str = "gradient"
    sigma: float = 1.0
    sigma0: float = 1.0
    jm: Any = 0.0
    # the gains as matrices, set in __post_init__
    _kd: np.ndarray = field(init=False, repr=False, compare=False)
    _L1: np.ndarray = field(init=False, repr=False, compare=False)
    _L2: np.ndarray = field(init=False, repr=False, compare=False)
    _Af: np.ndarray = field(init=False, repr=False, compare=False)
    _Gamma: np.ndarray = field(init=False, repr=False, compare=False)
    _Ginv: np.ndarray = field(init=False, repr=False, compare=False)
    _Jm: np.ndarray = field(init=False, repr=False, compare=False)
    _A: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n, m = self.constraint.n, self.constraint.m
        nb = len(self.dynamics.theta)
        problems = []
        if self.force not in FORCE_MODES:
            problems.append(f"force must be one of {', '.join(FORCE_MODES)}; got {self.force!r}")
        if self.adaptation not in ADAPTATIONS:
            problems.append(
                f"adaptation must be one of {', '.join(ADAPTATIONS)}; got {self.adaptation!r}"
            )
        lumped = np.eye(nb) if self.lumped is None else np.asarray(self.lumped, float)
        if lumped.ndim != 2 or lumped.shape[0] != nb:
            problems.append(f"lumped must have {nb} rows (one per base parameter)")
        r = lumped.shape[1] if lumped.ndim == 2 else 0
        if len(self.phat0) != r:
            problems.append(f"phat0 must have {r} entries; got {len(self.phat0)}")
        if len(self.lambda_d) != m:
            problems.append(f"lambda_d must have {m} entries (one per constraint)")
        if problems:
            raise ModelError(problems, model=self.constraint.robot.name)
        mats = {
            "_kd": _diag(self.kd, n, "kd"),
            "_L1": _diag(self.Lambda1, n, "Lambda1"),
            "_L2": _diag(self.Lambda2, n, "Lambda2"),
            "_Af": _diag(self.A_f, m, "A_f"),
            "_Gamma": _diag(self.Gamma, r, "Gamma"),
            "_Jm": _diag(self.jm, n, "jm"),
            "_A": lumped,
        }
        mats["_Ginv"] = np.linalg.inv(mats["_Gamma"])
        for k, v in mats.items():
            object.__setattr__(self, k, v)

    # ------------------------------------------------------------------ sizes
    @property
    def n_parameters(self) -> int:
        """r, the number of adapted parameters."""
        return int(self._A.shape[1])

    @property
    def state_names(self) -> tuple[str, ...]:
        """Controller states: ``phat1..r``, ``ef1..m`` and (least squares) ``P3_ij``."""
        r, m = self.n_parameters, self.constraint.m
        names = [f"phat{i + 1}" for i in range(r)] + [f"ef{i + 1}" for i in range(m)]
        if self.adaptation == "least_squares":
            names += [f"P3_{i + 1}{j + 1}" for i in range(r) for j in range(r)]
        return tuple(names)

    def initial_state(self) -> np.ndarray:
        """``(phat0, e_f(0) = 0, P3(0) = sigma0 I)``."""
        r, m = self.n_parameters, self.constraint.m
        parts = [np.asarray(self.phat0, float), np.zeros(m)]
        if self.adaptation == "least_squares":
            parts.append((self.sigma0 * np.eye(r)).ravel())
        return np.concatenate(parts)

    # ------------------------------------------------------------------- law
    def command(self, t: float, q: np.ndarray, qd: np.ndarray, c: np.ndarray) -> Command:
        """The law at time t from the measured q, q' and controller state c.

        Parameters
        ----------
        t
            Time (s).
        q, qd
            Measured joint positions and velocities (n numbers each).
        c
            Controller state (:attr:`state_names`).

        Returns
        -------
        Command
            ``u = u0 + B lambda_meas`` and the intermediate quantities.
        """
        con, dyn = self.constraint, self.dynamics
        n, m, r = con.n, con.m, self.n_parameters
        a = list(con.dependent)
        phat, ef = c[:r], c[r : r + m]
        A, L1, L2 = self._A, self._L1, self._L2
        x, xdot = con.reduced(q, qd)
        x2d, x2d_d, x2d_dd = self.reference(t)
        xd, xd_d, xd_dd = np.zeros(n), np.zeros(n), np.zeros(n)
        b = list(con.free)
        xd[b], xd_d[b], xd_dd[b] = x2d, x2d_d, x2d_dd
        e_m, e_m_d = x - xd, xdot - xd_d
        terms = con.terms(q, qd)
        tm, tmd, jac = terms["T_m"], terms["T_m_dot"], terms["J"]
        fa = (jac @ tm)[:, a].T  # m x m: the generalized force e_f sees, F^T lambda
        lam_d = np.asarray(self.lambda_d, float)
        Ef = np.zeros(n)
        Ef[a] = ef
        ef_d0 = self._Af @ ef - fa @ lam_d
        G = np.zeros((n, m))
        G[a, :] = fa  # Ef' = Ef0' + G lambda
        Ef_d0 = np.zeros(n)
        Ef_d0[a] = ef_d0
        v_r = xd_d - L1 @ e_m + L2 @ Ef
        r1 = xdot - v_r
        vr_d0 = xd_dd - L1 @ e_m_d + L2 @ Ef_d0
        w_r = tm @ v_r
        a_r0 = tm @ vr_d0 + tmd @ v_r
        a_lam = tm @ L2 @ G  # a_r = a_r0 + a_lam lambda
        theta_hat = A @ phat
        y0 = dyn.slotine_li_regressor(q, qd, w_r, a_r0)
        zero = np.zeros(n)
        g_y = dyn.regressor(q, zero, zero)
        # B = (Mhat + Jm) a_lam, column by column: Mhat v = (Y(q, 0, v) - Y(q, 0, 0)) theta_hat
        B = (
            np.column_stack(
                [
                    (dyn.regressor(q, zero, np.ascontiguousarray(col)) - g_y) @ theta_hat
                    for col in a_lam.T
                ]
            )
            + self._Jm @ a_lam
        )
        u0 = y0 @ theta_hat + self._Jm @ a_r0 - np.linalg.solve(tm.T, self._kd @ r1)
        if self.force == "cancel":
            B = B - jac.T
        else:
            u0 = u0 - jac.T @ lam_d
        parts = dict(
            q=q,
            qd=qd,
            tm=tm,
            jac=jac,
            fa=fa,
            ef=ef,
            ef_d0=ef_d0,
            r1=r1,
            w_r=w_r,
            a_r0=a_r0,
            a_lam=a_lam,
            phat=phat,
            e_m=e_m,
            c=c,
        )
        return Command(u0=u0, B=B, parts=parts)

    def derivative(self, cmd: Command, lam: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Controller state derivative once the force (and, for least squares, q'') is known.

        Parameters
        ----------
        cmd
            From :meth:`command`.
        lam
            Measured contact force (m numbers).
        qdd
            Measured joint acceleration (n numbers; least squares only).
        """
        p = cmd.parts
        r, m = self.n_parameters, self.constraint.m
        A, dyn = self._A, self.dynamics
        ef_d = p["ef_d0"] + p["fa"] @ lam
        if self.adaptation == "none":
            return np.concatenate([np.zeros(r), ef_d])
        a_r = p["a_r0"] + p["a_lam"] @ lam
        ybar = p["tm"].T @ dyn.slotine_li_regressor(p["q"], p["qd"], p["w_r"], a_r) @ A
        grad = ybar.T @ p["r1"]
        if self.adaptation == "gradient":
            return np.concatenate([-self._Ginv @ grad, ef_d])
        P3 = p["c"][r + m :].reshape(r, r)
        ya, eps = self.prediction_error(cmd, lam, qdd)
        phat_d = -P3 @ (grad + self.sigma * ya.T @ eps)
        P3_d = -self.sigma * P3 @ ya.T @ ya @ P3
        return np.concatenate([phat_d, ef_d, P3_d.ravel()])

    def prediction_error(
        self, cmd: Command, lam: np.ndarray, qdd: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(Y_a, eps)``: ``eps = T_m^T (Y(q, q', q'') A phat + Jm q'' - u - J^T lambda)``.

        Parameters
        ----------
        cmd
            From :meth:`command`.
        lam
            Measured contact force (m numbers).
        qdd
            Measured joint acceleration (n numbers).
        """
        p = cmd.parts
        u = cmd.u0 + cmd.B @ lam
        ya = p["tm"].T @ self.dynamics.regressor(p["q"], p["qd"], qdd) @ self._A
        rhs = p["tm"].T @ (u + p["jac"].T @ lam - self._Jm @ qdd)
        return ya, ya @ p["phat"] - rhs

    # ------------------------------------------------------------- Lyapunov
    def lyapunov(
        self,
        cmd: Command,
        lam: np.ndarray,
        qdd: np.ndarray,
        mass: np.ndarray,
        p_true: Any,
    ) -> tuple[float, float]:
        """``(V, D)`` with the proof's ``V' = -D`` (module docstring): V1, V1 + 1/2 e_f^T
        Lambda2 e_f or V3, with the true parameters and the true ``M`` (+ Jm).

        Parameters
        ----------
        cmd
            From :meth:`command`.
        lam
            Contact force (m numbers).
        qdd
            Joint acceleration (n numbers).
        mass
            The plant's inertia matrix at q (with Jm for a flexible robot's rigid model).
        p_true
            The true adapted parameters.
        """
        p = cmd.parts
        r, m = self.n_parameters, self.constraint.m
        r1, tm = p["r1"], p["tm"]
        pt = p["phat"] - np.asarray(p_true, float)
        mbar = tm.T @ mass @ tm
        dissipation = float(r1 @ self._kd @ r1)
        V = 0.5 * float(r1 @ mbar @ r1)
        if self.adaptation == "least_squares":
            P3 = p["c"][r + m :].reshape(r, r)
            V += 0.5 * float(pt @ np.linalg.solve(P3, pt))
            _, eps = self.prediction_error(cmd, lam, qdd)
            dissipation += 0.5 * self.sigma * float(eps @ eps)
        elif self.adaptation == "gradient":
            V += 0.5 * float(pt @ self._Gamma @ pt)
        if self.force == "feedforward":
            a = list(self.constraint.dependent)
            L2a = self._L2[np.ix_(a, a)]
            ef = p["ef"]
            V += 0.5 * float(ef @ L2a @ ef)
            dissipation -= float(ef @ L2a @ self._Af @ ef)
        return V, dissipation
