"""A process's heartbeat: proof that its main loop still runs, for the run's supervisor.

A node whose process is stopped (SIGSTOP, a debugger), stuck in a callback that does not
return (a dead loop), or blocked in a call that never comes back (a deadlock) publishes
nothing and says nothing. In lockstep the simulator names the silent topic after its
``timeout``, but a stalled *simulator* stops the run's clock, and every other node then waits
for it for ever. So every process of a run writes, from a timer of its own executor (the
thread that runs the callbacks), the time of the system's monotonic clock into a small file,
every ``PERIOD`` seconds (10 callbacks a second, against thousands of deliveries); the
supervisor reads it and knows how long each loop has not run.

The file is 8 bytes, a little-endian double, rewritten in place (one ``pwrite``, about 2 us).
``CLOCK_MONOTONIC`` is one clock for every process of the host, and a change of the wall
clock does not move it. Stdlib only: the supervisor and the composed recorder's bag writer
use it without rclpy.

Also here, for the same users and the sweeps' case children (uwv_sim.parallel): the
parent-death signal of a forked child (:func:`die_with_parent`).
"""

from __future__ import annotations

import faulthandler
import os
import signal
import struct
import sys
import time
from pathlib import Path

ENV = 'UWV_HEARTBEAT'  # the file of this process's heartbeat (set by the supervisor)
PERIOD = 0.1  # [s] wall clock between beats
DUMP_SIGNAL = signal.SIGUSR1  # the Python stack of every thread to the process's log (faulthandler)
_FORMAT = '<d'


class Heartbeat:
    """The writing side: ``beat()`` on every turn of the loop that must be seen running, and
    ``pulse()`` after each piece of work the loop does (a beat if PERIOD has passed since the
    last one). A node beats from a timer of its executor, and pulses after every callback of
    its inputs: a loop working through a backlog runs its timer only when the backlog is done
    (the events executor's one queue), so a process that only beat from its timer looked dead
    while it worked. Measured: a nice-10 recorder behind the loop on this 2-core machine, with 3
    busy processes beside the run, went 10 s without a beat while it wrote ~1000 messages a
    second with ~10 % of a core, and the run was stopped as stalled (with 2 busy processes: 2
    runs of 2). A callback that never returns (a dead loop) still stops both."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self.next = 0.0  # the monotonic time from which a pulse beats
        self.beat()

    @classmethod
    def from_env(cls) -> Heartbeat | None:
        """The heartbeat the supervisor asked for (``UWV_HEARTBEAT``), or None. A process
        with one also dumps its Python stacks on DUMP_SIGNAL (see :func:`enable_dumps`)."""
        if not enable_dumps():
            return None
        return cls(os.environ[ENV])

    def beat(self) -> None:
        now = time.monotonic()
        self.next = now + PERIOD
        os.pwrite(self.fd, struct.pack(_FORMAT, now), 0)

    def pulse(self) -> None:
        if time.monotonic() >= self.next:
            self.beat()


def enable_dumps() -> bool:
    """Under a supervisor (``UWV_HEARTBEAT`` set), dump the Python stack of every thread to
    stderr, the process's log, on DUMP_SIGNAL, so that the supervisor can show where a loop
    hangs, or a start that never reaches its loop (a process calls this first thing, before
    it builds its nodes). True if so."""
    if not os.environ.get(ENV):
        return False
    faulthandler.register(DUMP_SIGNAL, file=sys.stderr, all_threads=True)
    return True


def last_beat(path: str | os.PathLike) -> float | None:
    """The monotonic time of the newest beat in ``path``, or None (no file or no beat yet)."""
    try:
        with open(path, 'rb') as fh:
            data = fh.read(8)
    except OSError:
        return None
    if len(data) != 8:
        return None  # created, not yet written (or cut short): not a beat
    return struct.unpack(_FORMAT, data)[0]


_STATES = {
    'T': 'its process is stopped: SIGSTOP or a debugger',
    't': 'its process is stopped by a debugger',
    'R': 'its process is running: a callback that does not return, a dead loop?',
    'S': 'its process is waiting in a call that does not return, a deadlock?',
    'D': 'its process is waiting on the disk or the kernel',
    'Z': 'its process has ended',
}


def _state(pid: int) -> str | None:
    """The state letter of the process's main thread in ``/proc/<pid>/stat``, or None (gone)."""
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return None
    return stat.rsplit(')', 1)[1].split()[0]  # after the command name, which may hold spaces


