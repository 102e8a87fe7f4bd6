"""``uwv-trajectory``: publishes the reference (eta_d, eta_d_dot, eta_d_ddot) for every /clock tick.

Driven by /clock messages, not by sim-time timers (which skip ticks when time runs fast), so
each control step gets exactly one reference stamped with its time.

``time_origin`` (``zero``, the default, or ``first``): the /clock time at which the trajectory
starts. The simulator's clock starts at 0; a vehicle's /clock (a bridge publishing the
drivers' time, README "On a vehicle") does not, so there the trajectory starts at the first
/clock this node receives.
"""

from __future__ import annotations

from rclpy.parameter import Parameter

from uwv_dynamics.errors import ConfigError
from uwv_dynamics.validation import as_vector, sub_mapping
from uwv_ros import graph
from uwv_ros.node import UwvNode, run
from uwv_ros.params import declare, declare_groups
from uwv_sim.trajectory import Trajectory
from uwv_wire.codec import wire as cdr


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
        self.graph_subscription('/clock', self.on_clock, raw=True)
        self.last_ns = -1

    def on_clock(self, msg) -> None:
        ns = cdr.clock_ns(msg)
        if ns == self.last_ns:
            return
        self.last_ns = ns
        if self.origin_ns is None:
            self.origin_ns = ns
        p, v, a = self.trajectory.at((ns - self.origin_ns) * 1e-9)
        self.pub.publish(cdr.write_reference(ns, p, v, a))


def main(args=None) -> None:
    run(TrajectoryNode, args)


if __name__ == '__main__':
    main()
