"""``uwv-trajectory``: publishes the reference (eta_d, eta_d_dot, eta_d_ddot) for every /clock tick.

Driven by /clock messages, not by sim-time timers (which skip ticks when time runs fast), so
each control step gets exactly one reference stamped with its time.

``time_origin`` (``zero``, the default, or ``first``): the /clock time at which the trajectory
starts. The simulator's clock starts at 0; a vehicle's /clock (a bridge publishing the
drivers' time, docs/vehicle.md) does not, so there the trajectory starts at the first
/clock this node receives.

On the wall clock (``use_sim_time:=false``, no /clock, as on a vehicle whose drivers stamp with
ROS time) a steady timer publishes the reference of every control step (the multiples of the
control period, the estimator's steps) up to ``LEAD`` steps ahead of now, so that it is there
before the step's odometry (after a hiccup of this node, the steps of the last ``CATCH_UP_S``
that it missed come late); the trajectory starts at the node's first step (``time_origin:=first``:
start the node to start the run), which it logs.

``start`` (``now``, the default, or ``connected``, with ``time_origin:=first``): ``connected``
publishes nothing until every node of the loop has announced that its endpoints are matched,
so that on a vehicle the trajectory (the paper's opens with a 2 s hold) starts under control,
not while the other nodes are still starting. ``scripts/run_vehicle.sh`` sets it. ``trigger``:
connected, and then the first message on ``/uwv/start`` (std_msgs/String, its text logged): an
operator's go once the vehicle is in place (``run_vehicle.sh --start enter`` sends it when
Enter is pressed). Until then the loop runs with nothing to track: no command goes out.

``origin_pose`` (``scenario``, the default, or ``odometry``, with ``time_origin:=first``):
where the trajectory begins. ``scenario``: at the way-points as written (the paper's runs start
at the surface, heading 0). ``odometry``: at the vehicle's pose when the trajectory starts (the
newest ``/uwv/odom``); every DOF's way-points are shifted by the same offset, so the moves are
the scenario's, relative to where the vehicle is (a run started below the surface, on another
heading), and a DOF without way-points holds where it is. The trajectory does not start before
a state has come. With ``time_origin:=first`` the node reads ``/uwv/odom``; with ``scenario``
it logs a warning when the vehicle is more than ``ORIGIN_WARN_Z`` or ``ORIGIN_WARN_PSI`` from
its reference at the start (the first state), since the first commands then drive it there.
"""

from __future__ import annotations

import math

import numpy as np

from uwv_dynamics.errors import ConfigError
from uwv_dynamics.validation import as_vector, sub_mapping
from uwv_ros import graph
from uwv_ros.node import UwvNode, run
from uwv_ros.params import REFERENCE_TIMEOUT_S, control_period, declare_choice, declare_groups, declare_start
from uwv_sim.trajectory import Trajectory
from uwv_wire.codec import wire as cdr

LEAD = 2  # wall clock: publish the references this many control periods ahead
CATCH_UP_S = REFERENCE_TIMEOUT_S  # wall clock: after a hiccup, the steps missed this far back are sent late
ORIGIN_WARN_Z = 0.05  # [m] origin_pose:=scenario: warn when the vehicle starts farther in depth
ORIGIN_WARN_PSI = math.radians(10.0)  # [rad] ... or in heading from the trajectory's start