# Before its loop first runs, a busy process may still be in its start-up (the imports and
# the kernels' loading take seconds on a loaded 2-core machine): say so, not only "dead loop".
_UNSTARTED = dict(_STATES, R='its process is running: still starting (imports, kernels) or in a dead loop?')


# A runnable process that gets less than this share of a core is starved by other work (a
# nice-19 recorder beside a dead loop and another test's runs: 0 % in 2.5 s, seen in CI), not
# itself in a dead loop (~100 % of a core)
STARVED_SHARE = 0.1
CPU_WINDOW = 0.2  # [s] how long a runnable process's CPU time is watched to tell which
# ... and its state looked at this many times meanwhile: a starved process is runnable in
# nearly every look, one that sleeps and wakes to look for something (a wait that polls) in few
STATE_SAMPLES = 10
STARVED_RELOOK = 1.0  # [s] an unstarted process found starved is looked at again after this


def _cpu_seconds(pid: int) -> float | None:
    """The CPU time of every thread of the process so far [s], or None (gone): the scheduler's
    own nanosecond count of each thread (``/proc/<pid>/task/*/schedstat``). The tick counts of
    ``/proc/<pid>/stat`` (utime + stime, the fallback) charge a whole 10 ms tick to whichever
    task runs at the tick, so over the 0.2 s window a starved loop that ran in short bursts
    could count as 10 % or more of a core: a dead loop (once in CI)."""
    try:
        tids = os.listdir(f'/proc/{pid}/task')
    except OSError:
        return None
    total, read = 0, False
    for tid in tids:
        try:
            total += int(Path(f'/proc/{pid}/task/{tid}/schedstat').read_text().split()[0])
            read = True
        except (OSError, ValueError, IndexError):  # a thread that ended meanwhile, or no schedstat
            continue
    if read:
        return total * 1e-9
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')  # utime, stime


def process_state(pid: int, *, started: bool = True) -> str:
    """What ``/proc/<pid>/stat`` says of the process's main thread, in words (``started``:
    its loop has run once). A runnable one is watched for CPU_WINDOW, its state looked at
    STATE_SAMPLES times: runnable in most looks, it is busy (a dead loop, or still starting)
    or, with little CPU, starved by other work; runnable in few, it was caught awake in a
    wait that polls (a loop of short sleeps), and its usual state is the one named. (One look
    made such a wait 'starved' when a busy machine kept it runnable a moment after each sleep:
    the start-limit test failed so beside the other tests.)"""
    state = _state(pid)
    if state is None:
        return 'its process is gone'
    if state == 'R' and pid != os.getpid():  # (this process, asking, is busy doing so)
        t0, before = time.monotonic(), _cpu_seconds(pid)
        seen = [state]
        for _ in range(STATE_SAMPLES - 1):
            time.sleep(CPU_WINDOW / (STATE_SAMPLES - 1))
            if (now := _state(pid)) is not None:
                seen.append(now)
        after, elapsed = _cpu_seconds(pid), time.monotonic() - t0
        if 2 * seen.count('R') < len(seen):  # mostly not runnable: what it mostly was
            state = max(set(seen), key=seen.count)
        elif before is not None and after is not None and (share := (after - before) / elapsed) < STARVED_SHARE:
            return f'its process is runnable but had {100 * share:.0f} % of a core: starved by other work?'
    return (_STATES if started else _UNSTARTED).get(state, f'its process is in state {state}')


def is_starved(description: str) -> bool:
    """Whether a description of :func:`process_state` says starved (named after the others:
    a starved process is seldom the cause of a failure)."""
    return 'starved by other work' in description


def is_stopped(pid: int) -> bool:
    return _state(pid) in ('T', 't')


def catches(pid: int, sig: int = DUMP_SIGNAL) -> bool:
    """Whether the process has a handler for ``sig`` (``SigCgt`` of ``/proc/<pid>/status``).
    A process still in its imports has none for DUMP_SIGNAL yet, and SIGUSR1's default action
    ends the process: ask it for its stacks only when this is true."""
    try:
        status = Path(f'/proc/{pid}/status').read_text()
    except OSError:
        return False
    for line in status.splitlines():
        if line.startswith('SigCgt:'):
            return bool(int(line.split()[1], 16) >> (int(sig) - 1) & 1)
    return False


