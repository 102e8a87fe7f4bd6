"""``uwv-estimator``: Leonard's depth sensor and IMU -> the estimated state on ``/uwv/odom``.

Inputs: ``/uwv/sensors/depth`` (``sensor_msgs/FluidPressure``), ``/uwv/sensors/imu``
(``sensor_msgs/Imu``), both stamped with their sample time, and ``/clock``. Output, once per
control step t_k: ``/uwv/odom`` stamped t_k (eta, nu as in docs/design.md; x, y, u, v are not
observed and stay 0).

Lockstep (the default): the odometry for t_k is computed from exactly the readings published at
step k, which the sensors' schedules (``sensors.*.rate`` and ``delay``, whole control periods)
name: the depth reading sampled at t_k - d_depth if one is due, the IMU reading sampled at
t_k - d_imu if one is due. The step waits until those readings have all come, in whatever
order they arrive, so the result is the in-process runner's to the last bit. A reading names
its own step (its sample time plus its sensor's delay), so a step with a reading due goes as
soon as the last one is in, without waiting for /clock (one delivery less on the critical
path); a step with none due goes on /clock t_k.

Realtime (``mode:=realtime``): the step t_k goes as soon as the IMU reading that names it has
come (the IMU is read every control period), or on /clock t_k if that comes first, with the
readings that have arrived so far; a reading that comes after its step is used in the next.
On a vehicle, the drivers publish the two sensor topics and the IMU stream is the control tick.
"""

from __future__ import annotations

import numpy as np

from uwv_dynamics.errors import ConfigError
from uwv_estimation.estimator import EstimatorGains, StateEstimator
from uwv_estimation.specs import DepthReading, ImuReading, SensorSpecs
from uwv_ros import graph
from uwv_ros.node import UwvNode, run
from uwv_ros.params import declare_groups, declare_mode
from uwv_wire.codec import wire as cdr


class EstimatorNode(UwvNode):
    NODE_NAME = graph.ESTIMATOR

    def __init__(self) -> None:
        super().__init__(graph.ESTIMATOR)
        self.mode = declare_mode(self)
        doc = declare_groups(self, ('sensors', 'estimator', 'scenario'))
        period = float(doc.get('scenario', {}).get('control_period', 0.01))
        if not period > 0.0:
            raise ConfigError(f'scenario.control_period: expected a period > 0 s, got {period!r}')
        self.sensors = SensorSpecs.from_mapping(doc.get('sensors', {}))
        self.depth_schedule, self.imu_schedule = self.sensors.schedules(period)
        self.estimator = StateEstimator(EstimatorGains.from_mapping(doc.get('estimator', {})), self.sensors, period)
        self.period_ns = int(round(period * 1e9))
        # load the compiled kernels now (a throw-away estimator), not in the first control step
        warm = StateEstimator(self.estimator.gains, self.sensors, period)
        q = np.array([0.0, 0.0, 0.0, 1.0])
        warm.update(0, [DepthReading(0, self.sensors.depth.pressure(0.0))], [ImuReading(0, q, np.zeros(3))])
        cdr.imu(cdr.write_imu(0, q, np.zeros(3), 0.0, 0.0))
        cdr.fluid_pressure(cdr.write_fluid_pressure(0, 1e5, 0.0))
        self.pub_odom = self.graph_publisher('/uwv/odom')
        self.graph_subscription('/clock', self.on_clock, raw=True)
        self.graph_subscription('/uwv/sensors/depth', self.on_depth, raw=True)
        self.graph_subscription('/uwv/sensors/imu', self.on_imu, raw=True)
        self.ticks: list[int] = []
        self.depth: dict[int, DepthReading] = {}
        self.imu: dict[int, ImuReading] = {}
        self.last_ns = -1

    def on_clock(self, msg) -> None:
        ns = cdr.clock_ns(msg)
        if ns > self.last_ns and ns not in self.ticks:
            self.ticks.append(ns)
            self.process()

    def on_depth(self, msg) -> None:
        parsed = self.parse(cdr.fluid_pressure, msg, '/uwv/sensors/depth')
        if parsed is not None:
            self.depth[parsed[0]] = DepthReading(*parsed)
            if self.mode == 'lockstep':
                self._tick_of(parsed[0], self.depth_schedule)
            self.process()

    def on_imu(self, msg) -> None:
        parsed = self.parse(cdr.imu, msg, '/uwv/sensors/imu')
        if parsed is not None:
            ns, q, w = parsed
            self.imu[ns] = ImuReading(ns, q, w)
            # in both modes the IMU reading names its step (in realtime it is the control
            # tick: one delivery less than waiting for /clock)
            self._tick_of(ns, self.imu_schedule)
            self.process()

    def _tick_of(self, stamp_ns: int, schedule) -> None:
        """A reading sampled at ``stamp_ns`` is published at step sample + delay: that step is due."""
        ns = (stamp_ns // self.period_ns + schedule.delay) * self.period_ns
        if ns > self.last_ns and ns not in self.ticks:
            self.ticks.append(ns)
            self.ticks.sort()

    def _take(self, store: dict, schedule, k: int) -> list | None:
        """Lockstep: the reading due at step k (a list of 0 or 1), or None while it is missing."""
        if not schedule.due(k):
            return []
        stamp = schedule.sample_step(k) * self.period_ns
        return [store[stamp]] if stamp in store else None

    def process(self) -> None:
        while self.ticks:
            ns = self.ticks[0]
            if self.mode == 'lockstep':
                k = ns // self.period_ns
                depth = self._take(self.depth, self.depth_schedule, k)
                imu = self._take(self.imu, self.imu_schedule, k)
                if depth is None or imu is None:
                    return
            else:
                depth = [self.depth[s] for s in sorted(self.depth) if s <= ns]
                imu = [self.imu[s] for s in sorted(self.imu) if s <= ns]
            self.ticks.pop(0)
            for r in depth:
                self.depth.pop(r.stamp_ns, None)
            for r in imu:
                self.imu.pop(r.stamp_ns, None)
            for store in (self.depth, self.imu):  # readings older than the step can no longer be used
                for old in [s for s in store if s < ns - 100 * self.period_ns]:
                    del store[old]
            eta, nu = self.estimator.update(ns, depth, imu)
            self.pub_odom.publish(cdr.write_odometry(ns, eta, nu))
            self.last_ns = ns


def main(args=None) -> None:
    run(EstimatorNode, args)


if __name__ == '__main__':
    main()
