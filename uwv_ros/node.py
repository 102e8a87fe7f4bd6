"""Base class and main loop of every uwv node.

* Start barrier: a node announces itself on ``/uwv/ready`` (latched) once each of its
  publishers has its expected subscribers and each subscription has a publisher; the simulator
  starts stepping only when every node has announced, so no message is lost at start-up.
* End of run: the simulator publishes ``done`` on ``/uwv/sim/status`` (latched); every node
  then finishes its work and exits with code 0.
* Faults: ``fail()`` logs one line and ends the node with a non-zero code; the watchdog of the
  simulator turns a silent input into such a failure.
* Signals: SIGINT and SIGTERM end the loop cleanly (the recorder closes its bag); a node
  stopped by a signal before its work was done exits 128 + the signal number, so that a
  supervisor never mistakes it for a finished node.
* End of run, lossless: on ``done`` every node *drains*: it waits until each subscriber has
  acknowledged every sample it published, then announces ``drained {published counts}`` on
  ``/uwv/ready``, and leaves only when every node of the graph has drained (so no reader
  leaves while a writer still waits for it, and no writer's history is lost at exit), said
  ``leaving`` and heard every other node say it (LEAVE_TIMEOUT at most: a node stays while a
  peer may still need its ``drained`` sent again). The
  recorder leaves once it has written what every publisher announced. At exit each node
  prints one line ``<node>: published {topic: count, ...}`` for the run's supervisor.
* Matched readers: a publisher counts its matched readers *and* checks that each node the
  graph names as a reader (but the simulator, whose place the drivers take on a vehicle) is
  among the topic's readers: a reader that is not ours, an operator's plot, must not stand in
  for the recorder.
* Isolation: matching counts only the endpoints that actually match (same domain and the
  same DDS partition, which the supervisor chooses per run), never the domain's whole graph.
"""

from __future__ import annotations

import json
import os
import re
import signal
import struct
import sys
import time

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.time import Time
from std_msgs.msg import String

from uwv_dynamics.errors import ConfigError
from uwv_dynamics.validation import as_seconds
from uwv_wire.cdr import MessageError, clock_ns

from . import dds, graph
from .heartbeat import PERIOD as BEAT_PERIOD
from .heartbeat import Heartbeat, enable_dumps
from .live import guard as guard_parameters
from .params import declare, declare_writer_depth

EARLY = 'published before every reader was matched'  # the line of GraphPublisher.early counts at exit
TICK_PERIOD = 0.05  # [s] wall clock: the housekeeping timer (start barrier, drain, watchdogs)
ACK_TIMEOUT = 10.0  # [s] after 'done', how long to wait for every sample to be acknowledged
DRAIN_TIMEOUT = 20.0  # [s] after 'done', how long to wait for every node to have drained
# [s] once every node has drained, how long a node waits for every other to say it leaves too.
# A node that missed a peer's 'drained' (a sample lost on the way: 2 runs in about 50 one day)
# gets it again at the peer's next heartbeat (dds.HEARTBEAT_NS) only while the peer is there;
# a peer that left at once left it waiting DRAIN_TIMEOUT (a 1 s run took 22 s).
LEAVE_TIMEOUT = 2.0
# the environment may set both (docs/reliability.md): UWV_ACK_TIMEOUT, UWV_DRAIN_TIMEOUT
_NO_WAIT = rclpy.duration.Duration(seconds=0)
_BEATS: list[Heartbeat] = []  # this process's heartbeat, once serve() has made it: pulsed by the inputs' callbacks


def env_seconds(name: str, default: float) -> float:
    """A number of seconds > 0 from the environment variable ``name`` (``default`` if unset);
    a ConfigError names it otherwise."""
    text = os.environ.get(name, '').strip()
    return as_seconds(text, name) if text else default


def end_limits() -> tuple[float, float]:
    """(ack, drain): the end of a run's two limits, ACK_TIMEOUT and DRAIN_TIMEOUT by default."""
    return env_seconds('UWV_ACK_TIMEOUT', ACK_TIMEOUT), env_seconds('UWV_DRAIN_TIMEOUT', DRAIN_TIMEOUT)


# graph types that do not begin with a stamp (every other one begins with its header)
_UNSTAMPED = ('rosgraph_msgs/msg/Clock', 'std_msgs/msg/String', 'std_msgs/msg/Float64MultiArray')


def _set_clocks(clocks: list, ns: int) -> None:
    now = Time(nanoseconds=ns, clock_type=ClockType.ROS_TIME)
    for clock in clocks:
        clock.set_ros_time_override(now)


