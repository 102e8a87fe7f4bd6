"""The supervisor of the vehicle-side nodes on a vehicle (``scripts/run_vehicle.sh`` execs it).

    python -m uwv_bringup.vehicle [CONTROLLER] [--clock wall|drivers] [--sensor-qos best_effort|reliable]
                                  [--scenario FILE] [--params FILE] [--bag DIR] [--ready-timeout S]
                                  [--writer-depth N] [--stall-timeout S] [--start connected|enter|topic]

The six nodes of docs/vehicle.md (estimator in realtime, trajectory, observer, controller,
allocator, recorder), no simulator, against the vehicle's drivers. What it guarantees:

* Every argument and the structure of every params file are checked before anything starts,
  and ``ROS_DOMAIN_ID`` must be set (the drivers' domain: there is nothing to reserve); a bad
  one is one line on stderr and exit code 2. ``ROS_AUTOMATIC_DISCOVERY_RANGE`` is LOCALHOST
  unless set (drivers on another computer: SUBNET).
* Each node is a process of its own (a process group of its own: a terminal's Ctrl-C reaches
  only this supervisor), logging to ``<bag>.logs/<node>.log``; with ``--composed`` the five
  nodes of the loop share one process, ``uwv_composed`` (ROS 2 composition: one context, one
  executor, the same node code), and the recorder keeps a process of its own.
* It says when the loop is connected (the five nodes of the loop have announced on
  ``/uwv/ready`` that their endpoints are matched), and, if that has not happened after
  ``--ready-timeout``, what is missing: which nodes wait (a process that has not reached its
  loop, a constructor that never returns, with its Python stack), which driver topics have no
  publisher, whether anything takes ``/uwv/thrusters/cmd``. It keeps waiting (drivers may come
  later).
* ``--start``: the trajectory starts once the loop is connected (``connected``, the default),
  or after that when Enter is pressed (``enter``: the supervisor publishes on ``/uwv/start``)
  or when anything publishes on ``/uwv/start`` (``topic``: an operator's own tool). Until then
  the loop runs (state, estimate) with nothing to track, so no command goes out.
* Once the trajectory runs it watches the loop's topics (raw, best effort: nothing for a writer to wait
  for). A topic silent for ``--stall-timeout`` while its inputs are live names its publisher
  (``no /uwv/disturbance_estimate for 0.5 s: uwv_observer stopped publishing it, ...``; the
  sensors' silence names the drivers), once, and its end says how long; a summary line at
  the end. The run goes on (the drivers' failsafe is what stops the thrusters).
* A node that ends on its own stops the others (SIGINT, the bag is closed) and the script exits
  non-zero with the node's own error as its last line (2 for a configuration error, 1 otherwise).
* Control never waits for the recorder: the nodes' publishers keep the last ``--writer-depth``
  samples for each reader (``writer_depth:=N``, default WRITER_DEPTH: 10 s at 100 Hz), so a
  recorder that hangs or falls that far behind loses the oldest messages (the bag check at the
  end says so) instead of blocking the loop. ``--writer-depth 0`` gives the simulator's backpressure (the
  loop slows down for the recorder: a publish waits up to 5 s once 20,000 samples wait).
* Ctrl-C or SIGTERM is the normal end: the sources of the loop stop first (estimator,
  trajectory), then the rest, the recorder last, so it has every message the nodes published;
  the bag is checked against the nodes' own counts. Exit 0 if complete, 1 (naming the topics)
  if not; 130 if the loop was never connected (nothing to check).
"""

from __future__ import annotations

import json
import os
import re
import select
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from uwv_control.registry import label  # light: no numba, no numpy
from uwv_observer.registry import DEFAULT as DEFAULT_OBSERVER
from uwv_ros import dds, heartbeat  # neither imports rclpy
from uwv_ros.dds import WRITER_SAMPLES  # the largest writer_depth (that module does not import rclpy)
from uwv_ros.live import GAINS_CHANGED  # (no rclpy at its top)
from uwv_thrusters.nodes import pwm_node  # its names (the module imports neither rclpy nor numpy)

from . import diskspace
from .launch import (
    BASE_FILES,
    COMPOSED,
    NODES,
    PARAMS,
    RECORDER,
    SILENCE_NOTE,
    STOP_GRACE,
    STOP_SIGNALS,
    ForkedNode,
    Processes,
    ShmClean,
    UsageError,
    _cpu_latency,
    _json_after,
    _log_lines,
    _seconds,
    _why,
    bag_counts,
    check_controller,
    check_observer,
    check_params_files,
    child_of_this_process,
    claim_bag,
    hold_cpu_latency,
    keep_output,
    lock_domain,
    lock_holder,
    lock_path,
    new_bag,
    preload,
    recorder_nice,
    run_token,
)
from .launch import _say as say

EARLY = 'published before every reader was matched'  # uwv_ros.node.EARLY (that module imports rclpy)

