"""``uwv-sim``: the plant simulator node.

It integrates the scenario's true plant (model mismatch, thrusters, hanging load, tether) and
publishes what Leonard's drivers would, ``/uwv/sensors/depth`` (FluidPressure) and
``/uwv/sensors/imu`` (Imu) at their rates, after their delays; then ``/clock``; and for the
recorder ``/uwv/ground_truth/odom``, ``/uwv/thrusters/state`` and
``/uwv/ground_truth/disturbance`` (the true lumped disturbance of Eq. 9 as M_eta_hat d). The
estimator node turns the readings into ``/uwv/odom``. (``realism.model: ideal``, a full-state
measurement without sensors, exists in the in-process runner only.)

Lockstep (``mode:=lockstep``, the default): step k publishes t_k, then waits for the
``/uwv/thrusters/cmd`` stamped t_k, applies it over [t_k, t_k+1) and publishes step k+1. A
command that does not come within ``timeout`` seconds (wall clock) ends the run with an
error naming the topic.

Realtime (``mode:=realtime``): a wall-clock timer advances the plant every control period,
holding the latest command, as a vehicle does. What only the recorder reads is published after
the step's command has come (or, if none comes, before the plant moves on), off the
sensors -> command path. At the end it reports the delay from each
odometry stamp to the arrival of the matching command (p50, p99, misses). Standing in for the
vehicle's thruster interface (ESC / autopilot failsafe), it stops every thruster when no
command has come for ``command_timeout`` seconds, logs it once, and resumes when commands come
back; a run in which the failsafe engaged ends with exit code 6, saying for how long.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
from rclpy.parameter import Parameter
from std_msgs.msg import String

from uwv_dynamics.errors import ConfigError
from uwv_dynamics.model import VehicleParams
from uwv_dynamics.validation import as_seconds
from uwv_estimation.specs import SensorSpecs
from uwv_ros import graph
from uwv_ros.node import UwvNode, run
from uwv_ros.params import declare, declare_groups, declare_mode
from uwv_sim.plant import Plant
from uwv_sim.realism import Realism, realism_entries
from uwv_sim.scenarios import Scenario
from uwv_sim.sensors import LeonardSensors
from uwv_thrusters.allocation import ThrusterConfig
from uwv_wire.codec import wire as cdr


class SimNode(UwvNode):
    NODE_NAME = graph.SIM

    def __init__(self) -> None:
        super().__init__(graph.SIM)
        self.mode = declare_mode(self)
        self.timeout = declare(self, 'timeout', Parameter.Type.DOUBLE,
                               'wall seconds to wait for a thruster command before failing', 5.0)
        self.start_timeout = declare(self, 'start_timeout', Parameter.Type.DOUBLE,
                                     'wall seconds to wait for every node to be ready', 120.0)
        self.command_timeout = declare(self, 'command_timeout', Parameter.Type.DOUBLE,
                                       'realtime failsafe: wall seconds without a thruster command '
                                       'before every thruster is stopped (an ESC timeout: 0.1-0.3 s, '
                                       'docs/reference/realism_sources.md)', 0.25)
        for name in ('timeout', 'start_timeout', 'command_timeout'):
            as_seconds(getattr(self, name), name)
        doc = declare_groups(self, ('vehicle', 'thrusters', 'scenario', 'noise', 'plant', 'load', 'events',
                                    'trajectory', 'realism', 'sensors'), extra=realism_entries())
        nominal = VehicleParams.from_mapping(doc.get('vehicle', {}))
        self.thrusters = ThrusterConfig.from_mapping(doc.get('thrusters', {}))
        groups = ('scenario', 'trajectory', 'noise', 'plant', 'load', 'events')
        sc = Scenario.from_mapping({k: doc[k] for k in groups if k in doc})
        realism = Realism.from_mapping(doc.get('realism', {}))
        if realism.ideal:
            raise ConfigError('realism.model: ideal (a full-state measurement, no sensors) exists in the '
                              'in-process runner (uwv-batch) only; the node graph runs the sensors and uwv-estimator')
        realism.check_thrusters(self.thrusters.count)
        self.scenario = sc
        self.nominal = nominal
        true_vehicle = realism.apply(sc.plant.apply(nominal))
        dead = realism.dead_time_steps(sc.control_period)
        self.plant = Plant(true_vehicle, self.thrusters, sc.load, sc.plant_step, sc.initial_eta, sc.initial_nu,
                           realism, dead, sc.events, sc.control_period)
        specs = SensorSpecs.from_mapping(doc.get('sensors', {}))
        self.sensors = LeonardSensors(specs, sc.control_period, sc.seed)
        d = specs.depth
        self.depth_variance = (d.water_density * d.gravity * d.noise_std) ** 2 + d.resolution ** 2 / 12.0
        self.att_variance = specs.imu.yaw_noise_std ** 2
        self.rate_variance = specs.imu.gyro_std ** 2
        self.imu_frame = specs.imu.frame_id
        # load the compiled kernels now (on a throw-away plant)
        warm = Plant(true_vehicle, self.thrusters, sc.load, sc.plant_step, sc.initial_eta, sc.initial_nu, realism,
                     dead)
        warm.advance(np.zeros(self.thrusters.count), sc.control_period)
        warm.disturbance_force(np.zeros(6), nominal)
        self.period_ns = int(round(sc.control_period * 1e9))
        self.steps = sc.steps

        self.pub_depth = self.graph_publisher('/uwv/sensors/depth')
        self.pub_imu = self.graph_publisher('/uwv/sensors/imu')
        self.pub_clock = self.graph_publisher('/clock')
        self.pub_truth = self.graph_publisher('/uwv/ground_truth/odom')
        self.pub_thrust = self.graph_publisher('/uwv/thrusters/state')
        self.pub_dist = self.graph_publisher('/uwv/ground_truth/disturbance')
        self.pub_status = self.graph_publisher('/uwv/sim/status')
        self.graph_subscription('/uwv/thrusters/cmd', self.on_cmd, raw=True)

        self.k = 0
        self.truth_pending = False  # realtime: step k's ground truth is still to be published
        self.state = 'starting'
        self.t_start = time.monotonic()
        self.t_wait = 0.0
        self.latest_cmd = np.zeros(self.thrusters.count)
        self.stopped = np.zeros(self.thrusters.count)  # the failsafe's command
        self.applied = np.zeros(self.thrusters.count)  # the command applied over the last period
        self._B = np.ascontiguousarray(self.thrusters.matrix)
        self.sent_wall: dict[int, float] = {}
        self.delays: list[float] = []
        self.wall_run = 0.0
        self.last_cmd_wall = 0.0
        self.failsafe_since: float | None = None  # wall time the failsafe engaged
        self.failsafe_total = 0.0
        self.failsafe_episodes = 0

    # -- stepping ------------------------------------------------------------------------
    def stamp(self, k: int) -> int:
        return k * self.period_ns

    def publish_step(self) -> None:
        ns = self.stamp(self.k)
        depth, imu = self.sensors.readings(self.k, self.plant.x.copy())
        # The readings first (the estimator -> observer -> controller path is the longest),
        # then /clock (the trajectory node runs in parallel), then what only the recorder reads.
        self.sent_wall[ns] = time.monotonic()
        for r in depth:
            self.pub_depth.publish(cdr.write_fluid_pressure(r.stamp_ns, r.pressure, self.depth_variance))
        for r in imu:
            self.pub_imu.publish(cdr.write_imu(r.stamp_ns, r.quaternion, r.angular_velocity, self.att_variance,
                                               self.rate_variance, self.imu_frame))
        self.pub_clock.publish(cdr.write_clock(ns))
        if self.mode == 'realtime':
            # off the sensors -> command path: after the command (on_cmd), or before the plant
            # moves on if none came; the plant has not moved, so the values are the same
            self.truth_pending = True
        else:  # lockstep: now, while the other processes work on the step
            self.publish_truth()
        self.t_wait = time.monotonic()

    def publish_truth(self) -> None:
        """What only the recorder reads, for the step t_k the plant is at."""
        self.truth_pending = False
        ns = self.stamp(self.k)
        x = self.plant.x
        self.pub_truth.publish(cdr.write_odometry(ns, x[:6], x[6:]))
        self.pub_thrust.publish(cdr.write_joint_efforts(ns, self.thrusters.names, self.plant.produced))
        # the true disturbance at t_k, against the wrench the observer is told for it (the
        # command applied over [t_k-1, t_k), as allocated)
        force = self.plant.disturbance_force(self._B @ self.applied, self.nominal)
        self.pub_dist.publish(cdr.write_wrench(ns, force, 'world_ned'))

    def advance(self, command: np.ndarray) -> None:
        if self.truth_pending:
            self.publish_truth()
        self.plant.advance(command, self.scenario.control_period)
        self.applied = command
        self.k += 1
        if not np.all(np.isfinite(self.plant.x)):
            self.fail(f'the plant state became non-finite at t = {self.k * self.scenario.control_period:.3f} s', 4)
            return
        if self.k >= self.steps:
            self.end_run()
        else:
            self.publish_step()

    def end_run(self) -> None:
        self.wall_run = time.monotonic() - self.t_run0
        if self.failsafe_since is not None:
            self.failsafe_total += time.monotonic() - self.failsafe_since
            self.failsafe_since = None
        summary = {'steps': self.steps, 'sim_time': self.steps * self.scenario.control_period,
                   'wall_time': self.wall_run,
                   'realtime_factor': self.steps * self.scenario.control_period / self.wall_run,
                   'mode': self.mode, 'rejected_commands': self.rejected,
                   'sensor_counts': {'/uwv/sensors/depth': self.sensors.depth_schedule.count(self.steps),
                                     '/uwv/sensors/imu': self.sensors.imu_schedule.count(self.steps)}}
        d = np.array(self.delays) * 1e3
        summary.update({'delay_p50_ms': float(np.percentile(d, 50)) if d.size else None,
                        'delay_p99_ms': float(np.percentile(d, 99)) if d.size else None})
        if self.mode == 'realtime':
            summary.update({
                'delay_p50_ms': float(np.percentile(d, 50)) if d.size else None,
                'delay_p99_ms': float(np.percentile(d, 99)) if d.size else None,
                'delay_max_ms': float(d.max()) if d.size else None,
                'commands_missing': int(self.steps - d.size),
                'command_timeout_s': self.command_timeout,
                'failsafe_s': round(self.failsafe_total, 3),
                'failsafe_episodes': self.failsafe_episodes,
            })
        summary['published'] = self.published()
        # the summary line first: the run's supervisor takes it as "the run is over", so a
        # node that ends on our 'done' is never mistaken for one that left early
        print('uwv_sim: ' + json.dumps(summary), flush=True)
        self.pub_status.publish(String(data='done ' + json.dumps(summary)))
        self.state = 'done'
        if self.failsafe_episodes:
            message = (f'failsafe: the thrusters were stopped for {self.failsafe_total:.2f} s in '
                       f'{self.failsafe_episodes} episode(s) (no /uwv/thrusters/cmd for '
                       f'command_timeout = {self.command_timeout:g} s)')
            self.get_logger().error(message)
            print(f'{self.node_name}: {message}', file=sys.stderr, flush=True)
            self.exit_code = 6
        self.begin_drain()  # the others drain on our 'done'; we leave when they all have

    def on_cmd(self, msg) -> None:
        parsed = self.parse(cdr.joint_efforts, msg, self.thrusters.count, '/uwv/thrusters/cmd')
        if parsed is None:
            return
        ns, f = parsed
        if self.mode == 'realtime':
            now = time.monotonic()
            sent = self.sent_wall.pop(ns, None)
            if sent is not None:
                self.delays.append(now - sent)
            self.latest_cmd = f
            self.last_cmd_wall = now
            if self.truth_pending and ns == self.stamp(self.k):
                self.publish_truth()
            if self.failsafe_since is not None:
                gap = now - self.failsafe_since
                self.failsafe_total += gap
                self.failsafe_since = None
                self.get_logger().warning(f'failsafe: thruster commands are back after {gap:.2f} s; thrusters resumed')
            return
        if self.state != 'running' or ns != self.stamp(self.k):
            self.get_logger().warning(f'ignored a command stamped {ns * 1e-9:.3f} s '
                                      f'(waiting for {self.stamp(self.k) * 1e-9:.3f} s)', throttle_duration_sec=1.0)
            return
        sent = self.sent_wall.pop(ns, None)
        if sent is not None:
            self.delays.append(time.monotonic() - sent)
        self.advance(f)

    # -- main-loop hook --------------------------------------------------------------------
    def others(self) -> set[str]:
        names = {graph.ESTIMATOR, graph.TRAJECTORY, graph.OBSERVER, graph.CONTROLLER, graph.ALLOCATOR}
        return names | ({graph.RECORDER} if self.with_recorder else set())

    def on_done(self) -> None:  # our own 'done' comes back on the latched topic: ignore
        pass

    def tick(self) -> None:
        super().tick()
        now = time.monotonic()
        if self.state == 'starting':
            missing = self.others() - self.ready
            if not missing and self.endpoints_matched():
                self.get_logger().info(f'all nodes ready after {now - self.t_start:.2f} s; running {self.mode}')
                self.state = 'running'
                self.t_run0 = now
                self.last_cmd_wall = now
                self.publish_step()
                if self.mode == 'realtime':  # the plant on a wall-clock timer, as a vehicle's
                    self.steady_timer(self.scenario.control_period, self.realtime_step)
            elif now - self.t_start > self.start_timeout:
                self.fail(f'nodes not ready after {self.start_timeout:g} s: '
                          + (', '.join(sorted(missing)) or f'(own topics unmatched: {", ".join(self.unmatched())})'), 5)
        elif self.state == 'running':
            if self.mode == 'lockstep' and now - self.t_wait > self.timeout:
                self.fail(f'no /uwv/thrusters/cmd stamped {self.stamp(self.k) * 1e-9:.3f} s within '
                          f'{self.timeout:g} s: the topic went silent (is uwv_allocator, uwv_controller '
                          f'or uwv_observer still running?)', 3)

    def realtime_step(self) -> None:
        """One control period of the realtime plant (a steady timer): the latest command is
        held, or every thruster is stopped when none has come for ``command_timeout``."""
        if self.state != 'running' or self.finished:
            return
        now = time.monotonic()
        if self.failsafe_since is None and now - self.last_cmd_wall > self.command_timeout:
            self.failsafe_since = now
            self.failsafe_episodes += 1
            self.get_logger().error(f'failsafe: no /uwv/thrusters/cmd for {now - self.last_cmd_wall:.2f} s '
                                    f'(command_timeout {self.command_timeout:g} s): every thruster stopped')
        self.advance(self.latest_cmd if self.failsafe_since is None else self.stopped)


def main(args=None) -> None:
    run(SimNode, args)


if __name__ == '__main__':
    main()
