"""Output contracts that several tests check (the documents are their source).

``METRIC_KEYS``: the keys of every run record in ``metrics.json`` (docs/metrics.md).
"""

METRIC_KEYS = {
    "label",
    "design",
    "status",
    "status_reason",
    "complete",
    "t_stop",
    "rms_e1",
    "rms_e1_tail",
    "max_abs_e1_tail",
    "control_effort",
    "final_phat",
    "true_p",
    "lyapunov_checked",
    "lyapunov_max_increase",
    "lyapunov_ok",
}
