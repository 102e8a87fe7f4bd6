"""A publisher of the graph knows its readers by name, not only by count (real DDS, one process)."""

from __future__ import annotations

import time

import pytest

pytestmark = [pytest.mark.process, pytest.mark.ros]

rclpy = pytest.importorskip('rclpy')


def _spin_until(nodes, cond, ctx, timeout=10.0):
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ctx)
    for n in nodes:
        ex.add_node(n)
    end = time.monotonic() + timeout
    while time.monotonic() < end and not cond():
        ex.spin_once(timeout_sec=0.05)
    for n in nodes:
        ex.remove_node(n)
    return cond()


def test_a_foreign_reader_is_not_taken_for_the_recorder(context):
    """/uwv/odom expects the observer, the controller and the recorder. With the observer, the
    controller and an operator's plot matched, the count is there but the recorder is not:
    what is published then is early (the bag check allows for it); once the recorder reads,
    it is not."""
    import numpy as np
    from nav_msgs.msg import Odometry

    from uwv_ros import graph
    from uwv_ros.node import GraphPublisher
    from uwv_wire.codec import wire as cdr

    src = rclpy.create_node('uwv_estimator', namespace='uwv', context=context)
    qos = graph.qos_for('/uwv/odom')
    raw = src.create_publisher(Odometry, '/uwv/odom', qos)
    readers = graph.subscribers_of('/uwv/odom')
    pub = GraphPublisher('/uwv/odom', raw, len(readers), readers, src)
    subs = [rclpy.create_node(n, namespace='uwv', context=context) for n in ('uwv_observer', 'uwv_controller')]
    subs.append(rclpy.create_node('rqt_plot', context=context))
    for n in subs:
        n.create_subscription(Odometry, '/uwv/odom', lambda _m: None, qos, raw=True)
    assert _spin_until([src, *subs], lambda: raw.get_subscription_count() >= 3, context)
    msg = cdr.write_odometry(0, np.zeros(6), np.zeros(6))
    for _ in range(5):
        pub.publish(msg)
    assert not pub.all_matched() and pub.early == 5 and pub.waiting  # the count alone said matched
    rec = rclpy.create_node('uwv_recorder', namespace='uwv', context=context)
    rec.create_subscription(Odometry, '/uwv/odom', lambda _m: None, qos, raw=True)
    assert _spin_until([src, *subs, rec], pub.all_matched, context)
    pub.publish(msg)
    assert pub.early == 5 and not pub.waiting and pub.count == 6
    for n in (src, *subs, rec):
        n.destroy_node()
