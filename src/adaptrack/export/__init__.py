"""Controller code export: a Design as a C99 header and source, or as one NumPy module.

See ``docs/export.md``; the command line is ``adaptrack export``.
"""

from ._controller import LANGUAGES as LANGUAGES
from ._controller import ExportedController as ExportedController
from ._controller import export_controller as export_controller
from ._languages import METHODS as METHODS
from ._lower import ExportError as ExportError

__all__ = ["LANGUAGES", "METHODS", "ExportError", "ExportedController", "export_controller"]
