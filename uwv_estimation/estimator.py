"""The state estimator: depth-sensor and IMU readings -> (eta, nu) at every control step.

Leonard measures depth (pressure) and attitude and body rates (IMU); nothing measures x, y, u
or v (no DVL, no positioning in the pool). So:

- **depth z and its rate**: a two-state Kalman filter (z, z_dot) with a white-acceleration
  model (Bar-Shalom, Li & Kirubarajan 2001, Sec. 6.3.2, the discretised white-noise
  acceleration model): predict every control period T,
      F = [[1, T], [0, 1]],  Q = s_a^2 [[T^4/4, T^3/2], [T^3/2, T^2]],
  and update with each pressure reading converted to depth, R = s_z^2 + q^2/12 (white noise
  plus quantisation). A reading sampled D seconds ago is compared with the prediction for its
  sample time, H = [1, -D] (constant-velocity back-propagation);
- **phi, theta, psi** from the IMU's orientation, brought forward over the reading's delay with
  the measured rates (Fossen Eq. 2.29: Theta_dot = T(Theta) omega); **p, q, r** from the gyro;
- **w** from z_dot through the kinematics (Fossen Eq. 2.19, u = v = 0):
      z_dot = -sin(theta) u + cos(theta) sin(phi) v + cos(theta) cos(phi) w;
- **x, y, u, v**: not observed; held at their initial values (0). The paper's experiments
  control depth and yaw only, and so do ours (``controller.controlled_dofs``).

Each IMU reading is first turned into the body's axes (``sensors.imu.mount_rpy``), and each
pressure reading's depth is the port's (``sensors.depth.position``): the CG's is taken with the
roll and pitch of the IMU reading sampled with it (``uwv_estimation.mounting``; nothing of this
runs when both are zero). A reading of a roll or pitch beyond ``tilt_limit`` raises
:class:`uwv_dynamics.errors.SensorError`: no ROV floats so, and an IMU mounted rotated, unsaid,
reads so (``uwv_estimation.imu_check.tilt_problem``).

Every IMU reading also goes to :class:`uwv_estimation.imu_check.ImuRateCheck`: over a turn of
20 deg the gyro's yaw rate must integrate to the orientation's change of heading, or ``update``
raises :class:`uwv_dynamics.errors.SensorError` (``check_imu_rates``).

Before the first depth reading the filter holds its prior (z0, 0) with ``initial_depth_std``.

**The depth gate** (``depth_gate``, ``depth_gate_reset``). A pressure sensor on a tether or an
I2C bus gives the odd reading that no vehicle's motion explains; taken, one reading metres off
moves the state by most of it (the gain on a reading is about 0.6 here) and the heave rate by
hundreds of m/s, and the depth loop answers with full thrust. A reading whose innovation
exceeds ``depth_gate`` standard deviations of S (10 by default, a normalised innovation test,
Bar-Shalom et al. 2001, ch. 5; the 12 paper cases reach 1.4) is left out and counted
(``left_out``). After ``depth_gate_reset`` such readings in a row the depth did change (or the
filter was wrong): it starts again from the reading (z = the reading, z_dot = 0, the prior's
covariance; ``restarts``). The prior is a guess, so the first reading is never gated.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from uwv_dynamics.errors import SensorError
from uwv_dynamics.schema import build, param, specs

from .attitude import euler_to_quaternion, quaternion_to_euler, wrap
from .imu_check import ImuRateCheck, tilt_problem
from .mounting import DepthPort, ImuMount
from .specs import DepthReading, ImuReading, SensorSpecs

__all__ = ['EstimatorGains', 'StateEstimator', 'quaternion_to_euler', 'euler_to_quaternion', 'wrap']


def _brought(phi: float, theta: float, psi: float, p: float, q: float, r: float,
             dt: float) -> tuple[float, float, float]:
    """An attitude dt seconds on with body rates (p, q, r): Fossen Eq. 2.29,
    Theta_dot = T(Theta) omega, over dt."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth = max(math.cos(theta), 1e-3)
    phi_dot = p + (sphi * q + cphi * r) * math.tan(theta)
    theta_dot = cphi * q - sphi * r
    psi_dot = (sphi * q + cphi * r) / cth
    return phi + phi_dot * dt, theta + theta_dot * dt, psi + psi_dot * dt


