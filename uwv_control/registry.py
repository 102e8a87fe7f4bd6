"""The controller registry: one description per law, read by every part of uwv.

A description says what the rest of the system needs to know about a law without loading it
(no numba, no numpy here): its name, the class that implements it (``module:Class``, imported
only when a controller is built), whether it reads the observer's disturbance estimate, and
which observer gain set its runs use (Table 2 for BS/ABS, Table 4 for NLPD/ANLPD). The CLI,
the run supervisor, the nodes, the parameter schema, the in-process runner and the analysis
all read this table; nothing else lists the laws.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ['ControllerInfo', 'REGISTRY', 'CONTROLLERS', 'ADAPTIVE', 'PARTNER', 'info', 'observer_set_for']


class ControllerInfo(NamedTuple):
    name: str
    implementation: str  # 'module:Class'
    uses_disturbance: bool  # reads /uwv/disturbance_estimate (d_hat of the AGSTA-ESO)
    observer_set: str  # the observer gain group under ``observer:`` its runs use
    partner: str | None  # the non-adaptive law an adaptive one is compared with (or vice versa)
    equations: str  # where the paper defines it


REGISTRY: dict[str, ControllerInfo] = {
    c.name: c
    for c in (
        ControllerInfo('bs', 'uwv_control.controllers:Backstepping', False, 'abs', 'abs', 'Eq. (64)'),
        ControllerInfo('abs', 'uwv_control.controllers:Backstepping', True, 'abs', 'bs', 'Eqs. (49)-(50)'),
        ControllerInfo('nlpd', 'uwv_control.controllers:NonlinearPD', False, 'anlpd', 'anlpd', 'Eq. (80)'),
        ControllerInfo('anlpd', 'uwv_control.controllers:NonlinearPD', True, 'anlpd', 'nlpd',
                       'Eqs. (66)-(67), (70)-(71)'),
    )
}
CONTROLLERS: tuple[str, ...] = tuple(REGISTRY)
ADAPTIVE: tuple[str, ...] = tuple(n for n, c in REGISTRY.items() if c.uses_disturbance)
PARTNER: dict[str, str] = {n: c.partner for n, c in REGISTRY.items() if c.partner}


def info(name: str) -> ControllerInfo:
    """The description of a registered law; an unknown name is a ConfigError naming it."""
    try:
        return REGISTRY[name]
    except KeyError:
        from uwv_dynamics.errors import ConfigError

        raise ConfigError(f'controller: unknown controller {name!r}; '
                          f'expected one of {", ".join(CONTROLLERS)}') from None


def observer_set_for(controller: str) -> str:
    """Which observer gain set a run uses: Table 2 (abs) for BS/ABS, Table 4 for NLPD/ANLPD."""
    return info(controller).observer_set
