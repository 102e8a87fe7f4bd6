"""Thruster configuration matrix, bounded allocation and thruster dynamics."""

# Names are imported on first use (PEP 562), so that importing a light submodule (errors,
# validation, a params reader) does not load numpy kernels and numba it does not need.
_EXPORTS = {
    'Allocator': 'allocation',
    'ThrusterConfig': 'allocation',
    'allocate_box_qp': 'allocation',
    'configuration_matrix': 'allocation',
    'thrust_lag_step': 'thruster_model',
    'thrust_setpoint': 'thruster_model',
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