@dataclass(frozen=True)
class EstimatorGains:
    """The ``estimator`` group."""

    accel_std: float = param('accel_std', 'float', 'depth filter: white-acceleration process noise s_a',
                             'm/s^2', minimum=0.0, strict_min=True, default=2.0)
    initial_depth: float = param('initial_depth', 'float', 'prior depth before the first reading', 'm',
                                 default=0.0)
    initial_depth_std: float = param('initial_depth_std', 'float', 'prior standard deviation of the depth',
                                     'm', minimum=0.0, strict_min=True, default=0.05)
    compensate_delay: bool = param('compensate_delay', 'bool', 'bring readings forward over their delay',
                                   default=True)
    check_imu_rates: bool = param('check_imu_rates', 'bool', 'stop (SensorError) when the IMU\'s yaw rate does '
                                  'not integrate to its heading\'s change over a turn: rates in deg/s, or of the '
                                  'other sign convention (uwv_estimation.imu_check)', default=True)

    tilt_limit: float = param('tilt_limit', 'float', 'stop (SensorError) at an IMU reading of a roll or pitch '
                              'beyond this: no ROV floats so, and an IMU mounted rotated reads so until '
                              'sensors.imu.mount_rpy says how (uwv_estimation.imu_check.tilt_problem); pi: never',
                              'rad', minimum=0.0, strict_min=True, maximum=math.pi, default=math.radians(60.0))

    depth_gate: float = param('depth_gate', 'float', 'leave out a pressure reading whose depth is more than this '
                              'many standard deviations of the filter\'s prediction from it (a glitch of the sensor '
                              'or its link; the 12 paper cases reach 1.4); 0: take every reading', 'sigma',
                              minimum=0.0, default=10.0)
    depth_gate_reset: int = param('depth_gate_reset', 'int', 'after this many pressure readings in a row left out, '
                                  'the depth filter restarts from the reading (the depth did change)',
                                  minimum=1, default=5)

    @classmethod
    def from_mapping(cls, d, where: str = 'estimator') -> EstimatorGains:
        return build(cls, d or {}, where)

    @staticmethod
    def table():
        return [s for _, s in specs(EstimatorGains)]


