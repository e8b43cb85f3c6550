"""Controller synthesis: one function ``Plant, options -> Design`` per method (Ch. 3).

- :func:`exact`: exact feedback linearization with the true parameters (3.3.3).
- :func:`nonadaptive`: certainty equivalence with fixed estimates (3.3.11).
- :func:`mrac`: Algorithm I, state-space MRAC (Theorems 3.4.1/3.4.2, 3.6.1, 3.7.1).
- :func:`input_output`: Algorithm III, input-output adaptive control with zero dynamics (Ch. 5).
- :func:`pole_placement`: Algorithm II, adaptive pole placement (§4.2, Theorem 4.2.1).
- :func:`augmented_error`: Algorithm IV, augmented-error adaptive control (§4.3).
- :func:`modify`: projection, sigma-modification and dead zone for any adaptive Design;
  every adaptive method above takes them as the options ``projection=``, ``sigma=``,
  ``dead_zone=`` (docs/robust.md).

Gains follow one convention (:func:`companion_gains`); desired outputs come
from a :class:`Reference`. Every method returns a :class:`Design`, the
contract that codegen compiles. Which theorem a method implements, where it has
several, is its option ``variant=`` (``mrac``: ``VARIANTS``; ``input_output``:
``"A"``/``"B"``).

The registry (:func:`method`, :func:`methods`, :func:`register_method`) holds one
:class:`Method` record per method: factory, options, adaptive or not, the estimate
option, the adaptation metric, run-dependent initial state and derived signals.
Scenarios, ``adaptrack run`` and ``adaptrack compare`` read it, so a new method is
one module and one :func:`register_method` call.
"""

from ._augmented_error import augmented_error_initial_state as augmented_error_initial_state
from ._design import Adaptation as Adaptation
from ._design import Design as Design
from ._methods import augmented_error as augmented_error
from ._methods import exact as exact
from ._methods import input_output as input_output
from ._methods import mrac as mrac
from ._methods import nonadaptive as nonadaptive
from ._methods import pole_placement as pole_placement
from ._mrac import VARIANTS as VARIANTS
from ._options import OptionsError as OptionsError
from ._options import SynthesisError as SynthesisError
from ._reference import TIME as TIME
from ._reference import Reference as Reference
from ._reference import callable_reference as callable_reference
from ._reference import constant as constant
from ._reference import expression as expression
from ._reference import polynomial as polynomial
from ._reference import quintic as quintic
from ._reference import sinusoid as sinusoid
from ._reference import sum_of_sinusoids as sum_of_sinusoids
from ._reference_model import companion_gains as companion_gains
from ._reference_model import companion_matrix as companion_matrix
from ._reference_model import lyapunov_solution as lyapunov_solution
from ._registry import OPTION_KINDS as OPTION_KINDS
from ._registry import Method as Method
from ._registry import MethodOption as MethodOption
from ._registry import method as method
from ._registry import methods as methods
from ._registry import register_method as register_method
from ._robust import MODIFICATION_OPTIONS as MODIFICATION_OPTIONS
from ._robust import modify as modify
from ._robust import with_modifications as with_modifications

__all__ = [
    "MODIFICATION_OPTIONS",
    "OPTION_KINDS",
    "TIME",
    "VARIANTS",
    "Adaptation",
    "Design",
    "Method",
    "MethodOption",
    "OptionsError",
    "Reference",
    "SynthesisError",
    "augmented_error",
    "augmented_error_initial_state",
    "callable_reference",
    "companion_gains",
    "companion_matrix",
    "constant",
    "exact",
    "expression",
    "input_output",
    "lyapunov_solution",
    "method",
    "methods",
    "modify",
    "mrac",
    "nonadaptive",
    "pole_placement",
    "polynomial",
    "quintic",
    "register_method",
    "sinusoid",
    "sum_of_sinusoids",
    "with_modifications",
]