class TrajectoryNode(UwvNode):
    NODE_NAME = graph.TRAJECTORY

    def __init__(self) -> None:
        super().__init__(graph.TRAJECTORY)
        doc = declare_groups(self, ('scenario', 'trajectory'))
        sc = sub_mapping(doc, 'scenario', '')
        eta0 = as_vector(sc.get('initial_eta', [0.0] * 6), 6, 'scenario.initial_eta')
        self.trajectory = Trajectory.from_mapping(sub_mapping(doc, 'trajectory', ''), eta0)
        self.pub = self.graph_publisher('/uwv/reference')
        origin = declare_choice(self, 'time_origin', ('zero', 'first'),
                                'zero | first: the /clock time the trajectory starts at (first: a vehicle\'s clock)')
        self.origin_ns: int | None = 0 if origin == 'zero' else None
        start = declare_start(self, 'the references', trigger=True)
        self.wait_for_loop = start != 'now'
        self.triggered = start != 'trigger'
        if self.wait_for_loop and origin == 'zero':
            raise ConfigError(f'start: {start} needs time_origin:=first (the trajectory starts when the loop does)')
        if not self.triggered:
            from std_msgs.msg import String

            self.create_subscription(String, graph.START_TOPIC, self.on_start, graph.START_QOS)
        pose = declare_choice(self, 'origin_pose', ('scenario', 'odometry'),
                              'scenario | odometry: the trajectory begins at its way-points, or shifted to the '
                              'vehicle\'s pose when it starts (time_origin:=first)')
        if pose == 'odometry' and origin == 'zero':
            raise ConfigError('origin_pose: odometry needs time_origin:=first (the trajectory starts at the '
                              'vehicle\'s pose when the loop starts, not at the simulator\'s clock zero)')
        self.shift_to_pose = pose == 'odometry'
        self.pose: np.ndarray | None = None  # the newest /uwv/odom pose, until the trajectory starts
        self.checked = origin == 'zero'  # the vehicle's pose at the start compared (time_origin:=first)
        self.reads_pose = origin == 'first'  # a vehicle: where is it when the trajectory starts?
        self.odom_sub = None  # then /uwv/odom, read from when the loop is connected
        self.last_ns = -1
        if self.get_parameter('use_sim_time').value:
            self.graph_subscription('/clock', self.on_clock, raw=True)
        else:
            if origin == 'zero':
                raise ConfigError('time_origin: zero needs the simulator\'s /clock (use_sim_time:=true); '
                                  'on the wall clock use time_origin:=first')
            period = control_period(doc)
            self.period_ns = int(round(period * 1e9))
            self.catch_up_ns = max(1, round(CATCH_UP_S / period)) * self.period_ns
            self.steady_timer(period / 2, self.on_wall)

    def on_clock(self, msg) -> None:
        ns = cdr.clock_ns(msg)
        if ns != self.last_ns:
            self.publish(ns)

    def on_wall(self) -> None:
        """Wall clock: the references of the steps up to LEAD periods ahead of now, and after a
        hiccup of this node (its timer late by more than LEAD periods) those of the steps it
        missed, late, back to CATCH_UP_S ago: the controller's default ``reference_timeout``,
        beyond which it would not take them. Measured: creating the /uwv/odom reader when the
        loop is connected held this timer for 18-51 ms beside busy idle-priority processes, and
        before the catch-up the steps of that gap had no reference of their own (the
        vehicle-side test failed so in a fresh clone's suite, 2026-12-17)."""
        step = self.period_ns
        now = self.get_clock().now().nanoseconds // step * step
        first = now if self.last_ns < 0 else self.last_ns + step
        for ns in range(max(first, now - self.catch_up_ns), now + LEAD * step + 1, step):  # never a long-past step
            self.publish(ns)

    def tick(self) -> None:
        super().tick()
        if self.origin_ns is None or not self.checked:
            self._read_pose()

    def _read_pose(self) -> None:
        """time_origin:=first: subscribe to /uwv/odom once the loop is connected. Not before:
        the estimator counts its readers to know when the recorder has them all (graph.TOPICS
        names three), and a fourth one early made it take the trajectory for the recorder (its
        first 7 states were missing from the bag, in 3 of 20 runs). For the run's rest: a
        reader destroyed mid-run is a change of the graph for nothing."""
        if self.reads_pose and self.odom_sub is None and self.loop_connected():
            self.odom_sub = self.graph_subscription('/uwv/odom', self.on_odom, raw=True)

    def on_odom(self, msg) -> None:
        if self.checked and self.origin_ns is not None:  # started and compared: nothing more to know
            return
        parsed = self.parse(cdr.odometry, msg)
        if parsed is None:
            return
        if self.origin_ns is None:
            self.pose = parsed[1]
        elif not self.checked:  # started before any state came: compare with the reference now
            self._check_pose(parsed[1], self.trajectory.at((parsed[0] - self.origin_ns) * 1e-9)[0])

    def _check_pose(self, here: np.ndarray, ref: np.ndarray) -> None:
        """origin_pose:=scenario: warn once when the vehicle is far from its reference at the start."""
        self.checked = True
        dz, dpsi = here[2] - ref[2], math.remainder(here[5] - ref[5], math.tau)
        if abs(dz) > ORIGIN_WARN_Z or abs(dpsi) > ORIGIN_WARN_PSI:
            self.get_logger().warning(
                f'the vehicle is at z = {here[2]:.3f} m, psi = {math.degrees(here[5]):.1f} deg, the trajectory '
                f'at z = {ref[2]:.3f} m, psi = {math.degrees(ref[5]):.1f} deg: the first commands drive it '
                'there (origin_pose:=odometry, run_vehicle.sh --origin-pose odometry, starts the trajectory '
                'where the vehicle is)')

    def _begin(self, ns: int) -> bool:
        """The trajectory starts at ``ns``: shift it to the vehicle's pose (origin_pose:=odometry)
        or warn when the vehicle is far from its start; False while no state has come for that."""
        start, _v, _a = self.trajectory.at(0.0)
        here = self.pose
        if here is None:
            if self.shift_to_pose:
                self.get_logger().info('the trajectory waits for the first /uwv/odom (origin_pose: odometry)',
                                       throttle_duration_sec=2.0)
                return False
            self.get_logger().info(f'the trajectory starts at {ns} ns')  # checked at the first state
            return True
        if self.shift_to_pose:
            self.checked = True
            self.trajectory = self.trajectory.shifted(here - start)
            self.get_logger().info(f'the trajectory starts at {ns} ns from the vehicle\'s pose: z = {here[2]:.3f} m, '
                                   f'psi = {math.degrees(here[5]):.1f} deg (way-points shifted by '
                                   f'{here[2] - start[2]:+.3f} m, {math.degrees(here[5] - start[5]):+.1f} deg)')
        else:
            self.get_logger().info(f'the trajectory starts at {ns} ns')
            self._check_pose(here, start)
        return True

    def on_start(self, msg) -> None:
        if not self.triggered:
            self.triggered = True
            self.get_logger().info(f'{graph.START_TOPIC}: {msg.data!r}; the trajectory starts at the next step'
                                   + ('' if self.loop_connected() else ', once the loop is connected'))

    def publish(self, ns: int) -> None:
        if self.wait_for_loop:
            if not (self.triggered and self.loop_connected()):
                return
            self.wait_for_loop = False
        if self.origin_ns is None:
            if not self._begin(ns):
                return
            self.origin_ns = ns
        self.last_ns = ns
        p, v, a = self.trajectory.at((ns - self.origin_ns) * 1e-9)
        self.pub.publish(cdr.write_reference(ns, p, v, a))


def main(args=None) -> None:
    run(TrajectoryNode, args)


if __name__ == '__main__':
    main()
