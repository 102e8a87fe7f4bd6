"""The supervisor of one simulated run (``scripts/run_scenario.sh`` execs it).

    python -m uwv_bringup.launch [SCENARIO] [CONTROLLER] [--duration S] [--seed N] [--realtime]
                                 [--bag DIR] [--timeout S] [--command-timeout S]

What it guarantees (docs/reliability.md; the summary in the README, "Reliability"):

* Every argument and the structure of every params file are checked before anything starts;
  a bad one is one line on stderr and exit code 2.
* The seven nodes start as processes of their own (each in a process group of its own, so a
  terminal Ctrl-C reaches only this supervisor). A node that exits non-zero ends the run within seconds: the others are
  stopped (SIGTERM, then SIGKILL after 4 s) and the script exits non-zero with the node's own
  error as its last line (exit 2 for a configuration error, 1 otherwise). A node that leaves
  before the run is over (for example a recorder stopped by SIGTERM) is a failure too.
* Isolation: unless ``ROS_DOMAIN_ID`` is set, a domain in [100, 200) is reserved with a lock
  file for the supervisor's lifetime, so runs started without one never share a domain; and
  every run publishes in a DDS partition of its own (a Fast DDS profile written to the log
  folder), so even two runs on the same domain never see each other's data.
* Completeness: at the end, the number of messages the bag holds on every topic is compared
  with what each publisher says it published (and, in lockstep, with the number of steps).
  Any shortfall fails the run, naming the topics and the counts.
* Ctrl-C or SIGTERM stops every process and exits 130; the bag is closed and readable.
* The Fast DDS shared-memory segments of processes that are gone are removed on every exit.
"""

from __future__ import annotations

import fcntl
import io
import json
import math
import os
import random
import re
import signal
import socket
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from uwv_control.registry import CONTROLLERS, _entry_point, info, label  # light: no numba, no numpy
from uwv_observer.registry import DEFAULT as DEFAULT_OBSERVER  # light: no numba, no numpy
from uwv_ros import heartbeat  # stdlib only
from uwv_ros.dds import rmw_problem, write_profile  # light: no rclpy
from uwv_ros.heartbeat import die_with_parent, name_process  # noqa: F401 - die_with_parent used here and by paper.py

from . import diskspace

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / 'params'
PROG = 'run_scenario'

# (node name, console script, module of its main(), nice level); the recorder is off the
# critical path and yields the CPU to the pipeline, which keeps lockstep runs fast on 2 cores
# (one process per node, nice 10 in lockstep and 19 in realtime; composed nice 0: recorder_nice).
NODES = (
    ('uwv_recorder', 'uwv-recorder', 'uwv_sim.nodes.recorder_node', 10),
    ('uwv_allocator', 'uwv-allocator', 'uwv_thrusters.nodes.allocator_node', 0),
    ('uwv_controller', 'uwv-controller', 'uwv_control.nodes.controller_node', 0),
    ('uwv_observer', 'uwv-observer', 'uwv_observer.nodes.observer_node', 0),
    ('uwv_estimator', 'uwv-estimator', 'uwv_estimation.nodes.estimator_node', 0),
    ('uwv_trajectory', 'uwv-trajectory', 'uwv_sim.nodes.trajectory_node', 0),
    ('uwv_sim', 'uwv-sim', 'uwv_sim.nodes.sim_node', 0),
)
SIM = 'uwv_sim'
RECORDER = 'uwv_recorder'
COMPOSED = 'uwv_composed'  # --composed: the process running every node but the recorder
# Top-level parameter groups of the params files (a typo here would be ignored by every node).
GROUPS = ('vehicle', 'thrusters', 'esc', 'sensors', 'estimator', 'realism', 'controller', 'observer', 'scenario',
          'trajectory', 'noise', 'plant', 'load', 'events')
# The params files every node gets, before the scenario file (as uwv_sim.scenarios.BASE_FILES).
BASE_FILES = ('vehicle.yaml', 'sensors.yaml', 'realism.yaml', 'gains.yaml')
CODE_CONFIG = 2  # a node's exit code for a configuration error
CODE_FAILSAFE = 6  # the simulator's exit code when the realtime failsafe engaged
STOP_GRACE = 4.0  # [s] SIGTERM -> SIGKILL
AFTER_RUN = 25.0  # [s] how long the other nodes may take to finish once the simulator is done
# (UWV_AFTER_RUN sets it, and UWV_ACK_TIMEOUT and UWV_DRAIN_TIMEOUT the nodes' own limits: end_limits)
# [s] a process whose loop has not run this long (its heartbeat, uwv_ros.heartbeat) stops the run
# (UWV_STALL_LIMIT). Above the 5 s a publish may block waiting for a slow reader (uwv_ros.dds),
# and above the lockstep command timeout (5 s), so that the simulator names a silent topic first.
STALL_LIMIT = 10.0
# [s] a process whose loop has not run once this long after its start stops the run
# (UWV_START_LIMIT): a plugin's constructor that never returns. Measured, a start takes under
# 1.2 s here forked and 3-6 s with UWV_START=exec (the kernels are compiled beforehand by the
# scripts, _env.sh); without this the run waited for the simulator's start_timeout, 120 s,
# which named every node that waited for the hung one.
START_LIMIT = 30.0
STACK_LINES = 12  # of a stalled process's stacks, shown by the supervisor (the rest is in its log)
# [s] a loop not run this long is named beside another failure (its likely cause). 0.8 s: a
# 1 s stop is then always named (beats every 0.1 s, read every 0.1 s: it shows as 0.9-1.2 s;
# at 1.0 s the failsafe test missed it in 2 of 9 runs), and 1 s is the longest stop the
# realtime tests can make: Fast DDS's shared-memory port watch (1000 ms) may take a node
# stopped longer for a dead one (docs/reliability.md, "Not covered").
STALL_NOTE = 0.8
# [s] every pause of a loop of this or more goes to the run's `pauses` file, with the process's
# state and CPU share (uwv_ros.heartbeat.PauseLog): for the pauses too short to name
PAUSE_LOG = 0.2
START_NOTE = 10.0  # [s] a process not at its loop this long after its start: named beside a failure
# [s] run_vehicle.sh: the loop of a node whose topic went silent (--stall-timeout, 0.5 s) not run
# this long, three beats, is named with it (a busy loop beats every 0.1 s)
SILENCE_NOTE = 0.3
DOMAIN_RANGE = (100, 200)
LOCK_DIR = Path(os.environ.get('UWV_LOCK_DIR', '/tmp'))

USAGE = """usage: scripts/run_scenario.sh [SCENARIO] [CONTROLLER] [options]

  SCENARIO    nominal (default) | parametric | load_drop | path/to/scenario.yaml
  CONTROLLER  anlpd (default) | nlpd | abs | bs | a plugin: module:Class or an entry-point name

options:
  --duration S         run length [s] (> 0), overrides scenario.duration
  --seed N             noise seed (integer >= 0), overrides scenario.seed
  --realtime           pace the simulator on the wall clock (default: lockstep)
  --composed           run the six nodes of the loop and the recorder in one process (ROS 2
                       composition; the bag is written by a process of its own); the default
                       is one process per node
  --bag DIR            bag folder to create (default bags/<scenario>_<controller>_<UTC time>)
  --timeout S          lockstep: wall seconds to wait for a thruster command (default 5)
  --command-timeout S  realtime failsafe: seconds without a command before the thrusters stop
                       (default 0.25)
  --params FILE        one more ROS 2 params file, read after the others (repeatable), e.g.
                       a plugin controller's gains
  --observer O         the disturbance observer: agsta_eso (default, the paper's) or a plugin
                       (module:Class or an entry-point name of uwv.observers)
  --cpu-latency US     keep the CPUs' wake-up latency at or below US microseconds for the run
                       (Linux PM QoS, /dev/cpu_dma_latency; 0: idle CPUs poll): faster hops for
                       the loop, at the price of idle CPUs that stay busy; needs root or write
                       access to the device (default: the kernel's own idle policy)
  -h, --help           this text

The bag is a rosbag2 folder (metadata.yaml + one .mcap); the node logs are in <bag>.logs/."""


class UsageError(Exception):
    """A bad argument or params file: one line, exit code 2."""


