"""Pinocchio as the reference: models from URDF files or from a Manipulator's data."""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

# Pinocchio's dynamic parameters per body: m, mc_x, mc_y, mc_z, Ixx, Ixy, Iyy, Ixz, Iyz, Izz
# (inertia about the body-frame origin); ours: m, mx, my, mz, ixx, ixy, ixz, iyy, iyz, izz.
ORDER = [0, 1, 2, 3, 4, 5, 7, 6, 8, 9]


def from_urdf(path):
    model = pin.buildModelFromUrdf(str(path))
    return model, model.createData()


def from_manipulator(robot):
    """A Pinocchio model with the same joint placements, axes and bodies (tests the algorithms)."""
    model = pin.Model()
    parent = 0
    for joint, link in zip(robot.joints, robot.links, strict=True):
        rot = np.array(joint.origin_rotation.tolist(), dtype=float)
        placement = pin.SE3(rot, np.array([float(v) for v in joint.origin_xyz]))
        axis = np.array([float(v) for v in joint.axis])
        jm = (
            pin.JointModelRevoluteUnaligned(axis)
            if joint.kind == "revolute"
            else pin.JointModelPrismaticUnaligned(axis)
        )
        jid = model.addJoint(parent, jm, placement, joint.name)
        inertia = pin.Inertia(
            float(link.mass),
            np.array([float(v) for v in link.com]),
            np.array(link.inertia_matrix().tolist(), dtype=float),
        )
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        parent = jid
    model.gravity.linear = np.array([float(g) for g in robot.gravity])
    return model, model.createData()


def configuration(model, q):
    """Pinocchio's q: continuous joints are stored as (cos, sin)."""
    out = []
    for k, jmodel in enumerate(model.joints[1:]):
        out += [np.cos(q[k]), np.sin(q[k])] if jmodel.nq == 2 else [q[k]]
    return np.array(out)


def dynamics(model, data, q, qd, qdd):
    """(M, C qd, g, tau, standard regressor in our parameter order) from Pinocchio."""
    qp = configuration(model, q)
    m = np.asarray(pin.crba(model, data, qp)).reshape(model.nv, model.nv)
    m = np.triu(m) + np.triu(m, 1).T  # crba fills the upper triangle
    g = pin.computeGeneralizedGravity(model, data, qp).copy()
    cqd = pin.nonLinearEffects(model, data, qp, qd) - g
    tau = pin.rnea(model, data, qp, qd, qdd).copy()
    n = model.nv
    y = np.asarray(pin.computeJointTorqueRegressor(model, data, qp, qd, qdd)).reshape(n, 10 * n)
    y = np.hstack([y[:, 10 * k : 10 * k + 10][:, ORDER] for k in range(n)])
    return m, cqd, g, tau, y


def standard_parameters(model):
    """Every body's dynamic parameters in our order (fixed bodies merged by Pinocchio)."""
    return np.concatenate(
        [model.inertias[k].toDynamicParameters()[ORDER] for k in range(1, model.njoints)]
    )
