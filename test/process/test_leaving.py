"""The end of a run among the nodes (uwv_ros.node): a node leaves once every node has drained
and every other has said it leaves too, or LEAVE_TIMEOUT after it said so itself.

Why: one node's 'drained' on /uwv/ready was once lost on the way to another (a 1 s run took
22 s: the estimator waited DRAIN_TIMEOUT, 20 s, for the recorder's word, 2 runs in about 50 that
day). A lost sample comes again at its writer's next heartbeat, but only while the writer is
there, and the recorder had left 0.15 s after its word. Now no node leaves before every other
has heard every node's word (it says 'leaving' only then), so the word has time to come again.
Here a real node of the graph's kind on a domain of its own hears its peers' words from a
publisher in this process."""

from __future__ import annotations

import time

import pytest

rclpy = pytest.importorskip('rclpy')

from std_msgs.msg import String  # noqa: E402

from uwv_ros import graph  # noqa: E402
from uwv_ros.node import LEAVE_TIMEOUT, TICK_PERIOD, UwvNode  # noqa: E402

pytestmark = pytest.mark.ros

NAME = 'uwv_trajectory'
OTHERS = sorted(set(graph.NODES) - {NAME})


@pytest.fixture
def node_and_peers(ros_domain, monkeypatch):
    """The node, and a publisher of its peers' words, matched; rclpy on a domain of its own."""
    from rclpy.executors import SingleThreadedExecutor

    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.setenv('ROS_DOMAIN_ID', str(ros_domain))
    rclpy.init(domain_id=ros_domain)
    node = UwvNode(NAME)
    peers = rclpy.create_node('peers', namespace='uwv')
    say = peers.create_publisher(String, graph.READY_TOPIC, graph.LATCHED_QOS)
    heard: list[str] = []
    peers.create_subscription(String, graph.READY_TOPIC, lambda m: heard.append(m.data), graph.LATCHED_QOS)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(peers)

    def spin(seconds: float, until=lambda: False) -> float:
        """Spin, ticking the node every TICK_PERIOD as its timer does; the time it took."""
        t0 = time.monotonic()
        next_tick = t0
        while time.monotonic() - t0 < seconds and not until():
            ex.spin_once(timeout_sec=0.005)
            if time.monotonic() >= next_tick:
                node.tick()
                next_tick += TICK_PERIOD
        return time.monotonic() - t0

    spin(10.0, until=lambda: say.get_subscription_count() >= 2)  # the node's reader, and ours
    try:
        yield node, (lambda word: say.publish(String(data=word))), heard, spin
    finally:
        ex.shutdown()
        node.destroy_node()
        peers.destroy_node()
        rclpy.try_shutdown()


def _all_drained(node, say, spin) -> None:
    node.begin_drain()
    for p in OTHERS:
        say(f'drained {p} {{}}')
    spin(1.0, until=lambda: node._leave_start is not None)
    assert set(node.drained) == set(graph.NODES) and not node.finished


def test_a_node_stays_until_every_other_says_it_leaves(node_and_peers):
    node, say, heard, spin = node_and_peers
    _all_drained(node, say, spin)
    spin(0.3, until=lambda: f'leaving {NAME}' in heard)
    assert f'drained {NAME} {{}}' in heard and f'leaving {NAME}' in heard  # its own words, on the wire
    for p in OTHERS[1:]:
        say(f'leaving {p}')
    spin(0.5)  # all but one said it: the node stays (that one may still wait for its 'drained')
    assert not node.finished and node.leaving == set(graph.NODES) - {OTHERS[0]}
    say(f'leaving {OTHERS[0]}')
    took = spin(1.5, until=lambda: node.finished)
    assert node.finished and took < 1.0, took  # as the word comes (a few ms), long before the limit
    assert node.exit_code == 0


def test_a_node_leaves_at_the_limit_when_a_word_never_comes(node_and_peers):
    """A peer's 'leaving' lost, or a peer killed after it drained: the node leaves
    LEAVE_TIMEOUT after its own word, not DRAIN_TIMEOUT, with its exit code unchanged."""
    node, say, heard, spin = node_and_peers
    _all_drained(node, say, spin)
    t0 = node._leave_start
    spin(LEAVE_TIMEOUT + 2.0, until=lambda: node.finished)
    assert node.finished and node.exit_code == 0
    assert LEAVE_TIMEOUT <= time.monotonic() - t0 < LEAVE_TIMEOUT + 1.0


def test_a_peers_leaving_stands_for_its_drained_that_never_came(node_and_peers):
    """The other way round: this node missed a peer's 'drained' but hears it leave. It has
    drained (it says 'leaving' only then), so the node leaves with the others, not 20 s later."""
    node, say, heard, spin = node_and_peers
    node.begin_drain()
    lost = OTHERS[0]
    for p in OTHERS[1:]:
        say(f'drained {p} {{}}')
    spin(1.0)
    assert node._leave_start is None and not node.finished  # it waits for the word
    for p in OTHERS:
        say(f'leaving {p}')
    took = spin(1.5, until=lambda: node.finished)
    assert node.finished and took < 1.0 and lost not in node.drained, took


def test_another_runs_words_are_not_this_runs(node_and_peers):
    """Two loops on one domain (uwv_ros.graph.RUN_ENV): the words of nodes marked with another
    run are left out (said once, in its log), those of its own run are taken, and its own go
    out with its mark."""
    node, say, heard, spin = node_and_peers
    node.run_token = 'topside:41'
    node.begin_drain()
    for p in OTHERS:
        say(f'drained {p} {{}} @boat:7')
    spin(0.5)
    assert set(node.drained) <= {NAME} and node.other_runs == {'boat:7'} and node._leave_start is None
    for p in OTHERS:
        say(f'drained {p} {{}} @topside:41')
    spin(1.0, until=lambda: node._leave_start is not None)
    assert set(node.drained) == set(graph.NODES), node.drained
    spin(0.3, until=lambda: f'leaving {NAME} @topside:41' in heard)
    assert f'drained {NAME} {{}} @topside:41' in heard and f'leaving {NAME} @topside:41' in heard, heard


def test_the_run_mark_is_split_off_and_only_a_mark():
    assert graph.split_run('uwv_estimator @topside:41') == ('uwv_estimator', 'topside:41')
    assert graph.split_run('drained uwv_x {"/uwv/odom": 3} @h:1') == ('drained uwv_x {"/uwv/odom": 3}', 'h:1')
    assert graph.split_run('uwv_estimator') == ('uwv_estimator', '')
    assert graph.split_run('leaving uwv_x') == ('leaving uwv_x', '')
    assert graph.run_mark('') == '' and graph.run_mark('h:1') == ' @h:1'