class GraphPublisher:
    """A publisher of the graph that counts what it publishes (``count``), and of those the
    ones published while fewer than ``expected`` readers were matched (``early``: a recorder
    cannot have them; with the simulator's start barrier none, on a vehicle the few before
    every node was up). The /clock publisher also sets the ROS time of the clocks in ``feed``
    to the time it publishes (filled by :func:`_share_clock`: the simulator's own clock, with
    no /clock reader)."""

    __slots__ = ('topic', 'pub', 'count', 'feed', 'expected', 'early', 'waiting', 'readers', 'graph', 'taps',
                 'ask_first')

    def __init__(self, topic: str, pub, expected: int = 0, readers: tuple[str, ...] = (), graph=None) -> None:
        self.topic = topic
        self.pub = pub
        self.count = 0
        self.feed: list = []
        self.expected = expected
        self.early = 0
        self.waiting = expected > 0  # until every expected reader has been matched once
        self.readers = readers  # the node names of the expected readers (graph.TOPICS)
        self.graph = graph  # the node whose view of the graph names them
        self.taps: tuple = ()  # composed: readers of this process handed each message (see tap_to)
        self.ask_first = False  # composed: publish to DDS only while a reader is matched (_skip_unread)

    def all_matched(self) -> bool:
        """Every expected reader is matched: as many matched readers as expected, and each
        expected node among the topic's readers. The count alone can be made by a reader that
        is not ours: on a vehicle, an operator's plot of /uwv/odom counted as the recorder
        before it had matched, and the bag check then found the states it had not had."""
        if self.pub.get_subscription_count() < self.expected:
            return False
        if not self.readers or self.graph is None:
            return True
        names = {info.node_name for info in self.graph.get_subscriptions_info_by_topic(self.topic)}
        return set(self.readers) <= names

    def _note_early(self) -> None:
        if self.all_matched():
            self.waiting = False
        else:
            self.early += 1

    def publish(self, msg) -> None:
        if self.feed:
            _set_clocks(self.feed, clock_ns(msg))
        if self.waiting:
            self._note_early()
        if not self.ask_first or self.pub.get_subscription_count():
            self.pub.publish(msg)
        self.count += 1
        for tap in self.taps:
            tap(msg)

    def tap_to(self, reader: str, callback) -> None:
        """Hand every message from now on to ``callback`` as well, in place of the DDS reader
        of node ``reader`` in this process, no longer expected among the matched readers."""
        self.taps += (callback,)
        self.drop_reader(reader)

    def drop_reader(self, reader: str) -> None:
        """Node ``reader`` no longer reads this topic over DDS: not an expected reader."""
        if reader in self.readers:
            self.readers = tuple(r for r in self.readers if r != reader)
            self.expected -= 1
            self.waiting = self.waiting and self.expected > 0

    def get_subscription_count(self) -> int:
        return self.pub.get_subscription_count()

    def wait_for_all_acked(self, timeout) -> bool:
        return self.pub.wait_for_all_acked(timeout)


class TracedPublisher(GraphPublisher):
    """A GraphPublisher that also notes when each publish starts and ends (UWV_TRACE)."""

    __slots__ = ('trace',)

    def __init__(self, topic: str, pub, expected: int, trace: list, readers: tuple[str, ...] = (),
                 graph=None) -> None:
        super().__init__(topic, pub, expected, readers, graph)
        self.trace = trace

    def publish(self, msg) -> None:
        self.trace.append((time.monotonic_ns(), 'P', self.topic))
        super().publish(msg)
        self.trace.append((time.monotonic_ns(), 'p', self.topic))


