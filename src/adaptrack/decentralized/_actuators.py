"""Decentralized control of a manipulator through its DC-motor actuators (thesis §8.3).

The arm ``M(q) q'' + C(q, q') q' + g(q) = tau`` and, per joint k, the motor (8.3.1)
``J_mk theta_k'' + alpha_k theta_k' = beta_k V_k - r_k tau_k`` with ``q_k = r_k theta_k``,
``alpha_k = B_mk + K_b K_m / R``, ``beta_k = K_m / R``. Along a nominal joint trajectory
``q0(t)``, driven by the nominal voltages ``V0(t)`` that make it an exact solution, each
joint's deviation ``dx_k = (theta_k - theta0_k, theta_k' - theta0_k')`` obeys (8.3.6)::

    dx_k' = A_k(t) dx_k + B_k(t) (dV_k + R_k dtau_k)
    A_k = [[0, 1], [0, -alpha_k / J_k(t)]],  B_k = [0, beta_k / J_k(t)]^T,  R_k = -r_k / beta_k
    J_k(t) = J_mk + r_k^2 d_kk(q0(t))                                        (8.3.2), (8.3.5)
    dtau_k = (tau_k - tau0_k) - d_kk(q0) (q_k'' - q0_k'')                      docs/errata.md D5

(the configuration-dependent inertia along ``q0`` stays in ``A_k``, ``B_k``; its deviation
``(d_kk(q) - d_kk(q0)) q_k''`` joins the coupling, which (8.3.7) leaves out). Each joint is
one subsystem of Theorem 8.2.1 with ``C_k = I``; the local gain ``dV_k = k_k(t) dx_k``
(8.3.10), (8.3.29) uses the given bounds ``xi`` of Assumption 8.3.1 in ``rho_k`` (8.3.30).
The coupling depends on the accelerations, hence on the gains: Assumption 8.3.1 is checked
a posteriori along each run, ``|R_k dtau_k| <= sum_j xi_kj ||dx_j||`` at every output time.
"""

from __future__ import annotations

import functools
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from .._errors import ExpressionError, ModelError
from ._design import DecentralizedDesign, design_decentralized
from ._system import InterconnectedSystem, Subsystem

__all__ = ["ActuatedArm", "ActuatorRun", "simulate_actuators"]

_SLACK = 1e-8  # V' <= -2 alpha V: relative rounding slack, as in simulate_decentralized
_FLOOR = 1e-7  # fits and ratios above this fraction of ||dx(0)||


@functools.lru_cache(maxsize=8)
def _rigid_terms(robot: Any) -> tuple[sp.ImmutableMatrix, sp.ImmutableMatrix]:
    """``M(q)`` and ``C(q, q') q' + g(q)`` of a robot, once per robot (the symbolic expansion
    is the slowest step of a design)."""
    return robot.mass_matrix(), robot.coriolis_torque() + robot.gravity_torque()


def _per_joint(value: Any, n: int, name: str, problems: list[str]) -> tuple[float, ...]:
    values = [value] * n if isinstance(value, int | float) else list(value)
    if len(values) != n or not all(
        isinstance(v, int | float) and not isinstance(v, bool) and 0 < v < np.inf for v in values
    ):
        problems.append(f"{name} must be one positive number or {n} of them; got {value!r}")
        return (1.0,) * n
    return tuple(float(v) for v in values)


