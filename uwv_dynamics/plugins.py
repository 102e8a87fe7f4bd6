"""Plugin classes named in a parameter (the controller, the observer): one loader for both.

A plugin is ``module:Class`` importable from ``PYTHONPATH``, or a short name an installed
package registers in an entry-point group (``uwv.controllers``, ``uwv.observers``). Nothing is
imported here until a class is loaded, so the registries stay light.
"""

from __future__ import annotations

__all__ = ['entry_point', 'load_class']


def entry_point(group: str, name: str) -> str | None:
    """The ``module:Class`` an installed package registered as ``name`` in ``group``, or None."""
    from importlib.metadata import entry_points

    for ep in entry_points(group=group):
        if ep.name == name:
            return ep.value
    return None


def load_class(param: str, spec: str, target: str, base: type, unknown: str):
    """The class ``target`` (``module:Class``) names, a subclass of ``base``; every failure is a
    ConfigError naming ``param`` (``unknown``: the message for a target that is no
    ``module:Class`` at all)."""
    import importlib

    from .errors import ConfigError

    module, sep, attr = target.partition(':')
    if not sep or not module or not attr:
        raise ConfigError(unknown)
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise ConfigError(f'{param}: cannot import {module!r} for {spec!r} ({exc}); is it on PYTHONPATH?') from None
    cls = getattr(mod, attr, None)
    if not (isinstance(cls, type) and issubclass(cls, base)):
        raise ConfigError(f'{param}: {target!r} is not a subclass of {base.__module__}.{base.__qualname__}')
    return cls
