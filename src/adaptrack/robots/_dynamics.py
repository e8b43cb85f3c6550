"""Compiled numeric functions of a :class:`Manipulator`."""

from __future__ import annotations

from collections.abc import Callable
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from .._errors import ProblemsError
from ._program import BACKENDS, compile_program

if TYPE_CHECKING:
    from ._manipulator import Manipulator

__all__ = ["Dynamics"]

_F64 = np.dtype(np.float64)


class Dynamics:
    """``tau``, ``M``, ``C qd``, ``C``, ``g``, the regressors and ``Mdot`` as fast functions.

    Each function is generated from the model's recursive Newton-Euler program
    and compiled the first time it is called (numba machine code cached on
    disk, or plain Python). Arguments are float vectors of length n; results are
    float arrays. Made by :meth:`Manipulator.compile`.

    Parameters
    ----------
    robot
        The manipulator.
    backend
        ``"numba"`` or ``"python"``.
    cache_dir
        Kernel cache folder (numba).

    Examples
    --------
    >>> from adaptrack.robots import load_robot
    >>> dyn = load_robot("arm2_ex6_4_1").compile(backend="python")
    >>> q, qd, qdd = [0.1, 0.2], [0.3, -0.4], [1.0, 2.0]
    >>> tau = dyn.mass_matrix(q) @ qdd + dyn.coriolis(q, qd) + dyn.gravity(q)
    >>> bool(np.allclose(dyn.tau(q, qd, qdd), tau, atol=1e-12))
    True
    >>> bool(np.allclose(dyn.regressor(q, qd, qdd) @ dyn.theta, tau, atol=1e-12))
    True
    """

    def __init__(self, robot: Manipulator, *, backend: str = "numba", cache_dir: Any = None):
        self.robot = robot
        self.backend = backend
        self.cache_dir = cache_dir
        if backend not in BACKENDS:
            raise ProblemsError(f"backend must be one of {', '.join(BACKENDS)}; got {backend!r}")
        self._modules: dict[str, Any] = {}
        # numba kernels, called on the arguments as given: their signature and length
        # checks refuse anything else (TypeError, ValueError), which then takes the
        # converting path; what a control loop passes (float64 vectors) skips it
        self._direct: dict[str, Callable[..., np.ndarray]] = {}
        # tau's and Y's also as attributes: one dictionary look-up less per call
        self._tau: Callable[..., np.ndarray] | None = None
        self._y: Callable[..., np.ndarray] | None = None
        self._shape = (robot.n,)

    def _module(self, name: str) -> Any:
        module = self._modules.get(name)
        if module is None:
            robot = self.robot
            regressor = name in ("Y", "Y_slotine_li")
            module = compile_program(
                lambda: robot.program(name),
                "kernel",
                key=f"{robot.content_hash}\x1f{name}",
                backend=self.backend,
                cache_dir=self.cache_dir,
                constants=(lambda: {"THETA": robot.base_parameters.values}) if regressor else None,
            )
            self._modules[name] = module
        return module

    def kernel(self, name: str) -> Callable[..., np.ndarray]:
        """The compiled function of program ``name`` (float64 vectors in, 2-D array out).

        The numba kernels take writable C-contiguous float64 vectors only (any
        other argument is a TypeError, a wrong length a ValueError); the
        methods of this class convert and check their arguments.

        Parameters
        ----------
        name
            A program name; see :meth:`Manipulator.program` for the names and
            their inputs.
        """
        kernel: Callable[..., np.ndarray] = self._module(name).kernel
        if self.backend == "numba":
            self._direct[name] = kernel
            self._tau = self._direct.get("tau")
            self._y = self._direct.get("Y")
        return kernel

    @cached_property
    def theta(self) -> np.ndarray:
        """Values of the base parameters (the ``theta`` with ``Y theta = tau``)."""
        return np.array(self._module("Y").THETA)

    def _vec(self, value: Any, what: str) -> np.ndarray:
        # fast path: a float64 vector as the kernels take it (this runs in control loops)
        if type(value) is np.ndarray and value.shape == self._shape and value.dtype is _F64:
            flags = value.flags
            if flags.c_contiguous and flags.writeable:
                return value
        arr = np.ascontiguousarray(value, dtype=np.float64)
        if arr.shape != (self.robot.n,):
            raise ProblemsError(
                f"{what} must be a vector of {self.robot.n} numbers; got shape {arr.shape}",
                where=self.robot.name,
            )
        return arr if arr.flags.writeable else arr.copy()  # numba types read-only apart

    def _call(self, name: str, args: tuple[Any, ...], whats: tuple[str, ...]) -> np.ndarray:
        kernel = self._direct.get(name)
        if kernel is not None:
            try:
                return kernel(*args)
            except (TypeError, ValueError):
                pass  # as in tau
        return self.kernel(name)(*(self._vec(a, w) for a, w in zip(args, whats, strict=True)))

    def tau(self, q: Any, qd: Any, qdd: Any) -> np.ndarray:
        """``M(q) qdd + C(q, qd) qd + g(q)``.

        Parameters
        ----------
        q
            Joint positions (n numbers).
        qd
            Joint velocities (n numbers).
        qdd
            Joint accelerations (n numbers).
        """
        kernel = self._tau
        if kernel is not None:
            try:
                # ravel: the same view of the n x 1 result as [:, 0], made 3x faster
                return kernel(q, qd, qdd).ravel()
            except (TypeError, ValueError):
                pass  # not three float64 vectors of length n: convert them or say why not
        out = self.kernel("tau")(self._vec(q, "q"), self._vec(qd, "qd"), self._vec(qdd, "qdd"))
        return out.ravel()

    def mass_matrix(self, q: Any) -> np.ndarray:
        """``M(q)``.

        Parameters
        ----------
        q
            Joint positions (n numbers).
        """
        return self._call("M", (q,), ("q",))

    def coriolis(self, q: Any, qd: Any) -> np.ndarray:
        """``C(q, qd) qd``.

        Parameters
        ----------
        q
            Joint positions (n numbers).
        qd
            Joint velocities (n numbers).
        """
        return self._call("Cqd", (q, qd), ("q", "qd")).ravel()

    def coriolis_matrix(self, q: Any, qd: Any) -> np.ndarray:
        """The Christoffel ``C(q, qd)``.

        Parameters
        ----------
        q
            Joint positions (n numbers).
        qd
            Joint velocities (n numbers).
        """
        return self._call("C", (q, qd), ("q", "qd"))

    def gravity(self, q: Any) -> np.ndarray:
        """``g(q)``.

        Parameters
        ----------
        q
            Joint positions (n numbers).
        """
        return self._call("g", (q,), ("q",)).ravel()

    def regressor(self, q: Any, qd: Any, qdd: Any) -> np.ndarray:
        """``Y(q, qd, qdd)`` over the base parameters (n x r).

        Parameters
        ----------
        q
            Joint positions (n numbers).
        qd
            Joint velocities (n numbers).
        qdd
            Joint accelerations (n numbers).
        """
        kernel = self._y
        if kernel is not None:
            try:
                return kernel(q, qd, qdd)
            except (TypeError, ValueError):
                pass  # as in tau
        return self.kernel("Y")(self._vec(q, "q"), self._vec(qd, "qd"), self._vec(qdd, "qdd"))

    def standard_regressor(self, q: Any, qd: Any, qdd: Any) -> np.ndarray:
        """``Y(q, qd, qdd)`` over the 10 n standard parameters.

        Parameters
        ----------
        q
            Joint positions (n numbers).
        qd
            Joint velocities (n numbers).
        qdd
            Joint accelerations (n numbers).
        """
        return self._call("Y_standard", (q, qd, qdd), ("q", "qd", "qdd"))

    def slotine_li_regressor(self, q: Any, qd: Any, qr_d: Any, qr_dd: Any) -> np.ndarray:
        """``Y(q, qd, qr', qr'')`` with ``Y theta = M qr'' + C(q, qd) qr' + g``.

        Parameters
        ----------
        q
            Joint positions (n numbers).
        qd
            Joint velocities (n numbers).
        qr_d
            Reference velocity qr' (n numbers).
        qr_dd
            Reference acceleration qr'' (n numbers).
        """
        return self._call("Y_slotine_li", (q, qd, qr_d, qr_dd), ("q", "qd", "qr'", "qr''"))

    def mass_matrix_derivative(self, q: Any, qd: Any) -> np.ndarray:
        """``Mdot = sum_k dM/dq_k qd_k`` (the symbolic time derivative, compiled).

        Parameters
        ----------
        q
            Joint positions (n numbers).
        qd
            Joint velocities (n numbers).
        """
        return self._call("Mdot", (q, qd), ("q", "qd"))
