"""The controller registry: one description per law, read by every part of uwv.

A description says what the rest of the system needs to know about a law without loading it
(no numba, no numpy here): its name, the class that implements it (``module:Class``, imported
only when a controller is built), whether it reads the observer's disturbance estimate, and
which observer gain set its runs use (Table 2 for BS/ABS, Table 4 for NLPD/ANLPD). The CLI,
the run supervisor, the nodes, the parameter schema, the in-process runner and the analysis
all read this table; nothing else lists the laws.

Plugins: wherever a controller is named (``uwv-batch``, ``run_scenario.sh``, the
``controller`` parameter of the nodes), ``module:Class`` names a subclass of
``uwv_control.controllers.Controller`` importable from ``PYTHONPATH``, and an installed
package can register a short name in the entry-point group ``uwv.controllers``
(``pid = "my_package.pid:PidController"`` under ``[project.entry-points."uwv.controllers"]``).
The class says the rest itself (``NAME``, ``Gains``, ``USES_DISTURBANCE``, ``OBSERVER_SET``).
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ['ControllerInfo', 'REGISTRY', 'CONTROLLERS', 'ADAPTIVE', 'PARTNER', 'ENTRY_POINTS', 'info',
           'controller_class', 'observer_set_for', 'label']

ENTRY_POINTS = 'uwv.controllers'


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
        ControllerInfo('abs', 'uwv_control.controllers:AdaptiveBackstepping', True, 'abs', 'bs', 'Eqs. (49)-(50)'),
        ControllerInfo('nlpd', 'uwv_control.controllers:NonlinearPD', False, 'anlpd', 'anlpd', 'Eq. (80)'),
        ControllerInfo('anlpd', 'uwv_control.controllers:AdaptiveNonlinearPD', True, 'anlpd', 'nlpd',
                       'Eqs. (66)-(67), (70)-(71)'),
    )
}
CONTROLLERS: tuple[str, ...] = tuple(REGISTRY)
ADAPTIVE: tuple[str, ...] = tuple(n for n, c in REGISTRY.items() if c.uses_disturbance)
PARTNER: dict[str, str] = {n: c.partner for n, c in REGISTRY.items() if c.partner}


def _unknown(spec: str):
    from uwv_dynamics.errors import ConfigError

    return ConfigError(f'controller: unknown controller {spec!r}; expected one of {", ".join(CONTROLLERS)}, '
                       f'a name registered in the {ENTRY_POINTS!r} entry points, or module:Class')


def _entry_point(spec: str) -> str | None:
    from uwv_dynamics.plugins import entry_point

    return entry_point(ENTRY_POINTS, spec)


def controller_class(spec: str):
    """The class of a registered name, an entry-point name or ``module:Class``."""
    from uwv_dynamics.errors import ConfigError
    from uwv_dynamics.plugins import load_class

    from .controllers import Controller

    target = REGISTRY[spec].implementation if spec in REGISTRY else _entry_point(spec) or spec
    cls = load_class('controller', spec, target, Controller, str(_unknown(spec)))
    if not cls.NAME:
        raise ConfigError(f'controller: {target} has no NAME (the key of its gains under controller:)')
    return cls


def info(spec: str) -> ControllerInfo:
    """The description of a law: a registered one from the table (nothing imported), a
    plugin from its class. An unknown name is a ConfigError naming the parameter."""
    if spec in REGISTRY:
        return REGISTRY[spec]
    cls = controller_class(spec)
    doc = (cls.__doc__ or '').strip().splitlines()
    return ControllerInfo(cls.NAME, spec, bool(cls.USES_DISTURBANCE), cls.OBSERVER_SET, None, doc[0] if doc else '')


def observer_set_for(controller: str) -> str:
    """Which observer gain set a run uses: Table 2 (abs) for BS/ABS, Table 4 for NLPD/ANLPD."""
    return info(controller).observer_set


def label(spec: str) -> str:
    """A file-name-safe label of a controller (``my_pid:PidController`` -> ``my_pid.PidController``)."""
    return spec.replace(':', '.').replace('/', '_')