PROG = 'run_vehicle'
# the order they stop in: the sources of the loop first, the recorder last
SOURCES = ('uwv_estimator', 'uwv_trajectory')
MIDDLE = ('uwv_observer', 'uwv_controller', 'uwv_allocator')
VEHICLE_NODES = (*SOURCES, *MIDDLE, RECORDER)
LOOP = (*SOURCES, *MIDDLE)  # = uwv_ros.graph.LOOP (the recorder also reads the ground truth: no vehicle has it)
# --imu-rep103 TOPIC: the bridge of a REP 103 IMU driver (uwv-imu-rep103), a process of the run
# upstream of the loop, stopped with its sources
BRIDGE, BRIDGE_EXE, BRIDGE_MODULE = 'uwv_imu_rep103', 'uwv-imu-rep103', 'uwv_estimation.nodes.imu_rep103_node'
# --pwm: the allocator's forces as the ESCs' pulse widths (uwv-thruster-pwm, with params/esc.yaml), a
# process of the run downstream of the loop, stopped after it (its last word: every ESC at neutral)
PWM, PWM_TOPIC, PWM_EXE, PWM_MODULE = pwm_node.NODE_NAME, pwm_node.OUTPUT, 'uwv-thruster-pwm', pwm_node.__name__
ESC_FILE = 'esc.yaml'
_TOPIC_NAME = re.compile(r'/?[A-Za-z_~{][A-Za-z0-9_~{}]*(/[A-Za-z_{][A-Za-z0-9_{}]*)*')
DRAIN = 0.3  # [s] between the last node of the loop and the recorder stopping
WRITER_DEPTH = 1000  # samples each publisher keeps for a reader that falls behind (10 s at 100 Hz)
# (Until session 19 the recorder's process had FASTDDS_BUILTIN_TRANSPORTS=UDPv4, meant to take
# its data over loopback UDP instead of Fast DDS's shared memory. It did nothing: with
# ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST rmw_fastrtps installs its own shared-memory and UDP
# transports whatever the variable or the profile says; a probe node maps Fast DDS's shared
# memory with it set, and none with SUBNET. What keeps a hung recorder from holding the loop
# back is the bounded writer history (test_a_hung_recorder_never_holds_the_loop_back: every
# command within 23 ms of its step with the recorder stopped for 4 s). A writer whose
# shared-memory segment is full of buffers a hung reader holds still waits for one to come
# free: once, before that change was made, a command came 1010 ms late so.)
CHECK_PERIOD = 0.05  # [s] how often the supervisor looks at its nodes and the watch
# The recorder's nice level on a vehicle is the simulator's in lockstep, 10 (launch.recorder_nice): behind
# the loop, but not starved by whatever else the vehicle's computer runs. At 19 (the simulator's
# until session 20) a recorder beside busy processes gets about 1.5 % of a core: with two CPU
# hogs on this 2-core machine the loop connected only after 22-34 s (the recorder importing;
# the nodes wait for its readers), against 4.3-5.4 s at 10 (one hog: 1.8-2.3 s either way;
# none: 1.4-1.6 s). At 10 every vehicle-side test passes beside two hogs.
STALL_TIMEOUT = 0.5  # [s] a topic of the loop silent this long (50 control periods) is reported
# What the loop watch listens to: topic, who publishes it, the inputs (among these) it needs.
# A silent topic whose inputs are live names its publisher; one whose input is silent too, or
# went silent less than half a timeout after it, is the input's consequence. (The observer
# and the controller go on without a fresh estimate or reference, with the latest one: their
# silence is their own.)
WATCHED: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ('/uwv/sensors/imu', 'the drivers', ()),
    ('/uwv/sensors/depth', 'the drivers', ()),
    ('/uwv/odom', 'uwv_estimator', ('/uwv/sensors/imu', '/uwv/sensors/depth')),
    ('/uwv/reference', 'uwv_trajectory', ()),
    ('/uwv/disturbance_estimate', 'uwv_observer', ('/uwv/odom',)),
    # the adaptive laws stop commanding when the estimate is stale (disturbance_timeout)
    ('/uwv/wrench_cmd', 'uwv_controller', ('/uwv/odom', '/uwv/disturbance_estimate')),
    ('/uwv/thrusters/cmd', 'uwv_allocator', ('/uwv/wrench_cmd',)),
)


def watched_topics(bridge_input: str | None = None, pwm: bool = False) -> tuple[tuple[str, str, tuple[str, ...]], ...]:
    """WATCHED; with the REP 103 bridge, the drivers' IMU topic and the bridge's output from it;
    with ``pwm``, the pulse widths of uwv-thruster-pwm from the commands."""
    out = WATCHED
    if bridge_input is not None:
        out = ((bridge_input, 'the drivers', ()), ('/uwv/sensors/imu', BRIDGE, (bridge_input,)), *WATCHED[1:])
    if pwm:
        out = (*out, (PWM_TOPIC, PWM, ('/uwv/thrusters/cmd',)))
    return out


SUPERVISOR = 'uwv_vehicle_supervisor'  # its watcher node's name
FORCES_LOOK = 1.0  # [s] after the loop connected (the graph seen whole: names come after endpoints)


def force_readers(infos) -> list[str]:
    """The readers of /uwv/thrusters/cmd (rclpy's endpoint infos) that are neither the
    recorder, uwv-thruster-pwm or this supervisor's watch (nor of a node not discovered yet):
    with --pwm, a driver that takes the forces too."""
    return [f'{i.node_namespace.rstrip("/")}/{i.node_name}' for i in infos
            if i.node_name not in (RECORDER, PWM, SUPERVISOR, pwm_node.UNKNOWN)]


USAGE = """usage: scripts/run_vehicle.sh [CONTROLLER] [options]

The vehicle-side nodes against a vehicle's drivers (docs/vehicle.md), no simulator,
until Ctrl-C. ROS_DOMAIN_ID must be the drivers' domain.

  CONTROLLER  anlpd (default) | nlpd | abs | bs | a plugin: module:Class or an entry-point name

options:
  --clock C            wall (default): no /clock, every node on the ROS (system) time the
                       drivers stamp with; drivers: a /clock of the drivers (use_sim_time)
  --sensor-qos Q       best_effort (default; hears best-effort and reliable drivers) | reliable
  --scenario FILE      the trajectory and the control period (default params/nominal.yaml)
  --params FILE        one more ROS 2 params file, read after the others (repeatable): the
                       vehicle's own sensors, gains
  --bag DIR            bag folder to create (default bags/vehicle_<controller>_<UTC time>)
  --ready-timeout S    say what is missing if the loop is not connected after S (default 10)
  --writer-depth N     samples each publisher keeps for a reader that falls behind (default
                       1000: 10 s at 100 Hz); a recorder further behind loses the oldest
                       (the bag check says so), the loop never waits for it; 0: the loop
                       waits for the recorder (complete bag, the simulator's rule)
  --stall-timeout S    once connected, say which node stopped publishing if a topic of the
                       loop is silent for S (default 0.5) while its inputs are not
  --start S            when the trajectory starts: connected (default: once the loop is
                       connected), enter (then, when Enter is pressed on this terminal), topic
                       (then, at a message on /uwv/start from any publisher)
  --origin-pose P      where the trajectory begins: scenario (default: its way-points as
                       written, the paper's runs from the surface, heading 0) | odometry (the
                       same moves from the vehicle's pose when it starts: way-points shifted)
  --observer O         the disturbance observer: agsta_eso (default, the paper's) or a plugin
                       (module:Class or an entry-point name of uwv.observers)
  --imu-rep103 TOPIC   the drivers' IMU is a REP 103 one (FLU body, ENU world) on TOPIC: the
                       run starts uwv-imu-rep103 beside the loop, which converts its readings
                       to /uwv/sensors/imu (FRD/NED); the bridge is a process of the run
  --command-timeout S  the drivers' thruster failsafe: S without a command and they stop
                       every thruster (your ESCs' signal-loss timeout; default 0.25). The
                       observer then takes a zero wrench, not the last one
  --pwm                the thrusters take pulse widths: the run starts uwv-thruster-pwm, which
                       turns each /uwv/thrusters/cmd into /uwv/thrusters/pwm (us, through the
                       thrust curve of params/esc.yaml and your --params), holds every ESC at
                       neutral before the first command and after esc.command_timeout without
                       one (the failsafe: the observer's command_timeout too), and last at the
                       end; the bag records it
  --composed           run the five nodes of the loop in one process (ROS 2 composition:
                       less latency and CPU on a small vehicle computer); the recorder stays
                       a process of its own. The default is one process per node
  --cpu-latency US     keep the CPUs' wake-up latency at or below US microseconds while the
                       loop runs (Linux PM QoS, /dev/cpu_dma_latency; 0: idle CPUs poll, as a
                       real-time control computer is set up): less delay per hop, more power;
                       needs root or write access to the device (default: the kernel's policy)
  -h, --help           this text

The bag is a rosbag2 folder (metadata.yaml + one .mcap); the node logs are in <bag>.logs/."""


