"""Closed-loop simulation: continuous or sampled control, saturation, events, batches.

See ``docs/simulation.md``.
"""

from ._final import RunSummary as RunSummary
from ._interrupt import SimulationInterrupted as SimulationInterrupted
from ._noise import MeasurementNoise as MeasurementNoise
from ._options import DEFAULT_MEMORY_BUDGET as DEFAULT_MEMORY_BUDGET
from ._options import SimOptions as SimOptions
from ._options import SimulationError as SimulationError
from ._options import SimulationOptionsError as SimulationOptionsError
from ._options import StopEvent as StopEvent
from ._setup import MAX_GRID_POINTS as MAX_GRID_POINTS
from ._setup import MIN_SPAN as MIN_SPAN
from ._setup import output_grid as output_grid
from ._simulate import simulate as simulate
from ._simulate import simulate_batch as simulate_batch
from ._summary import batch_dataset as batch_dataset
from ._summary import batch_frame as batch_frame
from ._trajectory import Status as Status
from ._trajectory import Trajectory as Trajectory
from ._trajectory import TrajectoryError as TrajectoryError

__all__ = [
    "DEFAULT_MEMORY_BUDGET",
    "MAX_GRID_POINTS",
    "MIN_SPAN",
    "MeasurementNoise",
    "RunSummary",
    "SimOptions",
    "SimulationError",
    "SimulationInterrupted",
    "SimulationOptionsError",
    "Status",
    "StopEvent",
    "Trajectory",
    "TrajectoryError",
    "batch_dataset",
    "batch_frame",
    "output_grid",
    "simulate",
    "simulate_batch",
]
