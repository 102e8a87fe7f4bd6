"""Plant simulator, reference trajectories, scenarios, metrics and the in-process runner."""

from .metrics import integral_abs, rmse, tracking_metrics
from .plant import Plant, SensorNoise
from .runner import SimResult, SimulationError, run, run_case
from .scenarios import Case, Scenario, load_case
from .trajectory import Trajectory, Waypoints

__all__ = [
    'integral_abs',
    'rmse',
    'tracking_metrics',
    'Plant',
    'SensorNoise',
    'SimResult',
    'SimulationError',
    'run',
    'run_case',
    'Case',
    'Scenario',
    'load_case',
    'Trajectory',
    'Waypoints',
]
