"""Thruster configuration matrix, bounded allocation and thruster dynamics."""

# Names are imported on first use (uwv_dynamics._lazy).
from uwv_dynamics._lazy import lazy_exports

_EXPORTS = {
    'Allocator': 'allocation',
    'ThrusterConfig': 'allocation',
    'allocate_box_qp': 'allocation',
    'configuration_matrix': 'allocation',
    'thrust_lag_step': 'thruster_model',
    'thrust_setpoint': 'thruster_model',
}
__getattr__, __all__ = lazy_exports(__name__, _EXPORTS)