def ask_for_stacks(pid: int) -> bool:
    """Send DUMP_SIGNAL to a live process that catches it, without waiting for its answer
    (its faulthandler writes every thread's Python stack to its log). Not to a stopped
    process, which would answer only once resumed, and never where it was. True if sent."""
    if is_stopped(pid) or not catches(pid):
        return False
    try:
        os.kill(pid, DUMP_SIGNAL)
    except ProcessLookupError:
        return False
    return True


class StallWatch:
    """The supervisor's side: ``files`` maps a process name to (pid, heartbeat file), every
    process started by ``t0`` (monotonic; default: now).

    A process's first beat comes when its loop first runs, after its start-up (the imports,
    the kernels' loading, the nodes built). Before it, ``unstarted(now, limit)`` returns (name,
    seconds since ``t0``) of the processes whose loop has not run once after ``limit``: a start
    that never ends (a plugin's constructor that never returns). After it, ``stalled(now,
    limit)`` returns (name, seconds since its last beat) of the processes whose loop has not run
    for longer than ``limit``. Both: the longest first."""

    def __init__(self, files: dict[str, tuple[int, Path]], t0: float | None = None) -> None:
        self.files = files
        self.t0 = time.monotonic() if t0 is None else t0
        self.paused: list[tuple[str, float, float]] = []  # (name, start after t0, length) of ended pauses
        self._open: dict[str, float] = {}  # name -> the last beat before a pause still going on
        self._starved_until: dict[str, float] = {}  # name -> when an unstarted, starved process is looked at again

    def track_pauses(self, now: float, threshold: float, names=None) -> list[tuple[str, float]]:
        """Note every pause of a loop longer than ``threshold``, from its last beat before to
        its first beat after (call it every beat period): what a run lived through, or what
        explains a failsafe, for its end. Returns (name, start after t0) of the pauses noted
        in this call, as :meth:`pauses` names them."""
        begun = []
        for name in self.files if names is None else names:
            t = last_beat(self.files[name][1])
            if t is None:
                continue
            since = self._open.get(name)
            if since is not None:
                if t > since:  # it beats again
                    self.paused.append((name, since - self.t0, t - since))
                    del self._open[name]
            elif now - t > threshold:
                self._open[name] = t
                begun.append((name, t - self.t0))
        return begun

    def pauses(self, now: float) -> list[tuple[str, float, float]]:
        """(name, start after t0, length) of every pause noted, those still going on to ``now``,
        in the order they began."""
        going = [(n, since - self.t0, now - since) for n, since in self._open.items()]
        return sorted(self.paused + going, key=lambda x: x[1])

    def ages(self, now: float, names=None) -> dict[str, float]:
        out = {}
        for name, (_pid, path) in self.files.items():
            if names is not None and name not in names:
                continue
            t = last_beat(path)
            if t is not None:
                out[name] = max(0.0, now - t)  # a beat after `now` was read is a fresh one
        return out

    def stalled(self, now: float, limit: float, names=None) -> list[tuple[str, float]]:
        late = [(n, age) for n, age in self.ages(now, names).items() if age > limit]
        return sorted(late, key=lambda x: -x[1])

    def unstarted(self, now: float, limit: float, names=None) -> list[tuple[str, float]]:
        if now - self.t0 <= limit:
            return []
        waiting = [n for n in (self.files if names is None else names)
                   if n in self.files and last_beat(self.files[n][1]) is None]
        return [(n, now - self.t0) for n in waiting]

    def unstarted_cause(self, now: float, limit: float, names=None) -> tuple[str, str] | None:
        """(name, description) of the first process that has not reached its loop ``limit``
        after ``t0`` and is not starved, or None. One that is runnable but given almost no CPU
        is slow, not hung (a niced recorder still in its imports on a busy machine: it made the
        start-limit test name it instead of the plugin's constructor that never returned), and
        it is seldom a cause, so it is given more time, looked at again STARVED_RELOOK later
        (each look at a runnable process takes CPU_WINDOW). The simulator's start timeout still
        bounds a start that only ever starves."""
        for name, age in self.unstarted(now, limit, names):
            if now < self._starved_until.get(name, 0.0):
                continue
            what = self.describe_unstarted(name, age)
            if not is_starved(what):
                return name, what
            self._starved_until[name] = time.monotonic() + STARVED_RELOOK
        return None

    def describe(self, name: str, age: float) -> str:
        pid = self.files[name][0]
        return f'{name} has not run its loop for {age:.1f} s ({process_state(pid)})'

    def describe_unstarted(self, name: str, age: float) -> str:
        pid = self.files[name][0]
        return f'{name} has not reached its loop {age:.1f} s after its start ({process_state(pid, started=False)})'