@dataclass
class Options:
    scenario: str = 'nominal'
    controller: str = 'anlpd'
    observer: str = DEFAULT_OBSERVER
    duration: float | None = None
    seed: int | None = None
    realtime: bool = False
    bag: Path | None = None
    bag_named: bool = False  # --bag given (else the default name, which a suffix may extend)
    timeout: float = 5.0
    command_timeout: float | None = None
    params: list[Path] = field(default_factory=list)
    composed: bool = False
    cpu_latency: int | None = None  # [us] held for the run (uwv_bringup.cpu_latency), or the kernel's policy
    scenario_file: Path = field(default_factory=lambda: PARAMS / 'nominal.yaml')
    scenario_name: str = 'nominal'


def _seconds(option: str, text: str) -> float:
    from uwv_dynamics.errors import ConfigError
    from uwv_dynamics.validation import as_seconds  # numpy: imported when first needed

    try:
        return as_seconds(text, option)
    except ConfigError as exc:
        raise UsageError(str(exc)) from None


def check_controller(name: str) -> None:
    """A built-in law, an entry-point name or module:Class; a plugin is imported here, so a bad
    one fails before anything starts."""
    if name in CONTROLLERS:
        return
    if ':' not in name and not _entry_point(name):
        raise UsageError(f"unknown controller '{name}'; expected one of {', '.join(CONTROLLERS)}, "
                         'an entry-point name or module:Class')
    from uwv_dynamics.errors import ConfigError

    try:
        info(name)
    except ConfigError as exc:
        raise UsageError(str(exc)) from None


def check_observer(name: str) -> None:
    """The AGSTA-ESO or a plugin observer, imported here so that a bad one fails before
    anything starts."""
    from uwv_dynamics.errors import ConfigError
    from uwv_observer.registry import observer_class

    try:
        observer_class(name)
    except ConfigError as exc:
        raise UsageError(str(exc)) from None


def _seed(option: str, text: str) -> int:
    if not re.fullmatch(r'\d+', text):
        raise UsageError(f'{option}: expected an integer >= 0, got {text!r}')
    return int(text)


def _cpu_latency(text: str) -> int:
    from . import cpu_latency

    try:
        return cpu_latency.parse(text)
    except cpu_latency.CpuLatencyError as exc:
        raise UsageError(str(exc)) from None


def hold_cpu_latency(us: int | None) -> int | None:
    """The open request of ``--cpu-latency`` (a file descriptor to keep to the end of the run),
    or None without the option; a device that cannot be written is a UsageError."""
    if us is None:
        return None
    from . import cpu_latency

    try:
        return cpu_latency.hold(us)
    except cpu_latency.CpuLatencyError as exc:
        raise UsageError(str(exc)) from None


def parse_args(argv: list[str]) -> Options:
    opts = Options()
    positional: list[str] = []
    i = 0
    with_value = ('--duration', '--seed', '--bag', '--timeout', '--command-timeout', '--params', '--observer',
                  '--cpu-latency')
    while i < len(argv):
        arg = argv[i]
        if arg in ('-h', '--help'):
            print(USAGE)
            raise SystemExit(0)
        if arg in with_value:
            if i + 1 >= len(argv) or argv[i + 1].startswith('--'):
                raise UsageError(f'{arg}: expected a value')
            value = argv[i + 1]
            i += 2
            if arg == '--duration':
                opts.duration = _seconds(arg, value)
            elif arg == '--seed':
                opts.seed = _seed(arg, value)
            elif arg == '--bag':
                opts.bag = Path(value).absolute()
            elif arg == '--timeout':
                opts.timeout = _seconds(arg, value)
            elif arg == '--params':
                if not Path(value).is_file():
                    raise UsageError(f'--params: no such params file {value!r}')
                opts.params.append(Path(value).absolute())
            elif arg == '--observer':
                opts.observer = value
            elif arg == '--cpu-latency':
                opts.cpu_latency = _cpu_latency(value)
            else:
                opts.command_timeout = _seconds(arg, value)
            continue
        if arg == '--realtime':
            opts.realtime = True
        elif arg == '--composed':
            opts.composed = True
        elif arg.startswith('-'):
            raise UsageError(f'unknown option {arg} (see --help)')
        else:
            positional.append(arg)
        i += 1
    if len(positional) > 2:
        raise UsageError(f'unexpected argument {positional[2]!r} (expected at most SCENARIO and CONTROLLER)')
    if positional:
        opts.scenario = positional[0]
    if len(positional) > 1:
        opts.controller = positional[1]
    check_controller(opts.controller)
    check_observer(opts.observer)
    p = Path(opts.scenario)
    if p.is_file():
        opts.scenario_file, opts.scenario_name = p.absolute(), p.stem
    elif (PARAMS / f'{opts.scenario}.yaml').is_file() and opts.scenario not in ('vehicle', 'gains'):
        opts.scenario_file, opts.scenario_name = PARAMS / f'{opts.scenario}.yaml', opts.scenario
    else:
        raise UsageError(f"unknown scenario '{opts.scenario}'; "
                         'expected nominal, parametric, load_drop or a params file')
    opts.bag_named = opts.bag is not None
    opts.bag = new_bag(opts.bag, f'{opts.scenario_name}_{label(opts.controller)}')
    return opts


def new_bag(given: Path | None, name: str) -> Path:
    """The bag folder to create: ``given``, or bags/<name>_<UTC time>; never one that exists."""
    bag = given if given is not None else ROOT / 'bags' / f'{name}_{time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())}'
    if bag.exists():
        raise UsageError(f'{bag} exists already')
    return bag


def claim_bag(bag: Path, named: bool):
    """Make the bag folder this run's before anything starts: create ``<bag>.logs`` and hold a
    lock on ``<bag>.logs/run.lock`` for the supervisor's life (its forked nodes inherit it).
    Runs started in the same second with the default name (a seed sweep from the shell) get
    ``_2``, ``_3``, ... instead of one bag and one logs folder for all (measured before: of
    three, two failed on 'exists already' and all three wrote their logs into one folder).
    A ``--bag`` in use by a run still starting, or that exists, is an error. Returns the
    folder and the lock's open file."""
    for n in range(1, 1000):
        cand = bag if n == 1 else bag.with_name(f'{bag.name}_{n}')
        logs = Path(str(cand) + '.logs')
        if cand.exists():
            if named:
                raise UsageError(f'{cand} exists already')
            continue
        try:
            logs.mkdir(parents=True, exist_ok=True)
            fh = open(logs / 'run.lock', 'a+')
        except OSError as exc:
            raise UsageError(f'--bag: cannot create {logs} ({exc.strerror})') from None
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.seek(0)
            holder = fh.read().strip()
            fh.close()
            if named:
                raise UsageError(f'--bag: {cand} is in use by another run'
                                 + (f' (supervisor pid {holder})' if holder else '')) from None
            continue
        if cand.exists():  # made between the look above and the lock
            fh.close()
            if named:
                raise UsageError(f'{cand} exists already')
            continue
        fh.truncate(0)
        fh.write(f'{os.getpid()}\n')
        fh.flush()
        return cand, fh
    raise UsageError(f'--bag: no free name {bag.name}_<n> in {bag.parent}')


def check_params_files(files: list[Path]) -> dict:
    """The structure of each ROS 2 params file and its top-level groups (the values are
    validated by the nodes, each with an error that names the parameter). Returns the
    ``scenario`` group as the files give it, the later file winning (for the disk check)."""
    import yaml

    from uwv_dynamics.paramfile import safe_load
    from uwv_ros import rcl_params

    scenario: dict = {}
    for path in files:
        try:
            doc = safe_load(path.read_text())
        except OSError as exc:
            raise UsageError(f'{path}: cannot read the params file ({exc.strerror})') from None
        except yaml.YAMLError as exc:
            where = getattr(exc, 'problem_mark', None)
            at = f' at line {where.line + 1}, column {where.column + 1}' if where is not None else ''
            problem = getattr(exc, 'problem', None) or type(exc).__name__
            raise UsageError(f'{path}: not valid YAML{at}: {problem}') from None
        if not isinstance(doc, dict) or not doc:
            kind = 'empty' if not doc else f'a {type(doc).__name__}'
            raise UsageError(f'{path}: expected a ROS 2 params file '
                             f'(a mapping of node name -> ros__parameters), got {kind}')
        for node, body in doc.items():
            if not isinstance(body, dict) or set(body) != {'ros__parameters'}:
                raise UsageError(f'{path}: section {node!r} must hold exactly one key, ros__parameters')
            params = body['ros__parameters']
            if not isinstance(params, dict):
                raise UsageError(f'{path}: {node}.ros__parameters must be a mapping')
            for key in params:
                if key not in GROUPS:
                    raise UsageError(f'{path}: {key}: unknown parameter group; expected one of {", ".join(GROUPS)}')
            if isinstance(params.get('scenario'), dict):
                scenario.update(params['scenario'])
        # what PyYAML reads, rcl may not (a list of integers and doubles): every node would end
        # at its start with rcl's traceback
        if (why := rcl_params.problem(path)) is not None:
            raise UsageError(f'{path}: {why}')
    return scenario


