"""The :class:`~adaptrack.sim.Trajectory` of a constrained run: outputs, errors, drift, V."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ..sim import Status, Trajectory
    from ._dae import _Loop

__all__ = ["record", "sign_changes", "true_parameters"]


def sign_changes(t: np.ndarray, v: np.ndarray) -> list[float]:
    """Times where ``v`` changes sign (linear interpolation between samples).

    Parameters
    ----------
    t, v
        Samples.

    Examples
    --------
    >>> sign_changes(np.array([0.0, 1.0, 2.0]), np.array([1.0, -1.0, -2.0]))
    [0.5]
    """
    out = []
    for i in range(len(v) - 1):
        if v[i] == 0 or v[i] * v[i + 1] < 0:
            den = v[i] - v[i + 1]
            out.append(float(t[i] + (t[i + 1] - t[i]) * (v[i] / den if den else 0.0)))
    return out


def true_parameters(loop: _Loop, p_true: Sequence[float] | None) -> np.ndarray | None:
    if p_true is not None:
        return np.asarray(p_true, float)
    A = loop.law._A  # type: ignore[attr-defined]
    if A.shape[0] == A.shape[1]:
        return np.linalg.solve(A, loop.dyn.theta)
    return None


def record(
    loop: _Loop,
    t: np.ndarray,
    S: np.ndarray,
    held: list[np.ndarray] | None,
    *,
    status: Status,
    reason: str,
    settings: dict[str, Any],
    p_true: Sequence[float] | None,
    label: str,
) -> Trajectory:
    """Evaluate every output at the grid points of a run and build its Trajectory.

    ``settings["lyapunov_identity_residual"]`` is ``max_t |V(t) - V(0) + int_0^t D| / V(0)``
    (continuous adaptive runs; None otherwise), D the proof's dissipation.
    """
    from ..sim import Trajectory

    con, law, plant = loop.con, loop.law, loop.plant
    n, m = con.n, con.m
    N = len(t)
    r = law.n_parameters
    has_point = con.point is not None
    ny = (2 if has_point else n - m) + 3 * m
    U, Y, YD = np.zeros((N, n)), np.zeros((N, ny)), np.zeros((N, ny))
    V = np.full(N, np.nan)
    R = np.zeros((N, 3 * (n - m)))
    ptrue = true_parameters(loop, p_true)
    lam_d = np.asarray(law.lambda_d, float)
    guess = S[0, :n].copy() if N else np.zeros(n)
    for k in range(N):
        s = S[k]
        q, qd = s[:n], s[n : 2 * n]
        with np.errstate(all="ignore"):
            try:
                _, u, lam, qdd, cmd = loop.evaluate(
                    t[k], s, u_held=None if held is None else held[k]
                )
                if cmd is None:
                    cmd = law.command(t[k], *loop.measured(s), loop.split(s)[-1])
                x2d, x2d_d, x2d_dd = law.reference(t[k])
                R[k] = np.concatenate([x2d, x2d_d, x2d_dd])
                qm, _ = loop.measured(s)
                if ptrue is not None:
                    mass = plant.dynamics.mass_matrix(qm)
                    if plant.flexible:
                        mass = mass + loop.Jm
                    V[k] = law.lyapunov(cmd, lam, qdd, mass, ptrue)[0]
                if has_point:
                    guess = con.joint_position(x2d, guess)
                    p, pd = con.end_effector(q), con.end_effector(guess)
                    Y[k, :2], YD[k, :2] = p[:2], pd[:2]
                    off = 2
                else:
                    Y[k, : n - m], YD[k, : n - m] = q[list(con.free)], x2d
                    off = n - m
                Y[k, off : off + m], YD[k, off : off + m] = lam, lam_d
                Y[k, off + m : off + 2 * m] = con.residual(q)
                Y[k, off + 2 * m :] = con.jacobian(q) @ qd
                U[k] = u
            except (np.linalg.LinAlgError, ValueError):
                U[k] = Y[k] = YD[k] = np.nan
    off = 2 if has_point else n - m
    E = Y[:, : off + m] - YD[:, : off + m]
    lam_t = Y[:, off : off + m]
    phi_t, jq_t = Y[:, off + m : off + 2 * m], Y[:, off + 2 * m :]
    ns = plant.n_states
    settings = dict(settings)
    settings["max_abs_phi"] = float(np.nanmax(np.abs(phi_t))) if N else None
    settings["max_abs_Jqd"] = float(np.nanmax(np.abs(jq_t))) if N else None
    settings["lambda_sign_changes"] = [sign_changes(t, lam_t[:, i]) for i in range(m)]
    settings["lambda_convention"] = (
        "normal force on the tool along grad S/|grad S| (N)"
        if con.normalized
        else "multiplier of phi as written"
    )
    if N > 1 and loop.p_true is not None and np.all(np.isfinite(V)):
        resid = V - V[0] + S[:, -1]  # the last state is int_0^t D dt
        settings["lyapunov_identity_residual"] = float(np.max(np.abs(resid)) / max(V[0], 1e-12))
    else:
        settings["lyapunov_identity_residual"] = None
    names_y = (["px", "py"] if has_point else [f"q{i + 1}" for i in con.free]) + [
        f"{s}{i + 1}" for s in ("lambda", "phi", "Jqd") for i in range(m)
    ]
    return Trajectory(
        t=t,
        x=S[:, :ns],
        c=S[:, ns : ns + loop.nc],
        u=U,
        y=Y,
        y_d=YD,
        r=R,
        e=E,
        phat=S[:, ns : ns + r],
        V=V if ptrue is not None and law.adaptation != "none" else None,
        guard=np.ones(N),
        status=status,
        reason=reason,
        t_stop=float(t[-1]) if N else 0.0,
        state_names=plant.state_names,
        input_names=tuple(f"u{i + 1}" for i in range(n)),
        output_names=tuple(names_y),
        controller_names=law.state_names,
        parameter_names=tuple(f"p{i + 1}" for i in range(r)),
        true_parameters=tuple(float(v) for v in ptrue) if ptrue is not None else (),
        label=label,
        plant=con.robot.name,
        design=f"constrained {law.force}/{law.adaptation}",
        nfev=int(settings.get("nfev", 0)),
        settings=settings,
    )