class UwvNode(Node):
    """A node of the graph: typed parameters, the ready protocol, clean failure."""

    def __init__(self, name: str) -> None:
        own = NODE_ARGS.get(name)
        super().__init__(name, namespace='uwv', **({'cli_args': own} if own else {}))
        self.node_name = name
        self.finished = False
        self.exit_code = 0
        self.rejected = 0  # input messages rejected by parse()
        self.with_recorder = declare(self, 'expect_recorder', Parameter.Type.BOOL,
                                     'wait for the recorder before starting (no lost messages)', True)
        self.writer_depth = declare_writer_depth(self)
        self._graph_pubs: dict[str, GraphPublisher] = {}
        # developer aid: UWV_TRACE=DIR writes DIR/<node>.trace (monotonic ns, event, topic) for
        # every publish and every callback of the graph (benchmarks/trace_step.py reads them)
        self.trace: list | None = [] if os.environ.get('UWV_TRACE') else None
        self._skip: dict[str, tuple[str, ...]] = {}
        self._graph_subs: dict[str, object] = {}
        self._graph_callbacks: dict[str, tuple] = {}  # topic -> (own, wrapped) callback of a raw input
        self._clock_feed: list | None = None  # clocks our /clock subscription sets (_share_clock)
        self._stamp_feed: list = []  # our clock, when the stamps of our inputs set it (_share_clock)
        self._announced = False
        self._last_sim_check = 0.0
        self._sim_seen = False  # the simulator's status publisher has been matched once
        self._sim_missing_since: float | None = None
        self.ready: set[str] = set()  # nodes that announced themselves
        self.drained: dict[str, dict[str, int]] = {}  # node -> its published counts
        self._drain_start: float | None = None
        self._drained_sent = False
        self.leaving: set[str] = set()  # nodes that said they leave (every node had drained)
        self._leave_start: float | None = None
        # the run's mark on READY_TOPIC (graph.RUN_ENV, from the supervisor), and the other runs
        # heard on it (another loop on the domain: their messages are not this run's)
        self.run_token = os.environ.get(graph.RUN_ENV, '')
        self.other_runs: set[str] = set()
        self._ready_pub = self.create_publisher(String, graph.READY_TOPIC, graph.LATCHED_QOS)
        self.create_subscription(String, graph.READY_TOPIC, self._on_ready, graph.LATCHED_QOS)
        self._status_sub = self.create_subscription(String, '/uwv/sim/status', self._on_status, graph.LATCHED_QOS)

    def live_groups(self) -> tuple:
        """The parameters this node takes while it runs (``uwv_ros.live.LiveGroup``); every
        other one is read at its start only, and a change of it is refused."""
        return ()

    # -- graph endpoints -----------------------------------------------------------------
    def graph_publisher(self, topic: str, skip: tuple[str, ...] = ()):
        """A publisher of the graph; ``skip`` names subscribers not to wait for at start."""
        type_name = graph.TOPICS[topic][0]
        raw = self.create_publisher(graph.msg_class(type_name), topic, graph.qos_for(topic, self.writer_depth))
        self._skip[topic] = skip
        readers = self._readers(topic)
        n = len(readers)
        # by name: the nodes of the loop and the recorder, not the simulator (on a vehicle the
        # drivers, whatever their name, read the thruster commands in its place)
        names = tuple(r for r in readers if r != graph.SIM)
        pub = (GraphPublisher(topic, raw, n, names, self) if self.trace is None
               else TracedPublisher(topic, raw, n, self.trace, names, self))
        self._graph_pubs[topic] = pub
        return pub

    def _readers(self, topic: str) -> tuple[str, ...]:
        """The nodes expected to read ``topic`` (graph.TOPICS, less ``skip``)."""
        skip = self._skip.get(topic, ())
        return tuple(s for s in graph.subscribers_of(topic, self.with_recorder) if s not in skip)

    def graph_subscription(self, topic: str, callback, raw: bool = False, qos=None):
        """A subscription to a topic of the graph, with the graph's QoS unless ``qos`` is given."""
        type_name = graph.TOPICS[topic][0]
        own = callback
        if self.trace is not None:
            callback = self._traced(topic, callback)
        if topic == '/clock' and raw and self._clock_feed is None:
            callback = self._feeding_clocks(callback)
        elif raw and type_name not in _UNSTAMPED:
            callback = self._stamp_clocked(callback)
        wrapped = pulsing(callback)
        sub = self.create_subscription(graph.msg_class(type_name), topic, wrapped, qos or graph.qos_for(topic), raw=raw)
        self._graph_subs[topic] = sub
        if raw:
            self._graph_callbacks[topic] = (own, wrapped)
        return sub

    def take_input(self, topic: str, own: bool = False):
        """Composed: the callback of this node's input ``topic`` (raw bytes), for a publisher of
        this process to hand its messages to directly; this node's DDS reader of the topic goes.
        The callback as the reader had it (its heartbeat pulse, the clock it sets), or with
        ``own`` the node's own, bare. None if the node has no such raw input (or it was taken)."""
        callbacks = self._graph_callbacks.pop(topic, None)
        if callbacks is None:
            return None
        self.destroy_subscription(self._graph_subs.pop(topic))
        return callbacks[0] if own else callbacks[1]

    def _feeding_clocks(self, callback):
        """The /clock callback, which first sets the ROS time of the clocks in ``_clock_feed``
        (filled by :func:`_share_clock`; until then, and with UWV_SHARED_CLOCK=0, empty)."""
        feed = self._clock_feed = []

        def fed(msg) -> None:
            if feed:
                try:
                    ns = clock_ns(msg)
                except (MessageError, struct.error, ValueError):
                    ns = None  # malformed: the callback itself rejects it
                if ns is not None:
                    _set_clocks(feed, ns)
            callback(msg)

        return fed

    def _stamp_clocked(self, callback):
        """An input's callback, which first moves this node's clock to the input's stamp when
        ``_stamp_feed`` holds it (a node that reads no /clock, see :func:`_share_clock`; every
        graph message but /clock begins with its header's stamp). The clock only goes forward:
        the newest stamp seen is the node's sim time."""
        feed = self._stamp_feed
        last = [0]

        def fed(msg) -> None:
            if feed:
                try:
                    ns = clock_ns(msg)
                except (MessageError, struct.error, ValueError):
                    ns = 0  # malformed: the callback itself rejects it
                if ns > last[0]:
                    last[0] = ns
                    _set_clocks(feed, ns)
            callback(msg)

        return fed

    def _traced(self, topic: str, callback):
        trace = self.trace

        def traced(msg) -> None:
            trace.append((time.monotonic_ns(), 'R', topic))
            callback(msg)
            trace.append((time.monotonic_ns(), 'r', topic))

        return traced

    def endpoints_matched(self) -> bool:
        return not self.unmatched()

    def unmatched(self) -> list[str]:
        """Graph topics whose expected matched peers are not all there yet."""
        out = [t for t, p in self._graph_pubs.items() if not p.all_matched()]
        return out + [t for t, sub in self._graph_subs.items() if sub.get_publisher_count() < 1]

    def published(self) -> dict[str, int]:
        return {t: p.count for t, p in self._graph_pubs.items()}

    # -- run control ---------------------------------------------------------------------
    def _on_status(self, msg: String) -> None:
        if msg.data.startswith('done'):
            self.on_done()

    def _on_ready(self, msg: String) -> None:
        data, token = graph.split_run(msg.data)
        if token and self.run_token and token != self.run_token:
            if token not in self.other_runs:
                self.other_runs.add(token)
                # (in its log: the supervisor, which gave the mark, says it on the console)
                self.get_logger().info(f'another run on this domain announces on {graph.READY_TOPIC} '
                                       f'(@{token}): its nodes are not this run\'s')
            return
        word, _, rest = data.partition(' ')
        if word == 'drained':
            name, _, counts = rest.partition(' ')
            self.drained[name] = json.loads(counts) if counts else {}
        elif word == 'leaving':
            self.leaving.add(rest)
        else:
            self.ready.add(word)
            return
        if self._drain_start is not None and not self.finished:
            self._drain_tick()  # at once, not at the next tick: the last words end the run

    def loop_connected(self) -> bool:
        """Every node of the control loop (graph.LOOP) has announced that its endpoints are
        matched, this one included."""
        return self._announced and set(graph.LOOP) - {self.node_name} <= self.ready

    def peers(self) -> set[str]:
        """Every node of the graph (the recorder only if one is expected)."""
        return set(graph.NODES) if self.with_recorder else set(graph.NODES) - {graph.RECORDER}

    def on_done(self) -> None:
        """The simulator finished the run: drain, then finish."""
        self.begin_drain()

    def begin_drain(self) -> None:
        if self._drain_start is None:
            self._drain_start = time.monotonic()
            self._ack_timeout, self._drain_timeout = end_limits()  # checked at start (serve)

    def drain_complete(self) -> bool:
        """Every node has drained (the recorder adds: and it has written everything). A node
        that says it leaves has drained: its 'leaving' stands for a 'drained' that did not come."""
        return self.peers() <= set(self.drained) | self.leaving

    def _drain_tick(self) -> None:
        now = time.monotonic()
        waited = now - self._drain_start
        if not self._drained_sent:
            acked = all(p.wait_for_all_acked(_NO_WAIT) for p in self._graph_pubs.values())
            if not acked and waited < self._ack_timeout:
                return
            if not acked:
                late = [t for t, p in self._graph_pubs.items() if not p.wait_for_all_acked(_NO_WAIT)]
                self.get_logger().warning(f'not every sample acknowledged after {self._ack_timeout:g} s: {late}')
            self._drained_sent = True
            self._ready_pub.publish(String(data=f'drained {self.node_name} {json.dumps(self.published())}'
                                                 f'{graph.run_mark(self.run_token)}'))
            self.get_logger().info(f'drained: every sample acknowledged after {waited:.2f} s')
        if self.drain_complete():
            if self._leave_start is None:  # say so, and wait until every node has said it
                self._leave_start = now
                self.leaving.add(self.node_name)
                self._ready_pub.publish(String(data=f'leaving {self.node_name}{graph.run_mark(self.run_token)}'))
            late = sorted(self.peers() - self.leaving)
            if late and now - self._leave_start < LEAVE_TIMEOUT:
                return
            if late:
                self.get_logger().warning(f'leaving before {late} said they leave too, after {LEAVE_TIMEOUT:g} s')
            self.get_logger().info(f'leaving: every node drained, {waited:.2f} s after the run ended')
            self.finish(self.exit_code)
        elif waited > self._drain_timeout:
            missing = sorted(self.peers() - set(self.drained))
            self.get_logger().warning(f'leaving without every node drained after {self._drain_timeout:g} s: '
                                      f'{missing}')
            self.finish(self.exit_code)

    def parse(self, parser, *args):
        """parser(*args), or None after logging a rejected message (non-finite, malformed)."""
        try:
            return parser(*args)
        except MessageError as exc:
            self.rejected += 1
            # at most a line a second (a bad publisher sends one per step), with the count so far
            self.get_logger().warning(f'rejected: {exc} ({self.rejected} so far)', throttle_duration_sec=1.0)
            return None

    def finish(self, code: int = 0) -> None:
        self.exit_code = code
        self.finished = True
        if _LOOP:  # the loop runs: it ends after this callback if this was the last node, or failed
            _LOOP[0].check()

    def fail(self, message: str, code: int = 3) -> None:
        """Log one line and end the node with a non-zero exit code."""
        self.get_logger().error(message)
        print(f'{self.node_name}: {message}', file=sys.stderr, flush=True)
        self.finish(code)

    def steady_timer(self, period: float, callback):
        """A timer on the wall clock (steady), whatever ``use_sim_time`` says."""
        from rclpy.clock import Clock, ClockType

        direct = _DIRECT

        def timed() -> None:
            callback()
            if direct and direct[0].queue:
                direct[0].drain()  # what the callback published to this process's nodes (composed)

        return self.create_timer(period, timed, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def tick(self) -> None:
        """Housekeeping, on a steady TICK_PERIOD timer: announce readiness once every endpoint
        is matched, drain at the end of the run, notice a simulator that is gone."""
        if not self._announced and self.endpoints_matched():
            self._announced = True
            self._ready_pub.publish(String(data=f'{self.node_name}{graph.run_mark(self.run_token)}'))
        if self._drain_start is not None and not self.finished:
            self._drain_tick()
        # The simulator gone without a 'done' we saw (it was stopped, or 'done' was lost):
        # nothing more will come, so end instead of waiting for ever.
        if self.node_name != graph.SIM and self._announced and not self.finished and self._drain_start is None:
            now = time.monotonic()
            if now - self._last_sim_check > 0.5:
                self._last_sim_check = now
                if self._status_sub.get_publisher_count() > 0:
                    self._sim_seen, self._sim_missing_since = True, None
                elif self._sim_seen:
                    # gone only when missed for a whole second (not one unlucky look)
                    if self._sim_missing_since is None:
                        self._sim_missing_since = now
                    elif now - self._sim_missing_since >= 1.0:
                        self.get_logger().warning('the simulator is gone; ending')
                        self.on_done()

    def close(self) -> None:
        """Called once before the node is destroyed (flush files); reports the counts."""
        if self.trace is not None:
            out = os.path.join(os.environ['UWV_TRACE'], f'{self.node_name}.trace')
            os.makedirs(os.environ['UWV_TRACE'], exist_ok=True)
            with open(out, 'w') as fh:
                fh.writelines(f'{t} {e} {topic}\n' for t, e, topic in self.trace)
        print(f'{self.node_name}: published {json.dumps(self.published())}', flush=True)
        early = {t: p.early for t, p in self._graph_pubs.items() if p.early}
        if early:
            print(f'{self.node_name}: {EARLY} {json.dumps(early)}', flush=True)


def _executor(kind: str):
    if kind == 'events':
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor()


_LOOP: list = []  # the running serve() loop's _LoopEnd


class _LoopEnd:
    """The end of :func:`serve`'s loop: a future that the executor spins until. A signal
    completes it, and so does a node's :meth:`UwvNode.finish` once every node of the process
    has finished or one has failed."""

    def __init__(self, nodes: list) -> None:
        from rclpy.task import Future

        self.future = Future()
        self.nodes = nodes

    def check(self) -> None:
        nodes = self.nodes
        if any(n.exit_code for n in nodes if n.finished) or all(n.finished for n in nodes):
            self.stop()

    def stop(self) -> None:
        if not self.future.done():
            self.future.set_result(None)


SHUTDOWN_WAIT = 1.0  # [s] how long the exit waits for rclpy's shutdown before leaving anyway


def _shutdown(nodes) -> None:
    """Destroy the nodes and shut rclpy down, giving up (not hanging) after SHUTDOWN_WAIT.

    A shutdown that hangs (the events executor rarely does) leaves this process's Fast DDS
    shared-memory segments behind; the run's supervisor removes those of dead processes."""
    import threading

    done = threading.Event()

    def work() -> None:
        try:
            for node in nodes:
                node.destroy_node()
            rclpy.try_shutdown()
        except Exception:  # noqa: BLE001 - best effort at exit
            pass
        done.set()

    threading.Thread(target=work, daemon=True).start()
    done.wait(SHUTDOWN_WAIT)


# Composed mode: node name -> that node's own command-line arguments ('--ros-args', '-p', ...)
# (in a process of its own, a node takes them from the process's command line).
NODE_ARGS: dict[str, list[str]] = {}


def _share_clock(nodes) -> None:
    """Fewer /clock readers: every node keeps ``use_sim_time: true`` and reads sim time, but
    only the nodes whose code reads /clock (``graph.CLOCK_READERS``) have a reader of it.

    rclpy gives every node a TimeSource of its own, which subscribes to /clock when
    use_sim_time is set: with one process per node that is seven readers of every /clock,
    each a process woken and a Python callback per step, though only the estimator, the
    trajectory and the recorder use the time (and those read /clock themselves as well). Here
    each node's clock takes its time from what the node knows already, and its TimeSource
    lets go of its reader:

    * in a process where a node subscribes to /clock, that subscription sets every node's clock;
    * else, in the process that publishes /clock (the simulator's), what it publishes;
    * else, a node with graph inputs (the observer, controller, allocator) follows the newest
      stamp of its inputs, which in lockstep is the /clock of the step it works on;
    * else (a node with neither), the first such node's TimeSource drives the others' clocks
      (rclpy's TimeSource.attach_clock).

    Only a change of ``use_sim_time`` at run time is not followed (nothing here changes it).
    ``UWV_SHARED_CLOCK=0`` leaves rclpy's way (and the start barrier then waits for every
    node's /clock reader, ``graph.CLOCK_READERS``)."""
    active = [n for n in nodes if getattr(n, '_time_source', None) is not None and n._time_source.ros_time_is_active]
    if not active:
        return
    feeder = next((n for n in nodes if n._clock_feed is not None), None)
    source = next((n._graph_pubs['/clock'] for n in nodes if '/clock' in n._graph_pubs), None)
    shared = None
    for node in active:
        if feeder is not None:
            target = feeder._clock_feed
        elif source is not None:
            target = source.feed
        elif node._graph_subs:
            target = node._stamp_feed
        else:
            if shared is None:
                shared = node._time_source  # this TimeSource stays and drives the others
                continue
            node._time_source.detach_node()
            shared.attach_clock(node.get_clock())
            continue
        node._time_source.detach_node()
        target.append(node.get_clock())


TAPPED = 'recording'  # the log line of _tap_recorder: 'recording N topics from their publishers ...'
DIRECT = 'delivering'  # the log line of _deliver_directly
UNREAD = 'writing to DDS'  # the log line of _skip_unread


class _Direct:
    """Composed: the deliveries between the nodes of this process, without the middleware. A
    publish puts (callback, message) for each reader of the process in one FIFO queue; the
    queue is worked through after the executor's callback that published returns (see
    :func:`pulsing` and :meth:`UwvNode.steady_timer`), in the order published, as the events
    executor works through the deliveries of Fast DDS's intra-process path, and a callback run
    from the queue that publishes only adds to it (no callback runs inside another)."""

    __slots__ = ('queue', 'busy')

    def __init__(self) -> None:
        from collections import deque

        self.queue = deque()
        self.busy = False

    def tap(self, callbacks):
        """The tap of a publisher whose readers in this process are ``callbacks``."""
        put = self.queue.append
        cbs = tuple(callbacks)

        def queued(msg) -> None:
            for cb in cbs:
                put((cb, msg))

        return queued

    def drain(self) -> None:
        if self.busy:
            return
        self.busy = True
        q = self.queue
        try:
            while q:
                cb, msg = q.popleft()
                cb(msg)
        except BaseException:
            q.clear()  # the process ends: nothing half-delivered is run later
            raise
        finally:
            self.busy = False


_DIRECT: list[_Direct] = []  # composed: this process's deliveries between its nodes


def _deliver_directly(nodes) -> None:
    """Composed: every graph input of a node that another node of this process publishes is
    handed over through :class:`_Direct` instead of Fast DDS (its DDS reader is destroyed before
    the loop), as rclcpp's intra-process communication does. Except the thruster commands that
    the simulator reads: through DDS each lockstep step returns to the executor (its timers,
    the end of the loop) before the next begins. The latched topics keep their readers too.
    ``UWV_DIRECT=0``: every input through DDS, as before."""
    if len(nodes) < 2:
        return
    publishers: dict[str, list] = {}
    for node in nodes:
        for topic, pub in node._graph_pubs.items():
            publishers.setdefault(topic, []).append(pub)
    direct = _Direct()
    readers: dict[str, list] = {}
    for node in nodes:
        for topic in list(node._graph_subs):
            if topic not in publishers or graph.qos_for(topic) is graph.LATCHED_QOS:
                continue
            if topic == '/uwv/thrusters/cmd' and node.node_name == graph.SIM:
                continue
            callback = node.take_input(topic)
            if callback is not None:
                readers.setdefault(topic, []).append((node.node_name, callback))
    for topic, subs in readers.items():
        for pub in publishers[topic]:
            pub.taps += (direct.tap([cb for _name, cb in subs]),)
            for name, _cb in subs:
                pub.drop_reader(name)
    if readers:
        _DIRECT[:] = [direct]
        nodes[0].get_logger().info(f'{DIRECT} {sum(len(v) for v in readers.values())} inputs of '
                                   f'{len(readers)} topics inside this process: {" ".join(sorted(readers))}')


def _tap_recorder(nodes) -> None:
    """Composed, with the recorder among the nodes: each other node's publisher hands its
    messages to the recorder directly (:meth:`GraphPublisher.tap_to`), and the recorder drops its
    DDS reader of that topic (:meth:`UwvNode.take_input`), as rclcpp's intra-process
    communication hands a message to a subscription of the same process without the middleware.
    The recorder then gets the very bytes published, in the order published; each of those
    deliveries was a DDS write to a reader, an executor event and a Python callback (12.5 a
    lockstep step, of 25 deliveries). /clock and the latched topics keep their readers: a
    latched sample can be published before this, and the recorder's /clock reader may set the
    process's clocks; :func:`_deliver_directly` then hands /clock over in the order published
    (the recorder stamps an unstamped message with the latest /clock, which must come first).
    ``UWV_RECORDER_TAP=0``: every topic through DDS, as before. The recorder's callbacks are
    called as the message is published, never from the queue of :class:`_Direct`: a pulse's
    drain inside a publish would run one node's callback inside another's."""
    recorders = [n for n in nodes if n.node_name == graph.RECORDER]
    if len(nodes) < 2 or len(recorders) != 1:
        return
    rec = recorders[0]
    taken = []
    for node in nodes:
        if node is rec:
            continue
        for topic, pub in node._graph_pubs.items():
            if topic == '/clock' or graph.qos_for(topic) is graph.LATCHED_QOS:
                continue
            callback = rec.take_input(topic, own=True)
            if callback is not None:
                pub.tap_to(rec.node_name, callback)
                taken.append(topic)
    if taken:
        rec.get_logger().info(f'{TAPPED} {len(taken)} topics from their publishers in this process: '
                              f'{" ".join(sorted(taken))}')


def _skip_unread(nodes) -> None:
    """Composed: a publisher whose every reader of the graph is in this process, and handed its
    messages there (:func:`_tap_recorder`, :func:`_deliver_directly`), writes to DDS only while
    some other reader is matched (an operator's plot, ``ros2 topic echo``). Each write with no
    reader still cost Fast DDS a sample: in a traced 20 s composed run the loop's 12.5
    publishes of a step took 144 us with the writes and 100 us with the count asked first
    (2026-12-17). A topic a node of another process reads (the simulator's thruster commands,
    the recorder's /clock when it is its own process) is written as before, unasked.
    ``UWV_SKIP_UNREAD=0``: every message written."""
    if len(nodes) < 2:
        return
    asked = []
    for node in nodes:
        for topic, pub in node._graph_pubs.items():
            if pub.taps and pub.expected == 0 and graph.qos_for(topic) is not graph.LATCHED_QOS:
                pub.ask_first = True
                asked.append(topic)
    if asked:
        nodes[0].get_logger().info(f'{UNREAD} {len(asked)} topics only while a reader outside this process '
                                   f'is matched: {" ".join(sorted(asked))}')


def pulsing(callback):
    """``callback``, then a pulse of the process's heartbeat (a beat if one is due): a loop
    that works through a backlog of inputs is seen running, although its beat timer waits
    behind the backlog in the executor's queue (uwv_ros.heartbeat.Heartbeat)."""
    beats = _BEATS
    direct = _DIRECT

    def pulsed(msg) -> None:
        callback(msg)
        if beats:
            beats[0].pulse()
        if direct and direct[0].queue:
            direct[0].drain()  # what the callback published to this process's nodes (composed)

    return pulsed


def warm_log_callers() -> None:
    """Fill ``inspect``'s table of module files now, before the loop. rclpy's logger finds each
    message's caller with ``inspect.getframeinfo``, whose first call maps every loaded module to
    its file (a realpath of each): 51 ms in a process with the observer's 749 modules, then
    0.14 ms. So the first warning of a node stalled its loop (on the stand-in drivers in CI, the
    observer's first "wrench ... missing" warning: the estimate went 0.110 s stale and the
    controller's realtime guard dropped 10 commands). Modules imported later add only their own."""
    import inspect

    inspect.getframeinfo(inspect.currentframe())


def freeze_start_up() -> None:
    """Move everything the start made (the modules, the loaded kernels, the nodes and rclpy's
    objects: about 134,000 objects in a node's process) to the garbage collector's permanent
    generation (``gc.freeze``), so that a full collection during the loop looks only at what
    the loop made since. Measured in a forked node's process: a full collection took 64-94 ms
    (25-27 ms in a faster hour), 6-9 control periods at 100 Hz, long enough for the realtime
    guards to drop commands; 0.2-1.1 ms once frozen. No full collection came in a 60 s run, but
    a vehicle's run lasts hours. The start's own garbage stays with the frozen objects (a
    collection first would cost each node that 64-94 ms at its start)."""
    import gc

    gc.freeze()


def run(node_factory, args=None) -> None:
    """Main loop of a node in a process of its own: init, spin, clean exit with the node's
    exit code. See :func:`serve`."""
    serve([node_factory], args)


def serve(node_factories, args=None, node_args: dict[str, list[str]] | None = None) -> None:
    """Run nodes in this process on one executor: init, spin, clean exit.

    One factory is the usual one-node process. Several are the composed mode (as ROS 2 composes
    components): the nodes share one context, so one DDS participant, whose writers hand samples
    to the readers of the same process directly. ``node_args`` gives each node its own
    arguments. The process ends when every node has finished, or at once when one fails
    (its exit code is the process's), or on SIGINT/SIGTERM.

    The executor is ``events`` (rclpy.experimental.EventsExecutor, faster) unless
    ``UWV_EXECUTOR=single``. After the nodes have closed, rclpy is shut down properly (so Fast
    DDS removes its shared-memory segments), under a SHUTDOWN_WAIT watchdog that ends the
    process anyway if that shutdown hangs, as the events executor rarely does.
    """
    enable_dumps()  # under a supervisor: its stacks on request, a start that hangs included
    dds.use_default_profile()  # before the participant exists: Fast DDS reads it then
    try:
        rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    except RCLError as exc:  # a params file rcl cannot read, a bad --ros-args: one line, not rcl's traceback
        name = getattr(node_factories[0], 'NODE_NAME', 'uwv') if node_factories else 'uwv'
        why = re.sub(r', at /\S+:\d+', '', str(exc))
        bad = re.search(r"Couldn't parse params file: '--params-file (.+?)'", why)
        if bad:  # the parameter at rcl's line, and what to write instead
            from .rcl_params import problem

            why = f'{bad.group(1)}: {problem(bad.group(1)) or why}'
        print(f'{name}: ROS 2 could not start: {why}', file=sys.stderr, flush=True)
        sys.exit(2)
    NODE_ARGS.update(node_args or {})
    stop: list[int] = []

    def on_signal(signum, _frame):
        stop.append(signum)
        if _LOOP:
            _LOOP[0].stop()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    nodes: list[UwvNode] = []
    code = 0
    name = 'uwv'
    prof = None
    if os.environ.get('UWV_PROFILE'):  # developer aid: UWV_PROFILE=DIR writes DIR/<node>.prof
        import cProfile

        # UWV_PROFILE_CLOCK=cpu: the process's CPU time (what a node costs on a loaded machine),
        # else the wall clock (where it waits)
        cpu = os.environ.get('UWV_PROFILE_CLOCK') == 'cpu'
        prof = cProfile.Profile(time.process_time) if cpu else cProfile.Profile()
        prof.enable()
    try:
        end_limits()  # a bad UWV_ACK_TIMEOUT or UWV_DRAIN_TIMEOUT fails the start, named
        executor = _executor(os.environ.get('UWV_EXECUTOR', 'events'))
        for factory in node_factories:
            name = getattr(factory, 'NODE_NAME', 'uwv')
            node = factory()
            guard_parameters(node, node.live_groups())  # a set_parameters call: refused, or taken live
            nodes.append(node)
            executor.add_node(node)
            node.steady_timer(TICK_PERIOD, node.tick)
        if os.environ.get('UWV_RECORDER_TAP', '1') != '0':
            _tap_recorder(nodes)
        if os.environ.get('UWV_DIRECT', '1') != '0':
            _deliver_directly(nodes)
        if os.environ.get('UWV_SHARED_CLOCK', '1') != '0':
            _share_clock(nodes)
        if os.environ.get('UWV_SKIP_UNREAD', '1') != '0':
            _skip_unread(nodes)
        warm_log_callers()
        freeze_start_up()  # the last thing before the loop: what the start made is permanent
        beat = Heartbeat.from_env()  # the supervisor sees this loop run (uwv_ros.heartbeat)
        if beat is not None:
            nodes[0].steady_timer(BEAT_PERIOD, beat.beat)
            _BEATS.append(beat)  # and every input's callback pulses it: a backlog is work, not a stall
        # the executor runs the callbacks (subscriptions and timers) in its own loop until the
        # end: every node finished, one failed (UwvNode.finish), or a signal. Before, this loop
        # called spin_once, which returned to Python after about every callback in lockstep
        # (49,213 calls in a 20 s composed run, each also calling Context.ok): measured,
        # alternating 30 s lockstep runs, 4.29-4.47x against 4.75-4.93x real time one process
        # per node and 4.81-5.53x against 5.72-6.13x composed. (The 0.1 s timeout returns to
        # Python when no callback comes, so that a signal's handler runs.)
        end = _LoopEnd(nodes)
        _LOOP[:] = [end]
        if stop:
            end.stop()
        if any(n.finished for n in nodes):  # a node that finished before the loop began
            end.check()
        while not end.future.done():
            executor.spin_until_future_complete(end.future, timeout_sec=0.1)
        failed = [n for n in nodes if n.finished and n.exit_code]
        code = failed[0].exit_code if failed else 0
        if stop and not all(n.finished for n in nodes):
            for n in nodes:
                if not n.finished:
                    n.get_logger().info(f'stopped by signal {stop[0]}')
            code = code or 128 + stop[0]
    except ConfigError as exc:
        print(f'{name}: {exc}', file=sys.stderr, flush=True)
        code = 2
    except Exception as exc:  # noqa: BLE001 - one line, and the run script names the node
        import traceback

        traceback.print_exc()
        print(f'{name}: crashed: {type(exc).__name__}: {exc}', file=sys.stderr, flush=True)
        code = 1
    finally:
        _LOOP.clear()
        for node in nodes:
            try:
                node.close()
            except Exception as exc:  # noqa: BLE001
                print(f'{node.node_name}: error while closing: {exc}', file=sys.stderr, flush=True)
                code = code or 1
        # Under the run's supervisor (UWV_FAST_EXIT=1) the process leaves without rclpy's
        # shutdown: every node of the run leaves at the same moment, and a participant that is
        # destroyed after its peers have gone waits about 1 s per gone peer in Fast DDS (with
        # the GIL held, so no watchdog can cut it short): measured, 1 run in 4-8 took 1-3 s
        # longer. The data is safe by then (the drain), and the supervisor removes the
        # shared-memory segments of gone processes. A node started on its own shuts down fully.
        if os.environ.get('UWV_FAST_EXIT') != '1':
            _shutdown(nodes)
        if prof is not None:
            prof.disable()
            stem = nodes[0].node_name if len(nodes) == 1 else 'composed'
            out = os.path.join(os.environ['UWV_PROFILE'], f'{stem}.prof')
            os.makedirs(os.environ['UWV_PROFILE'], exist_ok=True)
            prof.dump_stats(out)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
