"""Declare the project's parameters on a node, with type and description, from a schema.

Every node declares the groups it needs (``vehicle``, ``thrusters``, ``controller``, ...)
from :data:`SCHEMA`; values come from the params files (``--ros-args --params-file``) or
``-p name:=value``. Then the same validators as the in-process runner check them. An override
under one of the node's groups that the schema does not know is an error (rclpy would
silently ignore it), and so is a value of the wrong ROS type.
"""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

from uwv_dynamics.errors import ConfigError
from uwv_dynamics.paramfile import nest
from uwv_dynamics.validation import as_seconds

from . import dds, graph

D, DA, S, SA, I, B = (
    Parameter.Type.DOUBLE,
    Parameter.Type.DOUBLE_ARRAY,
    Parameter.Type.STRING,
    Parameter.Type.STRING_ARRAY,
    Parameter.Type.INTEGER,
    Parameter.Type.BOOL,
)
_TYPE_WORD = {D: 'a double (write 1.0, not 1)', DA: 'a list of doubles (write 1.0, not 1)', S: 'a string',
              SA: 'a list of strings', I: 'an integer', B: 'true or false'}

SIX = ' [x y z phi theta psi]'
#: [s] the controller's default ``reference_timeout``: how old the newest reference may be to
#: stand in for a step's own; the wall-clock trajectory sends late the steps it missed this far back
REFERENCE_TIMEOUT_S = 0.1
SCHEMA: dict[str, tuple[Parameter.Type, str]] = {
    'vehicle.mass': (D, 'rigid-body mass m [kg]'),
    'vehicle.gravity': (D, 'gravitational acceleration g [m/s^2]'),
    'vehicle.buoyancy': (D, 'buoyancy force B [N]'),
    'vehicle.r_g': (DA, 'centre of gravity in base_link_frd [m]'),
    'vehicle.r_b': (DA, 'centre of buoyancy in base_link_frd [m]'),
    'vehicle.inertia': (DA, 'inertia about the CG: 3 principal moments or 9 numbers row-major [kg m^2]'),
    'vehicle.added_mass': (DA, 'added-mass magnitudes |Xud| |Yvd| |Zwd| |Kpd| |Mqd| |Nrd| [kg, kg m^2]'),
    'vehicle.damping_linear': (DA, 'linear damping magnitudes per DOF [N s/m, N m s]'),
    'vehicle.damping_quadratic': (DA, 'quadratic damping magnitudes per DOF [N s^2/m^2, N m s^2]'),
    'thrusters.names': (SA, 'thruster names, in allocation order'),
    'thrusters.positions': (DA, 'thruster positions in base_link_frd, x y z per thruster [m]'),
    'thrusters.directions': (DA, 'unit direction of a positive force, x y z per thruster'),
    'thrusters.force_max': (DA, 'forward force limit per thruster [N], > 0'),
    'thrusters.force_min': (DA, 'reverse force limit per thruster [N], < 0'),
    'thrusters.time_constant': (D, 'first-order thrust lag [s]; 0 for none'),
    'thrusters.dead_band': (D, 'commands below this magnitude give no thrust [N]'),
    'thrusters.regularization': (D, 'minimum-norm tie-break for rank-deficient layouts'),
    'controller.controlled_dofs': (SA, 'DOF the controller acts on, from x y z phi theta psi'),
    'scenario.name': (S, 'scenario name (bag and report label)'),
    'scenario.duration': (D, 'run length [s]'),
    'scenario.control_period': (D, 'control period [s]'),
    'scenario.plant_step': (D, 'plant RK4 sub-step [s]; a whole fraction of the control period'),
    'scenario.seed': (I, 'sensor-noise seed'),
    'scenario.initial_eta': (DA, 'initial pose' + SIX + ' [m, rad]'),
    'scenario.initial_nu': (DA, 'initial body velocity [u v w p q r] [m/s, rad/s]'),
    'noise.eta_std': (DA, 'sensor noise standard deviation on eta' + SIX + ' [m, rad]'),
    'noise.nu_std': (DA, 'sensor noise standard deviation on nu [u v w p q r] [m/s, rad/s]'),
    'plant.net_buoyancy_scale': (D, 'true plant: factor on the net buoyancy B - W'),
    'plant.damping_linear_scale': (DA, 'true plant: factor on the linear damping, per DOF'),
    'plant.damping_quadratic_scale': (DA, 'true plant: factor on the quadratic damping, per DOF'),
    'load.enabled': (B, 'hang the block below the vehicle (scenario 3)'),
    'load.submerged_weight': (D, 'submerged weight of the block [N]'),
    'load.line_length': (D, 'line length from the vehicle to the block [m]'),
    'load.floor_depth': (D, 'depth of the pool floor [m]'),
    'load.contact_width': (D, 'depth band over which the block settles on the floor [m]'),
    'events.wrench.start': (DA, 'scheduled external wrenches: start of each [s]'),
    'events.wrench.end': (DA, 'scheduled external wrenches: end of each [s]'),
    'events.wrench.value': (DA, 'scheduled external wrenches: Fx Fy Fz [N] Mx My Mz [N m], earth-fixed, '
                                'six per event'),
    'events.wrench.point': (DA, 'scheduled external wrenches: the body-fixed x y z [m] where each force acts '
                                '(its lever arm adds r x F), three per event; default the origin'),
    'events.wrench.frame': (SA, 'scheduled external wrenches: earth (default) or body, the frame of each '
                                'one\'s force and moment'),
    'events.thruster.name': (SA, 'scheduled thruster faults: the thruster of each'),
    'events.thruster.start': (DA, 'scheduled thruster faults: start of each [s]'),
    'events.thruster.end': (DA, 'scheduled thruster faults: end of each [s]'),
    'events.thruster.efficiency': (DA, 'scheduled thruster faults: produced thrust x this, in [0, 1]'),
}
for _dof in ('x', 'y', 'z', 'phi', 'theta', 'psi'):
    SCHEMA[f'trajectory.{_dof}.times'] = (DA, f'way-point times of {_dof} [s], increasing')
    SCHEMA[f'trajectory.{_dof}.values'] = (DA, f'way-point values of {_dof} [m or rad]')