@dataclass
class VehicleOptions:
    controller: str = 'anlpd'
    clock: str = 'wall'
    sensor_qos: str = 'best_effort'
    scenario_file: Path = field(default_factory=lambda: PARAMS / 'nominal.yaml')
    params: list[Path] = field(default_factory=list)
    bag: Path | None = None
    bag_named: bool = False  # --bag given (else the default name, which a suffix may extend)
    ready_timeout: float = 10.0
    writer_depth: int = WRITER_DEPTH
    stall_timeout: float = STALL_TIMEOUT
    start: str = 'connected'
    composed: bool = False
    observer: str = DEFAULT_OBSERVER
    origin_pose: str = 'scenario'
    cpu_latency: int | None = None  # [us] held while the loop runs (uwv_bringup.cpu_latency)
    command_timeout: float | None = None  # [s] the drivers' failsafe, for the observer (its default: 0.25)
    imu_rep103: str | None = None  # the drivers' REP 103 IMU topic: through uwv-imu-rep103
    pwm: bool = False  # the thrusters take pulse widths: through uwv-thruster-pwm


def parse_args(argv: list[str]) -> VehicleOptions:
    opts = VehicleOptions()
    positional: list[str] = []
    i = 0
    while i < len(argv):
        arg = argv[i]
        if arg in ('-h', '--help'):
            print(USAGE)
            raise SystemExit(0)
        if arg in ('--composed', '--pwm'):
            setattr(opts, arg[2:], True)
            i += 1
            continue
        if arg.startswith('-') and arg not in ('--clock', '--sensor-qos', '--scenario', '--params', '--bag',
                                               '--ready-timeout', '--writer-depth', '--stall-timeout', '--start',
                                               '--observer', '--origin-pose', '--cpu-latency',
                                               '--command-timeout', '--imu-rep103'):
            raise UsageError(f'unknown option {arg} (see --help)')
        if arg.startswith('-'):
            if i + 1 >= len(argv) or argv[i + 1].startswith('--'):
                raise UsageError(f'{arg}: expected a value')
            value = argv[i + 1]
            i += 2
            if arg == '--clock':
                if value not in ('wall', 'drivers'):
                    raise UsageError(f'--clock: expected wall or drivers, got {value!r}')
                opts.clock = value
            elif arg == '--sensor-qos':
                if value not in ('best_effort', 'reliable'):
                    raise UsageError(f'--sensor-qos: expected best_effort or reliable, got {value!r}')
                opts.sensor_qos = value
            elif arg in ('--scenario', '--params'):
                if not Path(value).is_file():
                    raise UsageError(f'{arg}: no such params file {value!r}')
                if arg == '--scenario':
                    opts.scenario_file = Path(value).absolute()
                else:
                    opts.params.append(Path(value).absolute())
            elif arg == '--bag':
                opts.bag = Path(value).absolute()
            elif arg == '--writer-depth':
                if not re.fullmatch(r'\d+', value) or int(value) > WRITER_SAMPLES:
                    raise UsageError(f'--writer-depth: expected an integer in [0, {WRITER_SAMPLES}], got {value!r}')
                opts.writer_depth = int(value)
            elif arg == '--start':
                if value not in ('connected', 'enter', 'topic'):
                    raise UsageError(f'--start: expected connected, enter or topic, got {value!r}')
                opts.start = value
            elif arg == '--stall-timeout':
                opts.stall_timeout = _seconds(arg, value)
            elif arg == '--observer':
                opts.observer = value
            elif arg == '--origin-pose':
                if value not in ('scenario', 'odometry'):
                    raise UsageError(f'--origin-pose: expected scenario or odometry, got {value!r}')
                opts.origin_pose = value
            elif arg == '--cpu-latency':
                opts.cpu_latency = _cpu_latency(value)
            elif arg == '--command-timeout':
                opts.command_timeout = _seconds(arg, value)
            elif arg == '--imu-rep103':
                if not _TOPIC_NAME.fullmatch(value) or value.lstrip('/') == 'uwv/sensors/imu':
                    raise UsageError(f'--imu-rep103: expected the topic of the drivers\' REP 103 IMU (not '
                                     f'/uwv/sensors/imu, the bridge\'s output), got {value!r}')
                opts.imu_rep103 = value
            else:
                opts.ready_timeout = _seconds(arg, value)
            continue
        positional.append(arg)
        i += 1
    if len(positional) > 1:
        raise UsageError(f'unexpected argument {positional[1]!r} (expected at most CONTROLLER)')
    if positional:
        opts.controller = positional[0]
    check_controller(opts.controller)
    check_observer(opts.observer)
    opts.bag_named = opts.bag is not None
    opts.bag = new_bag(opts.bag, f'vehicle_{label(opts.controller)}')
    return opts


def vehicle_bag_problems(bag: Path, logs: dict[str, list[str]]) -> list[str]:
    """What the bag lacks, against each node's own counts (its exit lines). A node also counts
    what it published before every reader of the topic was matched (``uwv_ros.node.EARLY``):
    the recorder may or may not have those, so a topic's bag count must lie in
    [published - early, published]."""
    written = bag_counts(bag)
    if written is None:
        return ['the bag has no metadata.yaml (the recorder did not close it)']
    problems = []
    for name, lines in logs.items():
        counts = _json_after(f'{name}: published ', [ln for ln in lines if ln.startswith(f'{name}: published {{')])
        if counts is None:
            problems.append(f'no publication counts from {name}')
            continue
        early = _json_after(f'{name}: {EARLY} ', lines) or {}
        for topic, n in sorted(counts.items()):
            got, lo = written.get(topic, 0), n - early.get(topic, 0)
            if got < lo:
                problems.append(f'{topic}: {got} of {lo} messages in the bag (published by {name} once its '
                                f'readers were matched{f", {n} in all" if n != lo else ""})')
            elif got > n:
                problems.append(f'{topic}: {got} messages in the bag, {n} published by {name}: '
                                f'{got - n} from a foreign publisher')
    return problems


def _say(msg: str) -> None:
    say(msg, PROG)


