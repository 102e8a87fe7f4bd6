"""6-DOF Fossen model of a marine craft in NED/FRD (paper Eqs. 1-3 and 9)."""

from .errors import ConfigError, DimensionError, SingularityError, UWVError
from .integrators import make_rk4, rk4_step
from .kinematics import J, J_dot, J_inv, rotation_zyx, skew, t_zyx, wrap_angle
from .model import (
    ModelArrays,
    VehicleParams,
    body_acceleration,
    coriolis,
    damping,
    earth_fixed_form,
    kinetic_energy,
    regular_form,
    restoring,
    state_derivative,
)
from .paramfile import load_params_file

__all__ = [
    'ConfigError',
    'DimensionError',
    'SingularityError',
    'UWVError',
    'make_rk4',
    'rk4_step',
    'J',
    'J_dot',
    'J_inv',
    'rotation_zyx',
    'skew',
    't_zyx',
    'wrap_angle',
    'ModelArrays',
    'VehicleParams',
    'body_acceleration',
    'coriolis',
    'damping',
    'earth_fixed_form',
    'kinetic_energy',
    'regular_form',
    'restoring',
    'state_derivative',
    'load_params_file',
]
