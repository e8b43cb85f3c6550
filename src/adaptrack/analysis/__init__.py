"""Analysis of simulated runs: tracking metrics and the Lyapunov-decrease check.

Definitions of every number are in ``docs/metrics.md``.
"""

from ._extra import derived_signal as derived_signal
from ._extra import extra_metrics as extra_metrics
from ._lyapunov import MIN_SAMPLES as MIN_SAMPLES
from ._lyapunov import SLACK_FACTOR as SLACK_FACTOR
from ._lyapunov import LyapunovCheck as LyapunovCheck
from ._lyapunov import lyapunov_check as lyapunov_check
from ._metrics import Metrics as Metrics
from ._metrics import metrics as metrics

__all__ = [
    "MIN_SAMPLES",
    "SLACK_FACTOR",
    "LyapunovCheck",
    "Metrics",
    "derived_signal",
    "extra_metrics",
    "lyapunov_check",
    "metrics",
]
