"""Robot manipulators (thesis Ch. 6): rigid serial chains and flexible joints.

A :class:`Manipulator` is built from a URDF file (:func:`from_urdf`), a TOML
robot file or a bundled name (:func:`load_robot`), or from :class:`Joint` and
:class:`Link` values. It gives M(q), C(q, qd) (Christoffel), g(q), the
regressor over the base inertial parameters and the Slotine-Li regressor,
symbolically and compiled (:meth:`Manipulator.compile`), and the
flexible-joint plant (6.3.1)-(6.3.3) (:meth:`Manipulator.with_flexible_joints`)
and the DC-motor-driven plant (8.3.1) (:meth:`Manipulator.with_dc_motors`);
holonomic constraints with the reduced coordinates of §6.4
(:func:`holonomic_constraint`), the adaptive motion and force law
(:class:`ConstrainedLaw`) and the DAE simulation with the contact force
(:func:`simulate_constrained`), rigid or with flexible joints (§7.6); and
the controllers of section 6.2 (:func:`computed_torque`, :func:`craig`,
:func:`slotine_li`) and their closed loop (:func:`simulate_robot`).
See ``docs/robots.md``.
"""

from ._base import BaseParameters as BaseParameters
from ._chain import PARAMETER_NAMES as PARAMETER_NAMES
from ._chain import Joint as Joint
from ._chain import Link as Link
from ._chain import rotation_rpy as rotation_rpy
from ._closed_loop import simulate_robot as simulate_robot
from ._constrained_control import ConstrainedLaw as ConstrainedLaw
from ._constrained_control import QuinticReference as QuinticReference
from ._constraint import Constraint as Constraint
from ._constraint import holonomic_constraint as holonomic_constraint
from ._controllers import RobotController as RobotController
from ._controllers import computed_torque as computed_torque
from ._controllers import craig as craig
from ._controllers import slotine_li as slotine_li
from ._dae import ConstrainedPlant as ConstrainedPlant
from ._dae import simulate_constrained as simulate_constrained
from ._dynamics import Dynamics as Dynamics
from ._files import bundled_robots as bundled_robots
from ._files import load_robot as load_robot
from ._files import parse_robot as parse_robot
from ._flexible import flexible_joint_plant as flexible_joint_plant
from ._manipulator import DEFAULT_GRAVITY as DEFAULT_GRAVITY
from ._manipulator import Manipulator as Manipulator
from ._motors import dc_motor_plant as dc_motor_plant
from ._urdf import from_urdf as from_urdf

__all__ = [
    "DEFAULT_GRAVITY",
    "PARAMETER_NAMES",
    "BaseParameters",
    "ConstrainedLaw",
    "ConstrainedPlant",
    "Constraint",
    "Dynamics",
    "Joint",
    "Link",
    "Manipulator",
    "QuinticReference",
    "RobotController",
    "bundled_robots",
    "computed_torque",
    "craig",
    "dc_motor_plant",
    "flexible_joint_plant",
    "from_urdf",
    "holonomic_constraint",
    "load_robot",
    "parse_robot",
    "rotation_rpy",
    "simulate_constrained",
    "simulate_robot",
    "slotine_li",
]
