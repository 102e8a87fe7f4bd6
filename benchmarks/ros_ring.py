"""A bare ping ring over DDS on this host: the yardstick for the lockstep pipeline.

    python benchmarks/ros_ring.py [--cycles N] [--executor events|single] [--types KIND]

Process i receives on /ring/hop<i> and publishes on /ring/hop<i+1 mod n>; process 0 sends the
next ping when the previous one has come back. Prints cycles per second. Each ping carries a
sequence number (the stamp's seconds, or data[0] of a Float64MultiArray), and process 0 takes
back only the one it sent last: until the first comes back it sends a new one every second,
since a ping that reaches a hop whose writer has not yet matched its reader is lost (seen in
a fresh clone's suite and twice in the bench: no ping back in 120 s). The message types
(``--types``) are
* ``critical`` (the default, issue 11's yardstick): 4 processes passing the critical path's
  types of the six-node graph, Odometry -> Odometry -> WrenchStamped -> Float64MultiArray,
  each received as a Python message (rclpy deserializes it) and a new one published;
* ``pipeline``: 5 processes with today's critical path, Imu -> Odometry -> WrenchStamped ->
  WrenchStamped -> JointState (sim -> estimator -> observer -> controller -> allocator);
* ``header``: 4 processes forwarding one std_msgs/Header (the lightest ring).
Every process sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and inherits one ROS_DOMAIN_ID.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

# the type each hop carries: hop i is published by process i - 1 and read by process i
KINDS = {
    'header': ('std_msgs/Header',) * 4,
    'critical': ('std_msgs/Float64MultiArray', 'nav_msgs/Odometry', 'nav_msgs/Odometry',
                 'geometry_msgs/WrenchStamped'),
    'pipeline': ('sensor_msgs/JointState', 'sensor_msgs/Imu', 'nav_msgs/Odometry', 'geometry_msgs/WrenchStamped',
                 'geometry_msgs/WrenchStamped'),
}


def _cls(name: str):
    import importlib

    pkg, typ = name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), typ)


def _filled(name: str):
    """A message of this type as the pipeline fills it (stamp, frame, the arrays)."""
    msg = _cls(name)()
    if hasattr(msg, 'header'):
        msg.header.frame_id = 'world_ned'
    if name == 'std_msgs/Float64MultiArray':
        msg.data = [0.1] * 12
    elif name == 'sensor_msgs/JointState':
        msg.name = [f'thruster_{i}' for i in range(6)]
        msg.effort = [1.0] * 6
    elif name == 'nav_msgs/Odometry':
        msg.child_frame_id = 'base_link_frd'
    return msg


def _seq(m) -> int:
    """The sequence number a ping carries: its stamp's seconds, or data[0]."""
    if hasattr(m, 'header'):
        return m.header.stamp.sec
    if hasattr(m, 'stamp'):  # std_msgs/Header itself
        return m.stamp.sec
    return int(m.data[0])  # std_msgs/Float64MultiArray


def _set_seq(msg, seq: int) -> None:
    if hasattr(msg, 'header'):
        msg.header.stamp.sec = seq
    elif hasattr(msg, 'stamp'):
        msg.stamp.sec = seq
    else:
        msg.data[0] = float(seq)


RESEND_S = 1.0  # [s] process 0 sends a new first ping until one has come back


