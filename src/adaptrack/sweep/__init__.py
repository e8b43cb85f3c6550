"""Sweeps: stability regions by bisection, grids and Monte Carlo, locally or on Dask.

A scenario file's ``[sweep]`` table (``docs/sweeps.md``) says what is varied and
what counts as a failed run; :func:`run_sweep` runs it in tasks of many runs (each
one ``simulate_batch`` call), writes one Parquet part file per finished task and
resumes an interrupted sweep without recomputing or duplicating anything.
"""

from ._engine import SweepResult as SweepResult
from ._engine import load_job as load_job
from ._engine import run_sweep as run_sweep
from ._spec import Axis as Axis
from ._spec import Bisection as Bisection
from ._spec import Criterion as Criterion
from ._spec import RandomAxis as RandomAxis
from ._spec import SweepSpec as SweepSpec
from ._spec import parse_sweep as parse_sweep
from ._store import SweepError as SweepError
from ._store import read_rows as read_rows

__all__ = [
    "Axis",
    "Bisection",
    "Criterion",
    "RandomAxis",
    "SweepError",
    "SweepResult",
    "SweepSpec",
    "load_job",
    "parse_sweep",
    "read_rows",
    "run_sweep",
]
