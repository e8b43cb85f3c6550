"""Analysis of simulated runs: tracking metrics and the Lyapunov-decrease check.

Definitions of every number are in ``docs/metrics.md``. Also: a starting adaptation gain
from a nominal run (:func:`gain_guidance`, rule in ``docs/synthesis.md``), trim points for
an output value and linear models of the plant or the closed loop at them (:func:`trim`,
:func:`linearize`), and the combined stability robustness of §7.4.
"""

from ._extra import derived_signal as derived_signal
from ._extra import extra_metrics as extra_metrics
from ._gain_guidance import ADAPTATION_TIME_FACTOR as ADAPTATION_TIME_FACTOR
from ._gain_guidance import GainGuidance as GainGuidance
from ._gain_guidance import gain_guidance as gain_guidance

# combined stability robustness, §7.4 (docs/robustness.md)
from ._linearize import LinearizedLoop as LinearizedLoop
from ._linearize import linearize_closed_loop as linearize_closed_loop
from ._lyapunov import MIN_SAMPLES as MIN_SAMPLES
from ._lyapunov import SLACK_FACTOR as SLACK_FACTOR
from ._lyapunov import LyapunovCheck as LyapunovCheck
from ._lyapunov import lyapunov_check as lyapunov_check
from ._metrics import Metrics as Metrics
from ._metrics import metrics as metrics
from ._robustness import CombinedRobustness as CombinedRobustness
from ._robustness import combined_robustness as combined_robustness
from ._robustness import slow_fast_matrix as slow_fast_matrix
from ._robustness_cases import ROBUSTNESS_CASES as ROBUSTNESS_CASES
from ._robustness_cases import robustness_loop as robustness_loop
from ._robustness_critical import CriticalMu as CriticalMu
from ._robustness_critical import critical_mu as critical_mu
from ._singular_perturbation import SingularPerturbationBound as SingularPerturbationBound
from ._singular_perturbation import singular_perturbation_bound as singular_perturbation_bound
from ._stability_radius import patel_toda_bound as patel_toda_bound
from ._stability_radius import stability_radius as stability_radius

# equilibria for an output value and linear models at them
from ._trim import TRIM_ATOL as TRIM_ATOL
from ._trim import LinearModel as LinearModel
from ._trim import TrimPoint as TrimPoint
from ._trim import linearize as linearize
from ._trim import trim as trim

__all__ = [
    "ADAPTATION_TIME_FACTOR",
    "MIN_SAMPLES",
    "ROBUSTNESS_CASES",
    "SLACK_FACTOR",
    "TRIM_ATOL",
    "CombinedRobustness",
    "CriticalMu",
    "GainGuidance",
    "LinearModel",
    "LinearizedLoop",
    "LyapunovCheck",
    "Metrics",
    "SingularPerturbationBound",
    "TrimPoint",
    "combined_robustness",
    "critical_mu",
    "derived_signal",
    "extra_metrics",
    "gain_guidance",
    "linearize",
    "linearize_closed_loop",
    "lyapunov_check",
    "metrics",
    "patel_toda_bound",
    "robustness_loop",
    "singular_perturbation_bound",
    "slow_fast_matrix",
    "stability_radius",
    "trim",
]
