"""The heartbeat of a process (uwv_ros.heartbeat), with real processes: one that beats from
its loop and is then stopped, one stuck in a dead loop, one blocked in a call that never
returns. The supervisor's side must tell how long each loop has not run, in what state its
process is, and, for a live one, where it hangs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from test.conftest import busy_cores
from uwv_ros.heartbeat import (
    CPU_WINDOW,
    DUMP_SIGNAL,
    ENV,
    PERIOD,
    STARVED_RELOOK,
    Heartbeat,
    PauseLog,
    StallWatch,
    ask_for_stacks,
    catches,
    is_starved,
    is_stopped,
    last_beat,
    process_state,
)

CHILD = textwrap.dedent("""
    import sys, threading, time
    from uwv_ros.heartbeat import PERIOD, Heartbeat

    beat = Heartbeat.from_env()
    print('beating', flush=True)
    kind = sys.argv[1]
    if kind == 'loop':          # beats from its loop for ever
        while True:
            beat.beat()
            time.sleep(PERIOD)

    def spin_for_ever():        # a callback with a bug
        x = 0
        while True:
            x += 1

    def wait_for_ever():        # a call that never returns (a deadlock)
        threading.Event().wait()

    def poll_for_ever():        # waits for something that never comes, looking every 50 ms
        while True:             # (each look costs 10 ms of CPU: caught runnable in about 1 of 6)
            time.sleep(0.05)
            end = time.perf_counter() + 0.01
            while time.perf_counter() < end:
                pass

    {'dead_loop': spin_for_ever, 'blocked': wait_for_ever, 'polling': poll_for_ever}[kind]()
