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

Realtime only, ``sensor_timeout`` (s of sensor time, default 0.1): the estimator publishes the
state of step t_k only while both sensors are alive: not while the newest IMU or depth reading
is older than the timeout at t_k. From the first step, the sensors have the timeout's grace:
their first readings come a step or two after the first step. A sensor that dies, or drivers
the node cannot hear, stop the odometry and with it the controller's commands (the drivers'
failsafe then stops the thrusters), instead of the loop going on with a dead-reckoned state.
It logs each silence once (at the start: once the grace has passed with a sensor unheard), and
the resumption.

``prior`` (``scenario``, the default, or ``none``, realtime only): the state of the steps
before both sensors have been heard. ``scenario``: the scenario's initial state, the filter's
prior, as at lockstep's step 0; in simulation that is where the vehicle starts. ``none``: no
odometry until both sensors have been heard, so the first state is that of the first step
with both readings. On a vehicle the prior is not where the vehicle is: a vehicle at 0.10 m
was at 0 m for the first two steps, and the controller commanded on that; with no sensor
heard at all, for the whole 0.1 s grace (``scripts/run_vehicle.sh`` sets ``none``).

``start`` (``now``, the default, or ``connected``, realtime only): with ``connected`` no step
goes until every node of the loop has announced that its endpoints are matched, so on a
vehicle whose drivers run already the first odometry, and with it the first command, is one
the recorder and every other reader can have (``scripts/run_vehicle.sh`` sets it).

What the drivers give is checked, each with a line naming the cause and exit 2: every IMU
reading's frame (``sensors.imu.frame_id``), each pressure (more than 1 m above the surface is
rejected), the rates on the first readings (``uwv_estimation.timing``: under 0.75 times
``sensors.*.rate``; realtime, a note when they arrive much later than ``sensors.*.delay``
says, or before they were sampled) and the IMU's rates against its orientation over every turn
(``uwv_estimation.imu_check``, ``estimator.check_imu_rates``). The gyro's bias about the
heading (``GyroBias``) is a warning, once, when it is beyond 0.1 deg/s after 10 s of readings
(and at every minute after): the loop runs on, with a yaw error that grows with it.

