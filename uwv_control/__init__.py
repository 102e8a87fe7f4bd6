"""Depth and yaw (and optionally full 6-DOF) tracking controllers: BS, ABS, NLPD, ANLPD."""

# Names are imported on first use (PEP 562), so that importing a light submodule (errors,
# validation, a params reader) does not load numpy kernels and numba it does not need.
_EXPORTS = {
    'CONTROLLERS': 'registry',
    'REGISTRY': 'registry',
    'DOF_NAMES': 'controllers',
    'Backstepping': 'controllers',
    'ControlOutput': 'controllers',
    'Controller': 'controllers',
    'NonlinearPD': 'controllers',
    'dof_mask': 'controllers',
    'make_controller': 'controllers',
    'backstepping_law': 'laws',
    'nlpd_gain': 'laws',
    'nonlinear_pd_law': 'laws',
    'tracking_error': 'laws',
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
