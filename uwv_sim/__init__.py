"""Plant simulator, reference trajectories, scenarios, metrics and the in-process runner."""

# Names are imported on first use (PEP 562), so that importing a light submodule (errors,
# validation, a params reader) does not load numpy kernels and numba it does not need.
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
__all__ = list(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    import importlib

    value = getattr(importlib.import_module(f'.{module}', __name__), name)
    globals()[name] = value
    return value