``sensor_qos`` (``reliable``, the default, or ``best_effort``): the QoS of the two sensor
subscriptions (:func:`uwv_ros.params.declare_sensor_qos`). Drivers that publish with the
sensor-data QoS (best effort) reach only a best-effort reader; lockstep needs every reading,
so it takes ``reliable`` only.
"""

from __future__ import annotations

import numpy as np
from rclpy.parameter import Parameter

from uwv_dynamics.errors import ConfigError, SensorError
from uwv_dynamics.validation import as_seconds
from uwv_estimation.estimator import EstimatorGains, StateEstimator
from uwv_estimation.imu_check import GyroBias
from uwv_estimation.mounting import ImuMount
from uwv_estimation.specs import DepthReading, ImuReading, SensorSpecs
from uwv_estimation.timing import sensor_checks
from uwv_ros import graph
from uwv_ros.node import UwvNode, run
from uwv_ros.params import (
    control_period,
    declare,
    declare_choice,
    declare_groups,
    declare_mode,
    declare_sensor_qos,
    declare_start,
)
from uwv_wire.cdr import HEADER_FRAME_AT, MessageError, frame_prefix, header_frame_id
from uwv_wire.codec import wire as cdr

BIAS_FIRST_S = 10.0  # [s] of IMU readings before the gyro's bias is first judged
BIAS_EVERY_S = 60.0  # [s] and then every so often, until it is said


class EstimatorNode(UwvNode):
    NODE_NAME = graph.ESTIMATOR

    def __init__(self) -> None:
        super().__init__(graph.ESTIMATOR)
        self.mode = declare_mode(self)
        qos = declare_sensor_qos(self, self.mode)
        timeout = declare(self, 'sensor_timeout', Parameter.Type.DOUBLE,
                          'realtime: seconds without an IMU or depth reading before the odometry stops', 0.1)
        self.timeout_ns = int(round(as_seconds(timeout, 'sensor_timeout') * 1e9))
        self.wait_for_loop = declare_start(self, 'the odometry') == 'connected'
        if self.wait_for_loop and self.mode != 'realtime':
            raise ConfigError('start: connected needs mode:=realtime (in lockstep the simulator starts the loop)')
        self.prior = declare_choice(self, 'prior', ('scenario', 'none'),
                                    'realtime: the state before both sensors are heard: scenario (the initial '
                                    'state) or none (no odometry until then: a vehicle)')
        if self.prior == 'none' and self.mode != 'realtime':
            raise ConfigError('prior: none needs mode:=realtime (lockstep publishes step 0 on the prior, '
                              'as the in-process runner does)')
        self.newest = {'imu': None, 'depth': None}  # realtime: the newest sample time of each sensor
        self.first_ns: int | None = None
        self.silent: str | None = None  # the sensor the odometry is stopped for, while it is
        doc = declare_groups(self, ('sensors', 'estimator', 'scenario'))
        period = control_period(doc)
        self.sensors = SensorSpecs.from_mapping(doc.get('sensors', {}))
        self.depth_schedule, self.imu_schedule = self.sensors.schedules(period)
        # every IMU reading's header.frame_id is checked: a byte compare, a parse only when it differs
        self.imu_frame = self.sensors.imu.frame_id
        self.imu_frame_bytes = frame_prefix(self.imu_frame)
        self.imu_frame_end = HEADER_FRAME_AT + len(self.imu_frame_bytes)
        self.wrong_frame = False
        # the rates the readings come at, against the stated ones, and (realtime) how long after
        # their sample time they arrive: each judged once, on the first readings
        checks = sensor_checks(self.sensors, period)
        self.rate_checks = {name: rate for name, (rate, _delay) in checks.items()}
        self.delay_checks = {name: delay for name, (_rate, delay) in checks.items()} if self.mode == 'realtime' else {}
        self.estimator = StateEstimator(EstimatorGains.from_mapping(doc.get('estimator', {})), self.sensors, period)
        # the gyro's bias about the heading (uwv_estimation.imu_check.GyroBias), judged once 10 s of
        # readings are in and every minute after: a warning, once (the loop runs on, and pays for it)
        self.gyro_bias = GyroBias() if self.estimator.gains.check_imu_rates else None
        self.bias_judged_at = BIAS_FIRST_S
        self.said_left_out = self.said_restarts = 0  # the depth gate's counts said so far
        self.period_ns = int(round(period * 1e9))
        if self.mode == 'realtime':  # a live sensor's newest reading is up to 1/rate + delay + a period old
            for name, spec in (('depth', self.sensors.depth), ('imu', self.sensors.imu)):
                age = 1.0 / spec.rate + spec.delay + period
                if not timeout > age:
                    raise ConfigError(f'sensor_timeout: {timeout:g} s would stop the odometry between two {name} '
                                      f'readings (1/rate + delay + control period = {age:g} s); expected more')
        # load the compiled kernels now (a throw-away estimator), not in the first control step
        warm = StateEstimator(self.estimator.gains, self.sensors, period)
        # (a level vehicle at rest, as its IMU reads it: mounted upside down, roll pi)
        q, w = ImuMount(self.sensors.imu.mount_rpy).to_sensor(np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3))
        warm.update(0, [DepthReading(0, self.sensors.depth.pressure(0.0))], [ImuReading(0, q, w)])
        cdr.imu(cdr.write_imu(0, q, w, 0.0, 0.0))
        cdr.fluid_pressure(cdr.write_fluid_pressure(0, 1e5, 0.0))
        self.pub_odom = self.graph_publisher('/uwv/odom')
        self.graph_subscription('/clock', self.on_clock, raw=True)
        self.graph_subscription('/uwv/sensors/depth', self.on_depth, raw=True, qos=qos)
        self.graph_subscription('/uwv/sensors/imu', self.on_imu, raw=True, qos=qos)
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
        parsed = self.parse(self._depth_reading, msg)
        if parsed is not None and self._timing_ok('depth', parsed[0]):
            self.depth[parsed[0]] = DepthReading(*parsed)
            self._alive('depth', parsed[0])
            if self.mode == 'lockstep':
                self._tick_of(parsed[0], self.depth_schedule)
            self.process()

    def _depth_reading(self, msg) -> tuple[int, float]:
        """(stamp, pressure) of a reading; MessageError (the reading rejected, counted and logged)
        for one no vehicle gives: above the surface by more than a metre."""
        ns, p = cdr.fluid_pressure(msg, '/uwv/sensors/depth')
        why = self.sensors.depth.implausible(p)
        if why is not None:
            raise MessageError(f'/uwv/sensors/depth: {why}')
        return ns, p

    def on_imu(self, msg) -> None:
        if msg[HEADER_FRAME_AT:self.imu_frame_end] != self.imu_frame_bytes and self._in_another_frame(msg):
            return
        parsed = self.parse(cdr.imu, msg, '/uwv/sensors/imu')
        if parsed is not None and self._timing_ok('imu', parsed[0]):
            ns, q, w = parsed
            self.imu[ns] = ImuReading(ns, q, w)
            self._alive('imu', ns)
            # in both modes the IMU reading names its step (in realtime it is the control
            # tick: one delivery less than waiting for /clock)
            self._tick_of(ns, self.imu_schedule)
            self.process()

    def _in_another_frame(self, msg: bytes) -> bool:
        """Whether an IMU reading names another frame than ``sensors.imu.frame_id``: then the node
        ends (exit 2) before that reading is used. The estimator takes forward-starboard-down body
        rates and an orientation relative to world_ned; a driver of REP 103's conventions (FLU,
        ENU) would turn every yaw and every yaw rate into something else, with no error."""
        if self.wrong_frame:
            return True
        try:
            frame = header_frame_id(msg, '/uwv/sensors/imu')
        except MessageError:
            return False  # malformed: the parse rejects it as such
        if frame == self.imu_frame:  # (a big-endian reading: the same frame, other bytes)
            return False
        self.wrong_frame = True
        self.fail(f'/uwv/sensors/imu: a reading in frame {frame!r}, expected {self.imu_frame!r} '
                  '(sensors.imu.frame_id): the estimator takes forward-starboard-down body rates and an '
                  'orientation relative to world_ned; convert the readings of a REP 103 driver (FLU body, '
                  'ENU world) first (uwv-imu-rep103), or name your FRD frame in sensors.imu.frame_id', code=2)
        return True

    def _timing_ok(self, sensor: str, stamp_ns: int) -> bool:
        """A reading's stamp to the sensor's checks of uwv_estimation.timing (each judges once,
        on the first readings): realtime, its age at arrival against ``sensors.*.delay`` (a note);
        the rate against ``sensors.*.rate`` (a note when faster; when slower the node fails, exit
        2, naming the parameter and the measured rate). False once the node has failed."""
        if self.finished:
            return False
        delay = self.delay_checks.get(sensor)
        now = self.get_clock().now().nanoseconds if delay is not None else 0
        if now and (note := delay.add(stamp_ns, now)) is not None:  # (now 0: no /clock yet)
            self.get_logger().warning(note)
        if delay is not None and delay.ages is None:
            del self.delay_checks[sensor]
        judged = self.rate_checks[sensor].add(stamp_ns)
        if judged is None:
            return True
        level, message = judged
        if level == 'note':
            self.get_logger().warning(message)
            return True
        self.ticks.clear()
        self.fail(f'/uwv/sensors/{sensor}: {message}', code=2)
        return False

    def _watch_gyro_bias(self) -> None:
        """The newest IMU reading to the bias measurement; judged at ``bias_judged_at`` s of
        readings (10 s, then every 60 s); a bias beyond GyroBias.LIMIT is a warning, once."""
        est, gb = self.estimator, self.gyro_bias
        gb.add(est.imu_stamp_ns, *est.att, *est.rates)
        if gb.span_s < self.bias_judged_at:
            return
        self.bias_judged_at += BIAS_EVERY_S
        if (why := gb.problem()) is not None:
            self.get_logger().warning(f'/uwv/sensors/imu: {why}; the yaw loop pays for it')
            self.gyro_bias = None

    def _say_left_out(self) -> None:
        """The depth gate's readings left out: a warning a second at most, with the count; a
        restart of the filter, each."""
        est = self.estimator
        self.said_left_out = est.left_out
        _ns, _z, dz, sigmas = est.last_left_out
        self.get_logger().warning(
            f'/uwv/sensors/depth: a reading {dz:+.3f} m from the predicted depth ({sigmas:.0f} sigma) left out '
            f'({est.left_out} so far): a glitch of the sensor or its link? (estimator.depth_gate '
            f'{est.gains.depth_gate:g})', throttle_duration_sec=1.0)
        if est.restarts != self.said_restarts:
            self.said_restarts = est.restarts
            self.get_logger().warning(
                f'/uwv/sensors/depth: {est.gains.depth_gate_reset} readings in a row left out: the depth filter '
                f'starts again from the readings (restart {est.restarts}; estimator.depth_gate_reset)')

    def _alive(self, sensor: str, stamp_ns: int) -> None:
        if self.newest[sensor] is None or stamp_ns > self.newest[sensor]:
            self.newest[sensor] = stamp_ns

    def _stale(self, ns: int) -> tuple[str, str | None] | None:
        """Realtime: (which sensor, why) step ``ns`` must not be published, or None. ``why`` is
        None while a sensor not yet heard is within the start-up grace (its first reading comes
        a step or two after the first step): no state yet, and nothing wrong to say."""
        if self.first_ns is None:
            self.first_ns = ns
        imu, depth = self.newest['imu'], self.newest['depth']
        if (imu is None or depth is None) and ns - self.first_ns <= self.timeout_ns:
            # the start-up grace: on the prior (prior:=scenario), or no state yet (none)
            return None if self.prior == 'scenario' else ('imu' if imu is None else 'depth', None)
        if imu is None:
            return 'imu', (f'no IMU reading in the {(ns - self.first_ns) * 1e-9:.3f} s since the first step '
                           '(are the drivers publishing, on a QoS this node matches? see sensor_qos)')
        if ns - imu > self.timeout_ns:
            return 'imu', f'no IMU reading for {(ns - imu) * 1e-9:.3f} s'
        if depth is None:
            return 'depth', 'no depth reading yet'
        if ns - depth > self.timeout_ns:
            return 'depth', f'no depth reading for {(ns - depth) * 1e-9:.3f} s'
        return None

    def _drop_readings_before(self, ns: int) -> None:
        for store in (self.depth, self.imu):
            for old in [s for s in store if s < ns]:
                del store[old]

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
        if self.finished:  # (failed: no state after that)
            return
        if self.wait_for_loop:  # start:=connected: no step before the loop is connected
            if not self.loop_connected():
                self.ticks.clear()
                newest = max(max(self.imu, default=0), max(self.depth, default=0))
                self._drop_readings_before(newest - 10 * self.period_ns)  # keep the last 10 periods
                return
            self.wait_for_loop = False
            self.get_logger().info('the loop is connected: odometry from the next IMU reading')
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
            self._drop_readings_before(ns - 100 * self.period_ns)  # too old to be used any more
            try:
                eta, nu = self.estimator.update(ns, depth, imu)
            except SensorError as e:  # the IMU's rates contradict its orientation: no state from them
                self.ticks.clear()
                self.fail(f'/uwv/sensors/imu: {e}', code=2)
                return
            if imu and self.gyro_bias is not None:
                self._watch_gyro_bias()
            if depth and self.estimator.left_out != self.said_left_out:
                self._say_left_out()
            self.last_ns = ns
            if self.mode == 'realtime':
                stale = self._stale(ns)
                if stale and stale[1] is None:  # prior:=none, a sensor not heard yet, within the grace
                    continue
                # one line when the odometry stops (with the first reason) and one when it resumes
                if stale and self.silent is None:
                    self.get_logger().error(f'odometry stopped: {stale[1]} '
                                            f'(sensor_timeout {self.timeout_ns * 1e-9:g} s)')
                elif not stale and self.silent is not None:
                    self.get_logger().info(f'odometry resumed at t = {ns * 1e-9:.2f} s')
                self.silent = stale[0] if stale else None
                if stale:
                    continue
            self.pub_odom.publish(cdr.write_odometry(ns, eta, nu))


def main(args=None) -> None:
    run(EstimatorNode, args)


if __name__ == '__main__':
    main()
