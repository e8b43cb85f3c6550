"""The rigid serial manipulator ``M(q) qdd + C(q, qd) qd + g(q) = u`` (6.2.1)."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from .._errors import ModelError, ProblemsError
from ._base import BaseParameters, base_parameters
from ._base_cache import cached_base_parameters
from ._chain import PARAMETER_NAMES, Joint, Link, standard_parameters
from ._program import Program, compile_program
from ._rnea import Chain, Passes

if TYPE_CHECKING:
    from ..model import Plant
    from ._dynamics import Dynamics

__all__ = ["DEFAULT_GRAVITY", "PROGRAMS", "Manipulator"]

#: Names of the programs a manipulator builds (:meth:`Manipulator.program`).
PROGRAMS = ("tau", "M", "Cqd", "C", "g", "Y", "Y_standard", "Y_slotine_li", "Mdot")

#: Gravity in the base frame, z up (the ROS and Pinocchio convention).
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)


def _vec(prefix: str, n: int) -> tuple[sp.Symbol, ...]:
    return tuple(sp.Symbol(f"{prefix}{i + 1}", real=True) for i in range(n))


@dataclass(frozen=True, kw_only=True)
class Manipulator:
    """An n-joint serial chain with revolute and prismatic joints on a fixed base.

    The model of (6.2.1) with the properties listed after (6.2.2): M(q)
    symmetric positive definite, the regressor ``Y(q, qd, qdd) p = M qdd + C
    qd + g`` (6.2.2) and ``Mdot - 2 C`` skew-symmetric for the Christoffel C.
    Build one with :func:`from_urdf`, :func:`load_robot` (a TOML robot file or
    a bundled name) or directly from :class:`Joint` and :class:`Link` values.

    Parameters
    ----------
    name
        Identifier.
    joints
        The joints from base to tip (fixed joints already merged).
    links
        ``links[i]`` is the body moved by ``joints[i]``.
    gravity
        Gravity vector in the base frame (m/s^2), default ``(0, 0, -9.81)``.
    title, description
        Free text for reports.

    Raises
    ------
    ModelError
        With every problem: no joint, unequal numbers of joints and links,
        duplicate joint names, a gravity that is not 3 finite numbers.

    Examples
    --------
    A pendulum: one revolute joint about x, a point mass 1 m below it.

    >>> robot = Manipulator(
    ...     name="pendulum",
    ...     joints=(Joint(name="j1", kind="revolute", axis=(1, 0, 0)),),
    ...     links=(Link(name="bob", mass=2, com=(0, 0, -1)),),
    ...     gravity=(0, 0, -10),
    ... )
    >>> robot.mass_matrix()
    Matrix([[2]])
    >>> robot.gravity_torque()
    Matrix([[20*sin(q1)]])
    """

    name: str
    joints: tuple[Joint, ...]
    links: tuple[Link, ...]
    gravity: tuple[sp.Expr, ...] = DEFAULT_GRAVITY
    title: str = field(default="", compare=False)
    description: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        problems: list[str] = []
        joints, links = tuple(self.joints), tuple(self.links)
        if not joints:
            problems.append("a manipulator needs at least one joint")
        if len(joints) != len(links):
            problems.append(f"{len(joints)} joints but {len(links)} links (one link per joint)")
        bad = [j for j in joints if not isinstance(j, Joint)] + [
            x for x in links if not isinstance(x, Link)
        ]
        if bad:
            problems.append(f"joints must be Joint and links Link values; got {bad[0]!r}")
        names = [j.name for j in joints if isinstance(j, Joint)]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            problems.append(f"joint names must be unique; repeated: {', '.join(dup)}")
        gravity: tuple[sp.Expr, ...] = ()
        try:
            gravity = tuple(sp.sympify(v, strict=True) for v in self.gravity)
        except (sp.SympifyError, TypeError):
            pass
        if len(gravity) != 3 or not all(g.is_number and g.is_finite for g in gravity):
            problems.append(f"gravity must be 3 finite numbers (m/s^2); got {self.gravity!r}")
        if problems:
            raise ModelError(problems, model=self.name or None)
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "links", links)
        object.__setattr__(self, "gravity", gravity)

    # ------------------------------------------------------------------ symbols
    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the joints, base to tip."""
        return tuple(j.name for j in self.joints)

    @property
    def q(self) -> tuple[sp.Symbol, ...]:
        """Joint positions ``q1 ... qn``."""
        return _vec("q", self.n)

    @property
    def qd(self) -> tuple[sp.Symbol, ...]:
        """Joint velocities ``dq1 ... dqn``."""
        return _vec("dq", self.n)

    @property
    def qdd(self) -> tuple[sp.Symbol, ...]:
        """Joint accelerations ``ddq1 ... ddqn``."""
        return _vec("ddq", self.n)

    @property
    def qr_d(self) -> tuple[sp.Symbol, ...]:
        """Reference velocity ``qr'`` of the Slotine-Li regressor, ``dqr1 ... dqrn``."""
        return _vec("dqr", self.n)

    @property
    def qr_dd(self) -> tuple[sp.Symbol, ...]:
        """Reference acceleration ``qr''`` of the Slotine-Li regressor, ``ddqr1 ... ddqrn``."""
        return _vec("ddqr", self.n)

    @property
    def standard_names(self) -> tuple[str, ...]:
        """The 10 n standard parameter names, ``m1, mx1, ..., izz1, m2, ...``."""
        return tuple(f"{p}{i + 1}" for i in range(self.n) for p in PARAMETER_NAMES)

    @property
    def standard_symbols(self) -> tuple[sp.Symbol, ...]:
        """Symbols of :attr:`standard_names`."""
        return tuple(sp.Symbol(s, real=True) for s in self.standard_names)

    @property
    def standard_values(self) -> tuple[sp.Expr, ...]:
        """The chain's standard parameters (exact where the description was)."""
        return tuple(v for link in self.links for v in standard_parameters(link))

    # ------------------------------------------------------------------ programs
    def _passes(self) -> Passes:
        # A fresh builder per program: sharing temporaries between programs would make
        # each program's text (and its floating-point operation order) depend on which
        # programs the process built before, while the kernel cache is keyed by the model.
        chain = Chain(joints=self.joints, links=self.links, gravity=self.gravity)
        return Passes(chain, self.q, self.qd, self.qdd, self.qr_d, self.qr_dd)

    # cached_property writes to the instance __dict__, which a frozen dataclass
    # allows; every value is a pure function of the (immutable) fields.
    @cached_property
    def _programs(self) -> dict[str, Program]:
        return {}

    def program(self, name: str) -> Program:
        """The straight-line program ``name`` (built once per model).

        Names: ``tau`` (inputs q, qd, qdd), ``M`` (q), ``Cqd`` (q, qd), ``C``
        (q, qd), ``g`` (q), ``Y`` and ``Y_standard`` (q, qd, qdd),
        ``Y_slotine_li`` (q, qd, qr', qr''), ``Mdot`` (q, qd).

        Parameters
        ----------
        name
            One of :data:`PROGRAMS`.

        Raises
        ------
        ProblemsError
            For an unknown name.
        """
        if name not in PROGRAMS:
            raise ProblemsError(
                f"unknown program {name!r}; expected one of {', '.join(PROGRAMS)}", where=self.name
            )
        cache = self._programs
        if name == "Y" and name not in cache:
            # the base columns of the standard program (built anyway for the base
            # parameters): the same text as building them alone, and one build less
            cache[name] = self.program("Y_standard").columns(self.base_parameters.columns)
        if name not in cache:
            p = self._passes()
            if name == "tau":
                cache[name] = p.torque()
            elif name == "M":
                cache[name] = p.mass()
            elif name == "Cqd":
                cache[name] = p.coriolis()
            elif name == "C":
                cache[name] = p.coriolis_matrix()
            elif name == "g":
                cache[name] = p.gravity()
            elif name == "Y_standard":
                cache[name] = p.regressor(range(10 * self.n))
            elif name == "Y_slotine_li":
                cache[name] = p.slotine_li(self.base_parameters.columns)
            else:
                cache[name] = self.program("M").time_derivative(
                    dict(zip(self.q, self.qd, strict=True)), [("q", self.q), ("qd", self.qd)]
                )
        return cache[name]

    @cached_property
    def content_hash(self) -> str:
        """SHA-256 of everything that changes the dynamics (keys the compiled kernels)."""
        parts = [sp.srepr(v) for v in self.gravity]
        for j, link in zip(self.joints, self.links, strict=True):
            parts += [j.kind, sp.srepr(j.origin_xyz), sp.srepr(j.origin_rotation), sp.srepr(j.axis)]
            parts += [sp.srepr(link.mass), sp.srepr(link.com), sp.srepr(link.inertia)]
        return hashlib.sha256("\x1f".join(parts).encode()).hexdigest()

    @cached_property
    def base_parameters(self) -> BaseParameters:
        """The base (identifiable) parameters, see :mod:`adaptrack.robots._base`.

        Computed once per model and kept in the kernel cache folder (a later
        process reads them back, identical to the last bit).
        """
        values = np.array([float(v) for v in self.standard_values])

        def compute() -> BaseParameters:
            fn = compile_program(
                lambda: self.program("Y_standard"), "kernel", key="", backend="python"
            ).kernel
            return base_parameters(fn, self.n, self.standard_names, self.standard_symbols, values)

        return cached_base_parameters(
            self.content_hash, compute, self.standard_names, self.standard_symbols, values
        )

    # ------------------------------------------------------------------ symbolic
    # The symbolic forms expand the straight-line programs: practical for small n;
    # numbers for any n come from :meth:`compile`.
    def _expanded(self, name: str, simplify: bool) -> sp.ImmutableMatrix:
        m = self.program(name).expand()
        if simplify:
            m = m.applyfunc(lambda e: sp.trigsimp(sp.expand(e)))
        return sp.ImmutableMatrix(m)

    def mass_matrix(self, *, simplify: bool = True) -> sp.ImmutableMatrix:
        """``M(q)`` (n x n), expanded (practical for small n; use :meth:`compile` for numbers).

        Parameters
        ----------
        simplify
            Expand and ``trigsimp`` each entry (default); False gives the raw expansion.
        """
        return self._expanded("M", simplify)

    def coriolis_matrix(self, *, simplify: bool = True) -> sp.ImmutableMatrix:
        """``C(q, qd)`` of the Christoffel symbols (n x n), expanded.

        Parameters
        ----------
        simplify
            Expand and ``trigsimp`` each entry (default); False gives the raw expansion.
        """
        return self._expanded("C", simplify)

    def coriolis_torque(self, *, simplify: bool = True) -> sp.ImmutableMatrix:
        """``C(q, qd) qd`` (n x 1), expanded.

        Parameters
        ----------
        simplify
            Expand and ``trigsimp`` each entry (default); False gives the raw expansion.
        """
        return self._expanded("Cqd", simplify)

    def gravity_torque(self, *, simplify: bool = True) -> sp.ImmutableMatrix:
        """``g(q)`` (n x 1), expanded.

        Parameters
        ----------
        simplify
            Expand and ``trigsimp`` each entry (default); False gives the raw expansion.
        """
        return self._expanded("g", simplify)

    def torque(self, *, simplify: bool = True) -> sp.ImmutableMatrix:
        """``M(q) qdd + C(q, qd) qd + g(q)`` (n x 1), expanded.

        Parameters
        ----------
        simplify
            Expand and ``trigsimp`` each entry (default); False gives the raw expansion.
        """
        return self._expanded("tau", simplify)

    def regressor(self, *, simplify: bool = True) -> sp.ImmutableMatrix:
        """``Y(q, qd, qdd)`` over the base parameters (n x r), expanded.

        ``Y theta_b = M qdd + C qd + g`` with ``theta_b`` the values of
        :attr:`base_parameters`.

        Parameters
        ----------
        simplify
            Expand and ``trigsimp`` each entry (default); False gives the raw expansion.
        """
        return self._expanded("Y", simplify)

    def slotine_li_regressor(self, *, simplify: bool = True) -> sp.ImmutableMatrix:
        """``Y(q, qd, qr', qr'')`` with ``Y theta_b = M qr'' + C(q, qd) qr' + g`` (n x r).

        Parameters
        ----------
        simplify
            Expand and ``trigsimp`` each entry (default); False gives the raw expansion.
        """
        return self._expanded("Y_slotine_li", simplify)

    # ------------------------------------------------------------------ numeric
    def compile(self, *, backend: str = "numba", cache_dir: Any = None) -> Dynamics:
        """Numeric functions of this model (compiled on first use of each).

        Parameters
        ----------
        backend
            ``"numba"`` (default) or ``"python"``.
        cache_dir
            Kernel cache folder for numba (default: the codegen cache).
        """
        from ._dynamics import Dynamics

        return Dynamics(self, backend=backend, cache_dir=cache_dir)

    def with_flexible_joints(
        self,
        K: float | Sequence[float],
        Jm: float | Sequence[float],
        *,
        unknown: Sequence[str] = (),
        name: str | None = None,
    ) -> Plant:
        """The flexible-joint robot (6.3.1)-(6.3.3) as a :class:`~adaptrack.Plant`.

        Parameters
        ----------
        K
            Joint stiffness: one number (K = K0 I) or one per joint.
        Jm
            Motor inertia: one number or one per joint.
        unknown
            Constants to make unknown parameters of the plant.
        name
            Plant name (default ``<robot>_flexible``).

        See :func:`adaptrack.robots.flexible_joint_plant` for the model and the errors.
        """
        from ._flexible import flexible_joint_plant

        return flexible_joint_plant(self, K, Jm, unknown=unknown, name=name)

    def with_dc_motors(
        self,
        *,
        Jm: float | Sequence[float],
        Bm: float | Sequence[float],
        Kb: float | Sequence[float],
        Km: float | Sequence[float],
        R: float | Sequence[float],
        r: float | Sequence[float],
        unknown: Sequence[str] = (),
        name: str | None = None,
    ) -> Plant:
        """The manipulator driven by DC motors through rigid gears (8.3.1) as a Plant.

        Parameters
        ----------
        Jm, Bm, Kb, Km, R, r
            Rotor inertia, shaft friction, back-EMF constant, torque constant,
            armature resistance and gear ratio: one number each or one per joint.
        unknown
            Constants to make unknown parameters of the plant.
        name
            Plant name (default ``<robot>_dc``).

        See :func:`adaptrack.robots.dc_motor_plant` for the model and the errors.
        """
        from ._motors import dc_motor_plant

        return dc_motor_plant(
            self, Jm=Jm, Bm=Bm, Kb=Kb, Km=Km, R=R, r=r, unknown=unknown, name=name
        )

    def __repr__(self) -> str:
        kinds = "".join("R" if j.kind == "revolute" else "P" for j in self.joints)
        return f"Manipulator({self.name!r}: {self.n} joints {kinds}, gravity={list(self.gravity)})"
