"""Parameters a running node takes (``scripts/param.sh set``, ``ros2 param set``), and the
refusal of every other one.

Every uwv node declares its parameters at its start and reads them once. Left to itself,
rclpy would take a later ``set_parameters`` call for any of them: answer "successful", store
the value, publish it on ``/parameter_events``, and the node would go on as before (a gain
set in the pool that changed nothing). :func:`guard` refuses such a call, with the reason.

A node that does take some parameters while it runs names them with :class:`LiveGroup`
(the controller: the running law's gains, ``controller.<law>.*``). A call is then checked as
the start checks the params files (the same schema, the error naming the parameter), refused
as a whole if a value is wrong, and applied by the group's ``apply`` once every parameter of
the call has passed, just before rclpy stores the values: in a callback of the node's
executor, between two others, so never in the middle of a control step. rclpy publishes each
accepted change on ``/parameter_events`` (stamped on the node's clock), and the recorder keeps
those in the bag.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from uwv_dynamics.errors import ConfigError
from uwv_dynamics.paramfile import show_value

# how a node's log says it took new gains (``gains``); run_vehicle.sh echoes every such line
# (this module imports no rclpy at its top, for that supervisor)
GAINS_CHANGED = 'gains changed at t = '

__all__ = ['GAINS_CHANGED', 'LiveGroup', 'guard', 'group_values', 'gains']


@dataclass(frozen=True)
class LiveGroup:
    """Parameters ``<prefix><key>`` that a running node takes.

    ``check(values)`` gets the group's values after the change (key -> value, the unset ones
    left out) and returns what ``apply(checked, new)`` needs, or raises ConfigError; ``new``
    maps the changed parameters' full names to their values.
    ``start_only`` maps keys of the group that are still read at the start only (an initial
    value) to the reason given."""

    prefix: str
    check: Callable[[dict[str, Any]], Any]
    apply: Callable[[Any, dict[str, Any]], None]
    start_only: dict[str, str] | None = None

    def describe(self) -> str:
        held = sorted(self.start_only or {})
        return f'{self.prefix}*' + (f' (less {", ".join(held)})' if held else '')


def gains(node, where: str, read: Callable[[dict[str, Any]], Any], take: Callable[[Any], None],
          start_only: dict[str, str] | None = None) -> LiveGroup:
    """A law's or an observer's gains, ``<where>.*``, as a live group: ``read(values)``
    validates them (raising ConfigError), ``take(gains)`` gives them to the running object, and
    each change is logged with the node's time (``gains changed at t = ...``)."""

    def apply(checked, new) -> None:
        take(checked)
        shown = '; '.join(f'{n} = {show_value(v)}' for n, v in sorted(new.items()))
        node.get_logger().info(f'{GAINS_CHANGED}{node.get_clock().now().nanoseconds * 1e-9:.2f} s: {shown}')

    return LiveGroup(f'{where}.', read, apply, start_only)


def _plain(value: Any) -> Any:
    """A parameter value as the schema reads it (arrays as lists)."""
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    return list(value)


def group_values(node, prefix: str, new: dict[str, Any] | None = None) -> dict[str, Any]:
    """The set values of the node's parameters ``<prefix>*`` (by key), with ``new`` over them."""
    out = {key: _plain(param.value) for key, param in node.get_parameters_by_prefix(prefix.rstrip('.')).items()
           if param.value is not None}
    for name, value in (new or {}).items():
        out[name[len(prefix):]] = _plain(value)
    return out


def guard(node, groups: Iterable[LiveGroup] = ()) -> None:
    """Refuse every change of a parameter of ``node`` that is not in ``groups``; check and
    apply the changes of those that are. Call it once the node has declared its parameters (a
    declaration is let through anyway). Nothing raised here ends the node: it is a refusal,
    with the reason."""
    from rcl_interfaces.msg import SetParametersResult

    groups = tuple(groups)
    live = ', '.join(g.describe() for g in groups) or 'none'

    def on_set(params) -> SetParametersResult:
        try:
            return _change(node, groups, live, params)
        except Exception as exc:  # noqa: BLE001 - a law's set_gains that failed: refused, the loop goes on
            node.get_logger().error(f'a parameter change failed: {type(exc).__name__}: {exc}')
            return SetParametersResult(successful=False, reason=f'failed: {type(exc).__name__}: {exc}')

    node.add_on_set_parameters_callback(on_set)


def _change(node, groups, live, params):
    """Check every parameter of one call; apply the live ones only when all of them pass. (The
    last of the node's callbacks: rclpy stores the values once it returns successful.)"""
    from rcl_interfaces.msg import SetParametersResult

    changes: dict[int, dict[str, Any]] = {}
    for p in params:
        if not node.has_parameter(p.name):  # a declaration, not a change
            continue
        i = next((i for i, g in enumerate(groups) if p.name.startswith(g.prefix)), None)
        if i is None:
            return SetParametersResult(successful=False, reason=(
                f'{p.name}: read at the start of {node.get_name()} only; restart it with the new value '
                f'in a params file (taken while it runs: {live})'))
        key = p.name[len(groups[i].prefix):]
        if key in (groups[i].start_only or {}):
            return SetParametersResult(successful=False, reason=f'{p.name}: {groups[i].start_only[key]}')
        changes.setdefault(i, {})[p.name] = p.value
    checked = []
    for i, new in changes.items():
        try:
            checked.append((groups[i], groups[i].check(group_values(node, groups[i].prefix, new)), new))
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
    for group, value, new in checked:
        group.apply(value, new)
    return SetParametersResult(successful=True)
