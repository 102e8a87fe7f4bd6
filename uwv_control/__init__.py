"""Depth and yaw (and optionally full 6-DOF) tracking controllers: BS, ABS, NLPD, ANLPD."""

# Names are imported on first use (uwv_dynamics._lazy).
from uwv_dynamics._lazy import lazy_exports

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
__getattr__, __all__ = lazy_exports(__name__, _EXPORTS)
