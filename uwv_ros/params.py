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
}
for _law in ('bs', 'abs'):
    SCHEMA[f'controller.{_law}.gamma'] = (DA, f'{_law.upper()} Gamma, Eq. (64)' + SIX)
    SCHEMA[f'controller.{_law}.upsilon'] = (DA, f'{_law.upper()} Upsilon, Eq. (64)' + SIX)
for _law in ('nlpd', 'anlpd'):
    for _k, _d in (('b_p', 'b_p of Eq. (70)'), ('d_p', 'd_p of Eq. (70) [m, rad]'), ('mu_p', 'mu_p of Eq. (70)'),
                   ('b_d', 'b_d of Eq. (71)'), ('d_d', 'd_d of Eq. (71) [m/s, rad/s]'), ('mu_d', 'mu_d of Eq. (71)')):
        SCHEMA[f'controller.{_law}.{_k}'] = (DA, f'{_law.upper()} {_d}' + SIX)
for _law, _eq in (('abs', '(50)'), ('anlpd', '(67)')):
    SCHEMA[f'controller.{_law}.lambda'] = (D, f'adaptation rate of K_hat, Eq. {_eq}')
    SCHEMA[f'controller.{_law}.K_hat0'] = (D, 'initial K_hat')
for _set, _table in (('abs', 'Table 2'), ('anlpd', 'Table 4')):
    for _k, _d in (('Lambda', 'Lambda of Eq. (11)'), ('mu1', 'GSTA shape constant mu1 of Phi1/Phi2'),
                   ('mu2', 'GSTA shape constant mu2 of Phi1/Phi2'),
                   ('omega', "adaptation rate of k1, Eq. (47) (the tables' mu)"),
                   ('varsigma', 'varsigma of Eq. (47)'), ('epsilon', 'epsilon of Eq. (48)'),
                   ('beta', 'beta of Eq. (48)'), ('delta', 'real-sliding band delta of Eq. (47)'),
                   ('k1_init', 'initial k1')):
        SCHEMA[f'observer.{_set}.{_k}'] = (DA, f'{_table}: {_d}' + SIX)
    SCHEMA[f'observer.{_set}.substep'] = (D, 'observer integration sub-step [s]')
for _dof in ('x', 'y', 'z', 'phi', 'theta', 'psi'):
    SCHEMA[f'trajectory.{_dof}.times'] = (DA, f'way-point times of {_dof} [s], increasing')
    SCHEMA[f'trajectory.{_dof}.values'] = (DA, f'way-point values of {_dof} [m or rad]')


def _nest(flat: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in flat.items():
        d = out
        parts = key.split('.')
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = value
    return out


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


def declare_controller(node: Node, description: str) -> str:
    """The ``controller`` parameter (bs | abs | nlpd | anlpd), validated."""
    from uwv_control.registry import info

    name = declare(node, 'controller', S, description, 'anlpd')
    info(name)  # an unknown name is a ConfigError naming the parameter
    return name


def declare_groups(node: Node, groups: tuple[str, ...]) -> dict[str, Any]:
    """Declare every schema parameter under ``groups``; return the values as nested dicts."""
    flat: dict[str, Any] = {}
    for name, (ptype, description) in SCHEMA.items():
        if name.split('.')[0] not in groups:
            continue
        value = declare(node, name, ptype, description)
        if value is not None:
            flat[name] = list(value) if isinstance(value, (list, tuple)) or hasattr(value, 'tolist') else value
    overrides = getattr(node, '_parameter_overrides', {})
    unknown = sorted(k for k in overrides if k.split('.')[0] in groups and k not in SCHEMA and '.' in k)
    if unknown:
        raise ConfigError(f'{unknown[0]}: unknown parameter (not in the uwv schema; a typo?)')
    return _nest(flat)
