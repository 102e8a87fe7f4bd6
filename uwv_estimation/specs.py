"""What the vehicle knows of its sensors: the ``sensors`` params group, and the readings.

The readings are what a driver publishes: ``DepthReading`` is a ``sensor_msgs/FluidPressure``
(absolute pressure [Pa], stamped with its sample time), ``ImuReading`` a ``sensor_msgs/Imu``
(orientation as a quaternion of the zyx Euler angles, body angular rate [rad/s]). The rates
and delays are whole numbers of control periods, so that in lockstep the estimator knows which
readings belong to step k (docs/design.md, section 4): a sensor of period n T and delay d T
samples at steps j n and its reading is available at step j n + d.

Values, ranges and sources: docs/plant_realism.md (from ../shared/reference/realism_sources.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from uwv_dynamics.errors import ConfigError
from uwv_dynamics.schema import build, param, specs
from uwv_dynamics.validation import check_keys, sub_mapping

__all__ = ['DepthSensorSpec', 'ImuSpec', 'SensorSpecs', 'DepthReading', 'ImuReading', 'Schedule']


class DepthReading(NamedTuple):
    stamp_ns: int  # sample time
    pressure: float  # absolute [Pa]


class ImuReading(NamedTuple):
    stamp_ns: int  # sample time
    quaternion: np.ndarray  # (x, y, z, w) of the zyx Euler angles (phi, theta, psi)
    angular_velocity: np.ndarray  # body (p, q, r) [rad/s]


@dataclass(frozen=True)
class DepthSensorSpec:
    """A pressure sensor (MS5837-02BA class, as a Bar02, at OSR 8192) at ``position`` on the body."""

    rate: float = param('rate', 'float', 'sample rate (the estimator stops if the readings come at under 0.75 '
                        'times it: uwv_estimation.timing)', 'Hz', minimum=0.0, strict_min=True, default=50.0)
    delay: float = param('delay', 'float', 'sample-to-publication delay', 's', minimum=0.0, default=0.02)
    noise_std: float = param('noise_std', 'float', 'white noise, as depth', 'm', minimum=0.0, default=0.00016)
    resolution: float = param('resolution', 'float', 'output quantisation', 'Pa', minimum=0.0, default=1.0)
    water_density: float = param('water_density', 'float', 'water density (fresh, 25 C)', 'kg/m^3',
                                 minimum=0.0, strict_min=True, default=997.0)
    atmospheric_pressure: float = param('atmospheric_pressure', 'float', 'pressure at the surface', 'Pa',
                                        minimum=0.0, default=101325.0)
    gravity: float = param('gravity', 'float', 'gravitational acceleration', 'm/s^2', minimum=0.0,
                           strict_min=True, default=9.81)
    position: np.ndarray = param('position', 'floats', 'where the pressure port is, x y z in the body\'s FRD axes '
                                 'from the body origin (the CG): the estimator takes the origin\'s depth from the '
                                 'port\'s with its attitude (uwv_estimation.mounting). 0 0 0: at the origin',
                                 'm', size=3, default=[0.0, 0.0, 0.0])

    #: [m] a reading that puts the sensor more than this above the surface is no vehicle's: the
    #: weather moves the surface pressure by +-4 kPa (+-0.4 m); a pressure in hPa, mbar or kPa, a
    #: gauge pressure (0 at the surface: 10.4 m above it), or an atmospheric_pressure of a place
    #: some 900 m lower (10 kPa) is more (docs/vehicle.md)
    ABOVE_SURFACE_LIMIT = 1.0

    @property
    def reading_variance(self) -> float:
        """[m^2] of a reading as depth: the white noise and the quantisation of the resolution
        (a uniform error of one step, step^2 / 12)."""
        return self.noise_std ** 2 + self.resolution ** 2 / (12.0 * (self.water_density * self.gravity) ** 2)

    def depth(self, pressure: float) -> float:
        """Depth [m] of an absolute pressure reading (hydrostatics)."""
        return (pressure - self.atmospheric_pressure) / (self.water_density * self.gravity)

    def implausible(self, pressure: float) -> str | None:
        """Why a reading cannot be a vehicle's (more than ABOVE_SURFACE_LIMIT above the surface),
        or None."""
        d = self.depth(pressure)
        if d >= -self.ABOVE_SURFACE_LIMIT:
            return None
        return (f'{pressure:.6g} Pa is {-d:.2f} m above the surface (sensors.depth.atmospheric_pressure '
                f'{self.atmospheric_pressure:.6g} Pa): FluidPressure is the absolute pressure in Pa; a reading '
                'in hPa or kPa, a gauge pressure, or the surface pressure of another altitude?')

    def pressure(self, depth: float) -> float:
        return self.atmospheric_pressure + self.water_density * self.gravity * depth


@dataclass(frozen=True)
class ImuSpec:
    """An AHRS (attitude from gyro, accelerometer and magnetometer fusion) and its gyro."""

    rate: float = param('rate', 'float', 'output rate (the estimator stops if the readings come at under 0.75 '
                        'times it: uwv_estimation.timing)', 'Hz', minimum=0.0, strict_min=True, default=100.0)
    delay: float = param('delay', 'float', 'sample-to-publication delay (fusion, tether link)', 's',
                         minimum=0.0, default=0.01)
    roll_pitch_noise_std: float = param('roll_pitch_noise_std', 'float', 'white noise on roll and pitch',
                                        'rad', minimum=0.0, default=5.0e-5)
    yaw_noise_std: float = param('yaw_noise_std', 'float', 'white noise on yaw', 'rad', minimum=0.0,
                                 default=5.0e-5)
    yaw_offset: float = param('yaw_offset', 'float', 'heading error at the start (heading referenced at '
                              'the start of a run: 0)', 'rad', default=0.0)
    yaw_drift: float = param('yaw_drift', 'float', 'heading drift (gyro bias instability)', 'rad/s',
                             default=2.1e-5)
    gyro_noise_density: float = param('gyro_noise_density', 'float', 'rate noise density', 'rad/s/sqrt(Hz)',
                                      minimum=0.0, default=8.7e-5)
    gyro_bias: np.ndarray = param('gyro_bias', 'floats', 'rate bias left after the boot calibration, p q r',
                                  'rad/s', size=3, default=[2.0e-4, -1.5e-4, 1.0e-4])
    mount_rpy: np.ndarray = param('mount_rpy', 'floats', 'how the IMU is mounted: roll pitch yaw (zyx Euler '
                                  'angles) of its FRD axes in the body\'s; the estimator turns its readings into the '
                                  'body\'s axes (uwv_estimation.mounting). 0 0 0: its axes are the body\'s; pi 0 0: '
                                  'upside down', 'rad', size=3, default=[0.0, 0.0, 0.0])
    frame_id: str = param('frame_id', 'str', 'header.frame_id of the readings: the frame their rates are '
                          'in, forward-starboard-down (FRD; the body\'s unless mount_rpy says otherwise), with '
                          'the orientation relative to world_ned. The '
                          'estimator stops at a reading in any other frame: a REP 103 driver (FLU body, ENU '
                          'world, frame base_link or imu_link) needs a conversion first (docs/vehicle.md)',
                          default='base_link_frd')

    @property
    def gyro_std(self) -> float:
        """Per-sample rate noise: density x sqrt(bandwidth), bandwidth rate / 2."""
        return self.gyro_noise_density * float(np.sqrt(self.rate / 2.0))


class Schedule(NamedTuple):
    period: int  # control periods between samples
    delay: int  # control periods from sample to publication

    def due(self, k: int) -> bool:
        """Whether a reading is published at step k."""
        return k >= self.delay and (k - self.delay) % self.period == 0

    def sample_step(self, k: int) -> int:
        return k - self.delay

    def count(self, steps: int) -> int:
        """Readings published in steps 0 .. steps - 1."""
        return 0 if steps <= self.delay else (steps - 1 - self.delay) // self.period + 1


def _whole(value: float, T: float, name: str) -> int:
    n = value / T
    if abs(n - round(n)) > 1e-6 * max(1.0, n):
        raise ConfigError(f'{name}: expected a whole number of control periods ({T:g} s), got {value:g} s')
    return int(round(n))


@dataclass(frozen=True)
class SensorSpecs:
    """The ``sensors`` group: ``sensors.depth.*`` and ``sensors.imu.*``."""

    depth: DepthSensorSpec
    imu: ImuSpec

    @classmethod
    def from_mapping(cls, d: dict[str, Any] | None, where: str = 'sensors') -> SensorSpecs:
        d = d or {}
        check_keys(d, (), ('depth', 'imu'), where)
        depth = build(DepthSensorSpec, sub_mapping(d, 'depth', where) if 'depth' in d else {}, f'{where}.depth')
        imu = build(ImuSpec, sub_mapping(d, 'imu', where) if 'imu' in d else {}, f'{where}.imu')
        if not imu.frame_id or imu.frame_id != imu.frame_id.strip():
            raise ConfigError(f'{where}.imu.frame_id: expected a frame name (no spaces around it), '
                              f'got {imu.frame_id!r}')
        # zyx Euler angles describe every rotation with these bounds; a mount written in degrees
        # is mostly out of them
        phi, theta, psi = (float(a) for a in imu.mount_rpy)
        if not (abs(phi) <= math.pi + 1e-9 and abs(theta) <= math.pi / 2 + 1e-9 and abs(psi) <= math.pi + 1e-9):
            raise ConfigError(f'{where}.imu.mount_rpy: expected roll and yaw in [-pi, pi] and pitch in '
                              f'[-pi/2, pi/2], in rad, got {imu.mount_rpy.tolist()} (if those are degrees: '
                              f'{[round(math.radians(a), 6) for a in (phi, theta, psi)]} rad)')
        if np.any(np.abs(depth.position) > cls.POSITION_LIMIT):
            raise ConfigError(f'{where}.depth.position: expected each of x y z within '
                              f'{cls.POSITION_LIMIT:g} m of the body origin, in m, got {depth.position.tolist()} '
                              '(mm or cm?)')
        return cls(depth, imu)

    #: [m] a pressure port further than this from the CG along any axis is on no vehicle the
    #: package is for (Leonard is 0.75 m long; a work-class ROV some 3 m): a position in cm or mm
    POSITION_LIMIT = 3.0

    def schedules(self, control_period: float, where: str = 'sensors') -> tuple[Schedule, Schedule]:
        """(depth, imu) schedules in control periods; rates and delays must be whole multiples."""
        out = []
        for name, s in (('depth', self.depth), ('imu', self.imu)):
            period = _whole(1.0 / s.rate, control_period, f'{where}.{name}.rate (its period)')
            if period < 1:
                raise ConfigError(f'{where}.{name}.rate: expected at most one reading per control period '
                                  f'({1.0 / control_period:g} Hz), got {s.rate:g} Hz')
            out.append(Schedule(period, _whole(s.delay, control_period, f'{where}.{name}.delay')))
        return out[0], out[1]

    @staticmethod
    def tables():
        """(prefix, Spec table) of the group, for the ROS declarations."""
        return (('sensors.depth', [s for _, s in specs(DepthSensorSpec)]),
                ('sensors.imu', [s for _, s in specs(ImuSpec)]))