def member(index: int, n: int, cycles: int, executor: str, kind: str = 'header', paced: float = 0.0) -> None:
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    import signal

    stop: list[int] = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    node = rclpy.create_node(f'ring{index}')
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    types = KINDS[kind]
    out_type = types[(index + 1) % n]
    pub = node.create_publisher(_cls(out_type), f'/ring/hop{(index + 1) % n}', qos)
    state = {'count': 0, 't0': None, 'done': False, 'seq': 0, 'sent_first': 0, 'stale': 0, 'sent_at': {},
             'drop': index == int(os.environ.get('UWV_RING_DROP_FIRST', '-1'))}  # a test's lost ping (ring_result)
    msg = _filled(out_type)

    def on_msg(m) -> None:
        if state['drop']:
            state['drop'] = False
            return
        if index != 0:
            if kind == 'header':
                pub.publish(m)
            else:  # a new message of the next type, with the sequence number of the one received
                _set_seq(msg, _seq(m))
                pub.publish(msg)
            return
        if paced:  # one ping per period from a timer: note the round trip of this one
            sent = state['sent_at'].pop(_seq(m), None)
            if sent is None:
                return
            state['count'] += 1
            state.setdefault('rtt', []).append(time.perf_counter() - sent)
            if state['count'] >= cycles + 50:
                import statistics

                r = sorted(state['rtt'][50:])
                print(json.dumps({'cycles': len(r), 'p50_ms': statistics.median(r) * 1e3,
                                  'p99_ms': r[int(0.99 * len(r))] * 1e3, 'max_ms': r[-1] * 1e3}), flush=True)
                state['done'] = True
            return
        if _seq(m) != state['seq']:  # a first ping sent again came back after all: not a cycle
            state['stale'] += 1
            return
        state['count'] += 1
        if state['count'] == 50:
            state['t0'] = time.perf_counter()
        if state['count'] >= cycles + 50:
            dt = time.perf_counter() - state['t0']
            print(json.dumps({'cycles': cycles, 'seconds': dt, 'cycles_per_s': cycles / dt,
                              'first_pings': state['sent_first'], 'stale': state['stale']}), flush=True)
            state['done'] = True
            return
        send()

    def send() -> None:
        state['seq'] += 1
        _set_seq(msg, state['seq'])
        pub.publish(msg)

    node.create_subscription(_cls(types[index]), f'/ring/hop{index}', on_msg, qos)
    if executor == 'events':
        from rclpy.experimental import EventsExecutor

        ex = EventsExecutor()
    else:
        from rclpy.executors import SingleThreadedExecutor

        ex = SingleThreadedExecutor()
    ex.add_node(node)
    deadline = time.monotonic() + 120.0
    hops = [f'/ring/hop{i}' for i in range(n)]
    if index == 0:  # wait until every hop of the ring has its writer and reader, then start
        # (one ping circulates: sent before a downstream pair has matched, it is lost; seeing
        # every endpoint in the graph is not every pair matched, so the first ping also goes
        # out again each RESEND_S until one is back)
        while time.monotonic() < deadline and not (
                pub.get_subscription_count() >= 1
                and all(node.count_publishers(h) >= 1 and node.count_subscribers(h) >= 1 for h in hops)):
            ex.spin_once(timeout_sec=0.05)
        time.sleep(1.0)
        from rclpy.clock import Clock, ClockType

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if paced:
            def ping() -> None:
                state['sent_at'][state['seq'] + 1] = time.perf_counter()  # the number send() gives it
                send()

            node.create_timer(1.0 / paced, ping, clock=steady)
        else:
            def first() -> None:
                if state['count'] == 0:
                    state['sent_first'] += 1
                    send()

            first()
            node.create_timer(RESEND_S, first, clock=steady)
    try:
        while not state['done'] and not stop and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
    except Exception:  # noqa: BLE001 - terminated by the parent when the ring is done
        pass
    if index == 0 and not state['done']:  # the deadline: say how far it got, and what it saw
        seen = {h: [node.count_publishers(h), node.count_subscribers(h)] for h in hops}
        print(f'ring member 0: {state["count"]} pings back before the deadline ({state["sent_first"]} first '
              f'pings sent, {state["stale"]} came back late); writers and readers per hop: '
              f'{json.dumps(seen)}', file=sys.stderr, flush=True)
    node.destroy_node()  # so that Fast DDS removes this process's shared-memory segments
    rclpy.try_shutdown()
    os._exit(0)


def ring(cycles: int = 3000, executor: str = 'events', kind: str = 'critical', paced: float = 0.0):
    """Run the ring; return cycles per second, or with ``paced`` (pings per second from a
    wall-clock timer) the round-trip times {p50_ms, p99_ms, max_ms}."""
    result = ring_result(cycles, executor, kind, paced)
    return result if paced else result['cycles_per_s']


def ring_result(cycles: int = 3000, executor: str = 'events', kind: str = 'critical', paced: float = 0.0) -> dict:
    """What member 0 reports: free-running {cycles, seconds, cycles_per_s, first_pings (sent
    until one came back), stale (first pings back after a later one)}, or paced {cycles, p50_ms,
    p99_ms, max_ms}. ``UWV_RING_DROP_FIRST=i`` in the environment: member i ignores the first
    ping it gets, as if lost on the way."""
    n = len(KINDS[kind])
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 50))
    procs = [subprocess.Popen([sys.executable, __file__, '--member', str(i), '--n', str(n), '--cycles', str(cycles),
                               '--executor', executor, '--types', kind, '--paced', str(paced)],
                             env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE if i == 0 else None, text=True)
             for i in range(n)]
    try:
        out, err = procs[0].communicate(timeout=150)
    finally:
        for p in procs[1:]:
            p.terminate()
        for p in procs[1:]:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
        exe = os.path.join(os.path.dirname(sys.executable), 'fastdds')  # segments of killed members
        if os.path.exists(exe):
            subprocess.run([exe, 'shm', 'clean'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=20)
    lines = out.strip().splitlines()
    if not lines:
        raise RuntimeError(f'the {n}-process {kind} ring did not complete {cycles} cycles within 120 s '
                           f'(ROS_DOMAIN_ID={env["ROS_DOMAIN_ID"]}; member 0 exited {procs[0].returncode}: '
                           f'{err.strip()})')
    return json.loads(lines[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--cycles', type=int, default=3000)
    ap.add_argument('--executor', default='events', choices=['events', 'single'])
    ap.add_argument('--member', type=int, default=None)
    ap.add_argument('--n', type=int, default=4)
    ap.add_argument('--types', default='critical', choices=sorted(KINDS))
    ap.add_argument('--paced', type=float, default=0.0, help='pings per second from a timer (round-trip times)')
    a = ap.parse_args()
    if a.member is not None:
        member(a.member, a.n, a.cycles, a.executor, a.types, a.paced)
        return
    if a.paced:
        r = ring(a.cycles, a.executor, a.types, a.paced)
        print(f'{len(KINDS[a.types])}-process {a.types} ring at {a.paced:g} Hz: round trip p50 {r["p50_ms"]:.2f} ms, '
              f'p99 {r["p99_ms"]:.2f} ms, max {r["max_ms"]:.2f} ms')
        return
    print(f'{len(KINDS[a.types])}-process {a.types} ring, {a.executor} executor: '
          f'{ring(a.cycles, a.executor, a.types):.0f} cycles/s')


if __name__ == '__main__':
    main()
