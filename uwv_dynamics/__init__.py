"""6-DOF Fossen model of a marine craft in NED/FRD (paper Eqs. 1-3 and 9)."""

# Names are imported on first use (uwv_dynamics._lazy).
from ._lazy import lazy_exports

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
__getattr__, __all__ = lazy_exports(__name__, _EXPORTS)
