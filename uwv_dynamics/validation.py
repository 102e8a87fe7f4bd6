"""Validation helpers used by every parameter dataclass of uwv.

Every check raises :class:`~uwv_dynamics.errors.ConfigError` whose message starts with the
dotted parameter name and states the expected value, e.g.
``vehicle.added_mass: expected 6 finite numbers >= 0, got 5 values``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .errors import ConfigError

__all__ = [
    'check_keys',
    'as_float',
    'as_int',
    'as_bool',
    'as_vector',
    'as_matrix',
    'as_str',
    'sub_mapping',
]


def check_keys(
    mapping: Mapping[str, Any], required: Sequence[str], optional: Sequence[str], where: str
) -> None:
    """Reject unknown keys and report missing ones, naming them."""
    if not isinstance(mapping, Mapping):
        raise ConfigError(f'{where}: expected a mapping of parameters, got {type(mapping).__name__}')
    known = set(required) | set(optional)
    unknown = sorted(set(mapping) - known)
    if unknown:
        names = ', '.join(f'{where}.{k}' if where else k for k in unknown)
        raise ConfigError(f'{names}: unknown parameter (known: {", ".join(sorted(known))})')
    missing = [k for k in required if k not in mapping]
    if missing:
        names = ', '.join(f'{where}.{k}' if where else k for k in missing)
        raise ConfigError(f'{names}: missing required parameter')


def _name(where: str, key: str) -> str:
    return f'{where}.{key}' if where else key


def sub_mapping(mapping: Mapping[str, Any], key: str, where: str) -> Mapping[str, Any]:
    """Return ``mapping[key]`` checked to be a mapping (an empty one when absent)."""
    value = mapping.get(key, {})
    if value is None:
        value = {}
    if not isinstance(value, Mapping):
        raise ConfigError(f'{_name(where, key)}: expected a group of parameters, got {value!r}')
    return value


def as_float(
    value: Any,
    name: str,
    *,
    minimum: float | None = None,
    maximum: float | None = None,
    strict_min: bool = False,
) -> float:
    """A finite float within optional bounds (booleans are rejected)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(f'{name}: expected a finite number, got {value!r}')
    x = float(value)
    if not math.isfinite(x):
        raise ConfigError(f'{name}: expected a finite number, got {value!r}')
    if minimum is not None and (x <= minimum if strict_min else x < minimum):
        rel = '>' if strict_min else '>='
        raise ConfigError(f'{name}: expected a number {rel} {minimum:g}, got {x:g}')
    if maximum is not None and x > maximum:
        raise ConfigError(f'{name}: expected a number <= {maximum:g}, got {x:g}')
    return x


def as_seconds(value: Any, name: str) -> float:
    """A duration: a finite number of seconds > 0, given as a number or as the text of one
    (a command-line option, an environment variable)."""
    if isinstance(value, str):
        try:
            x = float(value)
        except ValueError:
            x = math.nan
    elif isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        x = math.nan
    else:
        x = float(value)
    if not (x > 0.0 and math.isfinite(x)):
        raise ConfigError(f'{name}: expected a number of seconds > 0, got {value!r}')
    return x


def as_int(value: Any, name: str, *, minimum: int | None = None) -> int:
    """An integer (not a bool, not a float) with an optional lower bound."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ConfigError(f'{name}: expected an integer, got {value!r}')
    if minimum is not None and int(value) < minimum:
        raise ConfigError(f'{name}: expected an integer >= {minimum}, got {value}')
    return int(value)


def as_bool(value: Any, name: str) -> bool:
    """A boolean, exactly."""
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigError(f'{name}: expected true or false, got {value!r}')
    return bool(value)


def as_str(value: Any, name: str, choices: Sequence[str] | None = None) -> str:
    """A string, optionally one of ``choices``."""
    if not isinstance(value, str):
        raise ConfigError(f'{name}: expected a string, got {value!r}')
    if choices is not None and value not in choices:
        raise ConfigError(f'{name}: expected one of {", ".join(choices)}, got {value!r}')
    return value


def as_vector(
    value: Any,
    n: int | None,
    name: str,
    *,
    minimum: float | None = None,
    strict_min: bool = False,
) -> np.ndarray:
    """A 1-D float array of length ``n`` (any length when ``None``) with finite entries."""
    if isinstance(value, (str, bytes, Mapping)) or np.isscalar(value):
        raise ConfigError(f'{name}: expected a list of {n if n else "some"} numbers, got {value!r}')
    try:
        items = list(value)
    except TypeError:
        raise ConfigError(f'{name}: expected a list of numbers, got {value!r}') from None
    if any(isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating))
           for v in items):
        raise ConfigError(f'{name}: expected a list of numbers, got {value!r}')
    arr = np.asarray(items, dtype=float).reshape(-1)
    if n is not None and arr.size != n:
        raise ConfigError(f'{name}: expected {n} numbers, got {arr.size} values')
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f'{name}: expected finite numbers, got {value!r}')
    if minimum is not None:
        bad = arr <= minimum if strict_min else arr < minimum
        if np.any(bad):
            rel = '>' if strict_min else '>='
            raise ConfigError(
                f'{name}: expected every entry {rel} {minimum:g}, got {arr[bad][0]:g} '
                f'at index {int(np.flatnonzero(bad)[0])}'
            )
    return arr


def as_matrix(value: Any, shape: tuple[int, int], name: str) -> np.ndarray:
    """A float matrix of ``shape``, given as a flat row-major list or as nested lists."""
    if isinstance(value, np.ndarray):
        flat: Any = value.reshape(-1).tolist()
    else:
        try:
            items = list(value)
        except TypeError:
            raise ConfigError(f'{name}: expected {shape[0]}x{shape[1]} numbers, got {value!r}') from None
        flat = [v for row in items for v in row] if items and isinstance(items[0], (list, tuple)) else items
    arr = as_vector(flat, shape[0] * shape[1], f'{name} (row-major {shape[0]}x{shape[1]})')
    return arr.reshape(shape)
