"""Reports: the plant analysis (Markdown), run reports, comparisons and the reproduction.

matplotlib is imported lazily, only when figures are drawn, with the Agg canvas.
"""

from ._compare import comparison_figures as comparison_figures
from ._compare import write_comparison as write_comparison
from ._plants import analyze_bundled as analyze_bundled
from ._plants import plants_report as plants_report
from ._plants import write_plants_report as write_plants_report
from ._reproduce import reproduce as reproduce
from ._reproduce import write_run_report as write_run_report
from ._robustness_figure import robustness_figure as robustness_figure

__all__ = [
    "analyze_bundled",
    "comparison_figures",
    "plants_report",
    "reproduce",
    "robustness_figure",
    "write_comparison",
    "write_plants_report",
    "write_run_report",
]