_ROS_TYPE = {'float': D, 'floats': DA, 'str': S, 'strings': SA, 'int': I, 'bool': B}


def spec_entries(prefix: str, table) -> dict[str, tuple[Parameter.Type, str]]:
    """ROS declarations for a table of ``uwv_dynamics.schema.Spec`` under ``prefix``."""
    return {f'{prefix}.{sp.key}': (_ROS_TYPE[sp.kind], sp.description) for sp in table}


def controller_entries(spec: str) -> dict[str, tuple[Parameter.Type, str]]:
    """The gains of a law (registered or plugin), from its Gains dataclass's field metadata."""
    from uwv_control.registry import controller_class
    from uwv_dynamics.schema import specs

    cls = controller_class(spec)
    return spec_entries(f'controller.{cls.NAME}', [sp for _, sp in specs(cls.Gains)])


def observer_entries(observer: str | None = None) -> dict[str, tuple[Parameter.Type, str]]:
    """The AGSTA-ESO's two tables (``observer.abs``, ``observer.anlpd``) and, for a plugin
    ``observer``, its gains (``observer.<NAME>``, from its Gains dataclass)."""
    from uwv_observer.agsta_eso import OBSERVER_PARAMS
    from uwv_observer.registry import DEFAULT, observer_class

    out = {}
    for group, table in (('abs', 'Table 2'), ('anlpd', 'Table 4')):
        for name, (ptype, desc) in spec_entries(f'observer.{group}', OBSERVER_PARAMS).items():
            out[name] = (ptype, f'{table}: {desc}' + (SIX if ptype == DA else ''))
    cls = observer_class(observer) if observer else None
    if cls is not None and cls.NAME != DEFAULT:  # a plugin: its own gains
        from uwv_dynamics.schema import specs

        out.update(spec_entries(f'observer.{cls.NAME}', [sp for _, sp in specs(cls.Gains)]))
    return out


def sensor_entries() -> dict[str, tuple[Parameter.Type, str]]:
    """The ``sensors`` and ``estimator`` groups (uwv_estimation), from their dataclasses."""
    from uwv_estimation.estimator import EstimatorGains
    from uwv_estimation.specs import SensorSpecs

    out = {}
    for prefix, table in SensorSpecs.tables():
        out.update(spec_entries(prefix, table))
    out.update(spec_entries('estimator', EstimatorGains.table()))
    return out