class PauseLog:
    """Every pause of a loop of ``threshold`` s or more (shorter than the pauses the
    supervisors name on the console), with the state of the process's main thread when the
    pause was noted and the share of a core the process had from then to the pause's end. That
    tells a starved process (R, a share near 0) from one waiting in a call (S: a lock, a full
    queue) and one busy in Python (R, near 1). ``track(now, names)`` every beat period;
    ``text(now)`` for the run's ``pauses`` file (docs/reliability.md, "Not covered")."""

    HEAD = ('# process, start [s after the start], length [s], state when noted (R running or runnable, '
            'S waiting in a call, D on the disk, T stopped), share of a core from then to its end\n')

    def __init__(self, files: dict[str, tuple[int, Path]], t0: float | None, threshold: float) -> None:
        self.watch = StallWatch(files, t0)
        self.threshold = threshold
        self._noted: dict[tuple[str, float], tuple[str | None, float | None, float]] = {}
        self._done = 0
        self.lines: list[str] = []

    def track(self, now: float, names=None) -> None:
        for name, start in self.watch.track_pauses(now, self.threshold, names=names):
            pid = self.watch.files[name][0]
            self._noted[(name, start)] = (_state(pid), _cpu_seconds(pid), now)
        for name, start, length in self.watch.paused[self._done:]:
            self.lines.append(f'{name} {start:.3f} {length:.3f} {self._how(name, start, now)}')
            self._noted.pop((name, start), None)
        self._done = len(self.watch.paused)

    def _how(self, name: str, start: float, now: float) -> str:
        state, cpu, noted = self._noted.get((name, start), (None, None, now))
        end = _cpu_seconds(self.watch.files[name][0])
        share = (end - cpu) / (now - noted) if cpu is not None and end is not None and now > noted else None
        return f'{state or "?"} {"?" if share is None else f"{share:.2f}"}'

    def text(self, now: float) -> str:
        """The file: every pause that ended, then those still going on in a live process (one
        that has ended stops beating: not a pause)."""
        going = [f'{name} {since - self.watch.t0:.3f} {now - since:.3f} (still) '
                 f'{self._how(name, since - self.watch.t0, now)}' for name, since in self.watch._open.items()
                 if _state(self.watch.files[name][0]) not in (None, 'Z')]
        return self.HEAD + ''.join(f'{ln}\n' for ln in [*self.lines, *going])


_PR_SET_PDEATHSIG = 1  # linux/prctl.h
_PR_SET_NAME = 15


def _libc_prctl():
    """libc's prctl, or None off Linux (looked up before a fork, not in the child)."""
    if not sys.platform.startswith('linux'):
        return None
    import ctypes

    try:
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


_PRCTL = _libc_prctl()


def die_with_parent(parent: int, sig: int = signal.SIGTERM) -> None:
    """In a child just forked from ``parent``: have the kernel send ``sig`` to it when the
    parent dies. A supervisor killed by SIGKILL or the OOM killer gets no chance to stop its
    nodes, which would go on running (measured: all seven, in a realtime run) with nobody to
    check their bag; with this they stop as on Ctrl-C, and the recorder closes the bag. The
    setting survives the exec of ``nice`` and python. Async-signal-safe: no import, no lock."""
    if _PRCTL is not None:
        _PRCTL(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the prctl took effect
        os.kill(os.getpid(), sig)


def name_process(name: str) -> None:
    """In a forked child: the name ``top``, ``ps -o comm``, ``pgrep`` and /proc/<pid>/comm show
    for this process (the kernel keeps 15 bytes), instead of the supervisor's ``python``."""
    if _PRCTL is not None:
        _PRCTL(_PR_SET_NAME, name.encode()[:15], 0, 0, 0)