def run_steps(opts: Options, scenario: dict) -> tuple[float, int] | None:
    """(duration, control steps) of the run, or None if the files do not give numbers (the
    nodes then name the bad value)."""
    duration = opts.duration if opts.duration is not None else scenario.get('duration')
    period = scenario.get('control_period', 0.01)
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0 for v in (duration, period)):
        return None
    return float(duration), int(math.ceil(duration / period))


def lock_domain(dom: int, lock_dir: Path | None = None, kind: str = 'ros'):
    """The lock of ROS domain ``dom`` for this process (an open file: closing it, or the process
    ending, gives it back), or None if another run holds it. ``kind`` names the lock: ``ros``,
    a domain reserved for a run (run_scenario.sh, the tests); ``vehicle``, the one loop on a
    vehicle's domain (run_vehicle.sh).

    The lock files are shared by every user of the host, as the ROS domains are. So a file is
    opened read-only (all ``flock`` needs: another user's file, mode 0644, opens so, where
    ``open(path, 'w')`` fails), and one made here is made readable by all whatever the umask.
    A file that another user left unreadable counts as held. A folder this user cannot write to
    is a UsageError that names it."""
    path = lock_path(dom, lock_dir, kind)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CREAT | os.O_EXCL, 0o644)
        os.fchmod(fd, 0o644)  # (the umask may have taken the others' read)
    except FileExistsError:
        try:
            fd = os.open(path, os.O_RDONLY)
        except (PermissionError, FileNotFoundError):  # another user's, unreadable; or just removed
            return None
    except OSError as exc:
        raise UsageError(f'cannot make the ROS domain lock file {path} ({exc.strerror}): '
                         'UWV_LOCK_DIR must be a folder this user can write to') from None
    fh = os.fdopen(fd, 'rb')
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        return None
    return fh


def run_token() -> str:
    """This run's mark on /uwv/ready: ``<host>:<supervisor PID>`` (uwv_ros.graph.RUN_ENV)."""
    host = re.sub(r'[^A-Za-z0-9._-]', '_', socket.gethostname()) or 'host'
    return f'{host}:{os.getpid()}'


def lock_path(dom: int, lock_dir: Path | None = None, kind: str = 'ros') -> Path:
    return (LOCK_DIR if lock_dir is None else lock_dir) / f'uwv-{kind}-domain-{dom}.lock'


def lock_holder(path: Path) -> int | None:
    """The PID of the process that holds the flock on ``path`` (/proc/locks), or None."""
    try:
        inode = path.stat().st_ino
    except OSError:
        return None
    return next((pid for ino, pid in flocks() if ino == inode), None)


class DomainLock:
    """A ROS domain id held for this process's lifetime (flock on a file in LOCK_DIR)."""

    def __init__(self) -> None:
        self.domain: int | None = None
        self._fh = None

    def acquire(self) -> int:
        lo, hi = DOMAIN_RANGE
        ids = list(range(lo, hi))
        random.shuffle(ids)
        for dom in ids:
            if (fh := lock_domain(dom)) is not None:
                self.domain, self._fh = dom, fh
                return dom
        raise UsageError(f'no free ROS domain id in [{lo}, {hi}): every one is held by another run '
                         f'(lock files {LOCK_DIR}/uwv-ros-domain-N.lock; or set ROS_DOMAIN_ID)')


class _Tee(io.TextIOBase):
    """A text stream that writes to ``stream`` while it works and to ``log`` (if any) always.

    A supervisor's terminal can go away in the middle of a run (an ssh session to the vehicle
    dropped): every later write to it fails (EIO, or EPIPE for a pipe), and a print would end
    the supervisor before it has stopped its nodes and checked the bag."""

    def __init__(self, stream, log) -> None:
        self.stream, self.log, self.gone = stream, log, False

    def writable(self) -> bool:
        return True

    def write(self, s: str) -> int:
        if not self.gone:
            try:
                self.stream.write(s)
            except (OSError, ValueError):
                self.gone = True
        if self.log is not None:
            try:
                self.log.write(s)
            except OSError:  # a full disk: the watch stops the run
                pass
        return len(s)

    def flush(self) -> None:
        if not self.gone:
            try:
                self.stream.flush()
            except (OSError, ValueError):
                self.gone = True
        if self.log is not None:
            try:
                self.log.flush()
            except OSError:
                pass

    def fileno(self) -> int:
        return self.stream.fileno()


def keep_output(log_path: Path | None) -> None:
    """From here on, this process's stdout and stderr also go to ``log_path`` (the run's
    ``supervisor.log``; None: only survive a terminal that is gone)."""
    log = open(log_path, 'a', buffering=1) if log_path is not None else None  # noqa: SIM115 - for the process
    sys.stdout = _Tee(sys.stdout, log)
    sys.stderr = _Tee(sys.stderr, log)


# what the supervisors take as "stop the run as on Ctrl-C": a terminal's Ctrl-C, a kill, and
# the hang-up of a terminal that went away (SIGHUP's default would end the supervisor at once)
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _say(msg: str, prog: str = PROG) -> None:
    print(f'{prog}: {msg}', file=sys.stderr, flush=True)


def _why(rc: int) -> str:
    if rc < 0:
        return f'killed by signal {-rc}'
    if rc > 128:
        return f'killed by signal {rc - 128}' if rc - 128 == signal.SIGKILL else f'stopped by signal {rc - 128}'
    if rc == CODE_CONFIG:
        return 'exit code 2: configuration error'
    return f'exit code {rc}'


def _log_lines(path: Path) -> list[str]:
    try:
        return path.read_text(errors='replace').splitlines()
    except OSError:
        return []


def _error_line(name: str | tuple[str, ...], lines: list[str]) -> str | None:
    """The node's own one-line error: its last line that starts with '<name>: ' (any of the
    names, for a composed process)."""
    names = (name,) if isinstance(name, str) else name
    own = [ln for ln in lines if any(ln.startswith(f'{n}: ') and not ln.startswith(f'{n}: published ')
                                     for n in names)]
    return own[-1] if own else (lines[-1] if lines else None)


def _json_after(prefix: str, lines: list[str]) -> dict | None:
    for ln in reversed(lines):
        if ln.startswith(prefix):
            try:
                return json.loads(ln[len(prefix):])
            except ValueError:
                return None
    return None


def bag_counts(bag: Path) -> dict[str, int] | None:
    """Messages per topic from the bag's metadata.yaml (None if the bag was not closed)."""
    from uwv_dynamics.paramfile import safe_load

    meta = bag / 'metadata.yaml'
    if not meta.exists():
        return None
    info = safe_load(meta.read_text())['rosbag2_bagfile_information']
    return {t['topic_metadata']['name']: int(t['message_count']) for t in info.get('topics_with_message_count', [])}


