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
contract that codegen compiles.
"""

from ._augmented_error import augmented_error as _augmented_error_method
from ._augmented_error import augmented_error_initial_state as augmented_error_initial_state
from ._design import Design as Design
from ._exact import exact as exact
from ._input_output import input_output as _input_output_method
from ._mrac import VARIANTS as VARIANTS
from ._mrac import mrac as _mrac_method
from ._nonadaptive import nonadaptive as nonadaptive
from ._options import OptionsError as OptionsError
from ._options import SynthesisError as SynthesisError
from ._pole_placement import pole_placement as _pole_placement_method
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
from ._robust import MODIFICATION_OPTIONS as MODIFICATION_OPTIONS
from ._robust import modify as modify
from ._robust import with_modifications as with_modifications

# every adaptive method takes the robust options projection=, sigma=, dead_zone=
# (docs/robust.md); the private modules keep the unwrapped functions
mrac = with_modifications(_mrac_method)
pole_placement = with_modifications(_pole_placement_method)
input_output = with_modifications(_input_output_method)
augmented_error = with_modifications(_augmented_error_method)

__all__ = [
    "MODIFICATION_OPTIONS",
    "TIME",
    "VARIANTS",
    "Design",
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
    "modify",
    "mrac",
    "nonadaptive",
    "pole_placement",
    "polynomial",
    "quintic",
    "sinusoid",
    "sum_of_sinusoids",
    "with_modifications",
]
