"""``uwv-trajectory``: publishes the reference (eta_d, eta_d_dot, eta_d_ddot) for every /clock tick.

Driven by /clock messages, not by sim-time timers (which skip ticks when time runs fast), so
each control step gets exactly one reference stamped with its time.

``time_origin`` (``zero``, the default, or ``first``): the /clock time at which the trajectory
starts. The simulator's clock starts at 0; a vehicle's /clock (a bridge publishing the
drivers' time, README "On a vehicle") does not, so there the trajectory starts at the first
/clock this node receives.

On the wall clock (``use_sim_time:=false``, no /clock, as on a vehicle whose drivers stamp with
ROS time) a steady timer publishes the reference of every control step (the multiples of the
control period, the estimator's steps) up to ``LEAD`` steps ahead of now, so that it is there
before the step's odometry; the trajectory starts at the node's first step (``time_origin:=first``:
start the node to start the run), which it logs.

``start`` (``now``, the default, or ``connected``, with ``time_origin:=first``): ``connected``
publishes nothing until every node of the loop has announced that its endpoints are matched,
so that on a vehicle the trajectory (the paper's opens with a 2 s hold) starts under control,
not while the other nodes are still starting. ``scripts/run_vehicle.sh`` sets it. ``trigger``:
connected, and then the first message on ``/uwv/start`` (std_msgs/String, its text logged): an
operator's go once the vehicle is in place (``run_vehicle.sh --start enter`` sends it when
Enter is pressed). Until then the loop runs with nothing to track: no command goes out.
"""

from __future__ import annotations

from rclpy.parameter import Parameter

from uwv_dynamics.errors import ConfigError
from uwv_dynamics.validation import as_vector, sub_mapping
from uwv_ros import graph
from uwv_ros.node import UwvNode, run
from uwv_ros.params import control_period, declare, declare_groups, declare_start
from uwv_sim.trajectory import Trajectory
from uwv_wire.codec import wire as cdr

LEAD = 2  # wall clock: publish the references this many control periods ahead


class TrajectoryNode(UwvNode):
    NODE_NAME = graph.TRAJECTORY

    def __init__(self) -> None:
        super().__init__(graph.TRAJECTORY)
        doc = declare_groups(self, ('scenario', 'trajectory'))
        sc = sub_mapping(doc, 'scenario', '')
        eta0 = as_vector(sc.get('initial_eta', [0.0] * 6), 6, 'scenario.initial_eta')
        self.trajectory = Trajectory.from_mapping(sub_mapping(doc, 'trajectory', ''), eta0)
        self.pub = self.graph_publisher('/uwv/reference')
        origin = declare(self, 'time_origin', Parameter.Type.STRING,
                         'zero | first: the /clock time the trajectory starts at (first: a vehicle\'s clock)', 'zero')
        if origin not in ('zero', 'first'):
            raise ConfigError(f'time_origin: expected zero or first, got {origin!r}')
        self.origin_ns: int | None = 0 if origin == 'zero' else None
        start = declare_start(self, 'the references', trigger=True)
        self.wait_for_loop = start != 'now'
        self.triggered = start != 'trigger'
        if self.wait_for_loop and origin == 'zero':
            raise ConfigError(f'start: {start} needs time_origin:=first (the trajectory starts when the loop does)')
        if not self.triggered:
            from std_msgs.msg import String

            self.create_subscription(String, graph.START_TOPIC, self.on_start, graph.START_QOS)
        self.last_ns = -1
        if self.get_parameter('use_sim_time').value:
            self.graph_subscription('/clock', self.on_clock, raw=True)
        else:
            if origin == 'zero':
                raise ConfigError('time_origin: zero needs the simulator\'s /clock (use_sim_time:=true); '
                                  'on the wall clock use time_origin:=first')
            period = control_period(doc)
            self.period_ns = int(round(period * 1e9))
            self.steady_timer(period / 2, self.on_wall)

    def on_clock(self, msg) -> None:
        ns = cdr.clock_ns(msg)
        if ns != self.last_ns:
            self.publish(ns)

    def on_wall(self) -> None:
        """Wall clock: the references of the steps up to LEAD periods ahead of now."""
        step = self.period_ns
        now = self.get_clock().now().nanoseconds // step * step
        first = now if self.last_ns < 0 else self.last_ns + step
        for ns in range(max(first, now - step), now + LEAD * step + 1, step):  # never a long-past step
            self.publish(ns)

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
        self.last_ns = ns
        if self.origin_ns is None:
            self.origin_ns = ns
            self.get_logger().info(f'the trajectory starts at {ns} ns')
        p, v, a = self.trajectory.at((ns - self.origin_ns) * 1e-9)
        self.pub.publish(cdr.write_reference(ns, p, v, a))


def main(args=None) -> None:
    run(TrajectoryNode, args)


if __name__ == '__main__':
    main()
