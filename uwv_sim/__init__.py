"""Plant simulator, reference trajectories, scenarios, metrics and the in-process runner."""

# Names are imported on first use (uwv_dynamics._lazy).
from uwv_dynamics._lazy import lazy_exports

_EXPORTS = {
    'Plant': 'plant',
    'SensorNoise': 'plant',
    'SimResult': 'runner',
    'SimulationError': 'runner',
    'run': 'runner',
    'run_case': 'runner',
    'Case': 'scenarios',
    'Scenario': 'scenarios',
    'load_case': 'scenarios',
    'Trajectory': 'trajectory',
    'Waypoints': 'trajectory',
}
__getattr__, __all__ = lazy_exports(__name__, _EXPORTS)