class LoopWatch:
    """Which node of the connected loop stopped publishing (no ROS here: the supervisor feeds
    it the arrival times). ``heard(topic, t)`` for each message; ``check(t)`` returns the lines
    to say: a topic silent for ``timeout`` whose inputs are live, and were still heard half a
    timeout after its own last message, names its publisher; its recovery says how long it was
    silent. ``summary()`` the episodes at the end."""

    def __init__(self, timeout: float, now: float, watched=WATCHED, explain=None) -> None:
        self.timeout = timeout
        self.watched = watched
        # who -> '' or ' (<its process's loop has not run for ...>)', from its heartbeat
        self.explain = explain or (lambda _who: '')
        self.last = {topic: now for topic, _who, _inputs in watched}  # silence counts from the connection
        self.live_since = dict(self.last)  # topic -> when it last came back after a silence
        self.silent_since: dict[str, float] = {}  # topic -> start of its reported silence
        self.episodes: dict[str, list[float]] = {}  # topic -> the length of each silence [s]

    def heard(self, topic: str, t: float) -> None:
        if t - self.last[topic] > self.timeout:
            self.live_since[topic] = t  # back after a silence: what it feeds gets time to follow
        self.last[topic] = t

    def check(self, t: float) -> list[str]:
        out = []
        quiet = {topic for topic, last in self.last.items() if t - last > self.timeout}
        for topic, who, inputs in self.watched:
            if topic in self.silent_since and topic not in quiet:
                start = self.silent_since.pop(topic)
                gap = self.last[topic] - start
                self.episodes.setdefault(topic, []).append(gap)
                out.append(f'{topic} again after {gap:.1f} s')
            elif (topic in quiet and topic not in self.silent_since and not quiet & set(inputs)
                  and all(t - self.live_since[i] > self.timeout and self.last[i] - self.last[topic] >= self.timeout / 2
                          for i in inputs)):
                # silent, its inputs live for a timeout at least and heard for half a timeout after
                # its last message: not a consequence of theirs (an output that ended a little before
                # its input, as when the loop's messages are delayed at a sensors' gap, is theirs)
                self.silent_since[topic] = self.last[topic]
                since = t - self.last[topic]
                if not inputs:
                    why = f'{who} stopped sending it'
                    if who == 'the drivers':
                        why += (' (without it the estimator publishes no state, so no command goes out: the '
                                'thrusters\' driver must stop them)')
                else:
                    why = f'{who} stopped publishing it, with its inputs ({", ".join(inputs)}) live'
                out.append(f'no {topic} for {since:.1f} s: {why}{self.explain(who)}')
        return out

    def summary(self, t: float) -> str:
        for topic in list(self.silent_since):
            self.episodes.setdefault(topic, []).append(t - self.silent_since.pop(topic))
        if not self.episodes:
            return ''
        return 'silences in the loop: ' + '; '.join(
            f'{topic} {len(g)}x, longest {max(g):.1f} s' for topic, g in self.episodes.items())


LOG_TAIL_BYTES = 65536  # of a node's log, read for its last warnings (a vehicle's log can be long)
_LOG_LINE = re.compile(r'^\[(WARN|ERROR|FATAL)\] \[([\d.]+)\] \[uwv\.(\w+)\]: (.*)$')
_INFO_LINE = re.compile(r'^\[INFO\] \[[\d.]+\] \[uwv\.(\w+)\]: (.*)$')
_SO_FAR = re.compile(r' \(\d+ so far\)$')
_NUMBER = re.compile(r'[-+]?\d+(?:\.\d*)?(?:e[-+]?\d+)?')


def kind_of(text: str) -> str:
    """A line with its numbers replaced: the same warning of another step or value has the
    same kind."""
    return _NUMBER.sub('#', text)


def last_warnings(log: Path, node: str, n: int = 2, within: float = 5.0) -> list[str]:
    """The last ``n`` distinct warnings or errors the node logged in the last ``within`` seconds
    (its log's stamps are the system time), '[WARN] rejected: ...', the newest last; its lines
    only, in a composed process's log; [] if none or no log."""
    after = time.time() - within
    try:
        with open(log, 'rb') as fh:
            fh.seek(max(0, fh.seek(0, os.SEEK_END) - LOG_TAIL_BYTES))
            text = fh.read().decode(errors='replace')
    except OSError:
        return []
    out: list[str] = []
    for line in reversed(text.splitlines()):
        m = _LOG_LINE.match(line)
        if m and m.group(3) == node:
            if float(m.group(2)) < after:
                break
            said = f'[{m.group(1)}] {_SO_FAR.sub("", m.group(4))}'  # a repeated line counts once
            if said not in out:
                out.append(said)
                if len(out) == n:
                    break
    return out[::-1]


class LogEcho:
    """The nodes' warnings on the console as they are logged: on a vehicle they say what the
    operator must know (the trajectory starting away from the vehicle, readings rejected, a
    sensor faster than stated), and a node's log is not where anyone looks during a run.
    ``check()`` reads what each log has gained since the last look and returns a line for each
    warning not said before, ``<node> warns: <its text>`` (a line repeated, or with other numbers
    in it, counts once: 'wrench for 1797559012.940 s missing' of every step), at most ``MAX``
    for a node, then one saying the rest are in its log. Every change of gains a node took
    while it ran (``scripts/param.sh``) is said too, ``<node>: gains changed at t = ...``.
    Errors are not echoed: the supervisor's own lines on a silence or a failed node quote them."""

    MAX = 5
    PERIOD = 0.5  # [s] between two looks
    READ = 1 << 18  # [bytes] at most, of a log per look

    def __init__(self, logs: dict[str, Path]) -> None:
        self.logs = logs  # process -> its log
        self.offsets = dict.fromkeys(logs, 0)
        self.partial = dict.fromkeys(logs, b'')  # a line not yet ended
        self.said: dict[str, set[str]] = {}  # node -> what was echoed
        self.next = 0.0

    def check(self, now: float | None = None) -> list[str]:
        if now is not None:
            if now < self.next:
                return []
            self.next = now + self.PERIOD
        out = []
        for proc, path in self.logs.items():
            try:
                with open(path, 'rb') as fh:
                    fh.seek(self.offsets[proc])
                    data = fh.read(self.READ)
            except OSError:
                continue
            self.offsets[proc] += len(data)
            *lines, self.partial[proc] = (self.partial[proc] + data).split(b'\n')
            for raw in lines:
                line = raw.decode(errors='replace')
                if (info := _INFO_LINE.match(line)) and info.group(2).startswith(GAINS_CHANGED):
                    out.append(f'{info.group(1)}: {info.group(2)}')  # every one (scripts/param.sh)
                    continue
                m = _LOG_LINE.match(line)
                if m is None or m.group(1) != 'WARN':
                    continue
                node, text = m.group(3), _SO_FAR.sub('', m.group(4))
                said = self.said.setdefault(node, set())
                kind = kind_of(text)  # the same warning of another step or value: said once
                if kind in said or len(said) > self.MAX:
                    continue
                said.add(kind)
                out.append(f'{node} warns: {text}' if len(said) <= self.MAX else
                           f'{node} warns more: see {path}')
        return out


