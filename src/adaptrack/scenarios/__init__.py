"""Scenarios: the thesis's simulation examples as runnable, checkable files.

A scenario file (TOML, ``docs/scenarios.md``) names a plant, a reference,
simulation settings, one or more designs and the thesis's claims with a
machine-checkable check each. :func:`run_scenario` simulates every design,
measures the runs and decides every claim from the numbers.

>>> from adaptrack.scenarios import bundled_scenarios, load_scenario
>>> names = bundled_scenarios()
>>> names[:3]
['ex3_8_1', 'ex3_8_1_long', 'ex4_2_4']
>>> load_scenario("ex6_3_1").claims[0].role
<Role.THESIS: 'thesis'>
"""

from ._checks import evaluate_claim as evaluate_claim
from ._claims import ClaimSpec as ClaimSpec
from ._claims import ClaimVerdict as ClaimVerdict
from ._claims import Role as Role
from ._claims import Unfinished as Unfinished
from ._claims import Verdict as Verdict
from ._compare import COLUMNS as COLUMNS
from ._compare import Comparison as Comparison
from ._compare import compare as compare
from ._config import FIGURE_NAMES as FIGURE_NAMES
from ._config import Scenario as Scenario
from ._config import bundled_scenarios as bundled_scenarios
from ._config import load_scenario as load_scenario
from ._config import parse_scenario as parse_scenario
from ._designs import DesignSpec as DesignSpec
from ._kind import ScenarioKind as ScenarioKind
from ._output import write_results as write_results
from ._run import TAIL_FRACTION as TAIL_FRACTION
from ._run import RunResult as RunResult
from ._run import ScenarioResult as ScenarioResult
from ._run import SensitivityPoint as SensitivityPoint
from ._run import run_scenario as run_scenario
from ._schema import ScenarioError as ScenarioError

__all__ = [
    "COLUMNS",
    "FIGURE_NAMES",
    "TAIL_FRACTION",
    "ClaimSpec",
    "ClaimVerdict",
    "Comparison",
    "DesignSpec",
    "Role",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "ScenarioKind",
    "ScenarioResult",
    "SensitivityPoint",
    "Unfinished",
    "Verdict",
    "bundled_scenarios",
    "compare",
    "evaluate_claim",
    "load_scenario",
    "parse_scenario",
    "run_scenario",
    "write_results",
]
