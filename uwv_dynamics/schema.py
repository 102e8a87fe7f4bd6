"""Parameters described once, in the dataclass that holds them.

A field made with :func:`param` carries the parameter's key in the params files, its kind,
unit, description, bounds and default. The same description

* validates a mapping from a params file (:func:`build`), with errors that name the key, and
* declares the ROS 2 parameter with its type and description (``uwv_ros.params``),

so a gain is never written twice, and a user's controller plugin declares its own gains the
way ours do::

    @dataclass(frozen=True)
    class PidGains:
        kp: np.ndarray = param('kp', 'floats', 'proportional gain', 'N/m, N m/rad', size=6, minimum=0.0,
                               default=[0.0] * 6)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from .errors import ConfigError
from .validation import as_bool, as_float, as_int, as_str, as_vector, check_keys

__all__ = ['Spec', 'param', 'specs', 'build', 'REQUIRED']

KINDS = ('float', 'int', 'bool', 'str', 'floats', 'strings')


class _Required:
    def __repr__(self) -> str:
        return 'REQUIRED'


REQUIRED = _Required()


@dataclasses.dataclass(frozen=True)
class Spec:
    """One parameter: ``key`` in the params files, ``kind`` (one of KINDS), text and bounds."""

    key: str
    kind: str
    doc: str
    unit: str = ''
    size: int | None = None  # for 'floats': the number of entries (None: any, at least one)
    minimum: float | None = None
    strict_min: bool = False
    maximum: float | None = None
    default: Any = REQUIRED

    @property
    def description(self) -> str:
        return f'{self.doc} [{self.unit}]' if self.unit else self.doc

    def read(self, value: Any, name: str) -> Any:
        """The validated value (ConfigError naming ``name`` otherwise)."""
        if self.kind == 'float':
            return as_float(value, name, minimum=self.minimum, maximum=self.maximum, strict_min=self.strict_min)
        if self.kind == 'int':
            return as_int(value, name, minimum=None if self.minimum is None else int(self.minimum))
        if self.kind == 'bool':
            return as_bool(value, name)
        if self.kind == 'str':
            return as_str(value, name)
        if self.kind == 'strings':
            if isinstance(value, str) or not isinstance(value, (list, tuple)) or not value:
                raise ConfigError(f'{name}: expected a non-empty list of strings, got {value!r}')
            return tuple(as_str(v, name) for v in value)
        v = as_vector(value, self.size, name, minimum=self.minimum, strict_min=self.strict_min)
        if self.maximum is not None and np.any(v > self.maximum):
            lo = '' if self.minimum is None else f'{self.minimum:g}, '
            raise ConfigError(f'{name}: expected every entry in [{lo}{self.maximum:g}], got {v.tolist()}')
        return v


def param(key: str, kind: str, doc: str, unit: str = '', *, size: int | None = None, minimum: float | None = None,
          strict_min: bool = False, maximum: float | None = None, default: Any = REQUIRED):
    """A dataclass field described by a :class:`Spec` (see the module docstring)."""
    if kind not in KINDS:
        raise ValueError(f'param {key}: kind must be one of {KINDS}, got {kind!r}')
    spec = Spec(key, kind, doc, unit, size, minimum, strict_min, maximum, default)
    meta = {'uwv': spec}
    if default is REQUIRED:
        return dataclasses.field(metadata=meta)
    if isinstance(default, (list, tuple)):
        frozen = tuple(default)
        factory = (lambda: np.array(frozen, dtype=float)) if kind == 'floats' else (lambda: frozen)
        return dataclasses.field(default_factory=factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def specs(cls) -> list[tuple[str, Spec]]:
    """(field name, Spec) of every described field of a dataclass, in field order."""
    return [(f.name, f.metadata['uwv']) for f in dataclasses.fields(cls) if 'uwv' in f.metadata]


def build(cls, d: Mapping[str, Any], where: str):
    """``cls(**validated values)`` from a mapping of keys; unknown or missing keys are errors."""
    table = specs(cls)
    required = tuple(s.key for _, s in table if s.default is REQUIRED)
    optional = tuple(s.key for _, s in table if s.default is not REQUIRED)
    check_keys(d, required, optional, where)
    kwargs = {}
    for name, s in table:
        if s.key in d:
            kwargs[name] = s.read(d[s.key], f'{where}.{s.key}' if where else s.key)
    return cls(**kwargs)