class StateEstimator:
    """``update(t_k, depth readings, imu readings) -> (eta, nu)``, once per control step."""

    def __init__(self, gains: EstimatorGains, sensors: SensorSpecs, control_period: float) -> None:
        self.gains = gains
        self.sensors = sensors
        self.T = T = control_period
        s2 = gains.accel_std ** 2
        self.q = (s2 * T ** 4 / 4.0, s2 * T ** 3 / 2.0, s2 * T ** 2)  # Q00, Q01, Q11
        d = sensors.depth
        self.R = d.reading_variance
        # the filter in scalars (a 2-state filter in numpy costs more in call overhead than in math)
        self._start_filter(gains.initial_depth)
        self.att = (0.0, 0.0, 0.0)  # phi, theta, psi (Python floats: numpy scalars are slow in scalar math)
        self.rates = (0.0, 0.0, 0.0)  # p, q, r
        self.imu_stamp_ns: int | None = None
        self.started = False
        self.rate_check = ImuRateCheck() if gains.check_imu_rates else None
        mount, port = ImuMount(sensors.imu.mount_rpy), DepthPort(sensors.depth.position)
        self.mount = None if mount.identity else mount  # (None: nothing to do, and nothing done)
        self.port = None if port.at_origin else port
        # with a port off the origin: the IMU's recent roll and pitch, (stamp, phi, theta, p, q, r),
        # for the attitude at each pressure reading's sample time
        self.recent: deque[tuple[int, float, float, float, float, float]] = deque(maxlen=16)
        # the depth gate: readings left out in all and in a row, restarts, the last one left out
        # (its stamp, depth, distance from the prediction [m] and in standard deviations)
        self.depth_taken = False  # the prior is a guess, not gated against
        self.left_out = self.out_in_a_row = self.restarts = 0
        self.last_left_out: tuple[int, float, float, float] | None = None

    @property
    def z(self) -> np.ndarray:
        """The depth filter's state (z, z_dot)."""
        return np.array([self.z0, self.z1])

    @property
    def P(self) -> np.ndarray:
        return np.array([[self.p00, self.p01], [self.p01, self.p11]])

    def _start_filter(self, z0: float) -> None:
        """The depth filter at (z0, 0) with the prior's covariance: at the start, and after
        ``depth_gate_reset`` readings in a row were left out."""
        self.z0, self.z1 = z0, 0.0
        self.p00, self.p01, self.p11 = self.gains.initial_depth_std ** 2, 0.0, 0.1 ** 2

    def _attitude_at(self, t_ns: int) -> tuple[float, float, float]:
        """The newest IMU attitude brought to t_ns with its rates."""
        return _brought(*self.att, *self.rates, (t_ns - self.imu_stamp_ns) * 1e-9)

    def _port_below_origin(self, stamp_ns: int) -> float:
        """How far the pressure port was below the origin when a reading was sampled: with the
        roll and pitch of the last IMU reading sampled by then (the oldest kept if none was),
        brought to that time with its rates; level before any IMU reading."""
        if not self.recent:
            return self.port.below_origin(0.0, 0.0)
        ns, phi, theta, p, q, r = max((e for e in self.recent if e[0] <= stamp_ns), default=min(self.recent))
        if self.gains.compensate_delay:
            phi, theta, _ = _brought(phi, theta, 0.0, p, q, r, (stamp_ns - ns) * 1e-9)
        return self.port.below_origin(phi, theta)

    def update(self, t_ns: int, depth: list[DepthReading], imu: list[ImuReading]) -> tuple[np.ndarray, np.ndarray]:
        T = self.T
        if self.started:  # predict from t_k-1 to t_k: x <- F x, P <- F P F^T + Q, F = [[1, T], [0, 1]]
            self.z0 += T * self.z1
            self.p00 += 2.0 * T * self.p01 + T * T * self.p11 + self.q[0]
            self.p01 += T * self.p11 + self.q[1]
            self.p11 += self.q[2]
        self.started = True
        check, mount, tilt = self.rate_check, self.mount, self.gains.tilt_limit
        for r in (imu if check is not None else imu[-1:]):  # the state takes the newest; the check each
            q, w = r.quaternion, r.angular_velocity
            if mount is not None:  # the IMU's axes -> the body's (uwv_estimation.mounting)
                q, w = mount.to_body(q, w)
            self.att = quaternion_to_euler(q)
            self.rates = (float(w[0]), float(w[1]), float(w[2]))
            self.imu_stamp_ns = r.stamp_ns
            if abs(self.att[0]) > tilt or abs(self.att[1]) > tilt:
                raise SensorError(tilt_problem(self.att[0], self.att[1], tilt))
            if self.port is not None:
                self.recent.append((r.stamp_ns, self.att[0], self.att[1], *self.rates))
            if check is not None:
                why = check.add(r.stamp_ns, *self.att, *self.rates)
                if why is not None:
                    raise SensorError(why)
        for r in depth:  # update with H = [1, -lag]: the reading is compared at its sample time
            lag = (t_ns - r.stamp_ns) * 1e-9 if self.gains.compensate_delay else 0.0
            ph0 = self.p00 - lag * self.p01  # P H^T
            ph1 = self.p01 - lag * self.p11
            S = ph0 - lag * ph1 + self.R
            k0, k1 = ph0 / S, ph1 / S
            z = self.sensors.depth.depth(r.pressure)
            if self.port is not None:  # the port's depth -> the origin's, at the reading's sample time
                z -= self._port_below_origin(r.stamp_ns)
            innovation = z - (self.z0 - lag * self.z1)
            gate = self.gains.depth_gate
            if gate > 0.0 and self.depth_taken and innovation * innovation > gate * gate * S:
                self.left_out += 1
                self.out_in_a_row += 1
                self.last_left_out = (r.stamp_ns, z, innovation, abs(innovation) / math.sqrt(S))
                if self.out_in_a_row < self.gains.depth_gate_reset:
                    continue
                # that many in a row: the depth did change; the filter starts again from this reading
                self.restarts += 1
                self.out_in_a_row = 0
                self._start_filter(z)
                continue
            self.depth_taken = True
            self.out_in_a_row = 0
            self.z0 += k0 * innovation
            self.z1 += k1 * innovation
            self.p00 -= k0 * ph0
            self.p01 -= k0 * ph1
            self.p11 -= k1 * ph1
        phi, theta, psi = self.att
        p, q, r_ = self.rates
        if self.imu_stamp_ns is not None and self.gains.compensate_delay:
            phi, theta, psi = self._attitude_at(t_ns)
        cphi, cth = math.cos(phi), math.cos(theta)
        w = self.z1 / max(cth * cphi, 1e-3)
        eta = np.array([0.0, 0.0, self.z0, wrap(phi), wrap(theta), wrap(psi)])
        nu = np.array([0.0, 0.0, w, p, q, r_])
        return eta, nu
