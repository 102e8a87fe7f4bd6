"""Failure paths of what users run: scripts/run_scenario.sh as a whole (issue 7).

Bad starts end on their own, a node that leaves early or stalls fails the run naming it,
concurrent runs stay complete and apart, and realtime mode has a thruster failsafe.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from test.conftest import busy_cores
from test.process.conftest import ROOT, SCRIPT, Run, alive
from uwv_analysis.bagio import SIM_STEP_TOPICS, TOPICS, read_bag
from uwv_bringup.launch import lock_domain

pytestmark = [pytest.mark.process, pytest.mark.ros]

PER_STEP = sorted(set(SIM_STEP_TOPICS) | set(TOPICS))


def _pids(bag: Path) -> dict[str, int]:
    f = Path(str(bag) + '.logs') / 'pids'
    if not f.exists():
        return {}
    return {n: int(p) for n, p in (ln.split() for ln in f.read_text().splitlines() if ln.strip())}


@pytest.fixture
def bad_files(tmp_path):
    broken = tmp_path / 'broken.yaml'
    broken.write_text('/**:\n  ros__parameters:\n    scenario: {name: x, duration: [1.0\n')
    typo = tmp_path / 'typo.yaml'
    typo.write_text((ROOT / 'params/nominal.yaml').read_text().replace('duration: 60.0', 'durration: 60.0'))
    listed = tmp_path / 'list.yaml'
    listed.write_text('- nominal\n- parametric\n')
    mixed = tmp_path / 'mixed.yaml'  # valid YAML that rcl's parser refuses: an integer among doubles
    mixed.write_text('/**:\n  ros__parameters:\n    thrusters:\n      force_max: [51.5, 51.5, 51.5, 51.5, 51.5, 51]\n')
    return {'broken': str(broken), 'typo': str(typo), 'list': str(listed), 'mixed': str(mixed)}


@pytest.mark.parametrize('args, text', [
    (['--duration', '0'], '--duration: expected a number of seconds > 0'),
    (['--duration', '-1'], '--duration: expected a number of seconds > 0'),
    (['--duration', 'abc'], "--duration: expected a number of seconds > 0, got 'abc'"),
    (['--seed', 'abc'], "--seed: expected an integer >= 0, got 'abc'"),
    (['--duration'], '--duration: expected a value'),
    (['@broken'], 'not valid YAML at line 4'),
    (['@typo'], 'scenario.durration: unknown parameter'),
    (['@list'], 'expected a ROS 2 params file (a mapping of node name -> ros__parameters), got a list'),
    (['--params', '@mixed'], "mixed.yaml: thrusters.force_max: ROS 2 cannot read this params file (Sequence "
                             "should be of same type. Value type 'integer' do not belong at line_num 4): every entry "
                             'of a list must be of one type'),
    (['nominal', 'anlpd', '--duration', '0.001'], 'scenario.duration: expected at least one control period'),
    (['--cpu-latency', '1.5'], "--cpu-latency: expected an integer number of microseconds in [0, 2000000000], "
                               "got '1.5'"),
])
def test_bad_start_ends_nonzero_within_seconds_with_the_error_last(ros_env, tmp_path, bad_files, args, text):
    args = [bad_files[a[1:]] if a.startswith('@') else a for a in args]
    bag = tmp_path / 'bag'
    t0 = time.monotonic()
    out = subprocess.run(['bash', str(SCRIPT), *args, '--bag', str(bag)], env=ros_env, capture_output=True,
                         text=True, timeout=60, stdin=subprocess.DEVNULL)
    elapsed = time.monotonic() - t0
    assert out.returncode == 2, out.stderr
    assert elapsed < 30.0
    last = out.stderr.strip().splitlines()[-1]
    assert text in last, out.stderr
    assert 'Traceback' not in out.stderr
    assert not any(alive(p) for p in _pids(bag).values())


@pytest.mark.alone  # the request is the host's: polling idle CPUs change the timing of every test beside it
@pytest.mark.skipif(not os.access('/dev/cpu_dma_latency', os.W_OK), reason='needs write access to /dev/cpu_dma_latency')
def test_cpu_latency_is_held_by_the_supervisor_for_the_run(start_run):
    """``--cpu-latency 0``: while the run steps, its supervisor has /dev/cpu_dma_latency open and
    the kernel keeps every CPU's wake-up latency at 0 us; the run says so, first line and
    run.json, and ends as any other (the request goes with the supervisor's process)."""
    from test.test_cpu_latency import holds
    from uwv_bringup.cpu_latency import current

    run = start_run('nominal', 'bs', '--duration', '4', '--realtime', '--cpu-latency', '0')
    run.wait_running()
    assert holds(run.proc.pid), 'the supervisor holds no request'  # (the script execs the supervisor)
    assert current() == 0
    assert run.wait() == 0, run.stderr
    assert 'CPU wake-up latency held at 0 us' in run.stderr.splitlines()[0]
    assert json.loads((run.logs / 'run.json').read_text())['cpu_latency_us'] == 0


def test_recorder_stopped_by_sigterm_mid_run_fails_the_run_naming_it(start_run):
    run = start_run('nominal', 'bs', '--duration', '60')
    run.wait_running()
    time.sleep(1.0)
    os.kill(run.pids()['uwv_recorder'], signal.SIGTERM)
    rc = run.wait(timeout=60)
    assert rc == 1, run.stderr
    assert 'uwv_recorder died (stopped by signal 15)' in run.stderr
    assert read_bag(run.bag).t.size > 50  # what it had is closed and readable


def test_stalled_observer_ends_the_run_naming_the_silent_topic(start_run):
    run = start_run('nominal', 'anlpd', '--duration', '60', '--timeout', '2')
    run.wait_running()
    time.sleep(1.0)
    observer = run.pids()['uwv_observer']
    os.kill(observer, signal.SIGSTOP)
    try:
        t0 = time.monotonic()
        rc = run.wait(timeout=60)
    finally:
        try:
            os.kill(observer, signal.SIGCONT)
        except ProcessLookupError:
            pass
    assert rc == 1 and time.monotonic() - t0 < 20.0
    assert 'uwv_sim died (exit code 3)' in run.stderr
    # the cause is named beside it, from the observer's heartbeat (uwv_ros.heartbeat)
    assert ('uwv_sim died (exit code 3); uwv_observer has not run its loop for ' in run.stderr
            and 'its process is stopped: SIGSTOP or a debugger' in run.stderr), run.stderr
    assert 'no /uwv/thrusters/cmd stamped' in run.stderr.strip().splitlines()[-1]
    assert not any(alive(p) for p in run.pids().values())


@pytest.mark.parametrize('composed', [False, True])
def test_a_stalled_simulator_ends_the_run_instead_of_hanging_it(start_run, composed):
    """The simulator stopped (SIGSTOP) mid-run: its clock stops, and every other node waits for
    it, so before the heartbeats nothing ended the run (Ctrl-C did). Now the supervisor sees its
    loop not run for UWV_STALL_LIMIT (3 s here), stops every node (the stopped one resumed, so
    that it stops cleanly) and fails naming it, with the bag closed and readable."""
    run = start_run('nominal', 'bs', '--duration', '60', *(['--composed'] if composed else []),
                    env_extra={'UWV_STALL_LIMIT': '3'})
    run.wait_running()
    time.sleep(1.0)
    name = 'uwv_composed' if composed else 'uwv_sim'
    os.kill(run.pids()[name], signal.SIGSTOP)
    t0 = time.monotonic()
    rc = run.wait(timeout=60)
    assert rc == 1, run.stderr
    assert time.monotonic() - t0 < 3.0 + 0.25 + 4.0 + 3.0  # the limit, a beat, the stop grace, slack
    last = run.stderr.strip().splitlines()[-1]
    assert last.startswith(f'run_scenario: FAILED: {name} has not run its loop for '), run.stderr
    assert last.endswith(f's (its process is stopped: SIGSTOP or a debugger); bag up to that point in {run.bag}')
    assert not any(alive(p) for p in run.pids().values())
    assert (run.bag / 'metadata.yaml').exists()  # the recorder closed it
    assert read_bag(run.bag).t.size > 50


HANGING_PID = '''
from my_pid import PidController


class HangingPid(PidController):
    """The example PID with a bug: its 151st step never returns (a dead loop)."""

    calls = 0

    def step(self, *args):
        HangingPid.calls += 1
        while HangingPid.calls > 150:
            pass
        return super().step(*args)
'''


HANGING_INIT = '''
import time

from my_pid import PidController


class HangingInit(PidController):
    """The example PID with a bug in its constructor: it waits for something that never comes."""

    def __init__(self, *args, **kwargs):
        while True:
            time.sleep(0.05)
'''


PAUSING_PID = '''
import time

from my_pid import PidController


class PausingPid(PidController):
    """The example PID with a hiccup: its 151st step takes 1.5 s (a call that blocks, then returns)."""

    calls = 0

    def step(self, *args):
        PausingPid.calls += 1
        if PausingPid.calls == 151:
            time.sleep(1.5)
        return super().step(*args)
'''


@pytest.fixture
def hanging_plugin(tmp_path):
    import shutil

    folder = tmp_path / 'plugins'
    folder.mkdir()
    shutil.copy(ROOT / 'examples' / 'pid_controller.py', folder / 'my_pid.py')
    (folder / 'hang_pid.py').write_text(HANGING_PID)
    (folder / 'hang_init.py').write_text(HANGING_INIT)
    (folder / 'pause_pid.py').write_text(PAUSING_PID)
    return {'PYTHONPATH': str(folder)}


def _stack_lines(stderr: str, node: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.startswith(f'  {node}: ') and 'File "' in ln]


def test_a_plugin_law_in_a_dead_loop_is_named_with_where_it_hangs(start_run, hanging_plugin):
    """Lockstep: the simulator times out on the missing command (--timeout 2), and the supervisor
    names the cause beside it, from the controller's heartbeat, with the controller's Python
    stack (innermost first: the plugin's step)."""
    run = start_run('nominal', 'hang_pid:HangingPid', '--duration', '30', '--timeout', '2', env_extra=hanging_plugin)
    rc = run.wait(timeout=120)
    assert rc == 1, run.stderr
    assert ('uwv_sim died (exit code 3); uwv_controller has not run its loop for ' in run.stderr
            and 'its process is running: a callback that does not return, a dead loop?' in run.stderr), run.stderr
    stack = _stack_lines(run.stderr, 'uwv_controller')
    assert stack and 'hang_pid.py", line ' in stack[0] and stack[0].endswith(' in step'), run.stderr
    assert 'no /uwv/thrusters/cmd stamped ' in run.stderr.strip().splitlines()[-1]
    assert not any(alive(p) for p in run.pids().values())


def test_a_pause_of_a_live_loop_is_named_at_the_end_with_where_it_was(start_run, hanging_plugin):
    """Lockstep: the law's 151st step blocks for 1.5 s, then the run goes on and passes. The
    supervisor notes the pause (STALL_NOTE, 0.8 s, into it) and asks the controller for its
    stacks then, while it is still in the call; the line on the pause, at the end, says where
    they are, and they show the law's step."""
    run = start_run('nominal', 'pause_pid:PausingPid', '--duration', '3', env_extra=hanging_plugin)
    rc = run.wait(timeout=120)
    assert rc == 0, run.stderr
    head = "run_scenario: uwv_controller's loop did not run for "
    [pause] = [ln for ln in run.stderr.splitlines() if ln.startswith(head)]
    assert 1.4 <= float(pause.split(' for ')[1].split(' s')[0]) <= 2.5, pause
    assert pause.endswith(f'; its Python stacks 0.8 s into it are in {run.logs / "uwv_controller"}.log'), pause
    log = (run.logs / 'uwv_controller.log').read_text()
    frames = [ln.strip() for ln in log.splitlines() if ln.lstrip().startswith('File ')]
    assert any('pause_pid.py", line ' in f and f.endswith(' in step') for f in frames), log
    # the run's pauses file (every pause of 0.2 s or more, uwv_ros.heartbeat.PauseLog): the
    # controller's, in a call that sleeps (S) with next to no CPU
    lines = (run.logs / 'pauses').read_text().splitlines()
    assert lines[0].startswith('# process, start [s after the start], length [s], state when noted')
    [mine] = [ln.split() for ln in lines[1:] if ln.startswith('uwv_controller ')]
    assert 1.4 <= float(mine[2]) <= 2.5 and mine[3] == 'S' and float(mine[4]) < 0.3, lines


@pytest.mark.parametrize('composed', [False, True])
def test_a_constructor_that_never_returns_stops_the_run_at_the_start_limit(start_run, hanging_plugin, composed):
    """A plugin law whose constructor never returns: its process never reaches its loop, and
    every other node waits for it. At UWV_START_LIMIT (5 s here; 30 s by default) the
    supervisor stops the run naming that process alone, in its state, with where it hangs
    (the plugin's __init__), instead of the simulator's start timeout 120 s later naming the
    five nodes that waited. The hung process ignores SIGTERM (its loop would act on it), so it
    is killed after the stop grace. (At a limit of 3 s, beside the other tests, the controller
    was once still starting then, named "starved by other work?"; it reaches the plugin in
    about 1 s when quiet.)"""
    proc = 'uwv_composed' if composed else 'uwv_controller'
    limit = 5.0
    t0 = time.monotonic()
    run = start_run('nominal', 'hang_init:HangingInit', '--duration', '5', *(('--composed',) * composed),
                    env_extra=dict(hanging_plugin, UWV_START_LIMIT=f'{limit:g}'))
    rc = run.wait(timeout=120)
    assert rc == 1, run.stderr
    assert time.monotonic() - t0 < limit + 4.0 + 8.0  # the limit, the stop grace, the start and slack
    last = run.stderr.strip().splitlines()[-1]
    assert last.startswith(f'run_scenario: FAILED: {proc} has not reached its loop '), run.stderr
    assert ' s after its start (its process is waiting in a call that does not return, a deadlock?); bag up to' in last
    stack = _stack_lines(run.stderr, proc)
    assert stack and 'hang_init.py", line ' in stack[0] and stack[0].endswith(' in __init__'), run.stderr
    assert 'not ready' not in run.stderr  # the simulator's start timeout never came
    codes = run.exit_codes()
    assert codes[proc] == '-9' and not any(alive(p) for p in run.pids().values()), codes


@pytest.mark.alone  # realtime: paced by the wall clock
def test_realtime_a_plugin_law_in_a_dead_loop_stops_the_run_at_the_stall_limit(start_run, hanging_plugin):
    """Realtime: the simulator goes on (the failsafe stops the thrusters), so the run would last
    its 30 s and then 25 s more for the late controller; at UWV_STALL_LIMIT (2 s) the supervisor
    stops it, naming the controller and where it hangs."""
    run = start_run('nominal', 'hang_pid:HangingPid', '--duration', '30', '--realtime',
                    env_extra=dict(hanging_plugin, UWV_STALL_LIMIT='2'))
    run.wait_running()
    t0 = time.monotonic()
    rc = run.wait(timeout=120)
    assert rc == 1, run.stderr
    assert time.monotonic() - t0 < 1.5 + 2.0 + 4.0 + 5.0  # 150 steps, the limit, the stop grace, slack
    last = run.stderr.strip().splitlines()[-1]
    assert last.startswith('run_scenario: FAILED: uwv_controller has not run its loop for '), run.stderr
    assert 'its process is running: a callback that does not return, a dead loop?' in last
    stack = _stack_lines(run.stderr, 'uwv_controller')
    assert stack and 'hang_pid.py", line ' in stack[0] and stack[0].endswith(' in step'), run.stderr
    assert run.exit_codes()['uwv_controller'] == '-9'  # a dead loop never acts on its SIGTERM
    assert (run.bag / 'metadata.yaml').exists()


def _other_domain(ros_domain: int):
    for k in range(1, 100):
        cand = 120 + (ros_domain - 120 + k) % 100
        if (fh := lock_domain(cand)) is not None:
            return cand, fh
    pytest.fail('no second free ROS domain id')


def test_two_runs_at_once_on_different_domains_have_complete_bags(start_run, ros_domain):
    dom, fh = _other_domain(ros_domain)
    try:
        a = start_run('parametric', 'abs', '--duration', '2', '--seed', '3', bag='a')
        b = start_run('parametric', 'abs', '--duration', '2', '--seed', '3', bag='b',
                      env_extra={'ROS_DOMAIN_ID': str(dom)})
        rcs = [a.wait(), b.wait()]
    finally:
        fh.close()
    for run, rc in zip((a, b), rcs):
        assert rc == 0, run.stderr
        counts = read_bag(run.bag).counts
        assert {t: counts.get(t, 0) for t in PER_STEP} == {t: 200 for t in PER_STEP}
    assert json.loads((a.logs / 'run.json').read_text())['ros_domain_id'] != json.loads(
        (b.logs / 'run.json').read_text())['ros_domain_id']


def _realtime_run_with_nodes_stopped(start_run, controller: str, *nodes: str, seconds: float = 1.0,
                                     bag: str = 'bag') -> Run:
    """A 12 s realtime nominal run whose ``nodes`` are stopped (SIGSTOP) for ``seconds`` each,
    one after the other, 3 s apart, from 3 s after it started running. (1 s: the supervisor
    names a pause from STALL_NOTE = 0.8 s; and a node stopped longer may lose an input for good,
    1 of 4 runs at 1.5 s, docs/reliability.md, "Not covered".)"""
    run = start_run('nominal', controller, '--duration', '12', '--realtime', bag=bag)
    run.wait_running()
    for node in nodes:
        time.sleep(3.0)
        pid = run.pids()[node]
        os.kill(pid, signal.SIGSTOP)
        time.sleep(seconds)
        os.kill(pid, signal.SIGCONT)
    return run


PLANT_PAUSED = "run_scenario: uwv_sim's loop did not run for "


def _realtime_run_with_the_plant_running(start_run, controller: str, *nodes: str) -> tuple[Run, int]:
    """:func:`_realtime_run_with_nodes_stopped`, ended (its exit code with it), and once more if
    the simulator's own loop paused meanwhile (the supervisor names it from its heartbeat): the
    failsafe and the steps these tests count run in that loop, so a plant that paused with the
    stop tests nothing of the loop's nodes. Seen once in CI (2026-12-17: the simulator paused
    1.1 s beside a 1 s stop, and that stop's failsafe episode was missing; not reproduced here in
    40 runs of this test, 80 stops of 1 s, nor in 200 stops of 0.3 s: cause open, docs/reliability.md, "Not
    covered"). The supervisor's line on the pause says where the simulator's stacks are. A
    second run whose plant pauses fails the test."""
    run = _realtime_run_with_nodes_stopped(start_run, controller, *nodes)
    rc = run.wait(timeout=60)
    if not (paused := _plant_pauses(run)):
        return run, rc
    warnings.warn(f'the plant paused in the run, run again: {paused}', stacklevel=2)
    run = _realtime_run_with_nodes_stopped(start_run, controller, *nodes, bag='bag2')
    rc = run.wait(timeout=60)
    assert not (paused := _plant_pauses(run)), f'the plant paused in two runs of two: {paused}'
    return run, rc


def _plant_pauses(run: Run) -> list[str]:
    """The supervisor's lines on the simulator's pauses, and where its threads were (the
    stacks it asked for as each pause began, from the simulator's log)."""
    paused = [ln for ln in run.stderr.splitlines() if ln.startswith(PLANT_PAUSED)]
    if paused:
        log = (run.logs / 'uwv_sim.log').read_text(errors='replace').splitlines()
        paused += [ln.strip() for ln in log if ln.lstrip().startswith(('File ', 'Thread 0x', 'Current thread'))]
    return paused


@pytest.mark.alone  # realtime: paced by the wall clock, its silences measured
def test_realtime_failsafe_stops_the_thrusters_and_fails_the_run(start_run):
    """The controller stopped for 1 s in realtime: the simulator's failsafe stops every
    thruster and the run fails naming it; after the stop the controller commands again. (The
    stop was 1.5 s: in 1 of 4 runs here, and once in CI, its port overflowed and the
    trajectory's and the simulator's samples never reached it again. Before reference_timeout
    the controller then went on with the last reference it had, and the test passed; with it,
    it stopped commanding for the rest of the run, 8.5 s, as CI had seen once, 8.7 s.)"""
    run, rc = _realtime_run_with_the_plant_running(start_run, 'bs', 'uwv_controller')
    assert rc == 1, run.stderr
    last = run.stderr.strip().splitlines()[-1]
    # one episode for the stop; a short second one can follow while the controller works
    # through its backlog of stale odometry after SIGCONT (each reply then comes late)
    assert 'failsafe: the thrusters were stopped for' in last and 'episode' in last
    stopped_for = float(last.split('stopped for ')[1].split(' s')[0])
    # the 1.5 s stop less the 0.25 s timeout, plus the time the controller takes to catch up
    # after SIGCONT (load-dependent)
    # (8.5-8.7 s is the rest of the run: the controller never commanded again, the lost link of
    # the docstring; the line says which loops paused, and for how long)
    assert 0.5 < stopped_for < 8.0, last
    # the cause, from the heartbeats: the controller's loop paused for the 1 s stop (beats
    # every 0.1 s, checked every 0.1 s: the pause is seen to within 0.2 s, plus the load's slack)
    assert '; loops that paused: uwv_controller ' in last, last
    head = "run_scenario: uwv_controller's loop did not run for "
    [pause] = [ln for ln in run.stderr.splitlines() if ln.startswith(head)]
    assert 0.8 <= float(pause.split(' for ')[1].split(' s')[0]) <= 2.0, pause
    # it commands again after the stop: every stop of its commands (the backlog of odometry it
    # works through after SIGCONT can come before the references) ends in a resumption
    log = (run.logs / 'uwv_controller.log').read_text()
    assert log.count('commands stopped: ') == log.count('commands resumed at t = '), log
    b = read_bag(run.bag)
    f = b.series['f_thrust']
    zero = np.all(f == 0.0, axis=1)
    # the longest run of steps with every thruster at exactly zero thrust
    longest, cur = 0, 0
    for z in zero:
        cur = cur + 1 if z else 0
        longest = max(longest, cur)
    assert longest * 0.01 >= 0.3, longest  # exactly zero once the lag has decayed below the dead band
    summary = b.summary
    assert summary['failsafe_episodes'] >= 1 and summary['failsafe_s'] == pytest.approx(stopped_for, abs=0.01)


@pytest.mark.alone  # realtime: paced by the wall clock, its silences measured
def test_realtime_a_stalled_input_stops_the_commands_and_the_failsafe_the_thrusters(start_run):
    """Under ABS in realtime the observer, and 3 s later the trajectory, each stopped for 1 s:
    the controller goes on with the latest estimate or reference for its timeout (0.1 s), then
    stops commanding (it does not hold a frozen d_hat, nor track a frozen set point with its
    velocity: before reference_timeout it went on through the trajectory's stop, and a run with
    only that stop passed); the simulator's failsafe stops the thrusters 0.25 s later, once per
    stop, and the run fails naming both paused nodes. The controller logs each stop, with the
    input and its timeout, and each resumption once; the observer takes the stopped thrusters
    for what they are, not for a disturbance."""
    run, rc = _realtime_run_with_the_plant_running(start_run, 'abs', 'uwv_observer', 'uwv_trajectory')
    assert rc == 1, run.stderr
    last = run.stderr.strip().splitlines()[-1]
    assert 'failsafe: the thrusters were stopped for' in last, last
    assert int(last.split(' s in ')[1].split(' episode')[0]) >= 2, last  # one per stop
    assert '; loops that paused: uwv_observer ' in last and ', uwv_trajectory ' in last, last
    stopped_for = float(last.split('stopped for ')[1].split(' s')[0])
    assert 0.8 < stopped_for < 8.0  # twice the 1 s, less 0.1 + 0.25 s, plus the catching up
    log = (run.logs / 'uwv_controller.log').read_text()
    stops = [ln.split('commands stopped: ')[1] for ln in log.splitlines() if 'commands stopped: ' in ln]
    assert len(stops) == 2, log
    for stop, (topic, timeout) in zip(stops, (('/uwv/disturbance_estimate', 'disturbance_timeout'),
                                              ('/uwv/reference', 'reference_timeout'))):
        assert stop.startswith(f'the newest {topic} is ') and stop.endswith(f'({timeout} 0.1 s)'), stops
    resumed = [ln for ln in log.splitlines() if 'commands resumed at t = ' in ln]
    assert len(resumed) == 2, log
    b = read_bag(run.bag)
    cmd_steps = b.counts['/uwv/wrench_cmd']
    assert cmd_steps <= b.t.size - 160, (cmd_steps, b.t.size)  # at least 2 x 0.8 s of steps without a command
    # and the controller counts them: every odometry without a command, in its resumed lines
    named = sum(int(ln.split(' s (')[1].split(' step(s)')[0]) for ln in resumed)
    assert named == b.counts['/uwv/odom'] - cmd_steps, (named, b.counts['/uwv/odom'], cmd_steps)
    from uwv_analysis.analyze import command_gaps

    gaps = [g for g in command_gaps(b)['command_gaps'] if g['length_s'] >= 0.7]  # uwv-analyze names the silences
    assert len(gaps) == 2 and gaps[1]['after_s'] - gaps[0]['after_s'] > 2.0, gaps  # one per stop
    # while the failsafe holds the thrusters in the trajectory's stop, the observer (live) takes
    # them as stopped (its command_timeout, 0.25 s) and its estimate stays on the true
    # disturbance: median |d_hat_z - d_z| 0.7 N here; with the last wrench held it was 5.0 N
    # (8.0 N over the observer's own stop), the stopped thrust taken for a disturbance
    g = gaps[1]
    hold = (b.t >= g['after_s'] + 0.35) & (b.t < g['after_s'] + g['length_s'])
    err = b.series['d_hat_force'][hold, 2] - b.series['d_true_force'][hold, 2]
    assert hold.sum() >= 40 and np.median(np.abs(err)) < 2.0, np.median(np.abs(err))


def test_a_node_that_does_not_finish_after_the_run_is_stopped_and_the_bag_check_names_the_loss(start_run):
    """The recorder stopped (SIGSTOP) from early in the stepping to the end: the nodes give up
    on its acknowledgements and its drain (UWV_ACK_TIMEOUT, UWV_DRAIN_TIMEOUT, here 0.5 and
    1 s), the simulator leaves, and UWV_AFTER_RUN (2 s) later the supervisor names the
    recorder and stops it: SIGTERM, then SIGCONT, so that the stopped process acts on it and
    closes its bag with what it had (before, a stopped recorder was left to the SIGKILL and its
    bag was never closed). Exit 1, and the last line says what the bag lacks, topic by topic.
    Two busy processes hold both cores from the stop to the end, as another test's Dask workers
    did when the nice-19 recorder, resumed, had not closed its bag within the 4 s grace (seen in
    the suite; reproduced this way, 1 run of 1): the supervisor now gives the recorder's threads
    its own nice level back with the SIGTERM (where it may: root or CAP_SYS_NICE)."""
    from test.test_unnice import _may_lower_nice

    run = start_run('nominal', 'bs', '--duration', '4',
                    # (the stall limit above the stepping: on a loaded machine the 10 s of the run
                    # took longer than its default 10 s, which then named the stopped recorder first)
                    env_extra={'UWV_ACK_TIMEOUT': '0.5', 'UWV_DRAIN_TIMEOUT': '1', 'UWV_AFTER_RUN': '2',
                               'UWV_STALL_LIMIT': '60'})
    run.wait_running()
    time.sleep(0.3)
    os.kill(run.pids()['uwv_recorder'], signal.SIGSTOP)
    t0 = time.monotonic()
    with busy_cores(2 * _may_lower_nice()):
        rc = run.wait(timeout=120)
    assert rc == 1, run.stderr
    assert time.monotonic() - t0 < 30.0  # 1.5 s of stepping, 1 s of drain, 2 s, the grace
    assert 'FAILED: uwv_recorder did not finish within 2 s after the run ended' in run.stderr, run.stderr
    last = run.stderr.strip().splitlines()[-1]
    assert last.startswith('run_scenario: FAILED: bag does not match the publishers: '), run.stderr
    got = re.search(r'/uwv/odom: (\d+) of 400 messages in the bag \(published by uwv_estimator\)', last)
    assert got and 0 < int(got.group(1)) < 400, last
    assert run.exit_codes()['uwv_recorder'] == '143'  # it acted on its SIGTERM
    # closed, indexed, readable; its steps (from the simulator's topics) and the odometry the
    # recorder got before it stopped may differ by the step in flight
    assert abs(read_bag(run.bag).t.size - int(got.group(1))) <= 1
    sim = (run.logs / 'uwv_sim.log').read_text()
    assert 'not every sample acknowledged after 0.5 s' in sim and 'every node drained after 1 s' in sim, sim


@pytest.mark.alone  # realtime: paced by the wall clock
def test_a_failsafe_is_named_last_even_when_the_stalled_node_is_also_late(start_run):
    """The controller stopped (SIGSTOP) in realtime to the end: the failsafe stops the
    thrusters, the simulator leaves (exit 6), the controller never finishes, and the supervisor
    stops it after UWV_AFTER_RUN. The cause, the failsafe, is the last line, as at a normal end
    (once in CI a controller stopped for 1.5 s was also late: its shared-memory port overflowed,
    and the last line named only the late node)."""
    run = start_run('nominal', 'bs', '--duration', '4', '--realtime',
                    env_extra={'UWV_ACK_TIMEOUT': '0.5', 'UWV_DRAIN_TIMEOUT': '1', 'UWV_AFTER_RUN': '2'})
    run.wait_running()
    time.sleep(0.5)
    os.kill(run.pids()['uwv_controller'], signal.SIGSTOP)
    rc = run.wait(timeout=120)
    assert rc == 1, run.stderr
    assert 'FAILED: uwv_controller did not finish within 2 s after the run ended' in run.stderr, run.stderr
    last = run.stderr.strip().splitlines()[-1]
    assert last.startswith('run_scenario: FAILED: uwv_sim: failsafe: the thrusters were stopped for '), run.stderr
    assert run.exit_codes()['uwv_sim'] == '6' and run.exit_codes()['uwv_controller'] == '143'  # resumed to stop


@pytest.mark.parametrize('name, value', [('UWV_AFTER_RUN', '0'), ('UWV_ACK_TIMEOUT', 'abc'),
                                         ('UWV_DRAIN_TIMEOUT', '-1'), ('UWV_STALL_LIMIT', 'nan'),
                                         ('UWV_START_LIMIT', '0')])
def test_bad_end_limits_stop_the_start_naming_them(ros_env, tmp_path, name, value):
    out = subprocess.run(['bash', str(SCRIPT), '--duration', '1', '--bag', str(tmp_path / 'bag')],
                         env=dict(ros_env, **{name: value}), capture_output=True, text=True, timeout=60,
                         stdin=subprocess.DEVNULL)
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip().splitlines()[-1].endswith(f'{name}: expected a number of seconds > 0, got {value!r}')
    assert not (tmp_path / 'bag.logs' / 'pids').exists()


def test_a_domain_lock_folder_that_cannot_be_written_is_one_line(ros_env, tmp_path):
    """No ROS_DOMAIN_ID, so the run reserves one, in a UWV_LOCK_DIR that is not there: one line
    naming the folder, exit 2, nothing started (test/test_domain_lock.py has the other cases)."""
    env = {k: v for k, v in ros_env.items() if k != 'ROS_DOMAIN_ID'}
    env['UWV_LOCK_DIR'] = str(tmp_path / 'no locks here')
    out = subprocess.run(['bash', str(SCRIPT), '--duration', '1', '--bag', str(tmp_path / 'bag')], env=env,
                         capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert out.returncode == 2, out.stderr
    last = out.stderr.strip().splitlines()[-1]
    assert re.fullmatch(rf'run_scenario: cannot make the ROS domain lock file {re.escape(str(tmp_path))}/no locks '
                        r'here/uwv-ros-domain-1\d\d\.lock \(No such file or directory\): UWV_LOCK_DIR must be a '
                        'folder this user can write to', last), out.stderr
    assert 'Traceback' not in out.stderr and not (tmp_path / 'bag.logs' / 'pids').exists()


@pytest.mark.alone  # the recorder (nice 10) catches up on 3 s of samples, or the run names what it lacks
def test_recorder_stalled_for_seconds_never_gives_a_silent_short_bag(start_run):
    """A recorder stopped for 3 s: with Fast DDS's default writer history (400 samples, 0.1 s
    of blocking) every publisher failed with 'cannot publish data'. With the run profile's
    20,000 samples the publishers go on; but 3 s of samples overflow the recorder's
    shared-memory port (512 descriptors), after which Fast DDS may stop delivering some
    writers' samples to it; the recorder then waits for them until the supervisor stops it,
    25 s after the run, and closes its bag. (The end limits are shorter here, acknowledgements
    3 s, drain 5 s, after the run 10 s: either outcome is a pass, and the overflow waited them
    all, 45 s of the test's 56.) Either way the run must not pass with a short
    bag: exit 0 with every message, or exit 1 naming what the bag lacks (last)."""
    run = start_run('nominal', 'bs', '--duration', '20',
                    env_extra={'UWV_ACK_TIMEOUT': '3', 'UWV_DRAIN_TIMEOUT': '5', 'UWV_AFTER_RUN': '10'})
    run.wait_running()
    time.sleep(0.5)
    recorder = run.pids()['uwv_recorder']
    os.kill(recorder, signal.SIGSTOP)
    try:
        time.sleep(3.0)
    finally:
        os.kill(recorder, signal.SIGCONT)
    rc = run.wait(timeout=120)
    assert 'cannot publish data' not in run.stderr
    bag = read_bag(run.bag)
    if rc == 0:
        assert bag.t.size == 2000 and not bag.incomplete
    else:
        assert rc == 1, run.stderr
        assert 'bag does not match the publishers' in run.stderr.strip().splitlines()[-1]


@pytest.mark.alone  # a busy process per core: beside another test, both would be starved
def test_a_run_beside_work_that_holds_every_core_completes_with_its_bag(start_run):
    """Other work holding every core (a busy process per core, at nice 0, from before the start
    to the end): a 20 s run (longer than the 10 s stall limit) completes, exit 0, its bag complete. Before session 20 it
    failed in two ways. The recorder at nice 19 got about 1.5 % of a core: the nodes waited
    17-25 s at the start for its readers, and its bag came out short. And a recorder behind the
    loop was taken for a stalled one, 'uwv_recorder has not run its loop for 10.0 s (... a dead
    loop?)' (at nice 10 too: 2 runs of 2): its beat timer waited behind the backlog in the
    executor's queue. The recorder now runs at nice 10, and every input's callback pulses the
    heartbeat (uwv_ros.heartbeat.Heartbeat.pulse)."""
    with busy_cores(os.cpu_count() or 2):
        run = start_run('nominal', 'anlpd', '--duration', '20')
        rc = run.wait(timeout=240)
    assert rc == 0, run.stderr
    assert 'has not run its loop for' not in run.stderr, run.stderr
    ready = float(re.search(r'all nodes ready after ([\d.]+) s', (run.logs / 'uwv_sim.log').read_text()).group(1))
    assert ready < 10.0, ready  # 2-3 s measured at nice 10; 17-25 s at 19
    bag = read_bag(run.bag)
    assert bag.t.size == 2000 and not bag.incomplete


def test_a_second_run_on_a_bag_still_starting_is_refused_and_the_first_keeps_its_logs(start_run):
    """Before the claim, a second run given the same --bag while the first was starting (its
    recorder had not yet made the bag) passed the 'exists already' check, and the two wrote
    their pids, exit codes and supervisor logs into one folder."""
    a = start_run('nominal', 'bs', '--duration', '3', bag='same')
    lock = a.logs / 'run.lock'
    end = time.monotonic() + 60
    while not (lock.exists() and lock.read_text().strip()):  # a has claimed the folder: it is starting
        assert time.monotonic() < end and a.proc.poll() is None, 'the first run never claimed its bag'
        time.sleep(0.01)
    b = start_run('nominal', 'bs', '--duration', '3', bag='same')
    rc_b = b.wait(timeout=60)
    assert rc_b == 2, b.stderr
    last = b.stderr.strip().splitlines()[-1]
    assert (f'--bag: {a.bag} is in use by another run (supervisor pid ' in last
            or f'{a.bag} exists already' in last), b.stderr
    assert a.wait() == 0, a.stderr
    assert read_bag(a.bag).t.size == 300
    log = (a.logs / 'supervisor.log').read_text()
    assert log.count('DDS partition') == 1 and 'in use by another run' not in log, log


def test_runs_started_at_once_with_the_default_name_get_a_bag_each(ros_env):
    """A seed sweep from the shell: three runs at once, no --bag. The default name has a
    resolution of one second, so runs started together got the same one, and two of three
    failed on 'exists already' (measured before the claim); now they get _2, _3."""
    import shutil

    procs = [subprocess.Popen(['bash', str(SCRIPT), 'nominal', 'abs', '--seed', str(seed), '--duration', '0.5'],
                              env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              stdin=subprocess.DEVNULL) for seed in (1, 2, 3)]
    outs = [p.communicate(timeout=180) for p in procs]
    bags = []
    for _out, err in outs:
        m = re.search(r', bag (.+)\n', err)  # (a path may have spaces)
        if m:
            bags.append(Path(m.group(1)))
    try:
        for p, (_out, err) in zip(procs, outs):
            assert p.returncode == 0, err
        assert len(set(bags)) == 3 and all(b.parent == ROOT / 'bags' for b in bags), bags
        for bag in bags:
            assert read_bag(bag).t.size == 50
            assert json.loads((Path(f'{bag}.logs') / 'run.json').read_text())['bag'] == str(bag)
    finally:
        for bag in bags:
            shutil.rmtree(bag, ignore_errors=True)
            shutil.rmtree(f'{bag}.logs', ignore_errors=True)
