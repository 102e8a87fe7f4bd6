"""Scenarios and run cases, loaded from the ROS 2 params files in ``params/``.

A *scenario* file (``params/nominal.yaml``, ``parametric.yaml``, ``load_drop.yaml``) holds the
groups ``scenario`` (name, duration, periods, seed, initial state), ``noise``, ``plant``
(perturbations of the true plant only), ``load`` (the hanging block of scenario 3),
``events`` (scheduled external wrenches and thruster faults, beyond the paper's three
experiments) and ``trajectory``. A *case* adds the vehicle (``params/vehicle.yaml``), the gains
(``params/gains.yaml``) and the controller name. The same files feed the ROS nodes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uwv_control.controllers import Controller, make_controller
from uwv_control.registry import info
from uwv_dynamics.errors import ConfigError
from uwv_dynamics.model import VehicleParams
from uwv_dynamics.paramfile import load_params_file
from uwv_dynamics.validation import (
    as_bool,
    as_float,
    as_int,
    as_str,
    as_vector,
    check_keys,
    sub_mapping,
)
from uwv_estimation.estimator import EstimatorGains, StateEstimator
from uwv_estimation.specs import SensorSpecs
from uwv_observer.base import Observer
from uwv_observer.registry import DEFAULT as DEFAULT_OBSERVER
from uwv_observer.registry import make_observer
from uwv_thrusters.allocation import ThrusterConfig

from .realism import Realism
from .trajectory import Trajectory

__all__ = [
    'PARAMS_DIR',
    'SCENARIOS',
    'NoiseConfig',
    'PlantPerturbation',
    'LoadConfig',
    'EventSchedule',
    'Scenario',
    'Case',
    'scenario_path',
    'check_ros_reads',
    'load_case',
]

PARAMS_DIR = Path(__file__).resolve().parent.parent / 'params'
# Read in this order before the scenario file (later files win): the vehicle's model and
# thrusters, its sensors and estimator, the true plant's differences, the gains.
BASE_FILES = ('vehicle.yaml', 'sensors.yaml', 'realism.yaml', 'gains.yaml')
SCENARIOS = ('nominal', 'parametric', 'load_drop')


@dataclass(frozen=True)
class NoiseConfig:
    """Zero-mean Gaussian sensor noise on the measured eta and nu, per DOF standard deviation."""

    eta_std: np.ndarray  # [m, rad]
    nu_std: np.ndarray  # [m/s, rad/s]

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], where: str = 'noise') -> NoiseConfig:
        check_keys(d, (), ('eta_std', 'nu_std'), where)
        return cls(
            as_vector(d.get('eta_std', [0.0] * 6), 6, f'{where}.eta_std', minimum=0.0),
            as_vector(d.get('nu_std', [0.0] * 6), 6, f'{where}.nu_std', minimum=0.0),
        )

    @property
    def std(self) -> np.ndarray:
        return np.concatenate([self.eta_std, self.nu_std])


@dataclass(frozen=True)
class PlantPerturbation:
    """How the true plant differs from the nominal vehicle (scenario 2)."""

    net_buoyancy_scale: float = 1.0
    damping_linear_scale: np.ndarray = field(default_factory=lambda: np.ones(6))
    damping_quadratic_scale: np.ndarray = field(default_factory=lambda: np.ones(6))

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], where: str = 'plant') -> PlantPerturbation:
        keys = ('net_buoyancy_scale', 'damping_linear_scale', 'damping_quadratic_scale')
        check_keys(d, (), keys, where)
        return cls(
            as_float(d.get('net_buoyancy_scale', 1.0), f'{where}.net_buoyancy_scale', minimum=0.0),
            as_vector(d.get('damping_linear_scale', [1.0] * 6), 6, f'{where}.damping_linear_scale', minimum=0.0),
            as_vector(
                d.get('damping_quadratic_scale', [1.0] * 6), 6, f'{where}.damping_quadratic_scale', minimum=0.0
            ),
        )

    def apply(self, v: VehicleParams) -> VehicleParams:
        """The true plant: net buoyancy B - W scaled, damping scaled per DOF."""
        return v.replaced(
            buoyancy=v.weight + self.net_buoyancy_scale * v.net_buoyancy,
            damping_linear=v.damping_linear * self.damping_linear_scale,
            damping_quadratic=v.damping_quadratic * self.damping_quadratic_scale,
        )


@dataclass(frozen=True)
class LoadConfig:
    """A block hanging below the vehicle on a line; it rests on the floor when the vehicle is
    deeper than floor_depth - line_length, and its weight then vanishes (scenario 3).

    The weight is taken off over ``contact_width`` around the touch-down depth (the line goes
    slack as the block settles), so the force is continuous in depth.
    """

    enabled: bool = False
    submerged_weight: float = 0.0  # [N]
    line_length: float = 0.2  # [m]
    floor_depth: float = 0.5  # [m]
    contact_width: float = 0.01  # [m]

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], where: str = 'load') -> LoadConfig:
        keys = ('enabled', 'submerged_weight', 'line_length', 'floor_depth', 'contact_width')
        check_keys(d, (), keys, where)
        return cls(
            as_bool(d.get('enabled', False), f'{where}.enabled'),
            as_float(d.get('submerged_weight', 0.0), f'{where}.submerged_weight', minimum=0.0),
            as_float(d.get('line_length', 0.2), f'{where}.line_length', minimum=0.0),
            as_float(d.get('floor_depth', 0.5), f'{where}.floor_depth'),
            as_float(d.get('contact_width', 0.01), f'{where}.contact_width', minimum=0.0, strict_min=True),
        )

    @property
    def touch_depth(self) -> float:
        return self.floor_depth - self.line_length

    def as_array(self) -> np.ndarray:
        """[weight, touch depth, width] for the compiled plant (weight 0 when disabled)."""
        w = self.submerged_weight if self.enabled else 0.0
        return np.array([w, self.touch_depth, self.contact_width])


@dataclass(frozen=True)
class EventSchedule:
    """Scheduled events of the true plant (group ``events``), none by default.

    ``events.wrench``: external wrenches (a diver's push, a snagged line, a current's drag
    step), each a force [N] and a moment [N m] in the earth-fixed frame (NED) acting at the
    body origin, from ``start`` to ``end`` [s]: ``start``, ``end`` (one entry per event) and
    ``value`` (six per event: Fx Fy Fz Mx My Mz, event after event); optionally ``point``
    (three per event: the body-fixed x y z [m] where the force acts, default the origin; a
    line tied to a corner), whose lever arm adds the moment r x F in the body frame; and
    ``frame`` (one per event: ``earth``, the default, or ``body``: the force and moment turn
    with the vehicle, as a fouled propeller's push or a line along the hull would). ``events.thruster``: a
    thruster's produced thrust scaled by ``efficiency`` in [0, 1] (fouled, damaged; 0: failed)
    from ``start`` to ``end``: ``name``, ``start``, ``end``, ``efficiency``. An event acts over
    the control periods [t_k, t_k+1) with start <= t_k < end; overlapping wrenches add,
    overlapping faults of one thruster multiply. The controllers and the observer are not told:
    to them it is disturbance, and ``/uwv/ground_truth/disturbance`` includes it.
    """

    wrench_start: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wrench_end: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wrench_value: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    wrench_point: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    wrench_body: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # frame: body
    thruster_name: tuple[str, ...] = ()
    thruster_start: np.ndarray = field(default_factory=lambda: np.zeros(0))
    thruster_end: np.ndarray = field(default_factory=lambda: np.zeros(0))
    thruster_efficiency: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], where: str = 'events') -> EventSchedule:
        check_keys(d, (), ('wrench', 'thruster'), where)
        out = {}
        if 'wrench' in d:
            w = f'{where}.wrench'
            g = sub_mapping(d, 'wrench', where)
            check_keys(g, ('start', 'end', 'value'), ('point', 'frame'), w)
            start, end = cls._window(g, w)
            value = as_vector(g['value'], 6 * start.size, f'{w}.value')
            point = (as_vector(g['point'], 3 * start.size, f'{w}.point') if 'point' in g
                     else np.zeros(3 * start.size))
            frames = g.get('frame', ['earth'] * start.size)
            if (isinstance(frames, str) or not isinstance(frames, (list, tuple)) or len(frames) != start.size
                    or any(f not in ('earth', 'body') for f in frames)):
                raise ConfigError(f'{w}.frame: expected {start.size} of earth or body, one per event, got {frames!r}')
            out.update(wrench_start=start, wrench_end=end, wrench_value=value.reshape(start.size, 6),
                       wrench_point=point.reshape(start.size, 3),
                       wrench_body=np.array([f == 'body' for f in frames], dtype=bool))
        if 'thruster' in d:
            w = f'{where}.thruster'
            g = sub_mapping(d, 'thruster', where)
            check_keys(g, ('name', 'start', 'end', 'efficiency'), (), w)
            start, end = cls._window(g, w)
            names = g['name']
            if isinstance(names, str) or not isinstance(names, (list, tuple)) or not all(
                    isinstance(n, str) for n in names) or len(names) != start.size:
                raise ConfigError(f'{w}.name: expected {start.size} thruster name(s), one per event, got {names!r}')
            eff = as_vector(g['efficiency'], start.size, f'{w}.efficiency', minimum=0.0)
            if np.any(eff > 1.0):
                raise ConfigError(f'{w}.efficiency: expected every entry in [0, 1], got {eff[eff > 1.0][0]:g}')
            out.update(thruster_name=tuple(names), thruster_start=start, thruster_end=end, thruster_efficiency=eff)
        return cls(**out)

    @staticmethod
    def _window(g: Mapping[str, Any], w: str) -> tuple[np.ndarray, np.ndarray]:
        start = as_vector(g['start'], None, f'{w}.start', minimum=0.0)
        end = as_vector(g['end'], start.size, f'{w}.end')
        if start.size == 0:
            raise ConfigError(f'{w}.start: expected at least one event')
        if np.any(end <= start):
            i = int(np.flatnonzero(end <= start)[0])
            raise ConfigError(f'{w}.end: expected each end after its start, got {end[i]:g} <= {start[i]:g} '
                              f'at index {i}')
        return start, end

    @property
    def empty(self) -> bool:
        return self.wrench_start.size == 0 and self.thruster_start.size == 0

    @staticmethod
    def _active(start: np.ndarray, end: np.ndarray, t: float) -> np.ndarray:
        eps = 1e-9  # a time given on the control grid switches exactly there
        return (start <= t + eps) & (t + eps < end)

    def wrench_at(self, t: float) -> np.ndarray:
        """The external earth-fixed wrench [N, N m] over the control period starting at t (the
        events given in the earth frame)."""
        return self._earth(self._active(self.wrench_start, self.wrench_end, t))

    def _earth(self, on: np.ndarray) -> np.ndarray:
        on = on & ~self.wrench_body
        return self.wrench_value[on].sum(axis=0) if on.any() else np.zeros(6)

    def action_at(self, t: float) -> np.ndarray:
        """What :func:`uwv_sim.plant.external_force` takes for the period starting at t (21):
        the earth-fixed [F, M] at the origin (:meth:`wrench_at`), G = sum_i r_i F_i^T (9,
        row-major) of those forces' body-fixed points, and the body-fixed wrench of the
        ``frame: body`` events, their lever arms included: [F, M + r x F]."""
        on = self._active(self.wrench_start, self.wrench_end, t)
        G = np.zeros((3, 3))
        body = np.zeros(6)
        for i in np.flatnonzero(on):
            r, F = self.wrench_point[i], self.wrench_value[i, :3]
            if self.wrench_body[i]:
                body += np.concatenate([F, self.wrench_value[i, 3:] + np.cross(r, F)])
            else:
                G += np.outer(r, F)
        return np.concatenate([self._earth(on), G.ravel(), body])

    def efficiency_at(self, t: float, names: tuple[str, ...]) -> np.ndarray:
        """Each thruster's thrust factor over the control period starting at t."""
        eff = np.ones(len(names))
        for i in np.flatnonzero(self._active(self.thruster_start, self.thruster_end, t)):
            eff[names.index(self.thruster_name[i])] *= self.thruster_efficiency[i]
        return eff

    def check_thrusters(self, names: tuple[str, ...]) -> None:
        for n in self.thruster_name:
            if n not in names:
                raise ConfigError(f'events.thruster.name: unknown thruster {n!r}; expected one of {", ".join(names)}')


@dataclass(frozen=True)
class Scenario:
    name: str
    duration: float
    control_period: float
    plant_step: float
    seed: int
    initial_eta: np.ndarray
    initial_nu: np.ndarray
    noise: NoiseConfig
    plant: PlantPerturbation
    load: LoadConfig
    trajectory: Trajectory
    events: EventSchedule = field(default_factory=EventSchedule)

    @property
    def steps(self) -> int:
        """Number of control periods in the run."""
        return int(round(self.duration / self.control_period))

    @property
    def substeps(self) -> int:
        """Plant integration sub-steps per control period."""
        return int(round(self.control_period / self.plant_step))

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], where: str = '') -> Scenario:
        check_keys(d, ('scenario', 'trajectory'), ('noise', 'plant', 'load', 'events'), where)
        s = sub_mapping(d, 'scenario', where)
        w = 'scenario'
        keys = ('name', 'duration', 'control_period', 'plant_step', 'seed', 'initial_eta', 'initial_nu')
        check_keys(s, keys[:2], keys[2:], w)
        T = as_float(s.get('control_period', 0.01), f'{w}.control_period', minimum=0.0, strict_min=True)
        h = as_float(s.get('plant_step', 0.001), f'{w}.plant_step', minimum=0.0, strict_min=True)
        n = T / h
        if h > T or abs(n - round(n)) > 1e-9 * n:
            raise ConfigError(
                f'{w}.plant_step: expected a whole fraction of control_period ({T:g} s), got {h:g} s'
            )
        eta0 = as_vector(s.get('initial_eta', [0.0] * 6), 6, f'{w}.initial_eta')
        duration = as_float(s['duration'], f'{w}.duration', minimum=0.0, strict_min=True)
        if duration < T:
            raise ConfigError(f'{w}.duration: expected at least one control period ({T:g} s), got {duration:g} s')
        return cls(
            name=as_str(s['name'], f'{w}.name'),
            duration=duration,
            control_period=T,
            plant_step=h,
            seed=as_int(s.get('seed', 0), f'{w}.seed', minimum=0),
            initial_eta=eta0,
            initial_nu=as_vector(s.get('initial_nu', [0.0] * 6), 6, f'{w}.initial_nu'),
            noise=NoiseConfig.from_mapping(sub_mapping(d, 'noise', where)),
            plant=PlantPerturbation.from_mapping(sub_mapping(d, 'plant', where)),
            load=LoadConfig.from_mapping(sub_mapping(d, 'load', where)),
            trajectory=Trajectory.from_mapping(sub_mapping(d, 'trajectory', where), eta0),
            events=EventSchedule.from_mapping(sub_mapping(d, 'events', where)) if 'events' in d else EventSchedule(),
        )


