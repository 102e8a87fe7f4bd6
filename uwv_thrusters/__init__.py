"""Thruster configuration matrix, bounded allocation and thruster dynamics."""

from .allocation import Allocator, ThrusterConfig, allocate_box_qp, configuration_matrix
from .thruster_model import ThrusterModel, thrust_lag_step, thrust_setpoint

__all__ = [
    'Allocator',
    'ThrusterConfig',
    'ThrusterModel',
    'allocate_box_qp',
    'configuration_matrix',
    'thrust_lag_step',
    'thrust_setpoint',
]
