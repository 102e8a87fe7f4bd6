"""AGSTA-ESO: adaptive generalized super-twisting extended state observer (paper Sec. 3.1)."""

# Names are imported on first use (PEP 562), so that importing a light submodule (errors,
# validation, a params reader) does not load numpy kernels and numba it does not need.
_EXPORTS = {
    'AgstaEso': 'agsta_eso',
    'EsoGains': 'agsta_eso',
    'GstaEso': 'agsta_eso',
    'ObserverGains': 'agsta_eso',
    'ObserverOutput': 'agsta_eso',
    'eso_integrate': 'agsta_eso',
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