def scenario_path(scenario: str | Path, params_dir: Path = PARAMS_DIR) -> Path:
    """``nominal`` -> params/nominal.yaml; a path is taken as it is."""
    p = Path(scenario)
    if p.suffix in ('.yaml', '.yml') or p.exists():
        return p
    if str(scenario) not in SCENARIOS and not (params_dir / f'{scenario}.yaml').exists():
        raise ConfigError(f'scenario: unknown scenario {scenario!r}; '
                          f'expected one of {", ".join(SCENARIOS)} or a params file')
    return params_dir / f'{scenario}.yaml'


def check_ros_reads(path: Path) -> None:
    """ConfigError when ROS 2's own params-file parser refuses ``path``, which PyYAML reads (an
    integer among the doubles of a list): the nodes would end at their start with that file, and
    the scripts refuse it (uwv_ros.rcl_params, through ctypes: no rclpy). So the in-process
    commands refuse it the same way, and a file that runs here runs in ROS. Nothing for the
    shipped files (a test reads each with rcl), nor where rcl's parser library is not installed
    (the core runs without ROS)."""
    if Path(path).resolve().parent == PARAMS_DIR.resolve():
        return
    from uwv_ros.rcl_params import problem

    if (why := problem(path)) is not None:
        raise ConfigError(f'{path}: {why}')