def completeness(bag: Path, published: dict[str, dict[str, int]], summary: dict | None,
                 lockstep: bool) -> list[str]:
    """What the bag lacks: 'topic: N of M (published by node)' for every shortfall."""
    written = bag_counts(bag)
    if written is None:
        return ['the bag has no metadata.yaml (the recorder did not close it)']
    problems = []
    for node, topics in sorted(published.items()):
        for topic, n in sorted(topics.items()):
            got = written.get(topic, 0)
            if got < n:
                problems.append(f'{topic}: {got} of {n} messages in the bag (published by {node})')
            elif got > n:
                problems.append(f'{topic}: {got} messages in the bag, {n} published by {node}: '
                                f'{got - n} from a foreign publisher')
    if lockstep and summary is not None:
        steps = int(summary['steps'])
        own_rate = summary.get('sensor_counts', {})  # the sensors publish at their own rates
        for node, topics in sorted(published.items()):
            for topic, n in sorted(topics.items()):
                expected = int(own_rate.get(topic, steps))
                if topic != '/uwv/sim/status' and n != expected:
                    problems.append(f'{topic}: {node} published {n} messages in {steps} steps '
                                    f'(expected {expected})')
    return problems


def preload(nodes: tuple[str, ...] | None = None) -> float:
    """The shared warm-up before forking the nodes (docs/performance.md, "Start-up"): import the module of
    every node (of ``nodes``, the names of those to start: run_vehicle.sh's six), the type
    support of every message and service a node uses, inspect's table of module files, and
    the modules of numba that loading our cached kernels imports, scipy.linalg among them, with
    numba's runtime initialised (``uwv_dynamics._jit.import_cached_code_modules``; numba's whole
    registry with ``UWV_NUMBA_REFRESH=1``), once, here, so that the children inherit them
    instead of each importing them on two cores at the same time (1.1 s of CPU in each of five
    nodes before this warm-up existed). Our kernels are
    left for each node to load in its own process, in parallel: loading all of them here
    first was measured no faster for one process per node and 0.3 s slower composed. Nothing
    here starts a thread (rclpy is not initialised), so forking afterwards is safe. Returns
    the seconds it took."""
    import importlib

    t0 = time.monotonic()
    for name, _exe, module, _nice in NODES:
        if nodes is None or name in nodes:
            importlib.import_module(module)
    importlib.import_module('uwv_bringup.composed')
    from rclpy.type_support import check_for_type_support

    # (not `from uwv_dynamics._jit import`: that marks a file whose edits change the compiled
    # kernels, uwv_dynamics._kernel_cache, and this one compiles none)
    from uwv_dynamics import _jit

    _jit.import_cached_code_modules()
    import rcl_interfaces.msg
    import rcl_interfaces.srv
    import rosgraph_msgs.msg
    import std_msgs.msg
    import type_description_interfaces.srv

    from uwv_ros import graph

    classes = {graph.msg_class(spec[0]) for spec in graph.TOPICS.values()}
    classes |= {rcl_interfaces.msg.ParameterEvent, rcl_interfaces.msg.Log, rosgraph_msgs.msg.Clock,
                std_msgs.msg.String, type_description_interfaces.srv.GetTypeDescription}
    classes |= {getattr(rcl_interfaces.srv, n) for n in ('DescribeParameters', 'GetParameters', 'GetParameterTypes',
                                                          'ListParameters', 'SetParameters',
                                                          'SetParametersAtomically')}
    for cls in classes:
        check_for_type_support(cls)
    # inspect's table of module files (uwv_ros.node.warm_log_callers), for every module loaded
    # so far: each node then maps only what it imports after the fork. Measured 2026-12-17, a
    # forked observer: 175 ms of CPU for its own warm-up without this, 1 ms with it (130 ms
    # here, once, against about 150 ms in each of seven processes of a run)
    from uwv_ros.node import warm_log_callers

    warm_log_callers()
    return time.monotonic() - t0


def unnice(pid: int) -> int:
    """Every thread of ``pid`` (nice is a thread's on Linux) whose nice level is above this
    process's, set back to it; the number of threads changed. Lowering a nice level needs
    CAP_SYS_NICE (or RLIMIT_NICE): without it nothing changes, and nothing is said (the
    process still gets its STOP_GRACE)."""
    own = os.getpriority(os.PRIO_PROCESS, 0)
    changed = 0
    try:
        tids = [int(t) for t in os.listdir(f'/proc/{pid}/task')]
    except OSError:
        return 0
    for tid in tids:
        try:
            if os.getpriority(os.PRIO_PROCESS, tid) > own:
                os.setpriority(os.PRIO_PROCESS, tid, own)
                changed += 1
        except OSError:  # gone, or not permitted
            pass
    return changed


REALTIME_RECORDER_NICE = 19  # one process per node in realtime (recorder_nice)


def recorder_nice(composed: bool, realtime: bool = False) -> int:
    """The recorder's nice level. In lockstep, one process per node: 10 (NODES), where it
    yields the two cores to the five processes of the critical path (measured in session 3:
    lockstep 3.2-3.4x real time at 19 against 2.8-2.9x at 0), yet is not starved when other
    work holds the cores. At 19, with a busy process per core beside the run, the nodes waited
    17-25 s at the start for the recorder's readers, and a 60 s run ended with a short bag (the
    recorder 25 s late); at 10 it started in 2-3 s and its bag was complete (46 s in all).
    Quiet, 10 against 19: within 0-15 % (6 pairs, 5.57/5.66x, 4.97/5.72x, 4.40/5.15x real time
    and three at equal wall time). In realtime, one process per node: 19
    (REALTIME_RECORDER_NICE). There the loop's latency comes first, and a recorder needs about
    5 % of a core for 100 steps a second. With a lockstep run beside it, a realtime run whose
    own recorder was at 10 missed 12 and 21 of 2000 commands in 2 runs of 3; at 19, 0 in 6
    runs. 0 composed, where the loop is one process and the recorder has the other core
    (7.0-7.6x at 0, 6.7-6.9x at 19), and where several runs at once starved a nice recorder
    until its shared-memory port overflowed and the bags came out short (run_paper --jobs 3: 2
    of 12 cases failed at 19, none at 0); composed, it is the bag writer's (bag_pipe).
    ``UWV_RECORDER_NICE`` sets it in every mode. run_vehicle.sh's recorder, a process of its
    own in both modes, takes the lockstep one: on a vehicle a pool run's bag must not be lost
    to whatever else the computer runs (vehicle.py)."""
    given = os.environ.get('UWV_RECORDER_NICE', '').strip()
    if not given:
        if composed:
            return 0
        return REALTIME_RECORDER_NICE if realtime else next(nice for name, _exe, _module, nice in NODES
                                                            if name == RECORDER)
    if not re.fullmatch(r'\d+', given) or int(given) > 19:
        raise UsageError(f'UWV_RECORDER_NICE: expected an integer in [0, 19], got {given!r}')
    return int(given)


def child_of_this_process():
    """A ``preexec_fn`` for Popen: :func:`die_with_parent` with this process as the parent (the
    supervisor starts its nodes before any other thread of its own runs)."""
    parent = os.getpid()
    return lambda: die_with_parent(parent)


class ForkedNode:
    """A node process forked from the supervisor, with the part of ``subprocess.Popen``'s
    interface the supervisor uses (pid, poll, wait, send_signal, returncode)."""

    def __init__(self, pid: int, args: list[str]) -> None:
        self.pid = pid
        self.args = args  # the node's argv (as Popen.args; /proc shows the supervisor's)
        self.returncode: int | None = None

    @classmethod
    def start(cls, target: str, argv: list[str], log_path: Path, env: dict[str, str], nice: int,
              close: tuple[int, ...] = ()) -> ForkedNode:
        """Fork; the child runs ``module:function`` (a node's main) with ``argv``, after closing
        the descriptors ``close`` (the supervisor's pipe ends that are not the child's)."""
        import importlib

        module, _, function = target.partition(':')
        main_fn = getattr(importlib.import_module(module), function)
        sys.stdout.flush()
        sys.stderr.flush()
        log_fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        parent = os.getpid()
        pid = os.fork()
        if pid:
            os.close(log_fd)
            return cls(pid, ['nice', '-n', str(nice), *argv] if nice else list(argv))
        code = 1
        try:  # the child: never returns into the supervisor's code
            os.setpgid(0, 0)  # a process group of its own, as the exec path (see start())
            for sig in STOP_SIGNALS:  # the supervisor's handlers are not the node's (SIGHUP included)
                signal.signal(sig, signal.SIG_DFL)
            die_with_parent(parent)
            name_process(Path(argv[0]).name.replace('_', '-'))  # uwv-observer, ..., uwv-composed
            for fd in close:
                os.close(fd)
            devnull = os.open(os.devnull, os.O_RDONLY)
            os.dup2(devnull, 0)
            os.dup2(log_fd, 1)
            os.dup2(log_fd, 2)
            sys.stdout = open(1, 'w', buffering=1, closefd=False)
            sys.stderr = open(2, 'w', buffering=1, closefd=False)
            if nice:
                os.nice(nice)
            os.chdir(ROOT)
            os.environ.clear()
            os.environ.update(env)
            sys.argv = argv
            main_fn(argv)  # uwv_ros.node.run: ends the process with the node's exit code
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
        except BaseException:  # noqa: BLE001 - report, then leave with a failure
            import traceback

            traceback.print_exc()
        finally:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                os._exit(code)

    def poll(self) -> int | None:
        if self.returncode is None:
            try:
                pid, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:
                self.returncode = 255
                return self.returncode
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        end = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if end is not None and time.monotonic() > end:
                raise subprocess.TimeoutExpired(str(self.pid), timeout)
            time.sleep(0.01)
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


