"""Simulating a constrained manipulator: the DAE (6.4.1)-(6.4.2) with its contact force.

    M(q) q'' + C(q, q') q' + g(q) = J(q)^T lambda + u,      phi(q) = 0

is index 3. It is reduced to index 1 by differentiating the constraint twice
and stabilised after Baumgarte: the acceleration constraint

    J q'' = -J' q' - 2 alpha J q' - beta^2 phi

(``alpha = beta = 0``: plain index reduction, whose drift grows) is solved
together with the equations of motion for (q'', lambda) at every evaluation,

    [[M, -(J^T + B)], [J, 0]] [q''; lambda] = [u0 - C q' - g; -J' q' - 2 alpha J q' - beta^2 phi],

where the controller's torque is ``u = u0 + B lambda`` (:meth:`ConstrainedLaw.command`):
a law that reads the measured contact force is solved in the same linear system
(no algebraic loop is left to iterate). With a sample period ``Ts > 0`` the law
runs as a zero-order hold instead: at ``t_k`` it reads q, q', the force and the
acceleration the plant has under the held torque, its states step by Euler
over Ts, and the plant is integrated over ``[t_k, t_k + Ts]`` with the new u.

**lambda** is returned in the Trajectory's outputs (``lambda1..m``): for a
constraint built from a surface it is the normal force in newtons on the tool
along ``n = grad S / |grad S|`` (a unilateral contact holds while lambda > 0 when
S is written so that n points from the surface towards the robot); the times
where it changes sign are reported. The drift ``max |phi|`` and ``max |J q'|``
is in the settings of every run; a run whose drift passes ``drift_tol`` stops
(status EVENT) with that reason, a diverging run with STATE_BOUND or NON_FINITE.

Integrator: SciPy's ``solve_ivp`` (well kept, events for the stops, dense
output for the grid): ``LSODA`` for a continuous law, whose force channel makes
the loop mildly stiff (LSODA switches between Adams and BDF by itself and needs
3-6 times fewer evaluations than DOP853 for the same numbers), ``RK45`` between
the samples of a zero-order hold.
The model terms come from the compiled RNEA kernels (numba), the constraint
terms from ``lambdify(cse=True)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .._errors import ModelError

if TYPE_CHECKING:
    from ..sim import Trajectory
    from ._constrained_control import Command, ConstrainedLaw
    from ._constraint import Constraint
    from ._dynamics import Dynamics

__all__ = ["ConstrainedPlant", "simulate_constrained"]


@dataclass(frozen=True, kw_only=True)
class ConstrainedPlant:
    """A rigid or flexible-joint manipulator on a constraint: the model simulated.

    Parameters
    ----------
    constraint
        The constraint (its robot is the plant).
    dynamics
        Compiled true model of the robot.
    K, Jm
        Joint stiffness and motor inertia for the flexible-joint robot (7.6.1)-(7.6.3)
        (n numbers or one); None for the rigid robot (6.4.1)-(6.4.2).
    feedback
        What the controller reads of a flexible robot: ``"link"`` (q1, q1') or
        ``"motor"`` (q2, q2').
    K2
        Gain of the correction control ``u = u_r + Jm K2 (q1' - q2')`` (7.6.6), or None.
    """

    constraint: Constraint
    dynamics: Dynamics
    K: Any = None
    Jm: Any = None
    feedback: str = "link"
    K2: Any = None

    @property
    def flexible(self) -> bool:
        return self.K is not None

    @property
    def n_states(self) -> int:
        return (4 if self.flexible else 2) * self.constraint.n

    @property
    def state_names(self) -> tuple[str, ...]:
        n = self.constraint.n
        names = [f"q{i + 1}" for i in range(n)] + [f"dq{i + 1}" for i in range(n)]
        if self.flexible:
            names += [f"qm{i + 1}" for i in range(n)] + [f"dqm{i + 1}" for i in range(n)]
        return tuple(names)


def _diag(v: Any, n: int) -> np.ndarray:
    arr = np.asarray(v, float)
    return np.diag(np.broadcast_to(arr, (n,)).astype(float))


class _Loop:
    """The closed loop's right-hand side and its instantaneous quantities."""

    def __init__(self, plant: ConstrainedPlant, law: ConstrainedLaw, baumgarte: Sequence[float]):
        self.plant, self.law = plant, law
        self.con, self.dyn = plant.constraint, plant.dynamics
        self.n, self.m = self.con.n, self.con.m
        self.alpha, self.beta = baumgarte
        if plant.flexible:
            self.K, self.Jm = _diag(plant.K, self.n), _diag(plant.Jm, self.n)
            self.K2 = None if plant.K2 is None else _diag(plant.K2, self.n)
        self.ns = plant.n_states
        self.nc = len(law.state_names)
        #: with the true parameters, the proof's dissipation D is integrated as one more
        #: state (quadrature), so the identity V(t) = V(0) - int D is checked to the
        #: solver's tolerance rather than to the output grid's
        self.p_true: np.ndarray | None = None

    def split(self, s: np.ndarray) -> tuple[Any, ...]:
        n = self.n
        q, qd = s[:n], s[n : 2 * n]
        c = s[self.ns : self.ns + self.nc]
        if self.plant.flexible:
            return q, qd, s[2 * n : 3 * n], s[3 * n : 4 * n], c
        return q, qd, None, None, c

    def measured(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q, qd, qm, qmd, _ = self.split(s)
        if self.plant.flexible and self.plant.feedback == "motor":
            return qm, qmd  # type: ignore[return-value]
        return q, qd

    def gamma(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        terms = self.con.terms(q, qd)
        jq = terms["J"] @ qd
        return -terms["Jdot_qd"] - 2 * self.alpha * jq - self.beta**2 * terms["phi"]

    def evaluate(
        self, t: float, s: np.ndarray, u_held: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Command | None]:
        """``(s', u, lambda, q'', cmd)``; with ``u_held`` the law is not evaluated."""
        n, dyn, con = self.n, self.dyn, self.con
        q, qd, qm, qmd, c = self.split(s)
        mass = dyn.mass_matrix(q)
        h = dyn.coriolis(q, qd) + dyn.gravity(q)
        jac = con.terms(q, qd)["J"]
        cmd = None
        if self.plant.flexible:
            h = h + self.K @ (q - qm)  # type: ignore[operator]
            coupling = np.zeros((n, self.m))  # u acts on the motors, not on the links
        if u_held is None:
            cmd = self.law.command(t, *self.measured(s), c)
            u0, B = cmd.u0, cmd.B
        else:
            u0, B = u_held, np.zeros((n, self.m))
        if not self.plant.flexible:
            coupling = B
            base = u0
        else:
            base = np.zeros(n)
        top = np.hstack([mass, -(jac.T + coupling)])
        bottom = np.hstack([jac, np.zeros((self.m, self.m))])
        sol = np.linalg.solve(
            np.vstack([top, bottom]), np.concatenate([base - h, self.gamma(q, qd)])
        )
        qdd, lam = sol[:n], sol[n:]
        if u_held is None and self.plant.flexible:
            # the link force does not depend on u: the law reads it, then acts
            u = u0 + B @ lam
        elif u_held is None:
            u = u0 + B @ lam
        else:
            u = u_held
        if self.plant.flexible and u_held is None and self.K2 is not None:
            u = u + self.Jm @ self.K2 @ (qd - qmd)  # type: ignore[operator]
        parts = [qd, qdd]
        if self.plant.flexible:
            qmdd = np.linalg.solve(self.Jm, u + self.K @ (q - qm))  # type: ignore[arg-type]
            parts += [qmd, qmdd]
        dc = np.zeros(len(c)) if cmd is None else self.law.derivative(cmd, lam, self._accel(qdd, s))
        quad = []
        if self.p_true is not None:
            dissipation = 0.0
            if cmd is not None:
                q_meas = self.measured(s)[0]
                mass_c = mass if q_meas is q else dyn.mass_matrix(q_meas)
                if self.plant.flexible:
                    mass_c = mass_c + self.Jm
                dissipation = self.law.lyapunov(cmd, lam, self._accel(qdd, s), mass_c, self.p_true)[
                    1
                ]
            quad = [np.array([dissipation])]
        return np.concatenate([*parts, dc, *quad]), u, lam, qdd, cmd

    def _accel(self, qdd: np.ndarray, s: np.ndarray) -> np.ndarray:
        if self.plant.flexible and self.plant.feedback == "motor":
            return np.zeros(self.n)  # least squares is not offered on the flexible robot
        return qdd


def _events(loop: _Loop, drift_tol: float, bound: float) -> list[Callable[..., float]]:
    n, con = loop.n, loop.con

    def drift(t: float, s: np.ndarray) -> float:
        terms = con.terms(s[:n], s[n : 2 * n])
        d = max(np.max(np.abs(terms["phi"])), np.max(np.abs(terms["J"] @ s[n : 2 * n])))
        return float(drift_tol - d) if np.isfinite(d) else -1.0

    def size(t: float, s: np.ndarray) -> float:
        v = np.max(np.abs(s))
        return float(bound - v) if np.isfinite(v) else -1.0

    for ev in (drift, size):
        ev.terminal = True  # type: ignore[attr-defined]
        ev.direction = -1  # type: ignore[attr-defined]
    return [drift, size]


def simulate_constrained(
    plant: ConstrainedPlant,
    law: ConstrainedLaw,
    *,
    t_final: float,
    q0: Any,
    qd0: Any = None,
    n_points: int = 601,
    Ts: float = 0.0,
    baumgarte: Sequence[float] = (20.0, 20.0),
    drift_tol: float = 1e-4,
    state_bound: float = 1e6,
    rtol: float = 1e-7,
    atol: float = 1e-9,
    method: str | None = None,
    p_true: Any = None,
    label: str = "",
) -> Trajectory:
    """Simulate the constrained closed loop; see the module docstring.

    Parameters
    ----------
    plant
        The robot on its constraint (rigid or flexible).
    law
        The controller (:class:`ConstrainedLaw`).
    t_final
        End time (s).
    q0, qd0
        Initial joint positions and velocities (on the constraint; qd0 default 0).
        A flexible robot starts with the motors at the link angles, at rest.
    n_points
        Output grid points on ``[0, t_final]``.
    Ts
        Sample period of the zero-order hold (0: continuous law).
    baumgarte
        ``(alpha, beta)`` of the stabilised acceleration constraint; ``(0, 0)`` is
        plain index reduction.
    drift_tol
        The run stops (status EVENT) when ``|phi|`` or ``|J q'|`` passes it.
    state_bound
        The run stops (STATE_BOUND) when a state's magnitude passes it.
    rtol, atol, method
        ``solve_ivp`` settings; ``method`` defaults to ``"LSODA"`` for a continuous
        law (the force loop makes the closed loop mildly stiff: LSODA switches to
        BDF there, with 3-6 times fewer evaluations than DOP853 at the same
        results) and ``"RK45"`` between the samples of a zero-order hold (a held
        torque over 10 ms: non-stiff, and RK45 starts cheaply on each interval).
    p_true
        The true adapted parameters, for the Lyapunov function V (default: from
        the law's lumped map when it is square, else V is not computed).
    label
        Name of the run.

    Returns
    -------
    Trajectory
        States ``q, dq`` (``qm, dqm`` for a flexible robot); outputs ``px, py``
        (the point of a surface constraint), ``lambda1..m``, ``phi1..m``,
        ``Jqd1..m``; ``e = (px - px_d, py - py_d, lambda - lambda_d)`` (or
        ``(x_2 - x_2d, lambda - lambda_d)`` without a point); V the proof's
        Lyapunov function, ``settings`` the drift, the sign changes of lambda and
        the Lyapunov identity residual.
    """
    from scipy.integrate import solve_ivp

    from ..sim import Status

    con = plant.constraint
    n = con.n
    if Ts < 0 or t_final <= 0:
        raise ModelError(f"need t_final > 0 and Ts >= 0; got t_final = {t_final}, Ts = {Ts}")
    loop = _Loop(plant, law, baumgarte)
    method = method or ("RK45" if Ts > 0 else "LSODA")
    from ._constrained_record import true_parameters

    if Ts == 0 and law.adaptation != "none":
        loop.p_true = true_parameters(loop, p_true)
    q0a = np.asarray(q0, float)
    qd0a = np.zeros(n) if qd0 is None else np.asarray(qd0, float)
    s0 = [q0a, qd0a] + ([q0a, qd0a] if plant.flexible else []) + [law.initial_state()]
    if (
        plant.flexible
    ):  # spring at rest against gravity and the force: qm = q + K^-1 (g - J^T lam_d)
        g0 = plant.dynamics.gravity(q0a) - con.jacobian(q0a).T @ np.asarray(law.lambda_d)
        s0[2] = q0a + np.linalg.solve(loop.K, g0)
    if loop.p_true is not None:
        s0.append(np.zeros(1))
    s = np.concatenate(s0)
    t_eval = np.linspace(0.0, t_final, n_points)
    events = _events(loop, drift_tol, state_bound)
    status, reason = Status.OK, ""
    pieces_t: list[np.ndarray] = []
    pieces_s: list[np.ndarray] = []
    held: list[np.ndarray] = []
    nfev = 0

    def stop_reason(sol: Any) -> tuple[Status, str]:
        if sol.status == -1:
            return Status.STEP_TOO_SMALL, f"solve_ivp: {sol.message}"
        if sol.t_events[0].size:
            return Status.EVENT, (
                f"constraint drift passed drift_tol = {drift_tol:g} (|phi| or |J q'|) at t = "
                f"{sol.t_events[0][0]:.4g}"
            )
        if sol.t_events[1].size:
            return (
                Status.STATE_BOUND,
                f"a state passed {state_bound:g} at t = {sol.t_events[1][0]:.4g}",
            )
        return Status.OK, ""

    def rhs_guarded(f: Callable[[float, np.ndarray], np.ndarray]) -> Callable[..., np.ndarray]:
        def g(t: float, y: np.ndarray) -> np.ndarray:
            try:
                out = f(t, y)
            except np.linalg.LinAlgError:
                return np.full_like(y, np.nan)
            return out

        return g

    if Ts == 0:
        rhs = rhs_guarded(lambda t, y: loop.evaluate(t, y)[0])
        with np.errstate(all="ignore"):
            sol = solve_ivp(
                rhs,
                (0.0, t_final),
                s,
                method=method,
                t_eval=t_eval,
                rtol=rtol,
                atol=atol,
                events=events,
            )
        nfev = sol.nfev
        status, reason = stop_reason(sol)
        if status is Status.OK and sol.status != 0:
            status, reason = Status.NON_FINITE, f"solve_ivp: {sol.message}"
        if not np.all(np.isfinite(sol.y)):
            status, reason = Status.NON_FINITE, "a NaN or inf appeared in the state"
        pieces_t, pieces_s = [sol.t], [sol.y.T]
    else:
        k_max = int(np.ceil(t_final / Ts - 1e-9))
        _, u_prev, *_ = loop.evaluate(0.0, s)
        for k in range(k_max):
            t0, t1 = k * Ts, min((k + 1) * Ts, t_final)
            # what the sensors read at t_k under the torque held since t_{k-1}
            _, _, lam, qdd, _ = loop.evaluate(t0, s, u_held=u_prev)
            cmd = law.command(t0, *loop.measured(s), loop.split(s)[-1])
            u = cmd.u0 + cmd.B @ lam
            if plant.flexible and loop.K2 is not None:
                u = u + loop.Jm @ loop.K2 @ (s[n : 2 * n] - s[3 * n : 4 * n])
            dc = law.derivative(cmd, lam, loop._accel(qdd, s))
            nc, c_at = len(dc), slice(loop.ns, loop.ns + len(dc))
            inside = t_eval[(t_eval >= t0) & ((t_eval < t1) | (k == k_max - 1))]

            def held_rhs(t: float, y: np.ndarray, u: np.ndarray = u) -> np.ndarray:
                return loop.evaluate(t, y, u_held=u)[0]

            rhs = rhs_guarded(held_rhs)
            grid = np.union1d(inside, [t1])  # t1 too: the next sample starts there
            with np.errstate(all="ignore"):
                sol = solve_ivp(
                    rhs,
                    (t0, t1),
                    s,
                    method=method,
                    t_eval=grid,
                    rtol=rtol,
                    atol=atol,
                    events=events,
                )
            nfev += sol.nfev
            keep = np.isin(sol.t, inside)
            pieces_t.append(sol.t[keep])
            pieces_s.append(sol.y.T[keep])
            held += [u] * int(keep.sum())
            status, reason = stop_reason(sol)
            if status is not Status.OK:
                break
            s = sol.y[:, -1].copy()
            if nc:
                s[c_at] = s[c_at] + Ts * dc
            if not np.all(np.isfinite(s)):
                status, reason = Status.NON_FINITE, f"a NaN or inf appeared at t = {t1:.4g}"
                break
            u_prev = u
    from ._constrained_record import record

    return record(
        loop,
        np.concatenate(pieces_t) if pieces_t else np.zeros(0),
        np.vstack(pieces_s) if pieces_s else np.zeros((0, s.size)),
        held if Ts > 0 else None,
        status=status,
        reason=reason,
        settings={
            "t_final": t_final,
            "Ts": Ts,
            "baumgarte_alpha": baumgarte[0],
            "baumgarte_beta": baumgarte[1],
            "drift_tol": drift_tol,
            "rtol": rtol,
            "atol": atol,
            "solver": method,
            "state_bound": state_bound,
            "nfev": int(nfev),
        },
        p_true=p_true,
        label=label,
    )
