"""Differential geometry of control-affine plants (thesis §2.3, Ch. 3 and 5).

Pure functions on SymPy objects plus :func:`analyze`, which runs them all on a
:class:`~adaptrack.model.Plant` and returns an :class:`Analysis`.
"""

from ._analysis import Analysis as Analysis
from ._analysis import analyze as analyze
from ._distribution import Involutivity as Involutivity
from ._distribution import distribution_rank as distribution_rank
from ._distribution import involutivity as involutivity
from ._lie import ad as ad
from ._lie import dual_product as dual_product
from ._lie import gradient as gradient
from ._lie import lie_bracket as lie_bracket
from ._lie import lie_derivative as lie_derivative
from ._lie import lie_derivatives as lie_derivatives
from ._linearizability import DistributionCheck as DistributionCheck
from ._linearizability import Linearizability as Linearizability
from ._linearizability import feedback_linearizability as feedback_linearizability
from ._normal_form import NormalForm as NormalForm
from ._normal_form import normal_form as normal_form
from ._numeric import generic_rank as generic_rank
from ._numeric import is_generically_zero as is_generically_zero
from ._numeric import rank_at as rank_at
from ._relative_degree import RelativeDegree as RelativeDegree
from ._relative_degree import relative_degree as relative_degree
from ._singular import SingularSet as SingularSet
from ._singular import singular_set as singular_set
from ._structure import StructureCheck as StructureCheck
from ._structure import extended_matching as extended_matching
from ._structure import pure_feedback as pure_feedback
from ._transform import LinearizingTransformation as LinearizingTransformation
from ._transform import linearizing_transformation as linearizing_transformation

__all__ = [
    "Analysis",
    "DistributionCheck",
    "Involutivity",
    "Linearizability",
    "LinearizingTransformation",
    "NormalForm",
    "RelativeDegree",
    "SingularSet",
    "StructureCheck",
    "ad",
    "analyze",
    "distribution_rank",
    "dual_product",
    "extended_matching",
    "feedback_linearizability",
    "generic_rank",
    "gradient",
    "involutivity",
    "is_generically_zero",
    "lie_bracket",
    "lie_derivative",
    "lie_derivatives",
    "normal_form",
    "pure_feedback",
    "rank_at",
    "relative_degree",
    "singular_set",
]
