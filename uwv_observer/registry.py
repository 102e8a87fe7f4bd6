"""The observer registry: which disturbance observer a run uses (the ``observer`` parameter).

``agsta_eso`` (the default) is the paper's AGSTA-ESO. Wherever an observer is named
(``uwv-batch --observer``, ``run_scenario.sh --observer``, the ``observer`` parameter of the
observer node), ``module:Class`` names a subclass of ``uwv_observer.base.Observer``
importable from ``PYTHONPATH``, and an installed package can register a short name in the
entry-point group ``uwv.observers``. No numba or numpy is imported here until a class is.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ['DEFAULT', 'OBSERVERS', 'ENTRY_POINTS', 'PAPER_SETS', 'observer_class', 'make_observer']

DEFAULT = 'agsta_eso'
OBSERVERS: dict[str, str] = {DEFAULT: 'uwv_observer.agsta_eso:AgstaEso'}
ENTRY_POINTS = 'uwv.observers'
PAPER_SETS = ('abs', 'anlpd')  # the AGSTA-ESO's gain groups: Tables 2 and 4


def observer_class(spec: str):
    """The class of ``agsta_eso``, an entry-point name or ``module:Class``; an unknown or wrong
    one is a ConfigError naming the parameter."""
    from uwv_dynamics.errors import ConfigError
    from uwv_dynamics.plugins import entry_point, load_class

    from .base import Observer

    target = OBSERVERS.get(spec) or entry_point(ENTRY_POINTS, spec) or spec
    cls = load_class('observer', spec, target, Observer,
                     f'observer: unknown observer {spec!r}; expected {", ".join(OBSERVERS)}, a name '
                     f'registered in the {ENTRY_POINTS!r} entry points, or module:Class')
    if not cls.NAME or cls.NAME in PAPER_SETS:
        raise ConfigError(f'observer: {target} needs a NAME (the key of its gains under observer:), '
                          f'not one of {", ".join(PAPER_SETS)}')
    return cls


def gains_group(spec: str, controller: str) -> str:
    """The key under ``observer:`` of the run's gains: the controller's Table (``abs`` or
    ``anlpd``) for the AGSTA-ESO, however it is named; a plugin's ``NAME``."""
    cls = observer_class(spec)
    if cls.NAME == DEFAULT:
        from uwv_control.registry import observer_set_for

        return observer_set_for(controller)
    return cls.NAME


def read_gains(cls, values: Mapping[str, Any], where: str):
    """The validated gains of observer class ``cls`` from their group's values."""
    if cls.NAME == DEFAULT:
        return cls.Gains.from_mapping(values, where)
    from uwv_dynamics.schema import build

    return build(cls.Gains, values, where)


def make_observer(spec: str, group: Mapping[str, Any], controller: str, model):
    """Build the observer ``spec`` from the ``observer`` group of the params files (the
    AGSTA-ESO's two tables and any plugin's group; only the one the run uses is read): the
    AGSTA-ESO, however it is named, takes the controller's Table (``abs`` or ``anlpd``), a
    plugin its ``observer.<NAME>``."""
    from uwv_dynamics.validation import check_keys, sub_mapping

    cls = observer_class(spec)
    name = gains_group(spec, controller)
    check_keys(group, PAPER_SETS, () if cls.NAME == DEFAULT else (cls.NAME,), 'observer')
    return cls(read_gains(cls, sub_mapping(group, name, 'observer'), f'observer.{name}'), model)