@dataclass(frozen=True)
class Case:
    """Everything one closed-loop run needs."""

    controller_name: str
    nominal: VehicleParams
    plant_vehicle: VehicleParams
    thrusters: ThrusterConfig
    gains: Mapping[str, Any]  # the params files' controller and observer groups
    scenario: Scenario
    realism: Realism = field(default_factory=lambda: Realism(model='ideal'))
    sensors: SensorSpecs = field(default_factory=lambda: SensorSpecs.from_mapping({}))
    estimator: EstimatorGains = field(default_factory=EstimatorGains)
    observer_name: str = DEFAULT_OBSERVER  # uwv_observer.registry: agsta_eso or a plugin

    def make_controller(self) -> Controller:
        return make_controller(self.controller_name, self.gains['controller'], self.nominal.packed)

    def make_observer(self) -> Observer:
        return make_observer(self.observer_name, self.gains['observer'], self.controller_name, self.nominal.packed)

    def make_plant(self):
        from .plant import Plant

        sc = self.scenario
        return Plant(self.plant_vehicle, self.thrusters, sc.load, sc.plant_step, sc.initial_eta, sc.initial_nu,
                     self.realism, self.realism.dead_time_steps(sc.control_period), sc.events, sc.control_period)

    def make_estimator(self) -> StateEstimator:
        return StateEstimator(self.estimator, self.sensors, self.scenario.control_period)


