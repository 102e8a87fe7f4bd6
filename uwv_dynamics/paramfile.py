"""Reading ROS 2 params files without ROS.

A file under ``params/`` is a valid ROS 2 params file: top-level keys are node names (or the
wildcard ``/**``), each holding ``ros__parameters``. :func:`load_params_file` merges the
``ros__parameters`` of every section (wildcard first, then named nodes, in file order) into
one nested mapping, which the dataclasses of the core validate.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError

__all__ = ['flatten', 'load_params_file', 'merge', 'nest', 'safe_load', 'show_value']

# libyaml's parser when PyYAML has it (the wheels do): the same documents as yaml.safe_load,
# about 9x faster (the ten params files: 90 ms -> 10 ms; test_params checks they agree). Every
# node, the run's supervisor and each Dask worker read these files at start.


class _Loader(getattr(yaml, 'CSafeLoader', yaml.SafeLoader)):
    """The safe loader, with YAML 1.2's numbers in exponent form (1e-9, 1.0e5) read as floats,
    as rcl's parser reads them for the nodes (strtod): PyYAML's YAML 1.1 rule wants a point and
    a signed exponent, and read them as strings, so a value the nodes took was refused in process."""


_Loader.add_implicit_resolver('tag:yaml.org,2002:float',
                              re.compile(r'^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$'),
                              list('-+0123456789.'))
_LOADER = _Loader


def safe_load(text: str) -> Any:
    """``yaml.safe_load``, with libyaml's parser when there is one."""
    return yaml.load(text, Loader=_LOADER)  # noqa: S506 - a safe loader


def flatten(doc: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    """Nested groups as flat ``a.b.c: value`` entries (the inverse of :func:`nest`)."""
    out: dict[str, Any] = {}
    for k, v in doc.items():
        if isinstance(v, Mapping):
            out.update(flatten(v, f'{prefix}{k}.'))
        else:
            out[f'{prefix}{k}'] = v
    return out


def show_value(value: Any) -> str:
    """A parameter value as a params file or ``param.sh set`` takes it: ``[1, 2.5, 16.34]``
    (floats in their shortest form, %g)."""
    if isinstance(value, float):
        return f'{value:g}'
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        return '[' + ', '.join(show_value(v) for v in value) + ']'
    return str(value)


def merge(base: dict[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    """Recursive dict merge; values of ``extra`` win."""
    out = dict(base)
    for k, v in extra.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = merge(dict(out[k]), v)
        else:
            out[k] = v
    return out


def nest(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Dotted keys to nested dicts: {'a.b': 1} -> {'a': {'b': 1}} (a ROS parameter name to the
    groups of a params file)."""
    out: dict[str, Any] = {}
    for key, value in flat.items():
        d = out
        parts = key.split('.')
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = value
    return out


def load_params_file(path: str | Path) -> dict[str, Any]:
    """The merged ``ros__parameters`` of a ROS 2 params file, as nested dicts."""
    p = Path(path)
    try:
        doc = safe_load(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f'{p}: params file not found') from None
    except yaml.YAMLError as exc:
        raise ConfigError(f'{p}: not valid YAML ({exc})') from None
    if not isinstance(doc, Mapping) or not doc:
        raise ConfigError(f'{p}: expected a ROS 2 params file (node name -> ros__parameters)')
    sections = sorted(doc.items(), key=lambda kv: kv[0] != '/**')
    out: dict[str, Any] = {}
    for node, body in sections:
        if not isinstance(body, Mapping) or set(body) != {'ros__parameters'}:
            raise ConfigError(f'{p}: section {node!r} must hold exactly one key, ros__parameters')
        params = body['ros__parameters']
        if not isinstance(params, Mapping):
            raise ConfigError(f'{p}: {node}.ros__parameters must be a mapping')
        out = merge(out, params)
    return out
