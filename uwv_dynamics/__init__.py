"""6-DOF Fossen model of a marine craft in NED/FRD (paper Eqs. 1-3 and 9)."""

# Names are imported on first use (PEP 562), so that importing a light submodule (errors,
# validation, a params reader) does not load numpy kernels and numba it does not need.
_EXPORTS = {
    'ConfigError': 'errors',
    'DimensionError': 'errors',
    'SingularityError': 'errors',
    'UWVError': 'errors',
    'make_rk4': 'integrators',
    'J': 'kinematics',
    'J_dot': 'kinematics',
    'J_inv': 'kinematics',
    'rotation_zyx': 'kinematics',
    'skew': 'kinematics',
    't_zyx': 'kinematics',
    'wrap_angle': 'kinematics',
    'ModelArrays': 'model',
    'VehicleParams': 'model',
    'body_acceleration': 'model',
    'coriolis': 'model',
    'damping': 'model',
    'earth_fixed_form': 'model',
    'kinetic_energy': 'model',
    'regular_form': 'model',
    'restoring': 'model',
    'state_derivative': 'model',
    'load_params_file': 'paramfile',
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
