"""``uwv-recorder``: writes every topic of the graph to a rosbag2 folder (MCAP storage).

The bag is ``output`` (a folder that must not exist yet): ``metadata.yaml`` plus one
``.mcap`` file, CDR-serialised, each channel with its message definition (ros2msg) so that
other tools can decode it. Messages are stored as received (raw bytes, no decode), with the
log time taken from the message's header stamp (sim time), or for unstamped types
(``Float64MultiArray``, ``String``) the latest ``/clock``. It also keeps the parameter changes
made while the run goes (``/parameter_events``, the controller's live gains: ``uwv_ros.live``),
not the declarations of every node's start. After the simulator's ``done`` it
goes on recording until every node has drained (announced what it published, once all its
samples were acknowledged) and the bag holds all of it, then closes the bag and exits 0
(after ``uwv_ros.node.DRAIN_TIMEOUT`` at most; the run's supervisor names any shortfall).
On SIGINT or SIGTERM it closes the bag at once, complete and indexed, and exits 128 + the
signal number: the run was cut short.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_parameter_events
from rosbags.rosbag2 import StoragePlugin, Writer

from uwv_dynamics.errors import ConfigError
from uwv_observer.registry import DEFAULT as DEFAULT_OBSERVER
from uwv_ros import graph
from uwv_ros.node import UwvNode, pulsing, run
from uwv_ros.params import declare, declare_sensor_qos
from uwv_wire import msgdefs
from uwv_wire.cdr import MessageError, parameter_event_changes

from .bag_pipe import DiskFlush, PipeBagWriter

UNSTAMPED = {'std_msgs/msg/Float64MultiArray', 'std_msgs/msg/String', graph.PWM_TYPE}


def cdr_stamp_ns(raw: bytes) -> int:
    """header.stamp (or Clock.clock) of a CDR message: the first two 32-bit fields after the
    4-byte encapsulation header."""
    little = raw[1] == 1
    sec, nsec = struct.unpack_from('<iI' if little else '>iI', raw, 4)
    return sec * 1_000_000_000 + nsec


class RecorderNode(UwvNode):
    NODE_NAME = graph.RECORDER

    def __init__(self) -> None:
        super().__init__(graph.RECORDER)
        out = declare(self, 'output', Parameter.Type.STRING, 'bag folder to create (rosbag2, MCAP)', '')
        if not out:
            raise ConfigError('output: expected the path of the bag folder to create, e.g. bags/run1')
        self.path = Path(out)
        if self.path.exists():
            raise ConfigError(f'output: {self.path} exists already; a bag is never overwritten')
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # what the run was, for the analysis (metadata.yaml custom_data)
        controller = declare(self, 'controller', Parameter.Type.STRING, 'controller of the run (bag label)', '?')
        scenario = declare(self, 'scenario.name', Parameter.Type.STRING, 'scenario name (bag label)', '?')
        seed = declare(self, 'scenario.seed', Parameter.Type.INTEGER, 'noise seed (bag label)', -1)
        observer = declare(self, 'observer', Parameter.Type.STRING, 'observer of the run (bag label)', DEFAULT_OBSERVER)
        sensor_qos = declare_sensor_qos(self)  # on a vehicle: the drivers' QoS, as the estimator's
        # composed: the bag is written by a process of its own, through a pipe (bag_pipe)
        self.writer = PipeBagWriter.from_env() or Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.set_custom_data('uwv.scenario', scenario)
        self.writer.set_custom_data('uwv.controller', controller)
        self.writer.set_custom_data('uwv.seed', str(seed))
        self.writer.set_custom_data('uwv.observer', observer)
        self.writer.open()
        self.to_disk = DiskFlush(self.writer)  # a SIGKILL loses at most DISK_PERIOD of the bag
        # the message definitions of the bag's channels: rosbags' own text and hash of each type,
        # kept in uwv_wire.msgdefs (building rosbags' Jazzy typestore for them took 0.25 s of
        # CPU at every start); a PipeBagWriter sends only the type, its process adds them
        self.connections = {}
        self.clock_ns = 0
        self.sim_time = bool(self.get_parameter('use_sim_time').value)
        self.written: dict[str, int] = {}
        for topic, (type_name, _pub, subs) in graph.TOPICS.items():
            if graph.RECORDER not in subs:
                continue
            conn = self.writer.add_connection(topic, type_name, serialization_format='cdr',
                                              **msgdefs.connection_args(type_name))
            self.connections[topic] = conn
            stamped = type_name not in UNSTAMPED
            qos = sensor_qos if topic.startswith('/uwv/sensors/') else None
            self.graph_subscription(topic, self._make_cb(topic, conn, stamped, topic == '/clock'), raw=True, qos=qos)
        if declare(self, 'record_pwm', Parameter.Type.BOOL, f'also record {graph.PWM_TOPIC}, the ESCs\' pulse widths '
                   '(run_vehicle.sh --pwm: uwv-thruster-pwm)', False):
            topic, type_name = graph.PWM_TOPIC, graph.PWM_TYPE
            conn = self.writer.add_connection(topic, type_name, serialization_format='cdr',
                                              **msgdefs.connection_args(type_name))
            self.connections[topic] = conn
            self.create_subscription(graph.msg_class(type_name), topic,
                                     pulsing(self._make_cb(topic, conn, False, False)), graph.bounded_qos(10), raw=True)

        # the parameters changed while the run goes (uwv_ros.live: the controller's gains), as
        # rclpy publishes them; not the declarations of every node's start
        topic, type_name = graph.PARAMETER_EVENTS_TOPIC, graph.PARAMETER_EVENTS_TYPE
        conn = self.writer.add_connection(topic, type_name, serialization_format='cdr',
                                          **msgdefs.connection_args(type_name))
        self.connections[topic] = conn
        keep = self._make_cb(topic, conn, True, False)

        def on_event(raw: bytes) -> None:
            try:
                change = parameter_event_changes(raw)
            except MessageError as exc:
                self.get_logger().warning(str(exc), throttle_duration_sec=1.0)
                return
            if change:
                keep(raw)
        self.create_subscription(graph.msg_class(type_name), topic, pulsing(on_event),
                                 qos_profile_parameter_events, raw=True)

    def _make_cb(self, topic, conn, stamped, is_clock):
        def cb(raw: bytes) -> None:
            if stamped:
                ns = cdr_stamp_ns(raw)
                if is_clock:
                    self.clock_ns = ns
            else:  # the time of the step (on the wall clock, with no /clock: now)
                ns = self.clock_ns if self.sim_time else self.get_clock().now().nanoseconds
            self.writer.write(conn, ns, raw)
            self.written[topic] = self.written.get(topic, 0) + 1
        return cb

    def tick(self) -> None:
        super().tick()
        if isinstance(self.writer, PipeBagWriter) and not self.writer.closed:
            self.writer.flush()  # at least every TICK_PERIOD: the writer keeps pace, a crash loses little
        elif not isinstance(self.writer, PipeBagWriter):
            self.to_disk()

    def drain_complete(self) -> bool:
        """Every node has drained and the bag holds what each one published (by the counts
        of its 'drained': a 'leaving' does not stand for it here)."""
        if not self.peers() <= set(self.drained):
            return False
        return not self.shortfall()

    def shortfall(self) -> list[str]:
        return [f'{topic}: {self.written.get(topic, 0)} of {n} (from {node})'
                for node, counts in sorted(self.drained.items()) for topic, n in sorted(counts.items())
                if self.written.get(topic, 0) < n]

    def begin_drain(self) -> None:
        if self._drain_start is None:
            self.get_logger().info('run over; recording until every publisher has drained')
        super().begin_drain()

    def close(self) -> None:
        missing = self.shortfall() if self._drain_start is not None else []
        if missing:
            self.get_logger().error('the bag lacks messages: ' + '; '.join(missing))
        self.writer.close()
        print(f'uwv_recorder: {sum(self.written.values())} messages written to {self.path}', flush=True)
        print(f'uwv_recorder: written {json.dumps(self.written)}', flush=True)


def main(args=None) -> None:
    run(RecorderNode, args)


if __name__ == '__main__':
    main()
