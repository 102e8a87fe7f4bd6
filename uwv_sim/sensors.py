"""Leonard's sensors in the simulator: a pressure (depth) sensor and an IMU.

What the vehicle's drivers would publish, from the true state: readings sampled at each
sensor's rate, published after its delay (``uwv_estimation.specs``: whole numbers of control
periods), with the noise, resolution, bias and drift of ``sensors.*``:

- depth: p = p_atm + rho g z_p + n, n ~ N(0, (rho g s_z)^2), rounded to the resolution, with z_p
  the depth of the pressure port (``sensors.depth.position``; the origin's z when it is zero);
- IMU orientation: the true (phi, theta, psi) plus white noise, and on yaw the start offset and
  a drift growing linearly with time (the gyro's bias instability), as a quaternion;
- IMU rates: the true (p, q, r) plus the residual bias and white noise of s = density sqrt(rate/2),
  the bias and noise in the IMU's own axes: an IMU mounted rotated (``sensors.imu.mount_rpy``)
  reads the noisy orientation and the true rates in its axes (``uwv_estimation.mounting``).

Seeded: the depth sensor and the IMU draw from two independent streams spawned from
``SeedSequence(seed)``, so the same seed gives the same readings in process and in the node.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from uwv_estimation.attitude import euler_to_quaternion, wrap
from uwv_estimation.mounting import DepthPort, ImuMount
from uwv_estimation.specs import DepthReading, ImuReading, SensorSpecs

__all__ = ['LeonardSensors']


class LeonardSensors:
    """``readings(k, x)``: the readings published at step k, given the true state x(t_k)."""

    def __init__(self, specs: SensorSpecs, control_period: float, seed: int) -> None:
        self.specs = specs
        self.T = control_period
        self.period_ns = int(round(control_period * 1e9))
        self.depth_schedule, self.imu_schedule = specs.schedules(control_period)
        ss_depth, ss_imu = np.random.SeedSequence(seed).spawn(2)
        self.rng_depth = np.random.default_rng(ss_depth)
        self.rng_imu = np.random.default_rng(ss_imu)
        self._depth: deque[tuple[int, DepthReading]] = deque()
        self._imu: deque[tuple[int, ImuReading]] = deque()
        # the normals are drawn in chunks: the same streams as drawing one (depth) or six (IMU)
        # at a time, at a fraction of the cost per call
        self._zd = np.empty(0)
        self._zi = np.empty((0, 6))
        self._id = self._ii = 0
        imu = specs.imu
        self._gyro = (float(imu.gyro_bias[0]), float(imu.gyro_bias[1]), float(imu.gyro_bias[2]), imu.gyro_std)
        mount, port = ImuMount(imu.mount_rpy), DepthPort(specs.depth.position)
        self.mount = None if mount.identity else mount
        self.port = None if port.at_origin else port

    CHUNK = 512

    def _sample_depth(self, k: int, x: np.ndarray) -> DepthReading:
        d = self.specs.depth
        if self._id >= self._zd.size:
            self._zd = self.rng_depth.standard_normal(self.CHUNK)
            self._id = 0
        n = self._zd[self._id]
        self._id += 1
        z = float(x[2])
        if self.port is not None:
            z += self.port.below_origin(float(x[3]), float(x[4]))
        p = d.pressure(z) + d.water_density * d.gravity * d.noise_std * n
        if d.resolution > 0.0:
            p = d.resolution * round(p / d.resolution)
        return DepthReading(k * self.period_ns, float(p))

    def _sample_imu(self, k: int, x: np.ndarray) -> ImuReading:
        s = self.specs.imu
        if self._ii >= self._zi.shape[0]:
            self._zi = self.rng_imu.standard_normal((self.CHUNK, 6))
            self._ii = 0
        z = self._zi[self._ii].tolist()
        self._ii += 1
        t = k * self.T
        phi = float(x[3]) + s.roll_pitch_noise_std * z[0]
        theta = float(x[4]) + s.roll_pitch_noise_std * z[1]
        psi = wrap(float(x[5]) + s.yaw_offset + s.yaw_drift * t + s.yaw_noise_std * z[2])
        bp, bq, br, sg = self._gyro
        q = euler_to_quaternion(phi, theta, psi)
        if self.mount is None:
            rp, rq, rr = float(x[9]), float(x[10]), float(x[11])
        else:
            q, rs = self.mount.to_sensor(q, x[9:12])
            rp, rq, rr = rs.tolist()
        rates = np.array([rp + bp + sg * z[3], rq + bq + sg * z[4], rr + br + sg * z[5]])
        return ImuReading(k * self.period_ns, q, rates)

    def readings(self, k: int, x: np.ndarray) -> tuple[list[DepthReading], list[ImuReading]]:
        """Sample what is due at step k, then return what is published at step k (oldest first)."""
        ds, im = self.depth_schedule, self.imu_schedule
        if k % ds.period == 0:
            self._depth.append((k + ds.delay, self._sample_depth(k, x)))
        if k % im.period == 0:
            self._imu.append((k + im.delay, self._sample_imu(k, x)))
        depth = []
        while self._depth and self._depth[0][0] <= k:
            depth.append(self._depth.popleft()[1])
        imu = []
        while self._imu and self._imu[0][0] <= k:
            imu.append(self._imu.popleft()[1])
        return depth, imu