def esc_entries() -> dict[str, tuple[Parameter.Type, str]]:
    """The ``esc`` group (uwv_thrusters.pwm), from its dataclass."""
    from uwv_thrusters.pwm import EscSpec

    return spec_entries('esc', EscSpec.table())


def full_schema(controller: str | None = None, extra: dict | None = None) -> dict[str, tuple[Parameter.Type, str]]:
    """Every parameter the nodes know: SCHEMA, the sensor and estimator groups, the observer
    groups, the gains of the four laws and, for a plugin ``controller``, its gains; ``extra``:
    a node's own groups (the simulator's ``realism``)."""
    from uwv_control.registry import CONTROLLERS

    out = dict(SCHEMA)
    out.update(sensor_entries())
    out.update(esc_entries())
    out.update(extra or {})
    out.update(observer_entries())
    for name in CONTROLLERS + ((controller,) if controller and controller not in CONTROLLERS else ()):
        out.update(controller_entries(name))
    return out


_nest = nest  # the name the schema test imports


def declare(node: Node, name: str, ptype: Parameter.Type, description: str, default: Any = None) -> Any:
    """Declare one parameter with type and description; return its value (None if unset).

    A value of the wrong type raises ConfigError naming the parameter.
    """
    desc = ParameterDescriptor(description=description)
    try:
        if default is None:
            node.declare_parameter(name, ptype, desc)
        else:
            node.declare_parameter(name, default, desc)
        return node.get_parameter(name).value
    except InvalidParameterTypeException:
        got = node._parameter_overrides.get(name)  # noqa: SLF001 - the offending override
        shown = got.value if got is not None else '?'
        raise ConfigError(f'{name}: expected {_TYPE_WORD.get(ptype, ptype.name)}, got {shown!r}') from None
    except ParameterUninitializedException:
        return None


def declare_timeout_ns(node: Node, name: str, description: str, default: float) -> int:
    """Declare a duration in seconds (a finite number > 0, else ConfigError naming it); return
    it in nanoseconds, the unit of the stamps it is compared with."""
    return int(round(as_seconds(declare(node, name, Parameter.Type.DOUBLE, description, default), name) * 1e9))


def declare_choice(node: Node, name: str, choices: tuple[str, ...], description: str) -> str:
    """A string parameter that must be one of ``choices`` (the first is the default), validated
    with an error naming it: ``name: expected a, b or c, got 'x'``."""
    value = declare(node, name, S, description, choices[0])
    if value not in choices:
        raise ConfigError(f'{name}: expected {", ".join(choices[:-1])} or {choices[-1]}, got {value!r}')
    return value


def declare_mode(node: Node) -> str:
    """The ``mode`` parameter (lockstep | realtime) of the nodes that step with the clock, validated."""
    return declare_choice(node, 'mode', ('lockstep', 'realtime'), 'lockstep | realtime')


def control_period(doc: dict) -> float:
    """``scenario.control_period`` [s] of a node's declared groups (default 0.01), validated."""
    period = float(doc.get('scenario', {}).get('control_period', 0.01))
    if not period > 0.0:
        raise ConfigError(f'scenario.control_period: expected a period > 0 s, got {period!r}')
    return period


def declare_sensor_qos(node: Node, mode: str | None = None):
    """The ``sensor_qos`` parameter (reliable | best_effort) of the nodes that read the sensor
    topics: the QoS for their subscriptions, or None for the graph's own (reliable).

    Drivers that publish with the sensor-data QoS (best effort) reach only a best-effort
    reader. A node in lockstep (``mode``) waits for every reading, so it takes reliable only."""
    value = declare_choice(node, 'sensor_qos', ('reliable', 'best_effort'), 'reliable | best_effort: QoS of the '
                           'sensor subscriptions (best_effort takes drivers that publish with the sensor-data QoS)')
    if value == 'best_effort' and mode == 'lockstep':
        raise ConfigError('sensor_qos: best_effort needs mode:=realtime (lockstep waits for every reading, '
                          'and a best-effort reader may lose one)')
    return graph.SENSOR_QOS if value == 'best_effort' else None