class Processes:
    """What both supervisors (this one and run_vehicle.sh's) keep of the processes they start:
    name -> process, the nodes each runs, the exit codes, their heartbeats, the signal that
    asks to stop."""

    PROG = PROG  # the script whose lines these are

    def __init__(self, bag: Path) -> None:
        self.bag = bag
        self.logs = Path(str(bag) + '.logs')
        self.procs: dict[str, subprocess.Popen | ForkedNode] = {}
        self.members: dict[str, tuple[str, ...]] = {}  # process name -> the nodes it runs
        self.codes: dict[str, int] = {}
        self.interrupted = 0
        self.stalls = heartbeat.StallWatch({})  # filled by started()
        self.pause_log = heartbeat.PauseLog({}, None, PAUSE_LOG)
        self.stacks_asked: set[tuple[str, float]] = set()  # (name, start) of the pauses whose stacks were asked for

    def heartbeat_env(self, env: dict[str, str], proc: str) -> dict[str, str]:
        """``env`` for the process ``proc``, with the file of its heartbeat (uwv_ros.heartbeat)."""
        path = self.logs / f'{proc}.heartbeat'
        path.unlink(missing_ok=True)
        return dict(env, **{heartbeat.ENV: str(path)})

    def started(self) -> None:
        """Every process is started: write their pids and commands (a forked node's argv, which
        /proc does not show: to start one again by hand), watch their heartbeats."""
        import shlex

        (self.logs / 'pids').write_text(''.join(f'{n} {p.pid}\n' for n, p in self.procs.items()))
        (self.logs / 'commands').write_text(''.join(f'{n} {shlex.join(p.args)}\n' for n, p in self.procs.items()))
        self.stalls = heartbeat.StallWatch({n: (p.pid, self.logs / f'{n}.heartbeat') for n, p in self.procs.items()})
        self.pause_log = heartbeat.PauseLog(self.stalls.files, self.stalls.t0, PAUSE_LOG)

    def proc_of(self, node: str) -> str:
        return next(p for p, members in self.members.items() if node in members)

    def poll(self) -> list[str]:
        """Names of the processes that ended since the last call."""
        ended = []
        for name, p in self.procs.items():
            if name not in self.codes and p.poll() is not None:
                self.codes[name] = p.returncode
                ended.append(name)
        # of several seen at once, one killed by a signal first: the others most often ended
        # because it was gone (the composed recorder's two halves, a pipe between them)
        return sorted(ended, key=lambda n: self.codes[n] >= 0)

    def alive(self) -> list[str]:
        self.poll()
        return [n for n in self.procs if n not in self.codes]

    def on_signal(self, signum, _frame) -> None:
        self.interrupted = signum

    def let_it_close(self, name: str) -> None:
        """After the signal that asks a process to end: SIGCONT if it is stopped, and its
        threads back to this supervisor's nice level if they were lower (the recorder's 10),
        so that it closes within STOP_GRACE on a machine that other work keeps busy. Seen in
        the suite: a nice-19 recorder resumed beside a test whose Dask workers held both cores
        had not closed its bag 4 s later and was killed, its bag left without metadata.yaml."""
        p = self.procs[name]
        if p.poll() is not None:
            return
        unnice(p.pid)
        if heartbeat.is_stopped(p.pid):
            try:
                os.kill(p.pid, signal.SIGCONT)
            except ProcessLookupError:
                pass

    def write_codes(self) -> None:
        try:
            self.logs.mkdir(parents=True, exist_ok=True)
            (self.logs / 'exit_codes').write_text(''.join(f'{n} {self.codes.get(n, "none")}\n' for n in self.procs))
            (self.logs / 'pauses').write_text(self.pause_log.text(time.monotonic()))
        except OSError as exc:  # a full disk: the run's own message matters more than this file
            _say(f'cannot write {self.logs / "exit_codes"} ({exc.strerror})', self.PROG)

    def stack(self, name: str) -> list[str]:
        """Where the loop of a live process hangs: its Python stacks, innermost first (the
        faulthandler of uwv_ros.heartbeat writes them to its log on DUMP_SIGNAL); nothing for a
        stopped process, which cannot answer, nor for one that has no handler yet (still in its
        imports), which the signal would end."""
        log = self.logs / f'{name}.log'
        before = len(_log_lines(log))
        if not heartbeat.ask_for_stacks(self.procs[name].pid):
            return []
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            time.sleep(0.1)
            dump = [ln for ln in _log_lines(log)[before:] if ln.strip()]
            if any(ln.lstrip().startswith('File ') for ln in dump):
                time.sleep(0.1)  # the rest of the dump
                return [ln for ln in _log_lines(log)[before:] if ln.strip()][:STACK_LINES]
        return []

    def note_pauses(self, now: float, names: list[str], running=lambda: True) -> None:
        """Note the pauses of STALL_NOTE or more (``self.stalls.track_pauses``; every beat
        period), and ask each paused process for its stacks as its pause is noted, while its
        loop is still where it waits: a blocked call shows there (a stopped process is not
        asked: it would answer once resumed, from somewhere else). Only while ``running()``
        says the run goes on: a node whose loop has ended may be in Python's finalization,
        which gives SIGUSR1 back its default action (the end of the process)."""
        for name, start in self.stalls.track_pauses(now, STALL_NOTE, names=names):
            if running() and heartbeat.ask_for_stacks(self.procs[name].pid):
                self.stacks_asked.add((name, start))
        self.pause_log.track(now, names)

    def pause_lines(self) -> list[str]:
        """A line for every pause of a process's loop longer than STALL_NOTE that the run lived
        through (noted by ``self.stalls.track_pauses``; in lockstep the run waits for the paused
        node, in realtime the failsafe stops the thrusters meanwhile), from the heartbeats."""
        return [f"{name}'s loop did not run for {length:.1f} s, from {start:.1f} s after the start (its heartbeat)"
                + (f'; its Python stacks {STALL_NOTE:g} s into it are in {self.logs / name}.log'
                   * ((name, start) in self.stacks_asked))
                for name, start, length in self.stalls.pauses(time.monotonic())]

    @staticmethod
    def print_stacks(stacks: dict[str, list[str]]) -> None:
        for name, lines in stacks.items():
            for line in lines:
                print(f'  {name}: {line}', file=sys.stderr)

    def failed_node_end(self, name: str, rc: int, what: str) -> int:
        """The end of a run after the node (process) ``name`` ended with ``rc``, every other
        one stopped: the exit codes, the FAILED line, the node's own error line last; the
        script's exit code."""
        self.write_codes()
        _say(f'FAILED: {what}; bag up to that point in {self.bag}', self.PROG)
        last = _error_line(self.members.get(name, name), _log_lines(self.logs / f'{name}.log'))
        if last:
            print(last, file=sys.stderr, flush=True)
        return CODE_CONFIG if rc == CODE_CONFIG else 1


