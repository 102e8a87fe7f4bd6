"""AGSTA-ESO: adaptive generalized super-twisting extended state observer (paper Sec. 3.1), and the
interface any disturbance observer plugs in by (``base``, ``registry``)."""

# Names are imported on first use (uwv_dynamics._lazy).
from uwv_dynamics._lazy import lazy_exports

_EXPORTS = {
    'AgstaEso': 'agsta_eso',
    'EsoGains': 'agsta_eso',
    'GstaEso': 'agsta_eso',
    'ObserverGains': 'agsta_eso',
    'ObserverOutput': 'base',
    'Observer': 'base',
    'eso_integrate': 'agsta_eso',
}
__getattr__, __all__ = lazy_exports(__name__, _EXPORTS)