def declare_writer_depth(node: Node) -> int:
    """The ``writer_depth`` parameter of every node: 0 (the default) for reliable KEEP_ALL
    publishers, which a reader that falls behind slows down (the simulator's runs: the bag is
    complete whatever the recorder's share of the CPU); N > 0 for KEEP_LAST N, whose publish
    never waits, and a reader more than N samples behind loses the oldest (on a vehicle, where
    control must not wait for the recorder: run_vehicle.sh)."""
    value = declare(node, 'writer_depth', Parameter.Type.INTEGER,
                    '0: publishers wait for slow readers (complete bags); N > 0: keep the last N samples '
                    'for each reader, never wait', 0)
    if not 0 <= value <= dds.WRITER_SAMPLES:  # the profile's history limit
        raise ConfigError(f'writer_depth: expected 0 (keep every sample) or a depth in [1, {dds.WRITER_SAMPLES}], '
                          f'got {value!r}')
    return int(value)


def declare_start(node: Node, what: str, trigger: bool = False) -> str:
    """The ``start`` parameter of the loop's sources: ``now`` (the default); ``connected``, where
    the node waits until every node of the loop has announced that its endpoints are matched
    (UwvNode.loop_connected) before it publishes ``what``: on a vehicle, whose drivers run
    already, the loop then begins connected, recorded and under control; with ``trigger`` (the
    trajectory's), also ``trigger``: connected, and then a message on START_TOPIC (an operator's
    go: run_vehicle.sh --start enter)."""
    allowed = ('now', 'connected', 'trigger') if trigger else ('now', 'connected')
    return declare_choice(node, 'start', allowed, f'{" | ".join(allowed)}: publish {what} from the start, once '
                          'every node of the loop has announced that its endpoints are matched'
                          + (', or then on a message on ' + graph.START_TOPIC if trigger else ''))


def declare_controller(node: Node, description: str) -> str:
    """The ``controller`` parameter (bs | abs | nlpd | anlpd), validated."""
    from uwv_control.registry import info

    name = declare(node, 'controller', S, description, 'anlpd')
    info(name)  # an unknown name is a ConfigError naming the parameter
    return name


def declare_observer(node: Node) -> str:
    """The ``observer`` parameter (agsta_eso, the paper's, or a plugin), validated."""
    from uwv_observer.registry import DEFAULT, observer_class

    name = declare(node, 'observer', S, 'agsta_eso (the paper\'s AGSTA-ESO) | module:Class | an entry-point name '
                   'of uwv.observers', DEFAULT)
    observer_class(name)  # an unknown name is a ConfigError naming the parameter
    return name


def declare_groups(node: Node, groups: tuple[str, ...], controller: str | None = None,
                   extra: dict | None = None, observer: str | None = None) -> dict[str, Any]:
    """Declare every schema parameter under ``groups`` (for ``controller``, ``observer``,
    ``sensors`` and ``estimator``, the generated entries; ``controller`` and ``observer`` add a
    plugin's gains; ``extra`` a node's own entries); return the values as nested dicts."""
    schema = dict(SCHEMA)
    schema.update(extra or {})
    if 'sensors' in groups or 'estimator' in groups:
        schema.update(sensor_entries())
    if 'esc' in groups:
        schema.update(esc_entries())
    if 'observer' in groups:
        schema.update(observer_entries(observer))
    if 'controller' in groups:
        from uwv_control.registry import CONTROLLERS

        for name in CONTROLLERS + ((controller,) if controller and controller not in CONTROLLERS else ()):
            schema.update(controller_entries(name))
    flat: dict[str, Any] = {}
    for name, (ptype, description) in schema.items():
        if name.split('.')[0] not in groups:
            continue
        value = declare(node, name, ptype, description)
        if value is not None:
            flat[name] = list(value) if isinstance(value, (list, tuple)) or hasattr(value, 'tolist') else value
    overrides = getattr(node, '_parameter_overrides', {})
    unknown = sorted(k for k in overrides if k.split('.')[0] in groups and k not in schema and '.' in k)
    if unknown:
        raise ConfigError(f'{unknown[0]}: unknown parameter (not in the uwv schema; a typo?)')
    return _nest(flat)