@dataclass(frozen=True, kw_only=True)
class ActuatedArm:
    """A manipulator driven by DC motors (8.3.1) along a nominal trajectory.

    Parameters
    ----------
    robot
        The rigid manipulator (:class:`adaptrack.robots.Manipulator`).
    Jm, Bm, Kb, Km, R, r
        Motor data of (8.3.1): rotor inertia, shaft friction, back-EMF and torque constants,
        armature resistance, gear ratio (``q = r theta``); one number or one per joint.
    nominal
        ``q0_k(t)``, one expression per joint in the time symbol ``t`` (SymPy or text for
        the model layer's safe parser).

    Examples
    --------
    >>> from adaptrack.robots import load_robot
    >>> arm = ActuatedArm(robot=load_robot("arm2_ex6_4_1"), Jm=0.005, Bm=0.001, Kb=0.5,
    ...                   Km=0.5, R=2.0, r=0.02, nominal=("0.5", "0.3"))
    >>> [round(a, 4) for a in arm.alpha_m], arm.beta
    ([0.126, 0.126], (0.25, 0.25))
    """

    robot: Any
    Jm: Any
    Bm: Any
    Kb: Any
    Km: Any
    R: Any
    r: Any
    nominal: tuple[Any, ...]

    def __post_init__(self) -> None:
        from ..model._expr import parse_expression

        n = self.robot.n
        problems: list[str] = []
        for name in ("Jm", "Bm", "Kb", "Km", "R", "r"):
            object.__setattr__(self, name, _per_joint(getattr(self, name), n, name, problems))
        t = sp.Symbol("t", real=True)
        exprs = []
        if len(self.nominal) != n:
            problems.append(f"nominal: give {n} expressions (one per joint); got {self.nominal!r}")
        for k, e in enumerate(self.nominal):
            try:
                expr = (
                    e
                    if isinstance(e, sp.Expr)
                    else parse_expression(str(e), {"t": t}, field=f"nominal[{k}]")
                )
            except ExpressionError as exc:
                problems.append(str(exc))
                continue
            if expr.free_symbols - {t}:
                problems.append(f"nominal[{k}]: may use t only; got {expr}")
            exprs.append(expr)
        if problems:
            raise ModelError(problems, model=self.robot.name)
        object.__setattr__(self, "nominal", tuple(exprs))

    @property
    def n(self) -> int:
        return int(self.robot.n)

    @property
    def alpha_m(self) -> tuple[float, ...]:
        """``alpha_k = B_mk + K_b K_m / R`` (8.3.4)."""
        return tuple(
            b + kb * km / ra
            for b, kb, km, ra in zip(self.Bm, self.Kb, self.Km, self.R, strict=True)
        )

    @property
    def beta(self) -> tuple[float, ...]:
        """``beta_k = K_m / R`` (8.3.4)."""
        return tuple(km / ra for km, ra in zip(self.Km, self.R, strict=True))

    def inertia(self) -> tuple[sp.Expr, ...]:
        """``J_k(t) = J_mk + r_k^2 d_kk(q0(t))`` (8.3.2) along the nominal trajectory."""
        M = _rigid_terms(self.robot)[0]
        at = dict(zip(self.robot.q, self.nominal, strict=True))
        return tuple(
            sp.nsimplify(self.Jm[k], rational=True)
            + sp.nsimplify(self.r[k] ** 2, rational=True) * M[k, k].xreplace(at)
            for k in range(self.n)
        )

    def system(self, xi: Sequence[Sequence[float]]) -> InterconnectedSystem:
        """The joints as the subsystems (8.3.5) of Theorem 8.2.1, with the given bounds ``xi``.

        The coupling ``B_k R_k dtau_k`` depends on the accelerations, so the system carries no
        interconnection expression: it is matched by construction (it enters through
        ``B_k``) and its bound is the given ``xi`` (Assumption 8.3.1, checked along runs).

        Parameters
        ----------
        xi
            ``xi_kj`` of (8.3.9), an n x n table.
        """
        subs = []
        for k, J in enumerate(self.inertia()):
            a, b = (
                sp.nsimplify(self.alpha_m[k], rational=True),
                sp.nsimplify(self.beta[k], rational=True),
            )
            subs.append(
                Subsystem.linear(
                    name=f"joint{k + 1}",
                    A=[[0, 1], [0, -a / J]],
                    B=[[0], [b / J]],
                    C=[[1, 0], [0, 1]],
                    states=(f"dth{k + 1}", f"dw{k + 1}"),
                    inputs=(f"dV{k + 1}",),
                    output_names=(f"dy{k + 1}a", f"dy{k + 1}b"),
                )
            )
        return InterconnectedSystem(
            name=f"{self.robot.name}_actuators",
            subsystems=tuple(subs),
            xi=tuple(tuple(float(v) for v in row) for row in xi),
            title=f"{self.robot.title or self.robot.name}: a DC-motor subsystem per joint (8.3.5)",
        )

    def design(
        self, *, alpha: float, xi: Sequence[Sequence[float]], horizon: float
    ) -> DecentralizedDesign:
        """The decentralized design of Theorem 8.3.1 (Theorem 8.2.1 on the joints).

        Parameters
        ----------
        alpha
            The prescribed degree of stability.
        xi
            The bounds of Assumption 8.3.1.
        horizon
            The certified interval of a time-varying nominal trajectory.
        """
        return design_decentralized(self.system(xi), alpha=alpha, horizon=horizon)