class VehicleSupervisor(Processes):
    PROG = PROG
    def __init__(self, opts: VehicleOptions, env: dict[str, str]) -> None:
        super().__init__(opts.bag)
        self.opts = opts
        self.env = env
        # each node its own process, or with --composed the loop's five in one
        self.members = {COMPOSED: LOOP, RECORDER: (RECORDER,)} if opts.composed else {n: (n,) for n in VEHICLE_NODES}
        if opts.imu_rep103 is not None:  # upstream of the loop: first to start, stopped with the sources
            self.members = {BRIDGE: (BRIDGE,), **self.members}
        if opts.pwm:  # downstream of the loop, before the recorder: stopped after the loop
            recorder = self.members.pop(RECORDER)
            self.members = {**self.members, PWM: (PWM,), RECORDER: recorder}
        self.watch: LoopWatch | None = None
        self.stdin_closed = False
        self.recorder_nice = recorder_nice(False)  # UWV_RECORDER_NICE, checked in main()
        self.shm_clean = ShmClean(self.logs / 'fastdds_shm_clean.log', int(env['ROS_DOMAIN_ID']))
        self.disk = diskspace.DiskWatch(self.bag)
        self.stacks: dict[str, list[str]] = {}  # process -> its stacks, for the silence lines
        self.echo = LogEcho({proc: self.logs / f'{proc}.log' for proc in self.members})

    def ros_args(self, esc: bool = False) -> list[str]:
        """Every node's arguments: the params files (``esc``: with params/esc.yaml before the
        user's), the clock, the controller, the writer depth."""
        o = self.opts
        args = ['--ros-args']
        for f in (*(PARAMS / n for n in BASE_FILES), *([PARAMS / ESC_FILE] if esc else []), o.scenario_file, *o.params):
            args += ['--params-file', str(f)]
        return args + ['-p', f'use_sim_time:={"true" if o.clock == "drivers" else "false"}', '-p',
                       f'controller:={o.controller}', '-p', f'observer:={o.observer}', '-p',
                       f'writer_depth:={o.writer_depth}']

    def node_args(self, name: str) -> list[str]:
        """A node's own arguments, after the common ones."""
        o = self.opts
        own = {'uwv_estimator': ['-p', 'mode:=realtime', '-p', f'sensor_qos:={o.sensor_qos}', '-p', 'start:=connected',
                                  '-p', 'prior:=none'],  # no state until the sensors are heard
               'uwv_trajectory': ['-p', 'time_origin:=first', '-p',
                                  f'start:={"connected" if o.start == "connected" else "trigger"}',
                                  '-p', f'origin_pose:={o.origin_pose}'],
               RECORDER: ['-p', f'output:={self.bag}', '-p', f'sensor_qos:={o.sensor_qos}']}
        timeout = o.command_timeout
        if o.pwm:  # the failsafe is uwv-thruster-pwm's: one timeout for it and the observer
            if timeout is None:
                timeout = self.esc_timeout()
            own[PWM] = ['-p', f'esc.command_timeout:={timeout!r}']
            own[RECORDER] += ['-p', 'record_pwm:=true']
        if timeout is not None:
            own['uwv_observer'] = ['-p', f'command_timeout:={timeout!r}']
        return own.get(name, [])

    def esc_timeout(self) -> float:
        """esc.command_timeout as params/esc.yaml and the user's files give it (the later
        file winning; validated by uwv-thruster-pwm at its start)."""
        from uwv_dynamics.paramfile import load_params_file

        timeout = 0.25
        for f in (PARAMS / ESC_FILE, *self.opts.params):
            value = load_params_file(f).get('esc', {}).get('command_timeout')
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                timeout = float(value)
        return timeout

    def argv(self, proc: str) -> list[str]:
        """The argv a process's main takes (:meth:`target`): a node's console script's, or the
        composed loop's (argv[0] its name, as run_scenario.sh's forked start)."""
        members = self.members[proc]
        if proc == BRIDGE:
            return [str(Path(sys.executable).parent / BRIDGE_EXE), *self.ros_args(), '-p',
                    f'input:={self.opts.imu_rep103}']
        if proc == PWM:
            return [str(Path(sys.executable).parent / PWM_EXE), *self.ros_args(esc=True), *self.node_args(PWM)]
        if proc != COMPOSED:
            exe = {n: e for n, e, _m, _nice in NODES}[proc]
            return [str(Path(sys.executable).parent / exe), *self.ros_args(), *self.node_args(proc)]
        modules = {n: m for n, _e, m, _nice in NODES}
        own = {n: ['--ros-args', *args] for n in members if (args := self.node_args(n))}
        return [COMPOSED, ','.join(modules[n] for n in members), json.dumps(own), *self.ros_args()]

    @staticmethod
    def target(proc: str) -> str:
        """The ``module:function`` a forked process runs with :meth:`argv`."""
        if proc == COMPOSED:
            return 'uwv_bringup.composed:main'
        if proc == BRIDGE:
            return f'{BRIDGE_MODULE}:main'
        if proc == PWM:
            return f'{PWM_MODULE}:main'
        return next(f'{m}:main' for n, _e, m, _nice in NODES if n == proc)

    def node_logs(self) -> dict[str, list[str]]:
        """Each node of the loop -> the lines of its process's log (a composed log holds all five;
        each node's lines start with its name)."""
        lines = {p: _log_lines(self.logs / f'{p}.log') for p in self.members}
        return {n: lines[self.proc_of(n)] for n in LOOP}

    def start(self) -> None:
        """Start the processes: forked from this one after a shared warm-up of the modules
        they run (the default, as run_scenario.sh: connected 1.3-2.3 s after the start instead
        of 4.7-6.6 s, 7.6-10.2 s of CPU for a short run on the stand-in drivers instead of
        15.8-20.0, docs/performance.md "Session 22"), or each a fresh executable
        (``UWV_START=exec``). The supervisor's own ROS watcher starts after this (supervise),
        so no thread of DDS exists when it forks."""
        self.logs.mkdir(parents=True, exist_ok=True)
        nice = {n: (self.recorder_nice if n == RECORDER else v) for n, _e, _m, v in NODES}
        forked = os.environ.get('UWV_START', 'fork') != 'exec'
        probe = ReadyProbe.start(self.env)  # another loop on the domain? (beside the warm-up)
        if forked:
            preload(VEHICLE_NODES)
        if (other := probe.result()) is not None:
            raise AnotherLoop(another_loop(other, self.env['ROS_DOMAIN_ID']))
        for name in self.members:
            argv = self.argv(name)
            env = self.heartbeat_env(self.env, name)
            log_path = self.logs / f'{name}.log'
            if forked:
                self.procs[name] = ForkedNode.start(self.target(name), argv, log_path, env, nice.get(name, 0))
                continue
            cmd = [sys.executable, '-m', 'uwv_bringup.composed', *argv[1:]] if name == COMPOSED else argv
            if nice.get(name):
                cmd = ['nice', '-n', str(nice[name]), *cmd]
            with open(log_path, 'wb') as log:
                self.procs[name] = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log,
                                                    stderr=subprocess.STDOUT, env=env, process_group=0,
                                                    preexec_fn=child_of_this_process())
        self.started()

    def stop(self, names: tuple[str, ...]) -> None:
        """SIGINT to these nodes (each closes cleanly), SIGKILL after STOP_GRACE seconds."""
        live = [n for n in names if n in self.procs and self.procs[n].poll() is None]
        for n in live:
            self.procs[n].send_signal(signal.SIGINT)
            self.let_it_close(n)  # a stopped or niced one acts on it (the recorder closes its bag)
        end = time.monotonic() + STOP_GRACE
        for n in live:
            try:
                self.procs[n].wait(timeout=max(0.0, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                self.procs[n].kill()
                self.procs[n].wait(timeout=5)
        self.poll()

    def stop_in_order(self) -> None:
        """The sources of the loop (and the REP 103 bridge), then the rest of it (composed: the
        loop's process, whose nodes stop together), then uwv-thruster-pwm (which leaves every ESC
        at neutral), then after DRAIN the recorder."""
        bridge = (BRIDGE,) if BRIDGE in self.members else ()
        self.stop(tuple(dict.fromkeys(self.proc_of(n) for n in (*bridge, *SOURCES))))
        self.stop(tuple(dict.fromkeys(self.proc_of(n) for n in MIDDLE)))
        if PWM in self.members:
            self.stop((PWM,))
        time.sleep(DRAIN)
        self.stop((RECORDER,))

    def missing(self, watcher, ready: set[str]) -> str:
        """What keeps the loop from connecting, for the user."""
        parts = []
        waiting = [n for n in LOOP if n not in ready]
        if waiting:
            parts.append(f'not announced: {", ".join(waiting)}')
            # a process that has not reached its loop yet (a constructor that never returns),
            # with where it is; the operator decides (Ctrl-C), as for a silent node
            procs = sorted({self.proc_of(n) for n in waiting})
            for proc, age in self.stalls.unstarted(time.monotonic(), 0.0, names=procs):
                parts.append(self.stalls.describe_unstarted(proc, age))
                self.stacks[proc] = self.stack(proc)
        imu = self.opts.imu_rep103 or '/uwv/sensors/imu'  # the drivers' own topic
        topics = [imu, '/uwv/sensors/depth'] + (['/clock'] if self.opts.clock == 'drivers' else [])
        silent = [t for t in topics if watcher.count_publishers(t) == 0]
        if silent:
            parts.append(f'no publisher of {", ".join(silent)} (the drivers: running, on ROS_DOMAIN_ID='
                         f'{self.env["ROS_DOMAIN_ID"]}, ROS_AUTOMATIC_DISCOVERY_RANGE='
                         f'{self.env["ROS_AUTOMATIC_DISCOVERY_RANGE"]}?)')
        out = PWM_TOPIC if self.opts.pwm else '/uwv/thrusters/cmd'  # what the thrusters' driver takes
        if watcher.count_subscribers(out) < 2:  # the recorder and the thrusters' driver
            parts.append(f'nothing but the recorder takes {out} (the thrusters\' driver)')
        return '; '.join(parts) or 'every endpoint is there; waiting for the announcements'

    def supervise(self) -> int:
        import rclpy
        from rclpy.experimental import EventsExecutor
        from rclpy.signals import SignalHandlerOptions
        from std_msgs.msg import String

        from uwv_ros import graph

        rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
        watcher = rclpy.create_node(SUPERVISOR)
        executor = EventsExecutor()
        executor.add_node(watcher)
        ready: set[str] = set()
        others: list[str] = []  # the marks of other runs heard on /uwv/ready: another loop on the domain
        own = self.env.get(graph.RUN_ENV, '')

        def on_ready(m) -> None:
            data, token = graph.split_run(m.data)
            if token and token != own:
                if token not in others:
                    others.append(token)
                return
            ready.add(data.split(' ')[0])

        watcher.create_subscription(String, graph.READY_TOPIC, on_ready, graph.LATCHED_QOS)
        said_others = 0
        go: list[str] = []  # --start enter|topic: what started the trajectory
        if self.opts.start != 'connected':
            start_pub = watcher.create_publisher(String, graph.START_TOPIC, graph.START_QOS)
            watcher.create_subscription(String, graph.START_TOPIC, lambda m: go.append(m.data), graph.START_QOS)
        started = time.monotonic()
        next_report = started + self.opts.ready_timeout
        connected = False
        look_for_forces = None  # --pwm: when to look for a driver of forces beside the bridge
        running = False  # the trajectory runs: the watch is on
        try:
            while True:
                if self.interrupted and not connected:  # nothing ran: no bag to check
                    _say(f'interrupted ({signal.Signals(self.interrupted).name}) before the loop was connected, '
                         'stopping every node')
                    self.stop_in_order()
                    self.write_codes()
                    _say(f'stopped; bag {self.bag}')
                    return 130
                if self.interrupted:
                    _say(f'{signal.Signals(self.interrupted).name}: stopping: the sources of the loop first, '
                         'the recorder last')
                    self.stop_in_order()
                    return self.finished()
                if (full := self.disk.check(time.monotonic())) is not None:
                    _say(f'{full}; stopping: the sources of the loop first, the recorder last')
                    self.stop_in_order()
                    self.finished()
                    _say(f'FAILED: {full}; bag up to that point in {self.bag}')
                    return 1
                for name in self.poll():
                    return self.node_failed(name, self.codes[name])
                # every pause of a loop of STALL_NOTE or more, from the heartbeats (and where it was):
                # a line each at the end
                running_procs = [n for n in self.procs if n not in self.codes]
                self.note_pauses(time.monotonic(), running_procs, lambda: not self.interrupted)
                for line in self.echo.check(time.monotonic()):
                    _say(line)
                end = time.monotonic() + CHECK_PERIOD  # the watched topics' callbacks, then a look
                while (now := time.monotonic()) < end:
                    executor.spin_once(timeout_sec=end - now)
                for token in others[said_others:]:  # another loop's nodes announce on this domain
                    said_others += 1
                    line = another_loop(token, self.env['ROS_DOMAIN_ID'])
                    if not connected:  # nothing of ours has run: this one gives way
                        _say(f'{line}; this loop is not connected yet: stopping every node')
                        # in order, with SIGINT: a reader of the other loop's reliable topics
                        # killed outright holds its writers back until its lease ends (measured:
                        # the other loop's references stalled for over 0.5 s)
                        self.stop_in_order()
                        self.write_codes()
                        _say(f'FAILED: {line}')
                        return 2
                    # a running loop never stops for one that joins (which gives way itself):
                    # the computers' clocks need not agree on which came first
                    _say(f'{line}; this loop runs on (the other, not connected, stops itself)')
                if not connected and set(LOOP) <= ready:
                    connected = True
                    wait = {'connected': '', 'enter': '; press Enter to start the trajectory',
                            'topic': f'; the trajectory starts at a message on {graph.START_TOPIC}'}[self.opts.start]
                    _say(f'connected after {now - started:.1f} s: the loop runs{wait}; Ctrl-C ends the run')
                    look_for_forces = now + FORCES_LOOK if self.opts.pwm else None
                    running = self.opts.start == 'connected'
                    while self.opts.start == 'enter' and self.enter_pressed():
                        pass  # what was typed before the loop was connected is not a go
                    if running:
                        self.watch = self.start_watch(watcher, graph, now)
                elif look_for_forces is not None and now >= look_for_forces:
                    look_for_forces = None
                    if forces := force_readers(watcher.get_subscriptions_info_by_topic('/uwv/thrusters/cmd')):
                        _say(f'{", ".join(forces)} takes /uwv/thrusters/cmd (forces [N]) beside uwv-thruster-pwm: '
                             'if it drives thrusters, they are commanded twice over (check_drivers.sh --pwm names '
                             'what takes what)')
                elif not connected and now > next_report:
                    _say(f'not connected after {now - started:.0f} s: {self.missing(watcher, ready)}')
                    self.print_stacks(self.stacks)
                    self.stacks.clear()
                    next_report += max(self.opts.ready_timeout, 10.0)
                elif connected and not running:
                    if self.opts.start == 'enter' and self.enter_pressed():
                        if start_pub.get_subscription_count() < 2:  # the trajectory, and our own reader
                            _say(f'the trajectory does not hear {graph.START_TOPIC} yet; press Enter again')
                        else:
                            start_pub.publish(String(data='Enter on run_vehicle'))
                            go.append('Enter')
                    if go:
                        running = True
                        _say(f'start ({go[0]}): the trajectory begins')
                        self.watch = self.start_watch(watcher, graph, now)
                elif running:
                    for line in self.watch.check(now):
                        _say(line)
                    self.print_stacks(self.stacks)
                    self.stacks.clear()
        finally:
            executor.shutdown(timeout_sec=1.0)
            watcher.destroy_node()
            rclpy.try_shutdown()

    def enter_pressed(self) -> bool:
        """A line on stdin (--start enter), without waiting; a closed stdin is said once."""
        if self.stdin_closed:
            return False
        readable, _w, _x = select.select([sys.stdin], [], [], 0)
        if not readable:
            return False
        if sys.stdin.readline():
            return True
        self.stdin_closed = True
        _say('stdin is closed: no Enter to wait for; anything publishing on /uwv/start starts the trajectory')
        return False

    def start_watch(self, watcher, graph, now: float) -> LoopWatch:
        """Subscribe to the watched topics: raw (no deserialization) and best effort, so the
        supervisor costs the loop nothing it could wait for."""
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        watched = watched_topics(self.opts.imu_rep103, self.opts.pwm)
        watch = LoopWatch(self.opts.stall_timeout, now, watched=watched, explain=self.loop_state)
        qos = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
        for topic, _who, _inputs in watched:
            # the bridge's input is of its output's type
            kind = (graph.PWM_TYPE if topic == PWM_TOPIC else
                    graph.TOPICS[topic if topic in graph.TOPICS else '/uwv/sensors/imu'][0])
            watcher.create_subscription(graph.msg_class(kind), topic,
                                        lambda _m, t=topic: watch.heard(t, time.monotonic()), qos, raw=True)
        return watch

    def loop_state(self, who: str) -> str:
        """' (<process> has not run its loop for ...: its process is stopped ...)' when the process
        of the node ``who`` is stopped, or has not beaten for SILENCE_NOTE (hung, not slow); for
        a node whose loop runs, the last warnings or errors it logged, which say why it went
        silent (``(its log: [WARN] rejected: /uwv/sensors/depth: 1013.25 Pa is 10.26 m above the
        surface ...)``)."""
        if who not in {n for members in self.members.values() for n in members}:
            return ''  # a driver, not ours
        proc = self.proc_of(who)
        age = self.stalls.ages(time.monotonic(), names=[proc]).get(proc)
        if age is None or not (heartbeat.is_stopped(self.procs[proc].pid) or age > SILENCE_NOTE):
            said = last_warnings(self.logs / f'{proc}.log', who)
            return f' (its log: {"; ".join(said)})' if said else ''
        self.stacks[proc] = self.stack(proc)  # where a live one hangs, printed after the line
        return f' ({self.stalls.describe(proc, age)})'

    def node_failed(self, name: str, rc: int) -> int:
        time.sleep(0.3)  # a node that died often takes peers with it: name the first
        self.poll()
        what = f'{name} left (exit code 0)' if rc == 0 else f'{name} died ({_why(rc)})'
        if (full := diskspace.full_disk(self.bag)) is not None:
            what += f'; {full}'  # its own log, on that disk, may say nothing
        _say(f'{what}; stopping the other nodes')
        self.stop_in_order()
        return self.failed_node_end(name, rc, what)

    def finished(self) -> int:
        self.write_codes()
        for line in self.echo.check():  # what the nodes warned of since the last look
            _say(line)
        if self.watch is not None and (line := self.watch.summary(time.monotonic())):
            _say(line)
        for line in self.pause_lines():
            _say(line)
        problems = vehicle_bag_problems(self.bag, self.node_logs())
        written = bag_counts(self.bag) or {}
        print('bag: ' + json.dumps(written), file=sys.stderr, flush=True)
        if written.get('/uwv/odom'):  # the paper's metrics, from the estimated state (uwv-analyze for more)
            from uwv_analysis.bagio import main as print_metrics

            print_metrics([str(self.bag)])
            sys.stdout.flush()
        if problems:
            _say(f'FAILED: the bag {self.bag} does not hold what was published: ' + '; '.join(problems))
            return 1
        _say(f'stopped; bag {self.bag} ({sum(written.values())} messages: every one the nodes published '
             'once the recorder was matched)')
        return 0


def ready_for_rclpy() -> None:
    """What a tool on the drivers' domain does before its first import of rclpy: an
    ``RMW_IMPLEMENTATION`` the venv lacks is a UsageError (rcl would end the process with a
    line of its own), and Fast DDS gets the nodes' profile unless one is named."""
    if problem := dds.rmw_problem():
        raise UsageError(problem)
    dds.use_default_profile()


def drivers_domain(env) -> int:
    """``ROS_DOMAIN_ID`` of ``env``, which must be given (the drivers' domain: nothing to reserve);
    UsageError if it is not set or not a domain."""
    given = env.get('ROS_DOMAIN_ID', '').strip()
    if not given:
        raise UsageError("ROS_DOMAIN_ID: not set; set it to the domain of the vehicle's drivers")
    if not re.fullmatch(r'\d+', given) or int(given) > 232:
        raise UsageError(f'ROS_DOMAIN_ID: expected an integer in [0, 232], got {given!r}')
    return int(given)


class AnotherLoop(Exception):
    """Another loop's nodes announce on the domain: this run starts none of its own."""


class ReadyProbe:
    """A forked child that listens on /uwv/ready for ``PROBE_S`` (less once it hears one): a
    loop already on the domain (another computer's: this one's lock does not see it) has its
    nodes' announcements there, latched. ``result()``: the first one's run mark (``host:pid``;
    ``?:?`` for a node started by hand), or None. Started before the warm-up, beside it, so
    that it costs little of the start; the nodes start only after it (their readers would take
    the other loop's state and references at once, and its drivers their commands: measured,
    25 thruster commands of a second loop in 0.3 s, before its supervisor had heard the first)."""

    PROBE_S = 0.8  # [s] of listening: the first latched announcement came 0.01-0.49 s after the reader

    def __init__(self, pid: int, fd: int) -> None:
        self.pid, self.fd = pid, fd

    @classmethod
    def start(cls, env: dict[str, str]) -> ReadyProbe:
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: rclpy here only, never in the supervisor before its forks
            os.close(read)
            try:
                os.environ.clear()
                os.environ.update(env)
                cls._listen(write)
            finally:
                os._exit(0)
        os.close(write)
        return cls(pid, read)

    @classmethod
    def _listen(cls, fd: int) -> None:
        """Listen, write what was heard to ``fd`` (as soon as it is known), then leave DDS
        properly (its shared-memory segments removed)."""
        import rclpy
        from rclpy.signals import SignalHandlerOptions
        from std_msgs.msg import String

        from uwv_ros import graph

        rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node('uwv_vehicle_probe')
        heard: list[str] = []
        node.create_subscription(String, graph.READY_TOPIC, lambda m: heard.append(m.data), graph.LATCHED_QOS)
        end = time.monotonic() + cls.PROBE_S
        while time.monotonic() < end and not heard:
            rclpy.spin_once(node, timeout_sec=0.02)
        os.write(fd, ((graph.split_run(heard[0])[1] or '?:?') if heard else '').encode())
        os.close(fd)
        node.destroy_node()
        rclpy.try_shutdown()

    def result(self) -> str | None:
        ready = select.select([self.fd], [], [], 10.0)[0]
        text = os.read(self.fd, 4096).decode(errors='replace') if ready else ''
        os.close(self.fd)
        end = time.monotonic() + 2.0  # its DDS shutdown, then it is reaped (else killed)
        while True:
            try:
                done, _status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:
                break
            if done or time.monotonic() > end:
                if not done:
                    os.kill(self.pid, signal.SIGKILL)
                    os.waitpid(self.pid, 0)
                break
            time.sleep(0.01)
        return text or None


def another_loop(token: str, domain: str) -> str:
    """The line of another run's nodes heard on /uwv/ready (by its mark, ``<host>:<pid>``;
    ``?:?``: unmarked, nodes started by hand)."""
    if token == '?:?':
        return (f'another loop on ROS_DOMAIN_ID={domain}: uwv nodes started without run_vehicle.sh announce on '
                '/uwv/ready; two loops would both command the thrusters')
    host, _, pid = token.rpartition(':')
    return (f'another loop on ROS_DOMAIN_ID={domain}: the nodes of run_vehicle.sh (PID {pid} on {host}) announce '
            'on /uwv/ready; two loops would both command the thrusters')


def hold_the_loop(domain: int):
    """This computer's one vehicle loop on ``domain`` (a lock file, ``launch.lock_domain``):
    the lock for this process, or UsageError naming the run_vehicle.sh that holds it. Two loops
    on one vehicle would both command its thrusters, each its own trajectory, and each would
    take the other's nodes' ``/uwv/ready`` for its own."""
    held = lock_domain(domain, kind='vehicle')
    if held is not None:
        return held
    pid = lock_holder(lock_path(domain, kind='vehicle'))
    who = f'(PID {pid}) ' if pid else ''
    try:  # spin_thrusters.sh takes the same lock
        spinning = pid is not None and b'uwv_bringup.spin_thrusters' in Path(f'/proc/{pid}/cmdline').read_bytes()
    except OSError:
        spinning = False
    what = (f'spin_thrusters.sh {who}spins the thrusters on this domain: the two would both command them'
            if spinning else
            f'another run_vehicle.sh {who}runs the loop on this domain: two loops would both command the thrusters')
    raise UsageError(f'ROS_DOMAIN_ID={domain}: {what}; stop it first (Ctrl-C in its terminal'
                     + (f', or kill -INT {pid})' if pid else ')'))


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        opts = parse_args(argv)
        if problem := dds.rmw_problem():  # before rclpy is first imported
            raise UsageError(problem)
        scenario = check_params_files([*(PARAMS / n for n in BASE_FILES), *([PARAMS / ESC_FILE] if opts.pwm else []),
                                       opts.scenario_file, *opts.params])
        period = scenario.get('control_period', 0.01)
        if isinstance(period, (int, float)) and not isinstance(period, bool) and period > 0:
            # a vehicle run lasts until Ctrl-C: room for a minute of it, at least
            if problem := diskspace.room_problem(opts.bag, int(60.0 / period), 'a minute of the run'):
                raise UsageError(problem)
        profile = dds.use_default_profile()  # for the nodes and the supervisor's own watcher
        env = dict(os.environ)
        _loop_lock = hold_the_loop(drivers_domain(env))  # held to the end of the process (and its nodes)
        env['UWV_RUN'] = run_token()  # the run's mark on /uwv/ready: another loop is told apart by its own
        env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        env['PYTHONUNBUFFERED'] = '1'
        recorder_nice(False)
        _cpu_hold = hold_cpu_latency(opts.cpu_latency)  # held to the end of the process (--cpu-latency)
        opts.bag, _claim = claim_bag(opts.bag, opts.bag_named)  # held to the end of the process
    except UsageError as exc:
        _say(str(exc))
        return 2
    sup = VehicleSupervisor(opts, env)
    (sup.logs / 'run.json').write_text(json.dumps({
        'controller': opts.controller, 'clock': opts.clock, 'sensor_qos': opts.sensor_qos,
        'writer_depth': opts.writer_depth,
        'recorder_nice': sup.recorder_nice, 'start': opts.start, 'composed': opts.composed, 'observer': opts.observer,
        'cpu_latency_us': opts.cpu_latency, 'command_timeout_s': opts.command_timeout, 'imu_rep103': opts.imu_rep103,
        'pwm': opts.pwm,
        'ros_domain_id': int(env['ROS_DOMAIN_ID']), 'dds_profile': profile, 'bag': str(opts.bag)}, indent=1) + '\n')
    keep_output(sup.logs / 'supervisor.log')
    for sig in STOP_SIGNALS:
        signal.signal(sig, sup.on_signal)
    held = '' if opts.cpu_latency is None else f', CPU wake-up latency held at {opts.cpu_latency} us'
    _say(f'{opts.controller}, clock {opts.clock}, sensors {opts.sensor_qos}, ROS_DOMAIN_ID={env["ROS_DOMAIN_ID"]} '
         f'({env["ROS_AUTOMATIC_DISCOVERY_RANGE"]}), {"composed" if opts.composed else "one process per node"}, '
         f'bag {opts.bag}{held}')
    try:
        sup.start()
        code = sup.supervise()
    except AnotherLoop as exc:  # none of ours started
        _say(f'FAILED: {exc}; nothing started')
        return 2
    except BaseException:
        sup.stop_in_order()
        raise
    finally:
        sup.shm_clean.wait()
    return code


if __name__ == '__main__':
    sys.exit(main())