""")


@pytest.fixture
def child(tmp_path):
    procs = []

    def start(kind: str):
        path = tmp_path / f'{kind}.heartbeat'
        p = subprocess.Popen([sys.executable, '-c', CHILD, kind], env=dict(os.environ, **{ENV: str(path)}),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert p.stdout.readline().strip() == 'beating'
        procs.append(p)
        return p, path

    yield start
    for p in procs:
        p.kill()
        p.wait()


def test_a_beating_loop_is_fresh_and_a_stopped_one_ages_and_is_named_stopped(child):
    p, path = child('loop')
    watch = StallWatch({'node': (p.pid, path)})
    time.sleep(3 * PERIOD)
    age = watch.ages(time.monotonic())['node']
    assert 0.0 <= age <= 2 * PERIOD  # a beat every PERIOD (0.25 s), with room for a busy machine
    assert watch.stalled(time.monotonic(), 1.0) == []
    os.kill(p.pid, signal.SIGSTOP)
    try:
        time.sleep(1.5)
        assert is_stopped(p.pid)
        [(name, age)] = watch.stalled(time.monotonic(), 1.0)
        assert name == 'node' and 1.5 <= age <= 1.5 + 2 * PERIOD + 0.5
        assert watch.describe(name, age).endswith('(its process is stopped: SIGSTOP or a debugger)')
    finally:
        os.kill(p.pid, signal.SIGCONT)
    time.sleep(3 * PERIOD)
    assert watch.stalled(time.monotonic(), 1.0) == [] and not is_stopped(p.pid)


@pytest.mark.parametrize('kind, state, frame', [
    ('dead_loop', 'its process is running: a callback that does not return, a dead loop?', 'spin_for_ever'),
    ('blocked', 'its process is waiting in a call that does not return, a deadlock?', 'wait_for_ever'),
])
def test_a_hung_loop_is_named_with_its_state_and_dumps_where_it_hangs(child, kind, state, frame):
    p, path = child(kind)
    time.sleep(1.0)
    watch = StallWatch({'node': (p.pid, path)})
    [(name, age)] = watch.stalled(time.monotonic(), 0.8)  # it beat once, at its start
    assert age >= 1.0
    assert process_state(p.pid) == state
    # the supervisor asks where it hangs (faulthandler, registered by from_env); the process lives on
    os.kill(p.pid, signal.SIGUSR1)
    time.sleep(0.5)
    assert p.poll() is None
    p.kill()
    err = p.communicate()[1]
    assert f'in {frame}' in err, err
    assert err.index(f'in {frame}') < err.index('in <module>')  # innermost first


def test_no_file_or_no_beat_yet_is_no_beat(tmp_path):
    assert last_beat(tmp_path / 'missing') is None
    (tmp_path / 'empty').write_bytes(b'')
    assert last_beat(tmp_path / 'empty') is None
    watch = StallWatch({'a': (os.getpid(), tmp_path / 'missing'), 'b': (os.getpid(), tmp_path / 'empty')})
    assert watch.ages(time.monotonic()) == {} and watch.stalled(time.monotonic(), 0.0) == []
    hb = Heartbeat(tmp_path / 'hb')  # a beat at creation
    t = last_beat(hb.path)
    assert t is not None and 0.0 <= time.monotonic() - t < 1.0
    assert process_state(2 ** 22 + 12345) == 'its process is gone'


def test_a_process_that_never_beat_is_unstarted_once_the_limit_has_passed(tmp_path):
    """Before its first beat a process is not watched for a stall, only for its start: named
    once the start limit has passed since the watch began, with its age since then; one that
    has beaten once is started for good."""
    t0 = time.monotonic()
    hb = Heartbeat(tmp_path / 'b')
    watch = StallWatch({'a': (os.getpid(), tmp_path / 'a'), 'b': (os.getpid(), hb.path)}, t0=t0)
    assert watch.unstarted(t0 + 4.9, 5.0) == []
    [(name, age)] = watch.unstarted(t0 + 5.5, 5.0)
    assert name == 'a' and age == pytest.approx(5.5)
    assert watch.unstarted(t0 + 5.5, 5.0, names=['b']) == []
    what = watch.describe_unstarted(name, age)
    # this process (the reader) is running: before a first beat that may still be its start-up
    assert what == ('a has not reached its loop 5.5 s after its start '
                    '(its process is running: still starting (imports, kernels) or in a dead loop?)')
    assert watch.stalled(t0 + 5.5, 1.0, names=['a']) == []  # no beat: no stall


def test_the_stack_is_asked_for_only_of_a_process_that_catches_the_signal(tmp_path):
    """SIGUSR1's default action ends a process: a process still in its imports, with no handler
    yet, must not be asked for its stack. ``catches`` reads the handler mask from /proc."""
    code = 'import sys, time; print("up", flush=True); time.sleep(60)'
    plain = subprocess.Popen([sys.executable, '-c', code], stdout=subprocess.PIPE, text=True)
    first = 'from uwv_ros.heartbeat import enable_dumps; enable_dumps(); '
    dumps = subprocess.Popen([sys.executable, '-c', first + code], stdout=subprocess.PIPE, text=True,
                             env=dict(os.environ, **{ENV: str(tmp_path / 'hb')}))
    try:
        for p in (plain, dumps):
            assert p.stdout.readline() == 'up\n'
        assert not catches(plain.pid) and catches(dumps.pid, DUMP_SIGNAL)
        assert not catches(2 ** 22 + 12345)  # gone
    finally:
        for p in (plain, dumps):
            p.kill()
            p.wait()


def test_a_pause_of_a_loop_is_noted_from_its_last_beat_before_to_its_first_after(child):
    """A loop stopped for 1.5 s and resumed: one pause of about 1.5 s (to within two beat
    periods: one between beats, one between looks), none before the stop or after it; a pause
    still going on is given up to now."""
    p, path = child('loop')
    time.sleep(3 * PERIOD)
    watch = StallWatch({'node': (p.pid, path)})

    def look_for(seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            watch.track_pauses(time.monotonic(), 0.5)
            time.sleep(PERIOD)

    look_for(0.5)
    assert watch.pauses(time.monotonic()) == []
    os.kill(p.pid, signal.SIGSTOP)
    t_stop = time.monotonic() - watch.t0
    look_for(1.5)
    [(name, start, length)] = watch.pauses(time.monotonic())  # still going on
    assert name == 'node' and length >= 1.4
    os.kill(p.pid, signal.SIGCONT)
    look_for(1.0)
    [(name, start, length)] = watch.pauses(time.monotonic())
    assert start == pytest.approx(t_stop, abs=2 * PERIOD) and length == pytest.approx(1.5, abs=3 * PERIOD)


def test_a_pause_is_returned_once_as_it_begins_and_a_live_process_is_asked_for_its_stacks(child):
    """``track_pauses`` returns each pause once, in the call that notes it, with the start
    that ``pauses`` gives it: the supervisor then asks that process for its stacks while its
    loop is still where it waits (a simulator paused beside another node's stop, once in CI,
    said nothing of where). A live process blocked in a call answers with its Python stack; a
    stopped one is not asked (it would answer only once resumed, from somewhere else)."""
    p, path = child('blocked')
    q, qpath = child('loop')
    os.kill(q.pid, signal.SIGSTOP)
    try:
        watch = StallWatch({'blocked': (p.pid, path), 'stopped': (q.pid, qpath)})
        begun = []
        end = time.monotonic() + 1.5
        while time.monotonic() < end:
            begun += watch.track_pauses(time.monotonic(), 0.5)
            time.sleep(PERIOD)
        assert sorted(name for name, _start in begun) == ['blocked', 'stopped'], begun
        assert sorted(begun) == sorted((n, start) for n, start, _length in watch.pauses(time.monotonic()))
        assert not ask_for_stacks(q.pid)
        assert ask_for_stacks(p.pid)
        time.sleep(0.5)
        p.kill()
        _out, err = p.communicate(timeout=10)
        assert 'in wait_for_ever' in err, err
    finally:
        os.kill(q.pid, signal.SIGCONT)


def test_a_runnable_loop_starved_by_other_work_is_not_called_a_dead_loop(child):
    """A dead loop at nice 19 beside a busy process per core at nice 0 (a nice-19 recorder
    beside a law in a dead loop and another run, as seen in CI): runnable, but it gets almost
    no CPU, so it is named starved, after the likely causes, not 'a dead loop?'. The same loop
    at nice 0, alone, is busy (the parametrised test above)."""
    p, _path = child('dead_loop')
    os.setpriority(os.PRIO_PROCESS, p.pid, 19)
    # the loop and two busy processes pinned to one core: it never has that core to itself.
    # Spread over the cores, with one busy process more than there are cores, the loop was
    # still given a core for a moment beside another test, and named 'a dead loop' (CI once,
    # and the fresh-clone suite of 2026-12-17, 1 run of 3)
    cpu = min(os.sched_getaffinity(0))
    os.sched_setaffinity(p.pid, {cpu})
    with busy_cores(2) as hogs:
        for h in hogs:
            os.sched_setaffinity(h.pid, {cpu})
        time.sleep(0.5)
        state = process_state(p.pid)
        assert state.startswith('its process is runnable but had ') and state.endswith(
            ' % of a core: starved by other work?'), state
        assert int(state.split(' had ')[1].split(' %')[0]) < 10
        assert is_starved(state) and not is_starved('its process is running: a callback that does not return, '
                                                    'a dead loop?')


@pytest.mark.alone  # five busy processes, and a share of CPU measured: beside another test, both would suffer
def test_the_start_limit_names_the_process_that_waits_not_the_starved_one_beside_it(child, tmp_path):
    """Two processes that have not reached their loop at the start limit: a nice-19 one that is
    runnable but starved (the niced recorder still in its imports beside a busy machine) and
    one waiting in a call that never returns (a plugin's constructor). The cause is the one
    that waits, even with the starved one first in the supervisor's order; the starved one
    alone is no cause, and it is looked at again only STARVED_RELOOK later (a look at a
    runnable process takes CPU_WINDOW of the supervisor's loop). Before, the first in order
    was named: the start-limit test of test_reliability named the recorder so, twice, when
    test/process ran side by side. Two busy processes per core and one more (with one more than
    the cores only, beside the other tests, the loop was once given a core for a moment: 'still
    starting', named); the loop is first seen starved, up to five looks, before the test."""
    starved, _ = child('dead_loop')
    os.setpriority(os.PRIO_PROCESS, starved.pid, 19)
    hung, _ = child('blocked')
    never = tmp_path / 'no_beat_yet'  # neither has beaten: both unstarted
    watch = StallWatch({'uwv_recorder': (starved.pid, never), 'uwv_controller': (hung.pid, never)},
                       t0=time.monotonic() - 6.0)
    assert watch.unstarted_cause(time.monotonic(), 10.0) is None  # before the limit
    with busy_cores(2 * (os.cpu_count() or 1) + 1):
        time.sleep(0.5)
        for _ in range(5):
            if is_starved(state := process_state(starved.pid, started=False)):
                break
        else:
            pytest.fail(f'the nice-19 loop beside the busy cores was never starved: {state}')
        t = time.monotonic()
        name, what = watch.unstarted_cause(t, 5.0)
        assert name == 'uwv_controller' and what.startswith('uwv_controller has not reached its loop ')
        assert what.endswith(' s after its start (its process is waiting in a call that does not return, a deadlock?)')
        assert time.monotonic() - t >= CPU_WINDOW  # the recorder was looked at (and found starved)
        t = time.monotonic()
        assert watch.unstarted_cause(t, 5.0, names=['uwv_recorder']) is None
        assert time.monotonic() - t < CPU_WINDOW / 2  # not looked at again so soon
        time.sleep(STARVED_RELOOK)
        t = time.monotonic()
        assert watch.unstarted_cause(t, 5.0, names=['uwv_recorder']) is None  # looked at: still starved
        assert time.monotonic() - t >= CPU_WINDOW


def test_a_wait_that_polls_is_named_waiting_whenever_it_is_caught_awake(child):
    """A constructor that waits for something that never comes, looking every 50 ms (as the
    plugin of test_reliability's start-limit test), caught runnable at one of its looks (10 ms
    of CPU each here, about 1 look in 6): its CPU share is low, yet it is neither starved nor
    in a dead loop. It is runnable in few of the STATE_SAMPLES looks, so it is named by the
    state it mostly is in: waiting. Before, one look at a runnable moment named it 'starved by
    other work?' (under 10 % of a core) or 'a dead loop?' (the start-limit test failed so once
    beside the other tests). 40 looks: the old rule fails this with probability 1 - (5/6)^40,
    above 99.9 %; a look that finds it asleep costs nothing."""
    import random

    p, _path = child('polling')
    rng = random.Random(1)
    states = []
    for _ in range(40):
        time.sleep(rng.uniform(0.0, 0.06))  # looks spread over the 60 ms of its cycle
        states.append(process_state(p.pid, started=False))
    waiting = 'its process is waiting in a call that does not return, a deadlock?'
    assert all(s == waiting for s in states), states


def test_a_pulse_beats_only_once_a_period_has_passed(tmp_path):
    """Heartbeat.pulse, called after every input's callback (uwv_ros.node), writes a beat only
    when PERIOD has passed since the last one: thousands of callbacks a second cost a clock
    read each, and ten writes."""

    class Counted(Heartbeat):
        beats = 0

        def beat(self) -> None:
            self.beats += 1
            super().beat()

    beat = Counted(tmp_path / 'hb')
    first = last_beat(tmp_path / 'hb')
    t0 = time.monotonic()
    for _ in range(1000):
        beat.pulse()
    elapsed = time.monotonic() - t0
    assert beat.beats - 1 <= elapsed / PERIOD + 1, (beat.beats, elapsed)  # not one per pulse
    time.sleep(PERIOD * 1.2)
    before = beat.beats
    beat.pulse()  # a period has passed: this one beats
    assert beat.beats == before + 1 and last_beat(tmp_path / 'hb') - first >= PERIOD
    beat.pulse()  # and the next, at once, does not
    assert beat.beats == before + 1


def test_the_pause_log_has_each_pause_with_the_state_and_cpu_share_of_its_process(tmp_path):
    """PauseLog: a loop that does not beat for 0.35 s (its process asleep) is one line, S and a
    share near 0; a pause still going on is written as such while its process lives, and not at
    all once the process has ended (it stops beating because it is gone)."""
    sleeper = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'])
    try:
        beat = Heartbeat(tmp_path / 'loop.heartbeat')
        log = PauseLog({'loop': (sleeper.pid, tmp_path / 'loop.heartbeat')}, None, 0.2)
        log.track(time.monotonic())
        time.sleep(0.3)
        log.track(time.monotonic())  # 0.3 s since the last beat: noted
        time.sleep(0.05)
        beat.beat()
        log.track(time.monotonic())  # it beats again: the pause ends
        [line] = log.text(time.monotonic()).splitlines()[1:]
        name, _start, length, state, share = line.split()
        assert name == 'loop' and 0.33 <= float(length) < 0.6 and state == 'S' and float(share) < 0.1, line
        time.sleep(0.3)
        log.track(time.monotonic())  # a second pause, still going on
        assert log.text(time.monotonic()).splitlines()[2].split()[3] == '(still)'
    finally:
        sleeper.kill()
        sleeper.wait()
    assert len(log.text(time.monotonic()).splitlines()) == 2  # the head and the first pause
