"""Interoperation with python-control: a Design as ``NonlinearIOSystem`` objects and back.

See ``docs/interop.md``. python-control (the ``interop`` extra) is imported only when
a function here is called.
"""

from ._control import ControlSystems as ControlSystems
from ._control import InteropError as InteropError
from ._control import from_control as from_control
from ._control import to_control as to_control

__all__ = ["ControlSystems", "InteropError", "from_control", "to_control"]