def load_case(
    scenario: str | Path = 'nominal',
    controller: str = 'anlpd',
    params_dir: Path = PARAMS_DIR,
    *,
    duration: float | None = None,
    seed: int | None = None,
    overrides: Mapping[str, Any] | None = None,
    observer: str = DEFAULT_OBSERVER,
) -> Case:
    """Load and validate a case: vehicle.yaml + sensors.yaml + realism.yaml + gains.yaml + the
    scenario file (later files win) + the controller name.

    ``overrides`` is a nested mapping merged over the files (for sweeps and tests);
    ``observer`` the disturbance observer (``agsta_eso``, the paper's, or a plugin).
    """
    from uwv_dynamics.paramfile import merge

    info(controller)  # an unknown name is an error naming the parameter
    doc: dict[str, Any] = {}
    for name in BASE_FILES:
        doc = merge(doc, load_params_file(params_dir / name))
    path = scenario_path(scenario, params_dir)
    check_ros_reads(path)
    doc = merge(doc, load_params_file(path))
    if overrides:
        doc = merge(doc, overrides)
    vehicle_keys = ('vehicle', 'thrusters', 'esc', 'sensors', 'estimator', 'realism')
    gain_keys = ('controller', 'observer')
    check_keys(doc, ('vehicle', 'thrusters') + gain_keys + ('scenario', 'trajectory'),
               ('esc', 'sensors', 'estimator', 'realism', 'noise', 'plant', 'load', 'events'), '')
    nominal = VehicleParams.from_mapping(sub_mapping(doc, 'vehicle', ''))
    thrusters = ThrusterConfig.from_mapping(sub_mapping(doc, 'thrusters', ''))
    if 'esc' in doc:  # a vehicle's file with its ESCs (uwv-thruster-pwm's; no simulated thruster uses it)
        from uwv_thrusters.pwm import EscSpec, PwmMap

        PwmMap(EscSpec.from_mapping(sub_mapping(doc, 'esc', '')), thrusters)
    obs = sub_mapping(doc, 'observer', '')
    scen = Scenario.from_mapping({k: doc[k] for k in doc if k not in vehicle_keys + gain_keys})
    if duration is not None or seed is not None:
        from dataclasses import replace

        scen = replace(
            scen,
            duration=scen.duration if duration is None
            else as_float(duration, 'duration', minimum=0.0, strict_min=True),
            seed=scen.seed if seed is None else as_int(seed, 'seed', minimum=0),
        )
    realism = Realism.from_mapping(sub_mapping(doc, 'realism', '') if 'realism' in doc else {})
    realism.check_thrusters(thrusters.count)
    realism.dead_time_steps(scen.control_period)
    sensors = SensorSpecs.from_mapping(sub_mapping(doc, 'sensors', '') if 'sensors' in doc else {})
    sensors.schedules(scen.control_period)
    case = Case(
        controller_name=controller,
        nominal=nominal,
        plant_vehicle=realism.apply(scen.plant.apply(nominal)),
        thrusters=thrusters,
        gains={'controller': sub_mapping(doc, 'controller', ''), 'observer': obs},
        scenario=scen,
        realism=realism,
        sensors=sensors,
        estimator=EstimatorGains.from_mapping(sub_mapping(doc, 'estimator', '') if 'estimator' in doc else {}),
        observer_name=observer,
    )
    case.make_controller()  # validates the controller group now, with its key names
    case.make_observer()  # and the observer's
    return case
