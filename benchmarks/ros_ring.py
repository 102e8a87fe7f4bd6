"""A bare 4-process ping ring over DDS on this host: the yardstick for the lockstep pipeline.

    python benchmarks/ros_ring.py [--cycles N] [--executor events|single]

Process 0 publishes a Header on /ring/1; process i forwards /ring/i to /ring/(i+1) mod 4; process
0 sends the next ping when the previous one comes back. Prints cycles per second. Every
process sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and inherits one ROS_DOMAIN_ID.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time


def member(index: int, n: int, cycles: int, executor: str) -> None:
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import Header

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    import signal

    signal.signal(signal.SIGTERM, lambda *_: os._exit(0))
    node = rclpy.create_node(f'ring{index}')
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(Header, f'/ring/hop{(index + 1) % n}', qos)
    state = {'count': 0, 't0': None, 'done': False}
    msg = Header()

    def on_msg(m: Header) -> None:
        if index != 0:
            pub.publish(m)
            return
        state['count'] += 1
        if state['count'] == 50:
            state['t0'] = time.perf_counter()
        if state['count'] >= cycles + 50:
            dt = time.perf_counter() - state['t0']
            print(json.dumps({'cycles': cycles, 'seconds': dt, 'cycles_per_s': cycles / dt}), flush=True)
            state['done'] = True
            return
        pub.publish(msg)

    node.create_subscription(Header, f'/ring/hop{index}', on_msg, qos)
    if executor == 'events':
        from rclpy.experimental import EventsExecutor

        ex = EventsExecutor()
    else:
        from rclpy.executors import SingleThreadedExecutor

        ex = SingleThreadedExecutor()
    ex.add_node(node)
    deadline = time.monotonic() + 120.0
    if index == 0:  # wait until the whole ring is matched, then start
        while time.monotonic() < deadline and (pub.get_subscription_count() < 1
                                               or node.count_publishers('/ring/hop0') < 1):
            ex.spin_once(timeout_sec=0.05)
        time.sleep(1.0)
        pub.publish(msg)
    try:
        while not state['done'] and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
    except Exception:  # noqa: BLE001 - terminated by the parent when the ring is done
        pass
    os._exit(0)


def ring(cycles: int = 3000, executor: str = 'events', n: int = 4) -> float:
    """Run the ring; return cycles per second."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 50))
    procs = [subprocess.Popen([sys.executable, __file__, '--member', str(i), '--n', str(n), '--cycles', str(cycles),
                               '--executor', executor], env=env, stdout=subprocess.PIPE, text=True)
             for i in range(n)]
    try:
        out, _ = procs[0].communicate(timeout=150)
    finally:
        for p in procs[1:]:
            p.terminate()
        for p in procs[1:]:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
    return json.loads(out.strip().splitlines()[-1])['cycles_per_s']


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--cycles', type=int, default=3000)
    ap.add_argument('--executor', default='events', choices=['events', 'single'])
    ap.add_argument('--member', type=int, default=None)
    ap.add_argument('--n', type=int, default=4)
    a = ap.parse_args()
    if a.member is not None:
        member(a.member, a.n, a.cycles, a.executor)
        return
    print(f'{a.n}-process ring, {a.executor} executor: {ring(a.cycles, a.executor, a.n):.0f} cycles/s')


if __name__ == '__main__':
    main()