class Supervisor(Processes):
    def __init__(self, opts: Options, recorder_nice_level: int) -> None:
        super().__init__(opts.bag)
        self.opts = opts
        self.stopping = False
        self.shm_clean = ShmClean(self.logs / 'fastdds_shm_clean.log')  # its domain: set in main()
        self.recorder_nice = recorder_nice_level  # recorder_nice(), checked in main()
        self.after_run, self.stall_limit, self.start_limit = end_limits()[2:]  # checked in main()
        self._next_stall_check = 0.0
        self.disk = diskspace.DiskWatch(self.bag)

    # -- processes -------------------------------------------------------------------------
    def ros_args(self) -> list[str]:
        o = self.opts
        args = ['--ros-args']
        for name in BASE_FILES:
            args += ['--params-file', str(PARAMS / name)]
        args += ['--params-file', str(o.scenario_file)]
        for extra in o.params:
            args += ['--params-file', str(extra)]
        args += ['-p', 'use_sim_time:=true', '-p', f'controller:={o.controller}', '-p', f'observer:={o.observer}']
        if o.duration is not None:
            args += ['-p', f'scenario.duration:={o.duration!r}']
        if o.seed is not None:
            args += ['-p', f'scenario.seed:={o.seed}']
        return args

    def node_args(self, name: str) -> list[str]:
        o = self.opts
        if name == 'uwv_recorder':
            return ['-p', f'output:={self.bag}']
        if name == 'uwv_estimator':
            return ['-p', f'mode:={"realtime" if o.realtime else "lockstep"}']
        if name == SIM:
            args = ['-p', f'mode:={"realtime" if o.realtime else "lockstep"}', '-p', f'timeout:={o.timeout!r}']
            if o.command_timeout is not None:
                args += ['-p', f'command_timeout:={o.command_timeout!r}']
            return args
        if name == 'uwv_observer' and o.command_timeout is not None:  # the failsafe it models
            return ['-p', f'command_timeout:={o.command_timeout!r}']
        return []

    def start(self, env: dict[str, str]) -> None:
        """Start the nodes: forked from this process after one shared warm-up (the default),
        or each process as a fresh executable (``UWV_START=exec``); one process per node, or
        with ``--composed`` the six nodes of the loop and the recorder node in one process and
        the recorder's bag writer in its own."""
        forked = os.environ.get('UWV_START', 'fork') != 'exec'
        if forked:
            preload()
        bindir = Path(sys.executable).parent
        loop = tuple(n for n, *_ in NODES if n != RECORDER)
        # --composed: the recorder node joins the loop's process, where every delivery stays in
        # the process, and hands what it receives through a pipe to the process that writes the
        # bag, named uwv_recorder (uwv_sim.nodes.bag_pipe; UWV_RECORDER_PIPE=0: the recorder
        # in a process of its own). That process comes after the loop's, so that when both end
        # at once (the loop's killed, the writer at the end of its pipe) the loop's is named.
        tap = self.opts.composed and os.environ.get('UWV_RECORDER_PIPE', '1') != '0'
        if tap:
            groups = [(COMPOSED, (*loop, RECORDER)), (RECORDER, ())]
        else:
            groups = [(RECORDER, (RECORDER,))] + ([(COMPOSED, loop)] if self.opts.composed else
                                                 [(n, (n,)) for n in loop])
        by_name = {n: (exe, module, nice) for n, exe, module, nice in NODES}
        data_r = data_w = ack_r = ack_w = -1
        if tap:
            from uwv_sim.nodes.bag_pipe import ENV, grow_pipe

            data_r, data_w = os.pipe()
            ack_r, ack_w = os.pipe()
            grow_pipe(data_w)
        pipe_ends = tuple(fd for fd in (data_r, data_w, ack_r, ack_w) if fd >= 0)
        for proc, members in groups:
            self.members[proc] = members
            log_path = self.logs / f'{proc}.log'
            penv, fds = self.heartbeat_env(env, proc), ()
            if not members:  # the bag writer of the composed recorder
                nice = self.recorder_nice
                argv = [proc, str(data_r), str(ack_w), str(self.bag)]
                target = 'uwv_sim.nodes.bag_pipe:main'
                fds = (data_r, ack_w)
            elif len(members) == 1:
                exe, module, nice = by_name[proc]
                if proc == RECORDER:
                    nice = self.recorder_nice
                argv = [str(bindir / exe), *self.ros_args(), *self.node_args(proc)]
                target = f'{module}:main'
            else:
                nice = 0
                node_args = json.dumps({n: ['--ros-args', *self.node_args(n)] for n in members if self.node_args(n)})
                argv = [COMPOSED, ','.join(by_name[n][1] for n in members), node_args, *self.ros_args()]
                target = 'uwv_bringup.composed:main'
                if tap:
                    penv, fds = dict(penv, **{ENV: f'{data_w},{ack_r}'}), (data_w, ack_r)
            if forked:
                self.procs[proc] = ForkedNode.start(target, argv, log_path, penv, nice,
                                                    close=tuple(fd for fd in pipe_ends if fd not in fds))
                continue
            if not members:
                argv = [sys.executable, '-m', 'uwv_sim.nodes.bag_pipe', *argv[1:]]
            elif len(members) > 1:
                argv = [sys.executable, '-m', 'uwv_bringup.composed', *argv[1:]]
            cmd = ['nice', '-n', str(nice), *argv] if nice else argv
            with open(log_path, 'wb') as log:
                # A process group of its own (a terminal's Ctrl-C reaches only this supervisor), but
                # not a session of its own: with the kernel's autogroup scheduling every session is
                # its own CPU group, and the recorder's nice level would no longer yield to the
                # pipeline (measured at 19: lockstep 3.3x instead of 3.9x real time).
                self.procs[proc] = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                                    env=penv, cwd=ROOT, process_group=0, pass_fds=fds,
                                                    preexec_fn=child_of_this_process())
        for fd in pipe_ends:
            os.close(fd)  # the children hold their ends; the writer sees the end of its pipe
        self.started()

    def node_lines(self, node: str) -> list[str]:
        """The log lines of the process that runs ``node``."""
        return _log_lines(self.logs / f'{self.proc_of(node)}.log')

    def stop_all(self) -> None:
        """SIGTERM to every node still running, SIGKILL after STOP_GRACE seconds. A stopped
        process (SIGSTOP, a debugger) is resumed after its SIGTERM, so that it acts on it (the
        recorder closes its bag) instead of waiting for the SIGKILL."""
        self.stopping = True
        for name in self.alive():
            self._signal(name, signal.SIGTERM)
            self.let_it_close(name)
        end = time.monotonic() + STOP_GRACE
        while self.alive() and time.monotonic() < end:
            time.sleep(0.05)
        for name in self.alive():
            self._signal(name, signal.SIGKILL)
        for name in list(self.procs):
            try:
                self.procs[name].wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass
        self.poll()

    def _signal(self, name: str, sig: int) -> None:
        try:
            self.procs[name].send_signal(sig)
        except ProcessLookupError:
            pass

    def tail(self, name: str, n: int = 3) -> list[str]:
        lines = [ln for ln in _log_lines(self.logs / f'{name}.log') if ln.strip()]
        return lines[-n:]

    # -- the run ---------------------------------------------------------------------------
    def supervise(self) -> int:
        """Watch the nodes until the run is over; return the script's exit code."""
        sim_done_at: float | None = None
        while True:
            if self.interrupted:
                _say(f'interrupted ({signal.Signals(self.interrupted).name}), stopping every node')
                self.stop_all()
                _say(f'stopped; bag {self.bag}')
                return 130
            if (full := self.disk.check(time.monotonic())) is not None:
                _say(f'{full}; stopping every node')
                self.stop_all()
                self.write_codes()
                _say(f'FAILED: {full}; bag up to that point in {self.bag}')
                return 1
            if sim_done_at is None and (stall := self.stalled()) is not None:
                return self.node_stalled(*stall)
            for name in self.poll():
                rc = self.codes[name]
                if SIM in self.members[name] and rc in (0, CODE_FAILSAFE):
                    sim_done_at = time.monotonic()
                    continue
                if rc == 0 and (sim_done_at is not None or self.run_over()):
                    continue
                return self.node_failed(name, rc)
            if len(self.codes) == len(self.procs):
                return self.finished()
            if sim_done_at is not None and time.monotonic() - sim_done_at > self.after_run:
                late = self.alive()
                why = [heartbeat.process_state(self.procs[n].pid) for n in late
                       if heartbeat.is_stopped(self.procs[n].pid)]
                _say(f'FAILED: {", ".join(late)} did not finish within {self.after_run:g} s after the run ended'
                     + (f' ({"; ".join(why)})' if why else ''))
                self.stop_all()
                self.write_codes()
                # what the bag lacks, too: a recorder stopped now closes its bag (SIGTERM)
                _summary, problems, lines = self.bag_problems()
                if problems:
                    _say('FAILED: bag does not match the publishers: ' + '; '.join(problems))
                if self.codes.get(self.proc_of(SIM)) == CODE_FAILSAFE:
                    # the cause last, as at a normal end: a node stalled in realtime can also be
                    # late to finish (its shared-memory port overflowed; seen once in CI)
                    _say(self.failsafe_line(lines))
                return 1
            time.sleep(0.05)

    def stalled(self) -> tuple[str, str] | None:
        """(name, what) of a process whose loop has not run for the stall limit, or not once
        for the start limit after its start (checked every beat period)."""
        now = time.monotonic()
        if now < self._next_stall_check:
            return None
        self._next_stall_check = now + heartbeat.PERIOD
        # not self.alive(): its poll would take the exit of a node that just ended from the
        # supervise loop, which then never names it
        running = [n for n in self.procs if n not in self.codes]
        self.note_pauses(now, running, lambda: not self.stopping and not self.run_over())
        if late := self.stalls.stalled(now, self.stall_limit, names=running):
            return late[0][0], self.stalls.describe(*late[0])
        return self.stalls.unstarted_cause(now, self.start_limit, names=running)

    def failsafe_line(self, lines: dict[str, list[str]]) -> str:
        """The failsafe's FAILED line, with the pauses that may explain it."""
        pauses = [f'{name} {length:.1f} s' for name, _start, length in self.stalls.pauses(time.monotonic())]
        return f'FAILED: {_error_line(SIM, lines[SIM])}' + (f'; loops that paused: {", ".join(pauses)}' * bool(pauses))

    def stall_notes(self, but: str) -> tuple[str, dict[str, list[str]]]:
        """'; <process> has not run its loop for ...' for every other live process whose loop
        has not run for STALL_NOTE (or not once, START_NOTE after its start), and where each
        hangs: named beside a failure, such a process is most often its cause (in lockstep, a
        stopped observer makes the simulator time out on the silent command)."""
        names = [n for n in self.alive() if n != but]
        now = time.monotonic()
        late = [(n, self.stalls.describe(n, age)) for n, age in self.stalls.stalled(now, STALL_NOTE, names=names)]
        late += [(n, self.stalls.describe_unstarted(n, age))
                 for n, age in self.stalls.unstarted(now, START_NOTE, names=names)]
        late.sort(key=lambda x: heartbeat.is_starved(x[1]))  # the likely causes first
        return ''.join(f'; {what}' for _n, what in late), {n: self.stack(n) for n, _what in late}

    def node_stalled(self, name: str, what: str) -> int:
        """A process whose loop stopped running while the run goes on, or never started: nothing
        would end the run (a stalled simulator stops its clock, and every other node waits for
        it), or not before the simulator's start timeout. Show where it hangs, stop every node,
        fail."""
        stack = self.stack(name)
        _say(f'{what}; stopping every node')
        self.print_stacks({name: stack})
        self.stop_all()
        self.write_codes()
        _say(f'FAILED: {what}; bag up to that point in {self.bag}')
        return 1

    def writer_lost_its_pipe(self, name: str) -> bool:
        """``name`` is the composed recorder's bag writer (a process that runs no node), and it
        ended because its pipe closed: the loop's process went first."""
        if name != RECORDER or self.members.get(name):
            return False
        from uwv_sim.nodes.bag_pipe import PIPE_CLOSED

        return any(PIPE_CLOSED in ln for ln in _log_lines(self.logs / f'{name}.log'))

    def run_over(self) -> bool:
        """The simulator has ended the run (its summary line, written before its 'done')."""
        return any(ln.startswith(f'{SIM}: {{') for ln in self.node_lines(SIM))

    def node_failed(self, name: str, rc: int) -> int:
        # Give the others a moment: a node that died often takes its peers with it, and the
        # first to fail (not the first seen) is the one to name.
        time.sleep(0.3)
        self.poll()
        if self.writer_lost_its_pipe(name) and COMPOSED in self.procs:
            # --composed: the bag writer ends when its pipe closes, and the loop's process
            # closes it while it is still closing its other nodes, so the writer's end can be
            # seen first (seen in CI: a plugin observer that raised in its constructor was
            # named as 'uwv_recorder died (exit code 1)'). The loop's process is the cause.
            end = time.monotonic() + STOP_GRACE
            while COMPOSED not in self.codes and time.monotonic() < end:
                time.sleep(0.05)
                self.poll()
            if COMPOSED in self.codes:
                name, rc = COMPOSED, self.codes[COMPOSED]
        if rc == 0:
            what = f'{name} left before the run was over (exit code 0)'
        else:
            what = f'{name} died ({_why(rc)})'
        notes, stacks = self.stall_notes(but=name)
        what += notes
        if (full := diskspace.full_disk(self.bag)) is not None:
            what += f'; {full}'  # its own log, on that disk, may say nothing
        _say(f'{what}; stopping the other nodes')
        for line in self.tail(name):
            print(f'  {name}: {line}', file=sys.stderr)
        self.print_stacks(stacks)
        self.stop_all()
        return self.failed_node_end(name, rc, what)

    def bag_problems(self) -> tuple[dict | None, list[str], dict[str, list[str]]]:
        """The simulator's summary, what the bag lacks against every node's own count of what
        it published, and the nodes' log lines."""
        nodes = [n for members in self.members.values() for n in members]
        lines = {name: self.node_lines(name) for name in nodes}
        summary = _json_after(f'{SIM}: ', [ln for ln in lines[SIM] if ln.startswith(f'{SIM}: {{')])
        published = {}
        for name in nodes:
            counts = _json_after(f'{name}: published ', lines[name])
            if counts:
                published[name] = counts
        problems = completeness(self.bag, published, summary, not self.opts.realtime)
        missing_reports = [n for n in nodes if n != RECORDER and n not in published]
        if missing_reports:
            problems.append(f'no publication counts from {", ".join(missing_reports)}')
        return summary, problems, lines

    def finished(self) -> int:
        self.shm_clean.start()  # every node has ended: clean while the bag is read
        self.write_codes()
        summary, problems, lines = self.bag_problems()
        if summary is not None:
            print('run: ' + json.dumps({k: v for k, v in summary.items() if k != 'published'}), file=sys.stderr)
        code = 0
        from uwv_analysis.bagio import main as print_metrics

        print_metrics([str(self.bag)])
        sys.stdout.flush()
        for line in self.pause_lines():
            _say(line)
        if problems:
            _say(f'FAILED: the bag {self.bag} does not hold what was published:')
            for p in problems:
                print(f'  {p}', file=sys.stderr)
            _say('FAILED: bag does not match the publishers: ' + '; '.join(problems))
            code = 1
        if self.codes.get(self.proc_of(SIM)) == CODE_FAILSAFE:
            _say(self.failsafe_line(lines))
            code = 1
        return code


