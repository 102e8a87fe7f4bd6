"""The wire format: our CDR codec (uwv_wire.cdr) against rosbags' typestore, per message.

    python benchmarks/bench_wire.py

For each hot message type, the time to decode a message into the arrays a node needs and to
encode one from arrays, with ``uwv_wire.cdr`` and with ``rosbags.typesys`` (``deserialize_cdr``
/ ``serialize_cdr`` plus the conversion between message objects and arrays). Both must give
the same bytes and numbers (checked here). Then the cost per lockstep step: the critical path
decodes and encodes a known number of each type (counted from the nodes), so the extra time
per step with rosbags is compared with the time of one step of the pipeline (measured by
bench_pipeline.py: about 1600 us at 620 steps/s), which decides whether the nodes may use the
library (issue 8: unless the pipeline is more than 5 % slower for it).

The whole pipeline with the library instead (``UWV_WIRE=rosbags`` selects uwv_wire.typestore
in every node): ``UWV_WIRE=rosbags scripts/run_scenario.sh`` against the default, alternating.
Measured 2026-12-14 on this 2-core machine, 60 s nominal ANLPD: 3.90x and 3.72x real time
with uwv_wire.cdr, 3.07x and 2.94x with rosbags: 21 % slower, so the nodes keep uwv_wire.cdr.
"""

from __future__ import annotations

import time

import numpy as np
from rosbags.typesys import Stores, get_typestore

from uwv_wire import cdr

TS = get_typestore(Stores.ROS2_JAZZY)
Odometry = TS.types['nav_msgs/msg/Odometry']
WrenchStamped = TS.types['geometry_msgs/msg/WrenchStamped']
JointState = TS.types['sensor_msgs/msg/JointState']
Header = TS.types['std_msgs/msg/Header']
Time = TS.types['builtin_interfaces/msg/Time']
Vector3 = TS.types['geometry_msgs/msg/Vector3']
Wrench = TS.types['geometry_msgs/msg/Wrench']

NAMES = ['H1', 'H2', 'H3', 'V1', 'V2', 'V3']


def timeit(fn, n=20000) -> float:
    fn()
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n * 1e6


def main() -> None:
    rng = np.random.default_rng(1)
    ns = 123_450_000
    eta, nu, w, f = rng.normal(size=6), rng.normal(size=6), rng.normal(size=6), rng.normal(size=6)
    odom_raw = cdr.write_odometry(ns, eta, nu)
    wrench_raw = cdr.write_wrench(ns, w, 'world_ned')
    joint_raw = cdr.write_joint_efforts(ns, NAMES, f)

    def rb_odom_decode():
        m = TS.deserialize_cdr(odom_raw, 'nav_msgs/msg/Odometry')
        p, q = m.pose.pose.position, m.pose.pose.orientation
        e = cdr.quaternion_to_euler(q.x, q.y, q.z, q.w)
        lt, at = m.twist.twist.linear, m.twist.twist.angular
        return (m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, np.array([p.x, p.y, p.z, *e]),
                np.array([lt.x, lt.y, lt.z, at.x, at.y, at.z]))

    def rb_wrench_decode():
        m = TS.deserialize_cdr(wrench_raw, 'geometry_msgs/msg/WrenchStamped')
        fo, to = m.wrench.force, m.wrench.torque
        stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        return stamp, np.array([fo.x, fo.y, fo.z, to.x, to.y, to.z])

    def rb_wrench_encode():
        h = Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id='world_ned')
        m = WrenchStamped(header=h, wrench=Wrench(force=Vector3(x=w[0], y=w[1], z=w[2]),
                                                  torque=Vector3(x=w[3], y=w[4], z=w[5])))
        return TS.serialize_cdr(m, 'geometry_msgs/msg/WrenchStamped')

    def rb_joint_encode():
        h = Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id='base_link_frd')
        m = JointState(header=h, name=NAMES, position=np.zeros(0), velocity=np.zeros(0), effort=f.copy())
        return TS.serialize_cdr(m, 'sensor_msgs/msg/JointState')

    assert bytes(rb_wrench_encode()) == bytes(wrench_raw), 'rosbags and uwv_wire.cdr differ (wrench)'
    assert bytes(rb_joint_encode()) == bytes(joint_raw), 'rosbags and uwv_wire.cdr differ (joint state)'
    assert np.allclose(rb_odom_decode()[1], cdr.odometry(odom_raw)[1], atol=1e-12)

    rows = [
        ('decode Odometry', timeit(lambda: cdr.odometry(odom_raw)), timeit(rb_odom_decode)),
        ('decode WrenchStamped', timeit(lambda: cdr.wrench_stamped(wrench_raw, 't')), timeit(rb_wrench_decode)),
        ('encode WrenchStamped', timeit(lambda: cdr.write_wrench(ns, w, 'world_ned')), timeit(rb_wrench_encode)),
        ('encode JointState', timeit(lambda: cdr.write_joint_efforts(ns, NAMES, f)), timeit(rb_joint_encode)),
    ]
    print(f'{"operation":22s} {"uwv_wire.cdr us":>16s} {"rosbags us":>11s} {"extra us":>9s}')
    for name, a, b in rows:
        print(f'{name:22s} {a:16.1f} {b:11.1f} {b - a:9.1f}')
    # per lockstep step on the critical path (sim -> observer -> controller -> allocator -> sim),
    # counted from the nodes: odometry decoded 2x (observer, controller), wrench decoded 3x
    # (observer, controller, allocator), wrench encoded 4x (observer 1, controller 2, allocator 1),
    # joint state encoded 1x (allocator) and decoded 1x (sim, taken as a wrench decode)
    extra = 2 * (rows[0][2] - rows[0][1]) + 4 * (rows[1][2] - rows[1][1]) + 4 * (rows[2][2] - rows[2][1]) \
        + (rows[3][2] - rows[3][1])
    step_us = 1e6 / 620.0
    print(f'extra per lockstep step with rosbags: {extra:.0f} us = {100 * extra / step_us:.1f} % of a '
          f'{step_us:.0f} us step (620 steps/s)')


if __name__ == '__main__':
    main()
