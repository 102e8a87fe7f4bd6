"""AGSTA-ESO: adaptive generalized super-twisting extended state observer (paper Sec. 3.1)."""

from .agsta_eso import AgstaEso, EsoGains, GstaEso, ObserverGains, ObserverOutput, eso_integrate

__all__ = ['AgstaEso', 'EsoGains', 'GstaEso', 'ObserverGains', 'ObserverOutput', 'eso_integrate']
