"""``uwv-recorder``: writes every topic of the graph to a rosbag2 folder (MCAP storage).

The bag is ``output`` (a folder that must not exist yet): ``metadata.yaml`` plus one
``.mcap`` file, CDR-serialised, each channel with its message definition (ros2msg) so that
other tools can decode it. Messages are stored as received (raw bytes, no decode), with the
log time taken from the message's header stamp (sim time), or for unstamped types
(``Float64MultiArray``, ``String``) the latest ``/clock``. After the simulator's ``done`` it
drains what is still in flight, closes the bag and exits 0; on SIGINT or SIGTERM it closes
the bag at once, complete and indexed.
"""

from __future__ import annotations

import struct
import time
from pathlib import Path

from rclpy.parameter import Parameter
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from uwv_dynamics.errors import ConfigError
from uwv_ros import graph
from uwv_ros.node import UwvNode, run
from uwv_ros.params import declare

UNSTAMPED = {'std_msgs/msg/Float64MultiArray', 'std_msgs/msg/String'}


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
        self.drain = declare(self, 'drain', Parameter.Type.DOUBLE,
                             'after the run ends, wall seconds of silence before closing the bag', 0.5)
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
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.set_custom_data('uwv.scenario', scenario)
        self.writer.set_custom_data('uwv.controller', controller)
        self.writer.set_custom_data('uwv.seed', str(seed))
        self.writer.open()
        store = get_typestore(Stores.ROS2_JAZZY)
        self.connections = {}
        self.count = 0
        self.clock_ns = 0
        self.last_msg = time.monotonic()
        self.done_at: float | None = None
        for topic, (type_name, _pub, subs) in graph.TOPICS.items():
            if graph.RECORDER not in subs:
                continue
            conn = self.writer.add_connection(topic, type_name, typestore=store, serialization_format='cdr')
            self.connections[topic] = conn
            stamped = type_name not in UNSTAMPED
            self.graph_subscription(topic, self._make_cb(topic, conn, stamped, topic == '/clock'), raw=True)

    def _make_cb(self, topic, conn, stamped, is_clock):
        def cb(raw: bytes) -> None:
            if stamped:
                ns = cdr_stamp_ns(raw)
                if is_clock:
                    self.clock_ns = ns
            else:
                ns = self.clock_ns
            self.writer.write(conn, ns, raw)
            self.count += 1
            self.last_msg = time.monotonic()
        return cb

    def on_done(self) -> None:
        self.done_at = time.monotonic()

    def tick(self) -> None:
        super().tick()
        if self.done_at is not None:
            now = time.monotonic()
            if now - self.last_msg > self.drain or now - self.done_at > 10.0:
                self.finish(0)

    def close(self) -> None:
        self.writer.close()
        print(f'uwv_recorder: {self.count} messages written to {self.path}', flush=True)


def main(args=None) -> None:
    run(RecorderNode, args)


if __name__ == '__main__':
    main()