def flocks() -> list[tuple[int, int]]:
    """(inode, PID of the holder) of every flock on the host (/proc/locks)."""
    try:
        lines = Path('/proc/locks').read_text().splitlines()
    except OSError:
        return []
    out = []
    for line in lines:
        f = line.split()
        if len(f) > 5 and f[1] == 'FLOCK':
            try:
                out.append((int(f[5].rsplit(':', 1)[1]), int(f[4])))
            except ValueError:
                pass
    return out


def flocked_inodes() -> set[int]:
    """The inodes of every file with a flock on it (/proc/locks)."""
    return {inode for inode, _pid in flocks()}


def stale_ports(domain: int) -> list[str]:
    """Remove the Fast DDS shared-memory ports of ``domain`` once no live process listens on
    any of them, and return their names.

    A port's listener holds a flock on its ``_el`` file. ``fastdds shm clean`` removes a port
    whose ``_el`` is unlocked, but not one without an ``_el``: a sender makes such a port when
    it sends to a participant that has just left (with one process per node, the nodes leave
    one after the other), and it stayed on the host after the run, in about one run in ten
    (52 KiB each). Ports are 7400 + 250 domain + 0..249 (RTPS's port mapping), so only the run's
    domain is looked at; and if any port of it still has a live listener, another participant
    is on that domain (a ROS_DOMAIN_ID shared with something else), and nothing is removed.
    A port's named semaphore (``sem.fastrtps_port<N>_mutex``, 32 B) is left by the tool too,
    and after any process killed hard: 56 of them had piled up on this host over two days;
    the run's domain's go with their ports, and those whose port is gone."""
    shm = Path('/dev/shm')
    if not shm.is_dir():
        return []
    base = 7400 + 250 * domain
    ports = []
    for path in shm.glob('fastrtps_port*'):
        num = path.name[len('fastrtps_port'):]
        if num.isdigit() and base <= int(num) < base + 250:
            ports.append((path, shm / f'fastrtps_port{num}_el'))
    locked = flocked_inodes()
    try:
        if any(el.exists() and el.stat().st_ino in locked for _path, el in ports):
            return []  # a live participant on this domain
    except OSError:
        return []
    removed = []
    for path, el in ports:
        try:
            path.unlink(missing_ok=True)
            el.unlink(missing_ok=True)
            removed.append(path.name)
        except OSError:
            pass
    for sem in shm.glob('sem.fastrtps_port*_mutex'):
        num = sem.name[len('sem.fastrtps_port'):-len('_mutex')]
        if num.isdigit() and base <= int(num) < base + 250 and not (shm / f'fastrtps_port{num}').exists():
            try:
                sem.unlink(missing_ok=True)
                removed.append(sem.name)
            except OSError:
                pass
    return sorted(removed)