@dataclass(frozen=True, kw_only=True)
class ActuatorRun:
    """One run of the actuated arm and its checks.

    Attributes
    ----------
    t, q, dq
        Output times, joint positions and velocities.
    dx
        The stacked deviations ``(dtheta_1, dtheta_1', ..., dtheta_n, dtheta_n')``.
    norm, envelope, V, V_dot
        ``||dx(t)||``, the certified envelope, ``V`` and ``V'`` at the output times.
    coupling
        ``R_k dtau_k`` per joint (columns) at the output times.
    assumption_ratio
        ``|R_k dtau_k| / sum_j xi_kj ||dx_j||`` per joint (columns); Assumption 8.3.1 holds
        where it is at most 1.
    voltage
        The armature voltages ``V_k``.
    status, reason
        ``"ok"``, ``"diverged"`` or ``"failed"`` and why.
    lyapunov_ok, lyapunov_margin, lyapunov_rate, fitted_rate, envelope_ok
        As in :class:`~adaptrack.decentralized.DecentralizedRun`.
    assumption_ok
        Assumption 8.3.1 held at every output time above the noise floor.
    seconds
        Wall time of the integration.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    dx: np.ndarray
    norm: np.ndarray
    envelope: np.ndarray
    V: np.ndarray
    V_dot: np.ndarray
    coupling: np.ndarray
    assumption_ratio: np.ndarray
    voltage: np.ndarray
    status: str
    reason: str
    lyapunov_ok: bool
    lyapunov_margin: float
    lyapunov_rate: float
    fitted_rate: float
    envelope_ok: bool
    assumption_ok: bool
    seconds: float


def _lambdas(arm: ActuatedArm) -> dict[str, Any]:
    t = sp.Symbol("t", real=True)
    q, qd = arm.robot.q, arm.robot.qd
    M, h = _rigid_terms(arm.robot)
    q0 = sp.Matrix(arm.nominal)
    return {
        "M": sp.lambdify([q], M, modules="numpy", cse=True),
        "h": sp.lambdify([q, qd], h, modules="numpy", cse=True),
        "q0": sp.lambdify(t, [q0, q0.diff(t), q0.diff(t, 2)], modules="numpy", cse=True),
    }


def simulate_actuators(
    arm: ActuatedArm,
    design: DecentralizedDesign,
    offset: Sequence[float],
    *,
    t_end: float,
    samples: int = 1001,
    rtol: float = 1e-9,
    atol: float = 1e-12,
) -> ActuatorRun:
    """Simulate the arm with motors under ``V = V0(t) + k(t) dx`` and check Theorem 8.3.1.

    The plant is the full rigid arm with its motors (8.3.1) (reflected rotor inertia and
    friction added to ``M`` and ``C``), integrated by SciPy's DOP853 from
    ``q(0) = q0(0) + offset``, ``q'(0) = q0'(0)``. At every output time: ``V`` and ``V'``
    (from the right-hand side at the sampled state), the coupling ``R_k dtau_k`` from the
    deviation equation (8.3.6) itself, and the ratio of Assumption 8.3.1.

    Parameters
    ----------
    arm
        The actuated arm.
    design
        From :meth:`ActuatedArm.design`.
    offset
        ``q(0) - q0(0)``, one number per joint (rad).
    t_end
        End time (at most the design's horizon).
    samples
        Number of output times.
    rtol, atol
        Tolerances of DOP853.

    Returns
    -------
    ActuatorRun
        A diverging run is a result with its status and reason.
    """
    n = arm.n
    dq_0 = np.asarray(offset, dtype=float)
    if dq_0.shape != (n,) or not np.all(np.isfinite(dq_0)):
        raise ModelError(f"offset must be {n} finite numbers; got {dq_0.tolist()}")
    if not 0 < t_end <= design.horizon:
        raise ModelError(f"t_end must be in (0, {design.horizon:g}]; got {t_end!r}")
    f = _lambdas(arm)
    Jm, r = np.array(arm.Jm), np.array(arm.r)
    a_m, beta = np.array(arm.alpha_m), np.array(arm.beta)
    rho = np.array([g.rho for g in design.local])
    xi = design.bounds.xi

    def nominal(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q0, dq0, ddq0 = (np.asarray(v, dtype=float).ravel() for v in f["q0"](t))
        return q0, dq0, ddq0

    def parts(t: float, z: np.ndarray) -> dict[str, Any]:
        q, dq = z[:n], z[n:]
        q0, dq0, ddq0 = nominal(t)
        M0 = np.asarray(f["M"](q0), dtype=float)
        J = Jm + r**2 * np.diag(M0)
        # the nominal voltages: q0 solves the arm with motors exactly
        tau0 = M0 @ ddq0 + np.asarray(f["h"](q0, dq0), dtype=float).ravel()
        V0 = (r / beta) * (tau0 + (Jm / r**2) * ddq0 + (a_m / r**2) * dq0)
        dx = np.empty(2 * n)
        dx[0::2], dx[1::2] = (q - q0) / r, (dq - dq0) / r
        dV = np.empty(n)
        for k in range(n):
            B = np.array([0.0, beta[k] / J[k]])
            dV[k] = -0.5 * rho[k] * B @ design.local[k].P_at(t) @ dx[2 * k : 2 * k + 2]
        V = V0 + dV
        Mq = np.asarray(f["M"](q), dtype=float)
        rhs = (beta / r) * V - np.asarray(f["h"](q, dq), dtype=float).ravel() - (a_m / r**2) * dq
        ddq = np.linalg.solve(Mq + np.diag(Jm / r**2), rhs)
        return {"dx": dx, "dV": dV, "V": V, "ddq": ddq, "ddq0": ddq0, "J": J}

    def rhs(t: float, z: np.ndarray) -> np.ndarray:
        return np.concatenate([z[n:], parts(t, z)["ddq"]])

    limit = 1e6

    def escape(t: float, z: np.ndarray) -> float:
        return limit - float(np.max(np.abs(z)))

    escape.terminal = True  # type: ignore[attr-defined]
    q0, dq0, _ = nominal(0.0)
    z0 = np.concatenate([q0 + dq_0, dq0])
    t_eval = np.linspace(0.0, t_end, samples)
    start = _time.perf_counter()
    sol = solve_ivp(
        rhs, (0.0, t_end), z0, method="DOP853", t_eval=t_eval, rtol=rtol, atol=atol, events=escape
    )
    seconds = _time.perf_counter() - start
    if sol.status == 1:
        status, reason = (
            "diverged",
            f"|q| or |q'| reached {limit:g} at t = {sol.t_events[0][0]:.4g}",
        )
    elif sol.status < 0:
        status, reason = "failed", f"integrator: {sol.message}"
    else:
        status, reason = "ok", "reached t_end"
    T, Z = sol.t, sol.y.T
    m = len(T)
    DX, Vv, Vd = np.empty((m, 2 * n)), np.empty(m), np.empty(m)
    coupling, volts = np.empty((m, n)), np.empty((m, n))
    for i, (tk, zk) in enumerate(zip(T, Z, strict=True)):
        p = parts(tk, zk)
        dx = p["dx"]
        ddx = np.empty(2 * n)
        ddx[0::2] = dx[1::2]
        ddx[1::2] = (p["ddq"] - p["ddq0"]) / r
        v = vd = 0.0
        for k in range(n):
            sl = slice(2 * k, 2 * k + 2)
            P = design.local[k].P_at(tk)
            v += dx[sl] @ P @ dx[sl]
            vd += 2 * dx[sl] @ P @ ddx[sl] + dx[sl] @ design.local[k].P_dot(tk) @ dx[sl]
            # (8.3.6), second row: dtheta'' = -(alpha/J) dtheta' + (beta/J)(dV + R dtau)
            coupling[i, k] = (p["J"][k] / beta[k]) * (
                ddx[2 * k + 1] + a_m[k] / p["J"][k] * dx[2 * k + 1]
            ) - p["dV"][k]
        DX[i], Vv[i], Vd[i], volts[i] = dx, v, vd, p["V"]
    norm = np.linalg.norm(DX, axis=1)
    blocks = np.linalg.norm(DX.reshape(m, n, 2), axis=2)
    bound = blocks @ xi.T
    live = (norm > _FLOOR * norm[0]) & (norm[0] > 0)  # from dx(0) = 0 there is no rate to fit
    ratio = np.where(bound > 0, np.abs(coupling) / np.where(bound > 0, bound, 1.0), np.inf)
    margin = (
        float(np.max((Vd[live] + 2 * design.alpha * Vv[live]) / Vv[live])) if live.any() else 0.0
    )
    later = live & (T > 0)
    lyap_rate = (
        float(np.min(-np.log(Vv[later] / Vv[0]) / (2 * T[later]))) if later.any() else np.inf
    )
    fitted = float(-np.polyfit(T[later], np.log(norm[later]), 1)[0]) if later.sum() > 2 else np.nan
    envelope = design.envelope(T, float(norm[0]))
    return ActuatorRun(
        t=T,
        q=Z[:, :n],
        dq=Z[:, n:],
        dx=DX,
        norm=norm,
        envelope=envelope,
        V=Vv,
        V_dot=Vd,
        coupling=coupling,
        assumption_ratio=ratio,
        voltage=volts,
        status=status,
        reason=reason,
        lyapunov_ok=bool(margin <= _SLACK),
        lyapunov_margin=margin,
        lyapunov_rate=lyap_rate,
        fitted_rate=fitted,
        envelope_ok=bool(np.all(norm <= envelope * (1 + _SLACK))),
        assumption_ok=bool(np.all(ratio[live] <= 1.0)),
        seconds=seconds,
    )