class ShmClean:
    """Removes the Fast DDS shared-memory segments of processes that are gone (a node killed
    hard leaves its own behind; segments still in use by a live process are left alone), with
    Fast DDS's own tool (``fastdds shm clean``). ``start()`` once every node has ended, so the
    tool (0.1 s, a Python start) runs while the bag is read for the summary; ``wait()`` before
    leaving starts it if nothing did. The tool's output, its exit code and the segments left
    on the host afterwards (any run's, live ones included) go to ``log``, for diagnosis."""

    def __init__(self, log: Path | None = None, domain: int | None = None) -> None:
        self.proc: subprocess.Popen | None = None
        self.started = False
        self.log = log
        self.domain = domain  # the run's ROS domain: its stale ports are removed too (stale_ports)

    def start(self) -> None:
        if self.started:
            return
        self.started = True
        exe = Path(sys.executable).parent / 'fastdds'
        if not exe.exists():
            return
        out = subprocess.DEVNULL
        if self.log is not None:
            try:
                self.log.parent.mkdir(parents=True, exist_ok=True)
                out = open(self.log, 'w')
            except OSError:
                out = subprocess.DEVNULL
        try:
            self.proc = subprocess.Popen([str(exe), 'shm', 'clean'], stdin=subprocess.DEVNULL, stdout=out,
                                         stderr=subprocess.STDOUT)
        except OSError:
            self.proc = None
        finally:
            if out is not subprocess.DEVNULL:
                out.close()

    def wait(self) -> None:
        self.start()
        if self.proc is None:
            return
        try:
            self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        removed = stale_ports(self.domain) if self.domain is not None else []
        if self.log is not None:
            shm = Path('/dev/shm')
            left = sorted(p.name for p in shm.glob('fastrtps_*')) if shm.is_dir() else []
            try:
                with open(self.log, 'a') as fh:
                    fh.write(f'exit code {self.proc.returncode}; ports of domain {self.domain} with no listener, '
                             f'removed: {" ".join(removed) or "none"}; fastrtps segments on the host after it: '
                             f'{" ".join(left) or "none"}\n')
            except OSError:
                pass


def end_limits() -> tuple[float, float, float, float, float]:
    """The run's time limits, in seconds: every sample acknowledged, every node drained
    (both the nodes', uwv_ros.node), every node finished once the simulator is done, a
    process's loop not run, and not yet run once after its start (the supervisor's);
    UWV_ACK_TIMEOUT, UWV_DRAIN_TIMEOUT, UWV_AFTER_RUN, UWV_STALL_LIMIT and UWV_START_LIMIT set
    them."""
    from uwv_dynamics.errors import ConfigError
    from uwv_ros import node

    try:
        return (*node.end_limits(), node.env_seconds('UWV_AFTER_RUN', AFTER_RUN),
                node.env_seconds('UWV_STALL_LIMIT', STALL_LIMIT), node.env_seconds('UWV_START_LIMIT', START_LIMIT))
    except ConfigError as exc:
        raise UsageError(str(exc)) from None


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        opts = parse_args(argv)
        rec_nice = recorder_nice(opts.composed, opts.realtime)
        if problem := rmw_problem():  # before rclpy is first imported (end_limits imports it)
            raise UsageError(problem)
        end_limits()  # a bad UWV_ACK_TIMEOUT, ..., UWV_START_LIMIT: one line, nothing started
        scenario = check_params_files([*(PARAMS / n for n in BASE_FILES), opts.scenario_file, *opts.params])
        run = run_steps(opts, scenario)
        if run is not None and (problem := diskspace.room_problem(opts.bag, run[1], f'a {run[0]:g} s run')):
            raise UsageError(problem)
        env = dict(os.environ)
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        env['PYTHONUNBUFFERED'] = '1'
        env['UWV_FAST_EXIT'] = '1'  # the nodes skip rclpy's shutdown at exit (uwv_ros.node.serve)
        env['UWV_RUN'] = run_token()  # the run's mark on /uwv/ready (uwv_ros.graph.RUN_ENV)
        lock = DomainLock()
        given = env.get('ROS_DOMAIN_ID', '').strip()
        if given:
            if not re.fullmatch(r'\d+', given) or int(given) > 232:
                raise UsageError(f'ROS_DOMAIN_ID: expected an integer in [0, 232], got {given!r}')
            domain = int(given)
        else:
            domain = lock.acquire()
            env['ROS_DOMAIN_ID'] = str(domain)
        _cpu_hold = hold_cpu_latency(opts.cpu_latency)  # held to the end of the process (--cpu-latency)
        opts.bag, _claim = claim_bag(opts.bag, opts.bag_named)  # held to the end of the process
    except UsageError as exc:
        _say(str(exc))
        return 2
    sup = Supervisor(opts, rec_nice)
    sup.shm_clean.domain = domain
    partition = f'uwv_{uuid.uuid4().hex[:12]}'
    profile = sup.logs / 'fastdds_profile.xml'
    write_profile(profile, partition)  # the nodes' profile (uwv_ros.dds) in a partition of the run's
    env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(profile)
    env['FASTDDS_DEFAULT_PROFILES_FILE'] = str(profile)
    (sup.logs / 'run.json').write_text(json.dumps({
        'scenario': opts.scenario_name, 'controller': opts.controller, 'observer': opts.observer,
        'mode': 'realtime' if opts.realtime else 'lockstep', 'cpu_latency_us': opts.cpu_latency,
        'ros_domain_id': domain, 'dds_partition': partition, 'bag': str(opts.bag)}, indent=1) + '\n')
    keep_output(sup.logs / 'supervisor.log')
    for sig in STOP_SIGNALS:
        signal.signal(sig, sup.on_signal)
    mode = 'realtime' if opts.realtime else 'lockstep'
    held = '' if opts.cpu_latency is None else f', CPU wake-up latency held at {opts.cpu_latency} us'
    _say(f'{opts.scenario_name} / {opts.controller} ({mode}), ROS_DOMAIN_ID={domain}, '
         f'DDS partition {partition}, bag {opts.bag}{held}')
    try:
        sup.start(env)
        code = sup.supervise()
    except BaseException:
        sup.stop_all()
        raise
    finally:
        sup.shm_clean.wait()
    return code


if __name__ == '__main__':
    rc = main()
    # Leave without the interpreter's teardown of the preloaded modules (numba, LLVM, rclpy),
    # which took 1-2 s at every exit; everything of the run is closed and flushed by now.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(rc)
