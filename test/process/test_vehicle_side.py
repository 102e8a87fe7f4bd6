"""The vehicle-side nodes without the simulator: what pointing them at a vehicle means.

The estimator (realtime), the trajectory, observer, controller and allocator and the recorder
run from their console scripts, as a user starts them on a vehicle, against a stand-in for the
vehicle's drivers (``standin_driver.py``: plain rclpy, the standard message types, a wall-clock
timer, the sensors on the sensor-data QoS many drivers use). No uwv-sim, no run supervisor.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import signal
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from test.process.conftest import MOUNTED_PARAMS, ROOT, alive, run_standin_driver, standin_driver
from uwv_ros.dds import DEFAULT_PROFILE
from uwv_sim.scenarios import load_case
from uwv_wire.codec import wire as cdr

pytestmark = pytest.mark.process
# the tests that run the loop on a 100 Hz wall clock measure it (delays, silences, counts of
# commands), so each has the machine to itself (scripts/test.sh runs them one after another)
ALONE = pytest.mark.alone

VEHICLE_SIDE = ('uwv-estimator', 'uwv-trajectory', 'uwv-observer', 'uwv-controller', 'uwv-allocator', 'uwv-recorder')
STEPS = 300  # 3 s at 100 Hz
GAP = (120, 180)  # the drivers' sensors silent for these ticks (0.6 s), /clock going on
TIMEOUT_STEPS = 10  # the estimator's sensor_timeout (0.1 s) in control periods
T0 = 1_765_800_000  # [s] the drivers' clock at tick 0: a wall clock, not the simulator's 0
PERIOD = 10_000_000  # [ns]
# No command held back by discovery: with Fast DDS's default 3 s announcement period a node
# could see a writer that did not yet send to it, and the first ~3 s of commands came at once,
# 2.9 s late (uwv_ros.dds); the nodes' profile announces every 0.25 s.
MAX_DELAY_MS = 1000.0
F_MIN, F_MAX = -39.9, 51.5  # params/vehicle.yaml
# the nodes whose endpoints are all matched without a simulator (the recorder also reads the
# ground truth, which nobody publishes here)
LOOP = ('uwv_estimator', 'uwv_trajectory', 'uwv_observer', 'uwv_controller', 'uwv_allocator')


def _cmd(exe: str, *extra: str) -> list[str]:
    args = [str(Path(sys.executable).parent / exe), '--ros-args']
    for name in ('vehicle.yaml', 'sensors.yaml', 'gains.yaml', 'nominal.yaml'):
        args += ['--params-file', str(ROOT / 'params' / name)]
    return args + ['-p', 'use_sim_time:=true', '-p', 'controller:=abs', *extra]


def _run(ros_env, tmp_path: Path, driver_qos: str, sensor_qos: str, gap: tuple[int, int] = (0, 0),
         wall: bool = False, driver_args: tuple[str, ...] = ()) -> tuple[dict, Path, dict[str, int]]:
    bag = tmp_path / 'bag'
    own = {'uwv-estimator': ('-p', 'mode:=realtime', '-p', f'sensor_qos:={sensor_qos}', '-p', 'prior:=none'),
           'uwv-trajectory': ('-p', 'time_origin:=first'),
           'uwv-recorder': ('-p', f'output:={bag}', '-p', f'sensor_qos:={sensor_qos}')}
    procs: dict[str, subprocess.Popen] = {}
    hears = sensor_qos == 'best_effort' or driver_qos == 'reliable'  # else the estimator's readers never match
    logs = {exe: open(tmp_path / f'{exe}.log', 'w') for exe in VEHICLE_SIDE}
    try:
        for exe in VEHICLE_SIDE:
            extra = (*own.get(exe, ()), *(('-p', 'use_sim_time:=false') if wall else ()))
            procs[exe] = subprocess.Popen(_cmd(exe, *extra), env=ros_env, stdout=logs[exe],
                                          stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        out = tmp_path / 'driver.json'
        # the drivers' bridge exports the nodes' Fast DDS profile, as docs/vehicle.md says
        # (the nodes use it by themselves)
        run_standin_driver(ros_env, out, '--steps', str(STEPS), '--qos', driver_qos, '--gap', f'{gap[0]}-{gap[1]}',
                           '--wait-for', ','.join(n for n in LOOP if n != 'uwv_estimator' or hears),
                           *(('--wall',) if wall else ('--t0', str(T0))), *driver_args)
        result = json.loads(out.read_text())
        for exe, p in procs.items():  # Ctrl-C, as a user ends a run on the vehicle
            assert p.poll() is None, f'{exe} ended on its own: {(tmp_path / f"{exe}.log").read_text()[-2000:]}'
            p.send_signal(signal.SIGINT)
        codes = {exe: p.wait(timeout=30) for exe, p in procs.items()}
        return result, bag, codes
    finally:
        for p in procs.values():
            if alive(p.pid) and p.poll() is None:
                p.kill()
                p.wait(timeout=10)
        for fh in logs.values():
            fh.close()


@ALONE
def test_the_vehicle_side_runs_on_a_vehicles_drivers_and_records_the_run(ros_env, tmp_path):
    """A command for every tick while the sensors speak, none while they are silent (the
    odometry stops after sensor_timeout, so the drivers' failsafe can stop the thrusters),
    commands again when they are back; Ctrl-C ends every node and leaves a closed bag. One
    pressure reading 3 m off (tick 60, a glitch of the link) is left out by the depth gate, said
    in the estimator's log, and the state's depth stays at the drivers' 0.10 m."""
    result, bag, codes = _run(ros_env, tmp_path, driver_qos='best_effort', sensor_qos='best_effort', gap=GAP,
                              driver_args=('--depth-spike', '60:3.0'))
    ticks = result['ticks']
    assert len(ticks) == STEPS
    cmds = result['commands']
    stamps = [c['stamp_ns'] for c in cmds]
    assert set(stamps) <= set(ticks) and stamps == sorted(set(stamps))  # each for a tick, in order
    k_of = [(s - T0 * 10**9) // PERIOD for s in stamps]
    speaking = [k for k in range(1, STEPS + 1) if not GAP[0] <= k < GAP[1] + 2]
    got = set(k_of)
    assert sum(k in got for k in speaking) >= 0.95 * len(speaking), f'{len(got)} commands for {STEPS} ticks'
    # silent: the last depth reading is that of tick GAP[0] - 2 (every second tick), sampled a
    # period before; the odometry stops once it is older than the timeout
    last_depth_sample = GAP[0] - 3
    silent = [k for k in k_of if last_depth_sample + TIMEOUT_STEPS + 1 <= k < GAP[1]]
    assert silent == [], f'commands while the sensors were silent: ticks {silent}'
    assert any(GAP[1] <= k < GAP[1] + 5 for k in k_of), 'no command soon after the sensors came back'
    delays = np.array([c['delay_ms'] for c in cmds])
    assert np.median(delays) < 20.0, f'median sensors -> command {np.median(delays):.1f} ms'
    assert delays.max() < MAX_DELAY_MS, f'a command {delays.max():.0f} ms late (one-sided discovery?)'
    efforts = np.array([c['effort'] for c in cmds])
    assert efforts.shape[1] == 6 and np.all(np.isfinite(efforts))
    assert np.all(efforts >= F_MIN - 1e-9) and np.all(efforts <= F_MAX + 1e-9)
    assert cmds[0]['names'] == ['H1', 'H2', 'H3', 'V1', 'V2', 'V3']
    log = (tmp_path / 'uwv-estimator.log').read_text()
    assert log.count('odometry stopped: no depth reading for') == 1 and log.count('odometry resumed') == 1, log
    assert re.search(r'/uwv/sensors/depth: a reading \+3\.000 m from the predicted depth \(\d+ sigma\) left out '
                     r'\(1 so far\): a glitch of the sensor or its link\? \(estimator\.depth_gate 10\)', log), log
    # every node stopped by the signal, and the recorder closed a bag of the run
    assert set(codes.values()) <= {0, 130}, codes
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        refs = [cdr.reference(raw) for c, _t, raw in reader.messages() if c.topic == '/uwv/reference']
        odom_z = [cdr.odometry(raw)[1][2] for c, _t, raw in reader.messages() if c.topic == '/uwv/odom']
        bag_cmds = []
        for c, _t, raw in reader.messages([c for c in reader.connections if c.topic == '/uwv/thrusters/cmd']):
            st = reader.deserialize(raw, c.msgtype).header.stamp
            bag_cmds.append(st.sec * 1_000_000_000 + st.nanosec)
    # the trajectory starts at the drivers' first /clock (time_origin:=first), not at their t = 0
    trajectory = load_case('nominal', 'abs').scenario.trajectory
    first_ns = refs[0][0]
    assert first_ns == ticks[0]
    for ns, p, _v, _a in (refs[0], refs[len(refs) // 2], refs[-1]):
        np.testing.assert_allclose(p, trajectory.at((ns - first_ns) * 1e-9)[0], atol=1e-12)
    assert refs[-1][1][2] != refs[0][1][2]  # the depth reference moves over the 3 s
    n_sensed = STEPS - (GAP[1] - GAP[0])
    assert counts['/uwv/sensors/imu'] >= 0.95 * n_sensed
    # a command for every odometry but the steps the controller names (the realtime guard: in
    # CI, 2026-12-16, odometry 244 against 243 commands heard, in a slow hour); the driver heard
    # each one the bag has, but those after it stopped listening (0.5 s after its last tick)
    ctl_log = (tmp_path / 'uwv-controller.log').read_text()
    before_ref, stale = _skipped_steps(ctl_log)
    assert counts['/uwv/odom'] - before_ref - stale == counts['/uwv/thrusters/cmd'], ctl_log
    late = sorted(set(bag_cmds) - set(stamps))
    assert set(stamps) <= set(bag_cmds) and all(s >= ticks[-1] - 2 * PERIOD for s in late), (late, ticks[-1])
    assert counts.get('/uwv/ground_truth/odom', 0) == 0  # no simulator: no ground truth
    assert odom_z and max(abs(z - 0.10) for z in odom_z[20:]) < 0.005  # (the spike left out: 3 m otherwise)


@ALONE
def test_the_vehicle_side_on_the_wall_clock_with_no_clock(ros_env, tmp_path):
    """``use_sim_time:=false`` and no /clock: the drivers stamp each reading with the ROS time
    it was taken at, on no grid; the IMU reading is the control tick, and the trajectory
    publishes each step's reference ahead on a wall timer, so every step has its own."""
    result, bag, codes = _run(ros_env, tmp_path, driver_qos='best_effort', sensor_qos='best_effort', wall=True)
    cmds = result['commands']
    stamps = [c['stamp_ns'] for c in cmds]
    assert stamps == sorted(set(stamps)) and all(s % PERIOD == 0 for s in stamps)
    # two readings of a jittery driver can fall in one period (one step for both): >= 90 %
    assert len(cmds) >= 0.9 * STEPS, f'{len(cmds)} commands for {STEPS} IMU readings'
    delays = np.array([c['delay_ms'] for c in cmds if c['delay_ms'] is not None])
    assert len(delays) >= 0.9 * len(cmds) and np.median(delays) < 20.0, np.median(delays)
    assert delays.max() < MAX_DELAY_MS, f'a command {delays.max():.0f} ms late (one-sided discovery?)'
    assert set(codes.values()) <= {0, 130}, codes
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        by = {'/uwv/odom': [], '/uwv/reference': [], '/uwv/observer/gains': []}
        for c, t, raw in reader.messages():
            if c.topic in by:
                by[c.topic].append((t, raw))
    odom = [cdr.odometry(raw)[0] for _t, raw in by['/uwv/odom']]
    refs = {r[0]: r for r in (cdr.reference(raw) for _t, raw in by['/uwv/reference'])}
    assert set(odom) <= set(refs), 'a step without its own reference'
    trajectory = load_case('nominal', 'abs').scenario.trajectory
    first_ns = int(re.search(r'the trajectory starts at (\d+) ns', (tmp_path / 'uwv-trajectory.log').read_text())[1])
    assert first_ns <= min(refs)
    for ns in (odom[0], odom[len(odom) // 2], odom[-1]):
        np.testing.assert_allclose(refs[ns][1], trajectory.at((ns - first_ns) * 1e-9)[0], atol=1e-12)
    # the unstamped gains are logged at the time they were received: within the run, in order
    log_times = [t for t, _raw in by['/uwv/observer/gains']]
    assert len(log_times) == len(odom) and log_times == sorted(log_times)
    assert odom[0] - 10**9 < log_times[0] and log_times[-1] < odom[-1] + 10**9


@ALONE
def test_a_reliable_estimator_does_not_hear_best_effort_drivers(ros_env, tmp_path):
    """Why ``sensor_qos`` exists: DDS matches no reliable reader with a best-effort writer, so
    with the default the estimator hears nothing of such drivers. The /clock alone does not make
    it publish a state: with ``prior:=none`` (as on a vehicle) not one, so no command goes out,
    and its log says why once the start-up grace has passed."""
    result, _bag, codes = _run(ros_env, tmp_path, driver_qos='best_effort', sensor_qos='reliable')
    assert result['commands'] == []  # (with prior:=scenario: the grace's 10 steps, on the prior)
    assert 'odometry stopped: no IMU reading in the' in (tmp_path / 'uwv-estimator.log').read_text()
    assert set(codes.values()) <= {0, 130}, codes


@pytest.mark.parametrize('exe, args, text', [
    ('uwv-estimator', ('-p', 'sensor_qos:=best_effort'), 'sensor_qos: best_effort needs mode:=realtime'),
    ('uwv-estimator', ('-p', 'mode:=realtime', '-p', 'sensor_qos:=fast'), 'sensor_qos: expected reliable or'),
    ('uwv-estimator', ('-p', 'mode:=realtime', '-p', 'sensor_timeout:=0.0'), 'sensor_timeout: expected a number'),
    ('uwv-estimator', ('-p', 'mode:=realtime', '-p', 'sensor_timeout:=0.045'), 'between two depth readings'),
    ('uwv-recorder', ('-p', 'output:={bag}', '-p', 'sensor_qos:=fast'), 'sensor_qos: expected'),
    ('uwv-trajectory', ('-p', 'time_origin:=later'), 'time_origin: expected zero or first'),
    ('uwv-trajectory', ('-p', 'use_sim_time:=false'), 'time_origin: zero needs the simulator'),
    ('uwv-trajectory', ('-p', 'time_origin:=first', '-p', 'start:=later'), 'start: expected now, connected or trigger'),
    ('uwv-trajectory', ('-p', 'start:=trigger'), 'start: trigger needs time_origin:=first'),
    ('uwv-estimator', ('-p', 'mode:=realtime', '-p', 'start:=trigger'), "expected now or connected, got 'trigger'"),
    ('uwv-trajectory', ('-p', 'start:=connected'), 'start: connected needs time_origin:=first'),
    ('uwv-trajectory', ('-p', 'time_origin:=first', '-p', 'origin_pose:=here'), 'origin_pose: expected scenario or'),
    ('uwv-trajectory', ('-p', 'origin_pose:=odometry'), 'origin_pose: odometry needs time_origin:=first'),
    ('uwv-estimator', ('-p', 'start:=connected'), 'start: connected needs mode:=realtime'),
    ('uwv-estimator', ('-p', 'mode:=realtime', '-p', 'start:=soon'), 'start: expected now or connected'),
    ('uwv-estimator', ('-p', 'mode:=realtime', '-p', 'prior:=zero'), 'prior: expected scenario or none'),
    ('uwv-estimator', ('-p', 'prior:=none'), 'prior: none needs mode:=realtime'),
    ('uwv-allocator', ('-p', 'writer_depth:=-1'), 'writer_depth: expected 0 (keep every sample) or a depth'),
    ('uwv-controller', ('-p', 'writer_depth:=50000'), 'writer_depth: expected 0'),
    ('uwv-controller', ('-p', 'disturbance_timeout:=0.0'), 'disturbance_timeout: expected a number of seconds > 0'),
    ('uwv-controller', ('-p', 'disturbance_timeout:=.inf'), 'disturbance_timeout: expected a number of seconds > 0'),
    ('uwv-controller', ('-p', 'reference_timeout:=-1.0'), 'reference_timeout: expected a number of seconds > 0'),
    ('uwv-observer', ('-p', 'command_timeout:=0.0'), 'command_timeout: expected a number of seconds > 0'),
    ('uwv-estimator', ('-p', 'sensor_timeout:=-0.1'), 'sensor_timeout: expected a number of seconds > 0, got -0.1'),
])
def test_the_vehicle_parameters_are_checked_at_start(ros_env, tmp_path, exe, args, text):
    """One line naming the parameter, exit 2, and nothing written (the recorder creates no bag)."""
    bag = tmp_path / 'bag'
    out = subprocess.run(_cmd(exe, *(a.format(bag=bag) for a in args)), env=ros_env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 2 and text in out.stderr + out.stdout, out.stderr + out.stdout
    assert not bag.exists()


# -- scripts/run_vehicle.sh: the same nodes under their supervisor --------------------------------

VEHICLE_SCRIPT = ROOT / 'scripts' / 'run_vehicle.sh'


def _pids(bag: Path) -> dict[str, int]:
    logs = Path(f'{bag}.logs') / 'pids'
    return {n: int(p) for n, p in (ln.split() for ln in logs.read_text().splitlines())} if logs.exists() else {}


def _wait_for_text(path: Path, text: str, proc: subprocess.Popen, timeout: float) -> str:
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        out = path.read_text()
        if text in out:
            return out
        time.sleep(0.1)
    out = path.read_text()  # (what the script wrote as it exited, too)
    if text in out:
        return out
    if proc.poll() is not None:
        raise AssertionError(f'no {text!r}: the script exited ({proc.returncode}): {path.read_text()}')
    raise AssertionError(f'no {text!r} in {timeout:g} s: {path.read_text()}')


_driver = standin_driver


def _start_vehicle(ros_env, tmp_path: Path, *args: str, stdin=subprocess.DEVNULL,
                   controller: str = 'abs') -> tuple[subprocess.Popen, Path, Path]:
    bag, err = tmp_path / 'bag', tmp_path / 'run_vehicle.err'
    with open(err, 'w') as fh, open(tmp_path / 'run_vehicle.out', 'w') as out:
        proc = subprocess.Popen(['bash', str(VEHICLE_SCRIPT), controller, '--bag', str(bag), *args], env=ros_env,
                                stdin=stdin, stdout=out, stderr=fh, text=True)
    return proc, bag, err


def _stop(proc: subprocess.Popen, bag: Path, *others: subprocess.Popen | None) -> None:
    """Kill the script, the nodes it started (by the PIDs it wrote) and ``others`` (the test's
    own drivers), whatever is still running."""
    for p in (proc, *others):
        if p is not None and p.poll() is None:
            p.kill()
            p.wait(timeout=10)
    for pid in _pids(bag).values():
        if alive(pid):
            os.kill(pid, signal.SIGKILL)


@ALONE
@pytest.mark.parametrize('drivers, composed', [('after', False), ('before', False), ('after', True)])
def test_run_vehicle_runs_the_loop_on_the_drivers_until_ctrl_c(ros_env, tmp_path, drivers, composed):
    """The script starts the six nodes, says when the loop is connected, and on Ctrl-C stops
    the loop before the recorder: exit 0, a closed bag holding every message the nodes
    published once the recorder was matched, every node gone. The drivers start once the loop
    is connected (``after``), or run already when the script starts (``before``, as on a
    vehicle: the loop then runs from the first moment it can, and what went out before the
    recorder was matched is allowed for). ``composed``: the five nodes of the loop in one
    process (``--composed``), the recorder in its own; the same guarantees."""
    out = tmp_path / 'driver.json'
    early = None
    if drivers == 'before':  # sensors from the start, STEPS of them counted once the loop is connected
        early = _driver(ros_env, out, '--wall', '--steps', str(STEPS), '--start-now', '--wait-for', ','.join(LOOP))
        time.sleep(0.5)
    # composed also swaps the observer: the example plugin, on PYTHONPATH, as on a vehicle;
    # ``before`` gives the drivers' failsafe time to the observer
    extra = ('--composed', '--observer', 'linear_eso:LinearEso') if composed else ()
    if drivers == 'before':
        extra += ('--command-timeout', '0.3')
    vehicle_env = dict(ros_env, PYTHONPATH=str(ROOT / 'examples')) if composed else ros_env
    if drivers == 'before':  # and the nodes started as fresh executables, not forked (the default)
        vehicle_env = dict(vehicle_env, UWV_START='exec')
    proc, bag, err = _start_vehicle(vehicle_env, tmp_path, *extra)
    try:
        if early is None:
            run_standin_driver(ros_env, out, '--wall', '--steps', str(STEPS), '--wait-for', ','.join(LOOP))
        else:
            assert early.wait(timeout=150) == 0, early.stderr.read()
        result = json.loads(out.read_text())
        cmds = result['commands']
        assert len(cmds) >= 0.9 * STEPS, f'{len(cmds)} commands'
        assert drivers == 'after' or result['ticks_before_ready'] > 50  # the sensors ran before the loop
        assert proc.poll() is None, err.read_text()
        if drivers == 'before':
            # the argv the observer was started with: the supervisor's record of each process's
            # command (a forked node's /proc cmdline is the supervisor's), here of fresh
            # executables, so the record must be what /proc shows
            commands = dict(ln.split(' ', 1) for ln in (Path(f'{bag}.logs') / 'commands').read_text().splitlines())
            assert set(commands) == set(_pids(bag)), commands
            observer = shlex.split(commands['uwv_observer'])
            assert observer[0].endswith('uwv-observer') and 'command_timeout:=0.3' in observer, observer
            cmdline = Path(f'/proc/{_pids(bag)["uwv_observer"]}/cmdline').read_bytes().decode().split('\0')[:-1]
            assert cmdline[1:] == observer, (cmdline, observer)  # [0]: the python of the console script
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 0, err.read_text()
        text = err.read_text()
        assert 'connected after' in text and 'stopped; bag' in text, text
        from uwv_bringup.launch import bag_counts

        counts = bag_counts(bag)
        assert counts['/uwv/thrusters/cmd'] >= 0.9 * STEPS
        if drivers == 'after':  # the driver heard every command, and the bag has them
            assert counts['/uwv/thrusters/cmd'] >= len(cmds)
        # the estimator and the trajectory (start:=connected) began once the loop was connected:
        # no node published anything before its readers were matched, so the bag has the run
        # from its first step, whenever the drivers started; the first reference is the trajectory's t = 0
        assert set(_pids(bag)) == ({'uwv_composed', 'uwv_recorder'} if composed else {*LOOP, 'uwv_recorder'})
        run_json = json.loads((Path(f'{bag}.logs') / 'run.json').read_text())
        assert run_json['observer'] == ('linear_eso:LinearEso' if composed else 'agsta_eso')
        assert run_json['command_timeout_s'] == (0.3 if drivers == 'before' else None)
        for name in ('uwv_estimator', 'uwv_trajectory', 'uwv_observer', 'uwv_controller', 'uwv_allocator'):
            log = (Path(f'{bag}.logs') / f'{"uwv_composed" if composed else name}.log').read_text()
            assert 'published before every reader' not in log, log
            assert f'{name}: published {{' in log, log  # its own count, which the bag check read
        # a command for every odometry, but the steps the controller names as skipped: those the
        # estimator began before the trajectory (they start on the same announcement, and may
        # hear it a period apart), and those of the realtime guard against a stale estimate (the
        # observer late at the start, in a slow hour). Seen three times in session 14's runs, in
        # the slowest hour on record: odometry 300 against commands 299, 301 against 299 (1 + 1
        # named) and 301 against 295 (6 named); at most the 100 ms of odometry the controller
        # keeps before the first reference (11 steps), and a few more
        # CI, 2026-12-16: one stall of the observer (a 110 ms old estimate) cost 18 named steps:
        # the guard acting as it should, so its steps are bounded by the run's 90 % of commands
        ctl_log = (Path(f'{bag}.logs') / f'{"uwv_composed" if composed else "uwv_controller"}.log').read_text()
        before_ref, stale = _skipped_steps(ctl_log)
        assert before_ref <= 15 and stale <= 0.1 * STEPS, ctl_log
        assert counts['/uwv/odom'] - before_ref - stale == counts['/uwv/thrusters/cmd'], ctl_log
        from rosbags.highlevel import AnyReader

        with AnyReader([bag]) as reader:
            first = next(cdr.reference(raw) for c, _t, raw in reader.messages() if c.topic == '/uwv/reference')
            # the state and the reference as rosbags deserialises them (not our parser)
            z, z_ref = {}, {}
            wanted = [c for c in reader.connections if c.topic in ('/uwv/odom', '/uwv/reference')]
            for c, _t, raw in reader.messages(wanted):
                msg = reader.deserialize(raw, c.msgtype)
                ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
                if c.topic == '/uwv/odom':
                    z[ns] = msg.pose.pose.position.z
                else:
                    z_ref[ns] = msg.points[0].transforms[0].translation.z
        np.testing.assert_allclose(first[1], load_case('nominal', 'abs').scenario.trajectory.at(0.0)[0], atol=1e-12)
        # origin_pose:=scenario (the default): the vehicle 0.10 m below its first reference is said
        log = (Path(f'{bag}.logs') / f'{"uwv_composed" if composed else "uwv_trajectory"}.log').read_text()
        assert 'the vehicle is at z = 0.100 m' in log and 'the first commands drive it there' in log, log
        # prior:=none: no state before both sensors are heard, so every state is the drivers'
        # 0.10 m (with the prior, the first two said 0 m, and the controller commanded on that)
        assert all(abs(v - 0.10) < 0.005 for v in z.values()), sorted(z.items())[:3]
        # uwv-analyze on the pool run's bag: the paper's metrics from the estimated state, t = 0
        # at the first reference
        out = subprocess.run([str(Path(sys.executable).parent / 'uwv-analyze'), str(bag), '--json'],
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        row = json.loads(out.stdout)[0]
        both = sorted(set(z) & set(z_ref))
        assert row['state'] == 'estimated' and row['steps'] == len(z) and len(both) >= 0.9 * STEPS
        assert row['observer'] == run_json['observer']  # the bag's own label
        direct = float(np.sqrt(np.mean([(z[k] - z_ref[k]) ** 2 for k in both])))
        assert row['rmse_z_m'] == pytest.approx(direct, rel=1e-12)
        said = (tmp_path / 'run_vehicle.out').read_text()  # the script's own summary at Ctrl-C
        assert f'RMSE_z   {direct:.5f} m' in said and 'state    estimated' in said, said
        assert all(not alive(pid) for pid in _pids(bag).values())
    finally:
        _stop(proc, bag, early)


@ALONE
@pytest.mark.parametrize('composed', [False, True])
def test_run_vehicle_starts_the_trajectory_at_the_vehicles_pose(ros_env, tmp_path, composed):
    """--origin-pose odometry: the drivers' vehicle at 0.10 m, heading 30 deg; every reference of
    the run is the scenario's, shifted by the vehicle's pose when the trajectory started (its
    first reference is that pose), and the ramp that begins at t = 2 s still begins then.
    One process per node, the drivers' IMU is a REP 103 one (FLU body, ENU world: its yaw reads
    60 deg) on /imu/data, and ``--imu-rep103 /imu/data`` runs the bridge uwv-imu-rep103 as a
    process of the run: the estimator takes every reading (no frame or rate check stops it) and
    its heading is the NED 30 deg; the bag's IMU readings are the bridge's (frame base_link_frd,
    the driver's sample stamps, the specific force at rest -g on FRD z); the bridge stops with
    the loop (exit 0, its log beside the nodes').
    Composed, the drivers' IMU is mounted upside down and the pressure port 0.1 m above the CG,
    and a params file says so (sensors.imu.mount_rpy pi 0 0, sensors.depth.position -0.2 0 -0.1):
    the state is of the vehicle level, heading 30 deg, its origin at 0.20 m."""
    out = tmp_path / 'driver.json'
    steps = 400
    rep103 = ('--upside-down',) if composed else ('--rep103', '/imu/data', '--frame', 'base_link')
    bridge = () if composed else ('--imu-rep103', '/imu/data')
    mounted = tmp_path / 'mounted.yaml'
    mounted.write_text(MOUNTED_PARAMS)
    z0 = 0.20 if composed else 0.10  # the origin's depth
    proc, bag, err = _start_vehicle(ros_env, tmp_path, '--origin-pose', 'odometry',
                                    *(('--composed', '--params', str(mounted)) if composed else bridge))
    try:
        run_standin_driver(ros_env, out, '--wall', '--yaw', '30', '--steps', str(steps), '--wait-for',
                           ','.join(LOOP), *rep103)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 0, err.read_text()
        with AnyReader([bag]) as reader:
            refs = [cdr.reference(raw) for c, _t, raw in reader.messages() if c.topic == '/uwv/reference']
            odom = [cdr.odometry(raw) for c, _t, raw in reader.messages() if c.topic == '/uwv/odom']
            imu = [reader.deserialize(raw, c.msgtype) for c, _t, raw in reader.messages()
                   if c.topic == '/uwv/sensors/imu']
        assert len(refs) >= 0.9 * steps
        traj = load_case('nominal', 'abs').scenario.trajectory
        ns0, p0 = refs[0][0], refs[0][1]
        assert p0[2] == pytest.approx(z0, abs=0.002) and np.degrees(p0[5]) == pytest.approx(30.0, abs=0.2), p0
        moved = traj.shifted(p0 - traj.at(0.0)[0])
        for ns, p, v, a in refs:
            q, w, b = moved.at((ns - ns0) * 1e-9)
            np.testing.assert_allclose(p, q, rtol=0, atol=1e-12)
            np.testing.assert_allclose(v, w, rtol=0, atol=1e-12)
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
        assert max(p[2] for _ns, p, _v, _a in refs) > p0[2] + 0.01  # the ramp (from 2 s) is in the run
        log = (Path(f'{bag}.logs') / f'{"uwv_composed" if composed else "uwv_trajectory"}.log').read_text()
        assert f"from the vehicle's pose: z = {z0:.2f}" in log and 'psi = 30.0 deg' in log, log
        assert 'the first commands drive it there' not in log, log
        headings = np.degrees([eta[5] for _ns, eta, _nu in odom])
        assert len(odom) >= 0.9 * steps and np.allclose(headings, 30.0, atol=1e-9), headings[:5]
        assert np.abs([eta[3] for _ns, eta, _nu in odom]).max() < 1e-9  # level (upside down: pi unsaid)
        assert np.mean([eta[2] for _ns, eta, _nu in odom]) == pytest.approx(z0, abs=0.002)
        assert len(imu) >= 0.9 * steps and {m.header.frame_id for m in imu} == {'base_link_frd'}
        # the driver's sample grid, half a period off the nodes' (standin_driver.py): its stamps kept
        assert all(m.header.stamp.nanosec % PERIOD == PERIOD // 2 for m in imu)
        if not composed:  # the bridge's readings: FRD, gravity's specific force on z down
            assert all(m.linear_acceleration.z == -9.81 and m.angular_velocity.z == 0.0 for m in imu)
            codes = dict(ln.split() for ln in (Path(f'{bag}.logs') / 'exit_codes').read_text().splitlines())
            assert codes['uwv_imu_rep103'] == '0', codes
            said = (Path(f'{bag}.logs') / 'uwv_imu_rep103.log').read_text()
            assert "converting /imu/data (frame 'base_link', REP 103" in said and 'readings converted' in said
    finally:
        _stop(proc, bag)


@ALONE
@pytest.mark.parametrize('composed, victim', [(False, 'uwv_controller'), (True, 'uwv_composed'),
                                              (False, 'uwv_imu_rep103')])
def test_run_vehicle_says_what_is_missing_and_stops_when_a_node_dies(ros_env, tmp_path, composed, victim):
    """No drivers: after --ready-timeout it names what the loop waits for, and keeps waiting; a
    node killed (composed: the loop's process; with --imu-rep103, the bridge) then ends the run:
    exit 1 naming it, the other nodes stopped. With the bridge, what is missing is the drivers'
    own IMU topic. Meanwhile a second run_vehicle.sh on the same domain ends at once (exit 2,
    one line naming the first's PID, no bag, nothing started): two loops would both command the
    thrusters."""
    bridge = ('--imu-rep103', '/imu/data') if victim == 'uwv_imu_rep103' else ()
    proc, bag, err = _start_vehicle(ros_env, tmp_path, '--ready-timeout', '1.5', *(('--composed',) if composed else ()),
                                    *bridge)
    try:
        text = _wait_for_text(err, 'not connected after', proc, 60)
        imu = '/imu/data' if bridge else '/uwv/sensors/imu'
        assert f'no publisher of {imu}, /uwv/sensors/depth' in text, text
        assert 'uwv_estimator' in text and 'takes /uwv/thrusters/cmd' in text, text
        assert proc.poll() is None  # it waits on
        if victim == 'uwv_controller':
            second = tmp_path / 'second'
            second.mkdir()
            t0 = time.monotonic()
            other, other_bag, other_err = _start_vehicle(ros_env, second)
            assert other.wait(timeout=60) == 2, other_err.read_text()
            lines = [ln for ln in other_err.read_text().strip().splitlines() if not ln.startswith('uwv:')]
            assert lines == [f'run_vehicle: ROS_DOMAIN_ID={ros_env["ROS_DOMAIN_ID"]}: another run_vehicle.sh (PID '
                             f'{proc.pid}) runs the loop on this domain: two loops would both command the thrusters; '
                             f'stop it first (Ctrl-C in its terminal, or kill -INT {proc.pid})'], lines
            assert time.monotonic() - t0 < 10.0 and not other_bag.exists() and proc.poll() is None
        os.kill(_pids(bag)[victim], signal.SIGKILL)
        assert proc.wait(timeout=30) == 1, err.read_text()
        assert f'FAILED: {victim} died (killed by signal 9)' in err.read_text()
        assert all(not alive(pid) for pid in _pids(bag).values())
    finally:
        _stop(proc, bag)


def test_a_loop_on_another_computer_of_the_domain_is_told_by_its_mark(ros_env, tmp_path):
    """A loop connected on the drivers, and a second run_vehicle.sh on the same domain with a
    lock folder of its own (as on another computer, whose lock file this one cannot see): the
    second's probe hears the first's nodes announce on /uwv/ready with another run's mark, and
    it ends before starting any node of its own (exit 2, naming the first's PID; nothing
    started). The first runs on, commanding, and ends on Ctrl-C with a bag of its own messages
    only (exit 0). (Should the probe miss them, in 0.8 s, the marks are the second line: the
    second stops its nodes on hearing the first's, and the first's bag check names what they
    published in between: then exit 1.)"""
    folders = [tmp_path / 'first', tmp_path / 'second']
    for f in folders:
        (f / 'locks').mkdir(parents=True)
    out = tmp_path / 'driver.json'
    a, bag_a, err_a = _start_vehicle(dict(ros_env, UWV_LOCK_DIR=str(folders[0] / 'locks')), folders[0])
    b = driver = None
    try:
        driver = _driver(ros_env, out, '--wall', '--steps', '700', '--wait-for', ','.join(LOOP))
        _wait_for_text(err_a, 'connected after', a, 60)
        b, bag_b, err_b = _start_vehicle(dict(ros_env, UWV_LOCK_DIR=str(folders[1] / 'locks')), folders[1])
        assert b.wait(timeout=60) == 2, err_b.read_text()
        said = (f'another loop on ROS_DOMAIN_ID={ros_env["ROS_DOMAIN_ID"]}: the nodes of run_vehicle.sh '
                f'(PID {a.pid} on {socket.gethostname()}) announce on /uwv/ready; two loops would both command '
                'the thrusters')
        last_b = err_b.read_text().strip().splitlines()[-1]
        assert last_b.startswith('run_vehicle: FAILED: ' + said), err_b.read_text()
        probed = last_b.endswith('; nothing started')
        if probed:
            assert not _pids(bag_b), _pids(bag_b)  # no node of the second was started
        assert not any(alive(pid) for pid in _pids(bag_b).values())
        assert driver.wait(timeout=60) == 0, driver.stderr.read()
        assert a.poll() is None, err_a.read_text()
        commands = json.loads(out.read_text())['commands']
        assert len(commands) > 500, len(commands)  # (700 ticks: the first loop commanded throughout)
        a.send_signal(signal.SIGINT)
        code = a.wait(timeout=60)
        if probed:
            assert code == 0, err_a.read_text()
        else:
            assert code in (0, 1) and ('from a foreign publisher' in err_a.read_text() or code == 0), err_a.read_text()
    finally:
        _stop(a, bag_a, driver)
        if b is not None:
            _stop(b, bag_b)


@pytest.mark.parametrize('case', ['no_domain', 'bad_option', 'bad_value', 'bad_observer', 'bad_origin', 'bad_timeout',
                                  'bad_imu_topic'])
def test_run_vehicle_bad_starts_end_at_once_naming_the_cause(ros_env, tmp_path, case):
    """A bad start is one line and exit 2, within seconds (a bad value: the node's own error,
    last), and leaves no process behind."""
    env = dict(ros_env)
    args: tuple[str, ...] = ()
    if case == 'no_domain':
        env.pop('ROS_DOMAIN_ID')
        text = 'ROS_DOMAIN_ID: not set'
    elif case == 'bad_option':
        args, text = ('--clock', 'sun'), "--clock: expected wall or drivers, got 'sun'"
    elif case == 'bad_observer':
        args, text = ('--observer', 'kalman'), "observer: unknown observer 'kalman'"
    elif case == 'bad_origin':
        args, text = ('--origin-pose', 'here'), "--origin-pose: expected scenario or odometry, got 'here'"
    elif case == 'bad_timeout':
        args, text = ('--command-timeout', '0'), '--command-timeout: expected a number of seconds > 0'
    elif case == 'bad_imu_topic':
        args, text = ('--imu-rep103', 'imu data'), "--imu-rep103: expected the topic of the drivers' REP 103 IMU"
    else:
        bad = tmp_path / 'bad.yaml'
        bad.write_text('/**:\n  ros__parameters:\n    vehicle:\n      mass: -3.0\n')
        args, text = ('--params', str(bad)), 'vehicle.mass: expected a number > 0, got -3'
    proc, bag, err = _start_vehicle(env, tmp_path, *args)
    try:
        assert proc.wait(timeout=60) == 2, err.read_text()
        lines = err.read_text().strip().splitlines()
        assert text in lines[-1], lines
        assert all(not alive(pid) for pid in _pids(bag).values())
    finally:
        _stop(proc, bag)


def test_the_vehicle_bag_check_allows_only_what_came_before_the_recorder(tmp_path):
    """vehicle_bag_problems: a topic's bag count must lie in [published - early, published]."""
    from uwv_bringup.vehicle import EARLY, vehicle_bag_problems
    from uwv_ros.node import EARLY as NODE_EARLY

    assert EARLY == NODE_EARLY
    from uwv_bringup.vehicle import LOOP as VEHICLE_LOOP
    from uwv_ros.graph import LOOP

    assert VEHICLE_LOOP == LOOP
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'metadata.yaml').write_text(
        'rosbag2_bagfile_information:\n  topics_with_message_count:\n'
        '  - {topic_metadata: {name: /uwv/reference}, message_count: 90}\n'
        '  - {topic_metadata: {name: /uwv/odom}, message_count: 100}\n')
    logs = {'uwv_trajectory': ['uwv_trajectory: published {"/uwv/reference": 100}',
                               f'uwv_trajectory: {EARLY} {{"/uwv/reference": 12}}'],
            'uwv_estimator': ['uwv_estimator: published {"/uwv/odom": 100}']}
    assert vehicle_bag_problems(bag, logs) == []
    logs['uwv_trajectory'][1] = f'uwv_trajectory: {EARLY} {{"/uwv/reference": 5}}'
    assert vehicle_bag_problems(bag, logs) == [
        '/uwv/reference: 90 of 95 messages in the bag (published by uwv_trajectory once its readers were '
        'matched, 100 in all)']
    logs['uwv_estimator'] = ['uwv_estimator: published {"/uwv/odom": 99}']
    assert vehicle_bag_problems(bag, logs)[-1] == ('/uwv/odom: 100 messages in the bag, 99 published by '
                                                   'uwv_estimator: 1 from a foreign publisher')
    logs['uwv_estimator'] = []
    assert vehicle_bag_problems(bag, logs)[-1] == 'no publication counts from uwv_estimator'


def _once_more_if_stalled(run, stalled, tmp_path: Path):
    """``run(tmp_path)``, and once more in ``tmp_path/'again'`` when ``stalled(result)`` names
    (a non-empty text, warned) a stall of the host or of Fast DDS that the test is not about
    (docs/reliability.md, "Not covered"): the result of the last run, for the test's own
    assertions, so that two such runs of two fail."""
    result = run(tmp_path)
    why = stalled(result)
    if why:
        warnings.warn(f'{why}: run again', stacklevel=2)
        again = tmp_path / 'again'
        again.mkdir()
        result = run(again)
    return result


def _late_trajectory_once(ros_env, tmp_path: Path) -> tuple[list[dict], np.ndarray, str, str]:
    """The loop by hand on the stand-in drivers (wall clock), the trajectory started once the
    controller has said it has no reference, half a second later: (the drivers' commands, their
    delays [ms], the controller's log, the observer's log)."""
    wall = ('-p', 'use_sim_time:=false')
    own = {'uwv-estimator': ('-p', 'mode:=realtime', '-p', 'sensor_qos:=best_effort', '-p', 'expect_recorder:=false'),
           'uwv-trajectory': ('-p', 'time_origin:=first', '-p', 'expect_recorder:=false')}
    procs: dict[str, subprocess.Popen] = {}
    logs = {exe: open(tmp_path / f'{exe}.log', 'w') for exe in VEHICLE_SIDE}
    out = tmp_path / 'driver.json'
    driver = None
    try:
        for exe in ('uwv-estimator', 'uwv-observer', 'uwv-controller', 'uwv-allocator'):
            procs[exe] = subprocess.Popen(_cmd(exe, *own.get(exe, ('-p', 'expect_recorder:=false')), *wall),
                                          env=ros_env, stdout=logs[exe], stderr=subprocess.STDOUT,
                                          stdin=subprocess.DEVNULL)
        driver = _driver(ros_env, out, '--steps', '3000', '--after-commands', '150', '--wall',
                         '--wait-for', 'uwv_estimator,uwv_observer')
        # the loop runs with nothing to track (the controller says so at its first skip), for
        # half a second more, then the trajectory starts
        ctrl_log = tmp_path / 'uwv-controller.log'
        end = time.monotonic() + 60
        while 'no reference yet' not in ctrl_log.read_text() and time.monotonic() < end and driver.poll() is None:
            time.sleep(0.05)
        time.sleep(0.5)
        procs['uwv-trajectory'] = subprocess.Popen(_cmd('uwv-trajectory', *own['uwv-trajectory'], *wall),
                                                   env=ros_env, stdout=logs['uwv-trajectory'],
                                                   stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        assert driver.wait(timeout=120) == 0, driver.stderr.read()
        cmds = json.loads(out.read_text())['commands']
        delays = np.array([c['delay_ms'] for c in cmds if c['delay_ms'] is not None])
    finally:
        if driver is not None:
            if driver.poll() is None:
                driver.kill()
                driver.wait(timeout=10)
            driver.stderr.close()
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs.values():
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)
        for fh in logs.values():
            fh.close()
    return cmds, delays, ctrl_log.read_text(), (tmp_path / 'uwv-observer.log').read_text()


# what the loop's nodes log when the loop itself stalled (the estimate stale at the controller,
# the commands missing at the observer), which the controller's handling of a late reference
# never causes
_LOOP_STALLED = ('commands stopped: the newest /uwv/disturbance_estimate is', 'no /uwv/wrench_allocated for')


@ALONE
def test_a_late_trajectory_brings_no_burst_of_stale_commands(ros_env, tmp_path):
    """The loop runs before the trajectory is there (drivers up, the trajectory node started
    late): the controller has odometry but nothing to track. It then keeps only the newest
    step, so the first command, once the trajectory comes, is for a current step, not the
    first of a second's backlog sent at once.

    Three times on 2026-12-18 (two runs of this file and the suite, of about twelve runs) the
    whole loop paused 330-340 ms just after the trajectory came, and then worked through the
    readings of the pause: 15-38 commands 110-342 ms late, the observer saying the commands
    were missing or the controller that the estimate was stale (the single 348 ms late command
    in CI below is likely the same). It passed 12 runs alone that day. A run that shows that
    stall runs once more, and two such runs of two fail."""
    def stalled(result) -> str:
        _, delays, ctrl, obs = result
        late = delays[delays > MAX_DELAY_MS / 5]
        said = [s for s in _LOOP_STALLED if s in ctrl + obs]
        if late.size > 2 and late.max() < 500.0 and said:
            return (f'the loop stalled after the trajectory came ({late.size} commands late, '
                    f'at most {late.max():.0f} ms; {said})')
        return ''

    cmds, delays, ctrl, obs = _once_more_if_stalled(lambda folder: _late_trajectory_once(ros_env, folder), stalled,
                                                    tmp_path)
    assert len(cmds) > 50, f'{len(cmds)} commands'
    # a burst of stale commands is many commands each long after its step: the backlog of
    # odometry the loop ran through without a reference, 0.5 s or more, 50+ steps. A single
    # late command is a pause of the host, not a burst: in CI once one came 348 ms after its
    # step, the others the log showed within 16 ms (after a pause the controller takes the
    # newest step only)
    late = delays[delays > MAX_DELAY_MS / 5]
    assert late.size <= 2, (f'{late.size} commands more than {MAX_DELAY_MS / 5:.0f} ms late: {late.round()}\n'
                            f'{ctrl}\n{obs}')
    # the case was the one meant: the loop ran while there was no reference
    assert 'no reference yet' in ctrl
    # and the steps still waiting when the first reference came are named as skipped
    # (at most the 100 ms the controller keeps, 11 steps, and one more arriving meanwhile)
    before_ref = re.search(r'(\d+) earlier odometry step\(s\) without one skipped', ctrl)
    came_late = re.search(r'the first reference is for t = [\d.]+ s, ([\d.]+) s before the newest odometry step', ctrl)
    if came_late is None:
        assert before_ref is not None and 1 <= int(before_ref.group(1)) <= 12, ctrl
    else:
        # or the first reference came late (in CI once, 0.3 s after its step: every step
        # before it had been dropped already): the steps waiting then (the same at most 12)
        # go without a command, named, until their own references come
        assert before_ref is None and float(came_late.group(1)) > 0.1, ctrl
        resumed = re.search(r'commands resumed at t = [\d.]+ s \((\d+) step\(s\) without a command\)', ctrl)
        assert resumed is not None and 1 <= int(resumed.group(1)) <= 12, ctrl


HUNG_S = 3.0  # [s] the recorder stopped (SIGSTOP) while the loop runs
HUNG_STEPS = 600  # the drivers' ticks: 1 s before the stop, the stop, 2 s after


# the loop's processes besides the recorder, as the supervisor names their pauses
_LOOP_PROCESSES = ('uwv_trajectory', 'uwv_estimator', 'uwv_observer', 'uwv_controller', 'uwv_allocator')


def _recorder_hung_once(ros_env, tmp_path: Path, history: str):
    """run_vehicle.sh on the stand-in drivers (HUNG_STEPS ticks on the wall clock), the
    recorder stopped (SIGSTOP) for HUNG_S a second after the loop runs, then Ctrl-C:
    (the drivers' commands, their delays [ms], the script's exit code, its stderr, the bag)."""
    out = tmp_path / 'driver.json'
    env = dict(ros_env)
    depth = '100'
    if history == 'keep_all':
        from uwv_ros import dds

        small = tmp_path / 'small_history.xml'
        small.write_text(dds.profile_xml().replace(f'>{dds.WRITER_SAMPLES}<', '>100<'))
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(small)
        depth = '0'
    proc, bag, err = _start_vehicle(env, tmp_path, '--writer-depth', depth)
    driver = None
    try:
        driver = _driver(ros_env, out, '--wall', '--steps', str(HUNG_STEPS), '--wait-for', ','.join(LOOP))
        _wait_for_text(err, 'connected after', proc, 60)
        ticking = Path(f'{out}.ticking')
        end = time.monotonic() + 60
        while not ticking.exists() and time.monotonic() < end and driver.poll() is None:
            time.sleep(0.05)
        time.sleep(1.0)  # the loop runs on the drivers' readings, and the recorder has them
        recorder = _pids(bag)['uwv_recorder']
        os.kill(recorder, signal.SIGSTOP)
        stopped = time.monotonic()
        try:
            time.sleep(HUNG_S)
        finally:
            os.kill(recorder, signal.SIGCONT)
        assert time.monotonic() - stopped < HUNG_S + 1.0
        assert driver.wait(timeout=120) == 0, driver.stderr.read()
        cmds = json.loads(out.read_text())['commands']
        delays = np.array([c['delay_ms'] for c in cmds if c['delay_ms'] is not None])
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=60)
        assert all(not alive(pid) for pid in _pids(bag).values())
        return cmds, delays, code, err.read_text(), bag
    finally:
        _stop(proc, bag, driver)


def _froze_the_loop(text: str) -> list[str]:
    """The supervisor's end-of-run lines that name a pause of a loop process (not the
    recorder's own): what a stop inside Fast DDS's shared memory does to its peers."""
    return [ln for ln in text.splitlines()
            if any(ln.startswith(f"run_vehicle: {name}'s loop did not run for ") for name in _LOOP_PROCESSES)]


@ALONE
@pytest.mark.parametrize('history', ['bounded', 'keep_all'])
def test_a_hung_recorder_never_holds_the_loop_back(ros_env, tmp_path, history):
    """The recorder hangs for HUNG_S (SIGSTOP: no reads, no acknowledgements) while the loop
    runs on the drivers. ``bounded`` (run_vehicle.sh's rule, here --writer-depth 100: 1 s at
    100 Hz): every command still goes out on time, and at Ctrl-C the bag check names what the
    recorder lost (exit 1). ``keep_all`` (--writer-depth 0, the simulator's backpressure, with a
    writer history of 100 samples so that it fills within the stop, as 20,000 would after
    200 s): the loop's publishes wait for the recorder, and commands come seconds late; the case
    the bounded history exists for.

    Once in the suite (2026-12-18) the bounded run sent 123 of 600 commands: every loop process
    and the drivers waited in rclpy's publish for 1-2 s at a time, through the stop and 1.3 s
    past it. A process stopped while it holds a shared-memory lock or buffers of Fast DDS holds
    its writers there (docs/reliability.md, "Not covered"; docs/vehicle.md); it passed 6 runs of
    6 alone right after. So a bounded run whose loop processes paused runs once more, and two
    such runs of two fail."""
    def stalled(result) -> str:
        cmds, delays, _, text, _ = result
        if history == 'bounded' and (len(cmds) < 0.9 * HUNG_STEPS or delays.max() >= 500.0) and _froze_the_loop(text):
            return f'the recorder\'s stop froze the loop ({len(cmds)} commands): {_froze_the_loop(text)}'
        return ''

    cmds, delays, code, text, bag = _once_more_if_stalled(
        lambda folder: _recorder_hung_once(ros_env, folder, history), stalled, tmp_path)
    if history == 'bounded':
        assert len(cmds) >= 0.9 * HUNG_STEPS, f'{len(cmds)} commands: {text}'
        # (15-23 ms on a quiet machine, 242 ms once beside three busy processes; a publish
        # that waits for the recorder, the keep_all case, is > 1 s late)
        assert delays.max() < 500.0, f'a command {delays.max():.0f} ms late while the recorder hung: {text}'
        assert code == 1, text
        assert 'FAILED: the bag' in text and '/uwv/odom:' in text, text
    else:
        assert delays.max() > 1000.0, f'the loop did not wait for the recorder (max delay {delays.max():.0f} ms)'


@ALONE
def test_run_vehicle_shows_where_a_law_in_a_dead_loop_hangs(ros_env, tmp_path):
    """A plugin law whose 151st step never returns, on the vehicle: the silence line names the
    controller with its inputs live, says from its heartbeat that its loop does not run and
    that its process is busy (a dead loop, not a stop), and shows its Python stack, innermost
    first: the plugin's step. Ctrl-C still stops everything."""
    import shutil

    from test.process.test_reliability import HANGING_PID

    folder = tmp_path / 'plugins'
    folder.mkdir()
    shutil.copy(ROOT / 'examples' / 'pid_controller.py', folder / 'my_pid.py')
    (folder / 'hang_pid.py').write_text(HANGING_PID)
    env = dict(ros_env, PYTHONPATH=str(folder))
    proc, bag, err = _start_vehicle(env, tmp_path, controller='hang_pid:HangingPid')
    driver = None
    try:
        driver = _driver(ros_env, tmp_path / 'driver.json', '--wall', '--steps', '400', '--wait-for', ','.join(LOOP))
        text = _wait_for_text(err, 'no /uwv/wrench_cmd for', proc, 90)
        time.sleep(1.5)  # the stack, after the line
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        text = err.read_text()
        lines = [ln.removeprefix('run_vehicle: ') for ln in text.splitlines()]
        [silence] = [i for i, ln in enumerate(lines) if ln.startswith('no /uwv/wrench_cmd for')]
        line = lines[silence]
        assert 'uwv_controller stopped publishing it, with its inputs' in line, text
        assert 'uwv_controller has not run its loop for' in line, text
        assert 'its process is running: a callback that does not return, a dead loop?' in line, text
        stack = [ln for ln in lines[silence + 1:] if ln.startswith('  uwv_controller: ') and 'File "' in ln]
        assert stack and 'hang_pid.py", line ' in stack[0] and stack[0].endswith(' in step'), text
        assert not any(alive(p) for p in _pids(bag).values())
    finally:
        _stop(proc, bag, driver)


def _skipped_steps(ctl_log: str) -> tuple[int, int]:
    """The odometry steps the controller's log names as without a command: (before the first
    reference, while the disturbance estimate was stale: the realtime guard)."""
    before_ref = re.search(r'(\d+) earlier odometry step\(s\) without one skipped', ctl_log)
    stale = re.findall(r'commands resumed at t = .* \((\d+) step\(s\) without a command\)', ctl_log)
    return (int(before_ref.group(1)) if before_ref else 0), sum(int(n) for n in stale)


def _indented_after(lines: list[str], i: int) -> list[str]:
    """The indented lines (the stacks) right after line ``i``."""
    out = []
    for ln in lines[i + 1:]:
        if not ln.startswith('  '):
            break
        out.append(ln)
    return out


def test_run_vehicle_says_which_process_never_reached_its_loop_and_where_it_hangs(ros_env, tmp_path):
    """A plugin law whose constructor never returns, on the vehicle: the loop never connects,
    and the "not connected" line names, beside the nodes that have not announced, the
    controller's process as not at its loop, in its state, with its Python stack after the
    line (the plugin's __init__). The run waits (the operator's call); Ctrl-C ends it, exit
    130, the hung process killed after the stop grace."""
    import shutil

    from test.process.test_reliability import HANGING_INIT

    folder = tmp_path / 'plugins'
    folder.mkdir()
    shutil.copy(ROOT / 'examples' / 'pid_controller.py', folder / 'my_pid.py')
    (folder / 'hang_init.py').write_text(HANGING_INIT)
    env = dict(ros_env, PYTHONPATH=str(folder))
    proc, bag, err = _start_vehicle(env, tmp_path, '--ready-timeout', '2', controller='hang_init:HangingInit')
    try:
        # the stack, printed after the line; on a loaded machine the first report (2 s) may come
        # while the controller is still in its imports, and a later one (every 10 s) shows the hang
        _wait_for_text(err, 'hang_init.py", line ', proc, 60)
        time.sleep(0.5)  # the rest of it
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 130
        text = err.read_text()
        lines = [ln.removeprefix('run_vehicle: ') for ln in text.splitlines()]
        reports = [i for i, ln in enumerate(lines) if ln.startswith('not connected after ')]
        assert reports, text
        for i in reports:  # each report names the controller as not announced and not at its loop
            assert 'not announced: ' in lines[i], text
            assert 'uwv_controller' in lines[i].split('not announced: ')[1].split(';')[0], text
            assert '; uwv_controller has not reached its loop ' in lines[i], text
        # the report followed by the controller's stack in the plugin: in the state of the hang
        stacks = {i: [ln for ln in _indented_after(lines, i) if ln.startswith('  uwv_controller: ') and 'File "' in ln]
                  for i in reports}
        [first, *_] = [i for i in reports if any('hang_init.py", line ' in ln for ln in stacks[i])]
        state = 'its process is waiting in a call that does not return, a deadlock?'
        assert f's after its start ({state})' in lines[first].split('uwv_controller has not reached its loop ')[1], text
        stack = stacks[first]
        assert 'hang_init.py", line ' in stack[0] and stack[0].endswith(' in __init__'), text
        assert not any(alive(p) for p in _pids(bag).values())
    finally:
        _stop(proc, bag)


@pytest.mark.parametrize('composed', [False, True])
def test_imu_readings_in_another_frame_stop_the_run_before_any_command(ros_env, tmp_path, composed):
    """A driver of REP 103's conventions (body FLU, frame ``base_link``) on the vehicle: the
    estimator refuses its first reading, naming the frame and ``sensors.imu.frame_id``, and the
    script ends (exit 2, the estimator's line last) before any odometry or command has gone out.
    Named in ``sensors.imu.frame_id`` (a params file), the same frame is taken (the loop connects).
    Composed, an IMU in the right frame but mounted upside down, which the params do not say:
    its readings agree with themselves (a vehicle upside down), and the estimator refuses the
    first for its roll of 180 deg, naming sensors.imu.mount_rpy, the same way."""
    out = tmp_path / 'driver.json'
    proc, bag, err = _start_vehicle(ros_env, tmp_path, *(('--composed',) if composed else ()))
    driver = None
    try:
        mistake = ('--upside-down',) if composed else ('--frame', 'base_link')
        driver = _driver(ros_env, out, '--wall', '--steps', '300', *mistake, '--wait-for', ','.join(LOOP))
        assert proc.wait(timeout=90) == 2, err.read_text()
        text = err.read_text()
        last = text.strip().splitlines()[-1]
        said = ('/uwv/sensors/imu: the IMU reads roll +180.0, pitch +0.0 deg, beyond estimator.tilt_limit (60 deg): '
                'an ROV floats upright; an IMU mounted upside down or on its side needs sensors.imu.mount_rpy'
                if composed else
                "/uwv/sensors/imu: a reading in frame 'base_link', expected 'base_link_frd' (sensors.imu.frame_id)")
        assert said in last and 'uwv_estimator' in last, text
        assert not any(alive(p) for p in _pids(bag).values())
        # the bag closed and readable: no state, no command in it (the first reading, refused, may
        # have ended the loop before the recorder had it)
        with AnyReader([bag]) as reader:
            counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts.get('/uwv/odom', 0) == 0 and counts.get('/uwv/thrusters/cmd', 0) == 0, counts
    finally:
        _stop(proc, bag, driver)
    if composed:
        return
    own = tmp_path / 'frame.yaml'
    own.write_text('/**:\n  ros__parameters:\n    sensors:\n      imu:\n        frame_id: base_link\n')
    run2 = tmp_path / 'run2'
    run2.mkdir()
    proc, bag, err = _start_vehicle(ros_env, run2, '--params', str(own))
    driver = None
    try:
        driver = _driver(ros_env, out, '--wall', '--steps', '100', '--frame', 'base_link', '--wait-for', ','.join(LOOP))
        _wait_for_text(err, 'connected after', proc, 60)
        assert driver.wait(timeout=60) == 0, driver.stderr.read()
        assert proc.poll() is None, err.read_text()
        assert json.loads(out.read_text())['commands'], 'no command came back'
    finally:
        _stop(proc, bag, driver)


def test_imu_rates_of_the_other_sign_stop_the_run_within_the_first_turn(ros_env, tmp_path):
    """A driver whose gyro gives FLU's sign (REP 103) beside an orientation to NED, in the frame
    the estimator takes: every reading passes on its own, and the loop runs. The heading turns
    at 10 deg/s; once it has turned 20 deg (2 s of readings) the rates have integrated to
    -20 deg, and the estimator stops the run (exit 2, its line last, naming the opposite
    conventions). No state and no command of a step after that one goes out."""
    out = tmp_path / 'driver.json'
    proc, bag, err = _start_vehicle(ros_env, tmp_path)
    driver = None
    try:
        driver = _driver(ros_env, out, '--wall', '--steps', '500', '--turn', '10', '--rate-scale', '-1',
                         '--wait-for', ','.join(LOOP))
        assert proc.wait(timeout=90) == 2, err.read_text()
        text = err.read_text()
        last = text.strip().splitlines()[-1]
        assert 'uwv_estimator' in last and "/uwv/sensors/imu: the IMU's rates and its orientation disagree" in last \
            and 'opposite conventions' in last and '(ratio -1' in last, text
        assert not any(alive(p) for p in _pids(bag).values())
        with AnyReader([bag]) as reader:
            def stamps(topic):
                conns = [c for c in reader.connections if c.topic == topic]
                return [(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)
                        for m in (reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(conns))]
            odom, cmds = stamps('/uwv/odom'), stamps('/uwv/thrusters/cmd')
        # the loop ran until the turn was judged: about 2 s of states (the first reading starts the
        # window; 20 deg at 10 deg/s), a command for each (the last ones may not have reached the bag)
        assert odom and cmds, 'the loop never ran'
        span = (max(odom) - min(odom)) * 1e-9
        assert 1.7 < span < 2.05, span
        assert max(cmds) <= max(odom) + 0.05e9
    finally:
        _stop(proc, bag, driver)
    # the same turn with the rates of the orientation's convention: judged (20 deg in 2 s) and taken
    run2 = tmp_path / 'run2'
    run2.mkdir()
    proc, bag, err = _start_vehicle(ros_env, run2)
    driver = None
    try:
        # (and the pressure at 100 Hz, twice the stated rate: a note, which the console echoes)
        driver = _driver(ros_env, out, '--wall', '--steps', '300', '--turn', '10', '--depth-every', '1',
                         '--wait-for', ','.join(LOOP))
        assert driver.wait(timeout=60) == 0, driver.stderr.read()
        assert proc.poll() is None, err.read_text()
        assert len(json.loads(out.read_text())['commands']) > 250
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 0, err.read_text()
        # the nodes' warnings on the console, each once: the trajectory starts at 0 m, the vehicle
        # is at 0.10 m; the pressure readings come faster than stated
        text = err.read_text()
        assert text.count('run_vehicle: uwv_trajectory warns: the vehicle is at z = 0.100 m') == 1, text
        assert text.count('run_vehicle: uwv_estimator warns: sensors.depth.rate: 50 Hz stated, the depth sensor '
                          'readings come at 100 Hz') == 1, text
    finally:
        _stop(proc, bag, driver)


@pytest.mark.parametrize('sensor', ['imu', 'depth'])
def test_a_sensor_slower_than_stated_stops_the_run_naming_its_rate(ros_env, tmp_path, sensor):
    """The IMU at 50 Hz (params/sensors.yaml: 100 Hz), or the pressure sensor at 10 Hz (50 Hz):
    no single reading is wrong, and the loop runs (on the IMU's ticks, or with odometry that
    stops between two depth readings). Once the first 100 readings, or 2 s of them, have come,
    the estimator stops the run (exit 2), its line last, naming the parameter and the rate."""
    out = tmp_path / 'driver.json'
    proc, bag, err = _start_vehicle(ros_env, tmp_path)
    slow = ('--imu-every', '2') if sensor == 'imu' else ('--depth-every', '10')
    driver = None
    try:
        driver = _driver(ros_env, out, '--wall', '--steps', '600', *slow, '--wait-for', ','.join(LOOP))
        assert proc.wait(timeout=90) == 2, err.read_text()
        text = err.read_text()
        last = text.strip().splitlines()[-1]
        expected = ('sensors.imu.rate: 100 Hz stated, the IMU readings come at 50 Hz' if sensor == 'imu' else
                    'sensors.depth.rate: 50 Hz stated, the depth sensor readings come at 10 Hz')
        assert 'uwv_estimator' in last and f'/uwv/sensors/{sensor}: {expected}' in last, text
        assert not any(alive(p) for p in _pids(bag).values())
    finally:
        _stop(proc, bag, driver)


def _silence_line_with_no_command(ros_env, tmp_path, topic: str, *driver_args: str, also: str = '') -> str:
    """run_vehicle.sh on stand-in drivers started with ``driver_args`` (200 ticks): its line on
    the silent ``topic`` (what follows 'no <topic> for'), once the drivers have ended with not
    one command back (and the console has said ``also``)."""
    out = tmp_path / 'driver.json'
    proc, bag, err = _start_vehicle(ros_env, tmp_path)
    driver = None
    try:
        driver = _driver(ros_env, out, '--wall', '--steps', '200', *driver_args, '--wait-for', ','.join(LOOP))
        line = _wait_for_text(err, f'no {topic} for', proc, 60).split(f'no {topic} for')[1].splitlines()[0]
        assert driver.wait(timeout=60) == 0, driver.stderr.read()
        assert json.loads(out.read_text())['commands'] == [], 'a command went out'
        if also:
            _wait_for_text(err, also, proc, 10)
        return line
    finally:
        _stop(proc, bag, driver)


def test_pressure_in_hpa_is_rejected_and_the_silence_line_says_why(ros_env, tmp_path):
    """A driver that gives the pressure in hPa (1013 for 101325 Pa): each reading is more than
    10 m above the surface, so the estimator rejects it, publishes no state (no command goes
    out), and the script's line on the silent /uwv/odom quotes the estimator's own reason."""
    line = _silence_line_with_no_command(ros_env, tmp_path, '/uwv/odom', '--pressure-scale', '0.01')
    assert 'uwv_estimator stopped publishing it, with its inputs' in line, line
    assert "(its log: " in line and '[WARN] rejected: /uwv/sensors/depth: ' in line, line
    assert ' m above the surface (sensors.depth.atmospheric_pressure 101325 Pa)' in line, line


def test_drivers_clock_ahead_stops_the_commands_and_the_silence_line_says_why(ros_env, tmp_path):
    """Drivers on a computer whose clock runs 1 s ahead of this one (no chrony): every step is
    stamped 1 s after the trajectory's newest reference, so the controller commands nothing
    (reference_timeout), and the script's line on the silent /uwv/wrench_cmd quotes its reason,
    with the clocks named."""
    # and, from the readings' arrival (about -0.99 s after their sample time), the estimator's
    # note, on the console
    line = _silence_line_with_no_command(
        ros_env, tmp_path, '/uwv/wrench_cmd', '--clock-offset', '1.0',
        also="uwv_estimator warns: sensors.imu.delay: 0.01 s stated, the IMU readings arrive -")
    [note] = [ln for ln in (tmp_path / 'run_vehicle.err').read_text().splitlines() if 'sensors.imu.delay' in ln]
    # (-1 offset plus the link's latency, in 3 digits: -0.994, or -1 when the latency is under 0.5 ms)
    age = float(re.search(r'the IMU readings arrive (-[\d.]+) s after their sample time', note).group(1))
    assert -1.05 < age < -0.9, note
    assert "before they were sampled, so the drivers' clock is ahead of this computer's" in note, note
    assert 'uwv_controller stopped publishing it' in line and 'commands stopped: the newest /uwv/reference' in line
    lead = float(re.search(r'the step is stamped ([\d.]+) s ahead of this node\'s clock', line).group(1))
    assert 0.9 < lead < 1.1, line
    assert "are the drivers' clock and this computer's synchronised (chrony, PTP)?" in line, line


def test_drivers_clock_behind_is_said_on_the_console_and_the_loop_runs(ros_env, tmp_path):
    """Drivers whose clock runs 1 s behind this computer's: the steps follow their stamps and
    the references are there (the trajectory is ahead), so the loop runs; the estimator sees
    each reading arrive about 1 s after its sample time, 100 times its stated delay, and says
    so once per sensor, on the console."""
    out = tmp_path / 'driver.json'
    proc, bag, err = _start_vehicle(ros_env, tmp_path)
    driver = None
    try:
        driver = _driver(ros_env, out, '--wall', '--steps', '300', '--clock-offset', '-1.0',
                         '--wait-for', ','.join(LOOP))
        assert driver.wait(timeout=60) == 0, driver.stderr.read()
        assert len(json.loads(out.read_text())['commands']) > 250
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 0, err.read_text()
        text = err.read_text()
        for sensor, label, stated in (('imu', 'IMU', '0.01'), ('depth', 'depth sensor', '0.02')):
            [note] = [ln for ln in text.splitlines() if f'uwv_estimator warns: sensors.{sensor}.delay' in ln]
            age = float(re.search(rf'{stated} s stated, the {label} readings arrive ([\d.]+) s after', note).group(1))
            assert 0.99 < age < 1.05, note  # 1 s behind, plus the 0-10 ms from sample to sending
            assert "synchronise the drivers' clock with this computer's (chrony, PTP)" in note
    finally:
        _stop(proc, bag, driver)


# 1 s, not longer: a process stopped for more than about a second can lose its shared-memory
# links for good (Fast DDS's port watch, docs/reliability.md, "Not covered"), and the run would then fail safe
OBSERVER_STOP_S = 1.0


def _observer_stopped_once(ros_env, tmp_path: Path):
    """run_vehicle.sh on the stand-in drivers (800 ticks, the sensors silent for ticks
    150-250), the observer stopped (SIGSTOP) for OBSERVER_STOP_S once the sensors are back:
    (proc, bag, err, driver, ''), the run going on, once the estimate's silence has ended. Or,
    with that run stopped, driver None and what went silent when the stop froze other
    processes: once in CI (2026-12-18) the drivers' and the trajectory's publish calls waited
    in Fast DDS for the whole stop (the watch named the sensors and the reference, not the
    estimate; it never said the estimate again). A process stopped inside a shared-memory
    critical section of Fast DDS holds its peers there (docs/reliability.md, "Not covered");
    that is DDS's, not the watch's."""
    out = tmp_path / 'driver.json'
    proc, bag, err = _start_vehicle(ros_env, tmp_path, '--stall-timeout', '0.3')
    driver = None
    try:
        driver = _driver(ros_env, out, '--wall', '--steps', '800', '--gap', '150-250', '--wait-for', ','.join(LOOP))
        _wait_for_text(err, 'connected after', proc, 60)
        _wait_for_text(err, '/uwv/sensors/imu again after', proc, 30)
        time.sleep(1.0)
        mark = len(err.read_text())
        observer = _pids(bag)['uwv_observer']
        os.kill(observer, signal.SIGSTOP)
        try:
            time.sleep(OBSERVER_STOP_S)
        finally:
            os.kill(observer, signal.SIGCONT)
        end = time.monotonic() + 30
        while time.monotonic() < end and proc.poll() is None:
            since = err.read_text()[mark:]
            if '/uwv/disturbance_estimate again after' in since:
                return proc, bag, err, driver, ''
            others = [ln for ln in since.splitlines() if ln.startswith('run_vehicle: no /uwv/')
                      and not ln.startswith('run_vehicle: no /uwv/disturbance_estimate')]
            if others and '/uwv/disturbance_estimate' not in since:
                time.sleep(1.0)  # (the estimate's lines, if they come after all)
                if '/uwv/disturbance_estimate' not in err.read_text()[mark:]:
                    _stop(proc, bag, driver)
                    return proc, bag, err, None, f"the observer's stop froze other processes: {others}"
            time.sleep(0.1)
        raise AssertionError(f"no '/uwv/disturbance_estimate again after' in 30 s: {err.read_text()}")
    except BaseException:
        _stop(proc, bag, driver)
        raise


@ALONE
def test_run_vehicle_names_the_node_that_stopped_publishing(ros_env, tmp_path):
    """Once connected, the script watches the loop's topics. The drivers' sensors silent for 1 s
    (ticks 150-250) are the drivers' silence, not the estimator's; the observer stopped
    (SIGSTOP) for 1 s later is named as the observer, with its input live; each silence's end
    is said, and at Ctrl-C a summary line; the run itself is unharmed (exit 0, bag complete)."""
    proc, bag, err, driver, _ = _once_more_if_stalled(lambda folder: _observer_stopped_once(ros_env, folder),
                                                      lambda result: result[4], tmp_path)
    assert driver is not None, f'the observer\'s stop froze other processes in two runs of two: {err.read_text()}'
    try:
        assert driver.wait(timeout=120) == 0, driver.stderr.read()
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=60)
        text = err.read_text()
        lines = [ln.removeprefix('run_vehicle: ') for ln in text.splitlines()]
        # (the drivers end before the Ctrl-C: a second silence of the sensors, at the end)
        imu = [i for i, ln in enumerate(lines) if ln.startswith('no /uwv/sensors/imu for')]
        assert imu and 'the drivers stopped sending it' in lines[imu[0]], text
        gap = float(re.search(r'/uwv/sensors/imu again after ([\d.]+) s', text).group(1))
        assert 0.8 <= gap <= 1.4, text  # 100 ticks without a reading
        obs = [i for i, ln in enumerate(lines) if ln.startswith('no /uwv/disturbance_estimate for')]
        assert len(obs) == 1 and imu[0] < obs[0], text
        assert 'uwv_observer stopped publishing it, with its inputs (/uwv/odom) live' in lines[obs[0]], text
        # and why: its heartbeat (uwv_ros.heartbeat) and its process's state
        assert 'uwv_observer has not run its loop for' in lines[obs[0]], text
        assert 'its process is stopped: SIGSTOP or a debugger' in lines[obs[0]], text
        # and in the run's pauses file (uwv_ros.heartbeat.PauseLog): the observer, stopped (T)
        pauses = [ln.split() for ln in (Path(str(bag) + '.logs') / 'pauses').read_text().splitlines()[1:]]
        assert any(p[0] == 'uwv_observer' and p[3] == 'T' and 0.8 <= float(p[2]) <= 1.8 for p in pauses), pauses
        gap = float(re.search(r'/uwv/disturbance_estimate again after ([\d.]+) s', text).group(1))
        assert 0.8 <= gap <= 1.8, text
        # the sensors' silence silenced the estimator too, but that is not the estimator's
        assert 'uwv_estimator stopped' not in text, text
        # nor is the controller's silence while the estimate was stale (disturbance_timeout):
        # it stopped commanding instead of going on with a frozen d_hat, and resumed
        assert 'uwv_controller stopped' not in text, text
        log = (Path(str(bag) + '.logs') / 'uwv_controller.log').read_text()
        assert 'commands stopped: the newest /uwv/disturbance_estimate is' in log, log
        assert 'commands resumed at t = ' in log, log
        assert 'silences in the loop: ' in text, text
        # and at the end, from the heartbeats, the observer's pause (1 s, to within two beats)
        [pause] = [ln for ln in lines if ln.startswith("uwv_observer's loop did not run for ")]
        assert 0.8 <= float(pause.split(' for ')[1].split(' s')[0]) <= 1.8, pause
        assert code == 0, text
        with AnyReader([bag]) as reader:
            cmd = np.array(sorted(t for c, t, _raw in reader.messages() if c.topic == '/uwv/wrench_cmd')) * 1e-9
        gaps = np.diff(cmd)[np.diff(cmd) > 0.3]
        assert gaps.size == 2, gaps  # the sensors' silence (1 s), then the observer's stop (1 s)
        assert 0.7 <= gaps[1] <= 1.8, gaps  # 1 s, less the 0.1 s the latest estimate still served
        # uwv-analyze reports the same silences of the thruster commands
        from uwv_analysis.analyze import analyze_run
        from uwv_analysis.bagio import read_bag

        row = analyze_run(read_bag(bag))
        long_ones = [g['length_s'] for g in row['command_gaps'] if g['length_s'] > 0.3]
        np.testing.assert_allclose(long_ones, gaps, rtol=0, atol=0.011)
        assert row['longest_command_gap_s'] == pytest.approx(gaps.max(), abs=0.011)
    finally:
        _stop(proc, bag, driver)


def test_the_silence_line_quotes_the_nodes_recent_warnings_only(tmp_path):
    """last_warnings: the node's own warnings and errors (not another node's in a composed log),
    a line repeated with its count once, at most two, the newest last, none older than the
    window, nothing for no log."""
    from uwv_bringup.vehicle import last_warnings

    now = time.time()
    log = tmp_path / 'uwv_composed.log'
    log.write_text('\n'.join([
        f'[WARN] [{now - 60:.9f}] [uwv.uwv_estimator]: an old warning',
        f'[INFO] [{now - 3:.9f}] [uwv.uwv_estimator]: an info line',
        f'[WARN] [{now - 2.5:.9f}] [uwv.uwv_estimator]: rejected: /uwv/sensors/depth: why (1 so far)',
        f'[ERROR] [{now - 2:.9f}] [uwv.uwv_estimator]: odometry stopped: no depth reading yet',
        f'[WARN] [{now - 1.5:.9f}] [uwv.uwv_observer]: the observer\'s own',
        f'[WARN] [{now - 1:.9f}] [uwv.uwv_estimator]: rejected: /uwv/sensors/depth: why (52 so far)',
    ]) + '\n')
    assert last_warnings(log, 'uwv_estimator') == [
        '[ERROR] odometry stopped: no depth reading yet', '[WARN] rejected: /uwv/sensors/depth: why']
    assert last_warnings(log, 'uwv_observer') == ["[WARN] the observer's own"]
    assert last_warnings(log, 'uwv_controller') == []
    assert last_warnings(log, 'uwv_estimator', n=5)[0] == '[ERROR] odometry stopped: no depth reading yet'
    assert last_warnings(log, 'uwv_estimator', n=5, within=100)[0] == '[WARN] an old warning'
    assert last_warnings(tmp_path / 'none.log', 'uwv_estimator') == []


def test_the_console_echoes_each_warning_once_as_it_is_logged(tmp_path):
    """LogEcho: a node's warnings (not its info or errors) as they are appended to its log, each
    distinct text once (its '(N so far)' dropped), a line cut in the middle of its writing when
    it is whole, at most MAX a node and then one line naming the log; nothing for no log."""
    from uwv_bringup.vehicle import LogEcho

    log = tmp_path / 'uwv_composed.log'
    echo = LogEcho({'uwv_composed': log, 'uwv_recorder': tmp_path / 'none.log'})
    assert echo.check() == []
    with open(log, 'a') as fh:
        fh.write('[INFO] [1.0] [uwv.uwv_estimator]: an info line\n'
                 '[WARN] [1.1] [uwv.uwv_estimator]: rejected: /uwv/sensors/depth: why (1 so far)\n'
                 '[ERROR] [1.2] [uwv.uwv_estimator]: odometry stopped\n'
                 '[WARN] [1.3] [uwv.uwv_trajectory]: the vehicle is at z = 0.100 m')
    # the trajectory's line has no end yet: said once it has one
    assert echo.check() == ['uwv_estimator warns: rejected: /uwv/sensors/depth: why']
    with open(log, 'a') as fh:
        fh.write('\n[WARN] [1.4] [uwv.uwv_estimator]: rejected: /uwv/sensors/depth: why (52 so far)\n'
                 '[WARN] [1.5] [uwv.uwv_observer]: wrench for 1797559012.940 s missing; used the latest\n'
                 '[WARN] [1.6] [uwv.uwv_observer]: wrench for 1797559013.950 s missing; used the latest\n')
    # the same warning with other numbers counts once
    assert echo.check() == ['uwv_trajectory warns: the vehicle is at z = 0.100 m',
                            'uwv_observer warns: wrench for 1797559012.940 s missing; used the latest']
    with open(log, 'a') as fh:
        fh.writelines(f'[WARN] [2.{i}] [uwv.uwv_observer]: warning {"abcdefgh"[i]}\n' for i in range(8))
    said = echo.check()
    assert said == [f'uwv_observer warns: warning {c}' for c in 'abcdefgh'[:LogEcho.MAX - 1]] + \
        [f'uwv_observer warns more: see {log}']
    assert echo.check() == []
    # paced: a second look within PERIOD reads nothing
    assert echo.check(100.0) == [] and echo.next == 100.0 + LogEcho.PERIOD


def test_the_loop_watch_names_the_first_silent_link_and_only_it():
    """LoopWatch on made-up arrival times (100 Hz): a silence that starts upstream is reported
    once, at its source; a topic silent while its inputs are live names its publisher; each
    silence's end gives its length."""
    from uwv_bringup.vehicle import WATCHED, LoopWatch

    w = LoopWatch(0.3, now=0.0)
    topics = [t for t, _w, _i in WATCHED]

    def run(t0: float, t1: float, silent: set[str]) -> list[str]:
        said = []
        for k in range(int(round(t0 * 100)), int(round(t1 * 100))):
            t = k / 100
            for topic in topics:
                if topic not in silent:
                    w.heard(topic, t)
            said += w.check(t)
        return said

    assert run(0.0, 1.0, set()) == []
    # the IMU stops: the estimator, observer, controller and allocator go quiet with it
    said = run(1.0, 2.0, set(topics) - {'/uwv/sensors/depth', '/uwv/reference'})
    assert len(said) == 1 and said[0].startswith('no /uwv/sensors/imu for 0.3') and 'the drivers' in said[0], said
    # the IMU comes back; the estimator (and all after it) 0.2 s later, as after a real gap:
    # not blamed, it only follows its input
    said = run(2.0, 2.2, set(topics) - {'/uwv/sensors/imu', '/uwv/sensors/depth', '/uwv/reference'})
    said += run(2.2, 3.0, set())
    assert said == ['/uwv/sensors/imu again after 1.0 s'], said
    # the controller stops (its input, the odometry, live): it and the allocator after it
    said = run(3.0, 4.0, {'/uwv/wrench_cmd', '/uwv/thrusters/cmd'})
    assert said == ['no /uwv/wrench_cmd for 0.3 s: uwv_controller stopped publishing it, with its inputs '
                    '(/uwv/odom, /uwv/disturbance_estimate) live'], said
    said = run(4.0, 4.5, set())
    assert said == ['/uwv/wrench_cmd again after 1.0 s'], said
    assert w.summary(5.0) == ('silences in the loop: /uwv/sensors/imu 1x, longest 1.0 s; '
                              '/uwv/wrench_cmd 1x, longest 1.0 s')
    # the estimate ends 0.12 s before the odometry, which ends with the IMU (the loop's messages
    # delayed at the start of a sensors' gap): the estimate's silence follows its input's, so
    # only the IMU is named, although for 0.12 s the estimate is quiet and the odometry not yet
    w = LoopWatch(0.3, now=0.0)
    said = run(0.0, 1.0, set())
    said += run(1.0, 1.12, {'/uwv/disturbance_estimate', '/uwv/wrench_cmd', '/uwv/thrusters/cmd'})
    said += run(1.12, 2.0, set(topics) - {'/uwv/sensors/depth', '/uwv/reference'})
    assert len(said) == 1 and said[0].startswith('no /uwv/sensors/imu for 0.3') and 'the drivers' in said[0], said


@ALONE
def test_run_vehicle_starts_the_trajectory_when_enter_is_pressed(ros_env, tmp_path):
    """--start enter, the drivers running: once connected the loop runs (state, estimate) with
    nothing to track, so no command goes out; Enter starts the trajectory at its t = 0, and the
    commands follow; the bag check holds (exit 0)."""
    out = tmp_path / 'driver.json'
    driver = _driver(ros_env, out, '--wall', '--start-now', '--steps', '500', '--wait-for', ','.join(LOOP))
    proc, bag, err = _start_vehicle(ros_env, tmp_path, '--start', 'enter', stdin=subprocess.PIPE)
    try:
        proc.stdin.write('\n')  # typed before the loop is connected: not a go
        proc.stdin.flush()
        _wait_for_text(err, 'press Enter to start the trajectory', proc, 60)
        time.sleep(1.0)  # the loop runs, with nothing to track
        assert 'the trajectory begins' not in err.read_text()
        enter_ns = time.time_ns()
        proc.stdin.write('\n')
        proc.stdin.flush()
        _wait_for_text(err, 'start (Enter): the trajectory begins', proc, 10)
        assert driver.wait(timeout=120) == 0, driver.stderr.read()
        cmds = json.loads(out.read_text())['commands']
        assert len(cmds) >= 200, f'{len(cmds)} commands'
        # every command is for a step after Enter (its stamp is the step's time; 2 steps of the
        # trajectory's lead, 20 ms, are allowed)
        first = min(c['stamp_ns'] for c in cmds)
        assert first >= enter_ns - 20_000_000, (first - enter_ns) * 1e-6
        assert first <= enter_ns + 500_000_000, (first - enter_ns) * 1e-6
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=60)
        text = err.read_text()
        assert code == 0, text
        from rosbags.highlevel import AnyReader

        from uwv_bringup.launch import bag_counts

        counts = bag_counts(bag)
        assert counts['/uwv/odom'] > counts['/uwv/thrusters/cmd'] + 50  # the state ran before the go
        with AnyReader([bag]) as reader:
            first_ref = next(cdr.reference(raw) for c, _t, raw in reader.messages() if c.topic == '/uwv/reference')
        np.testing.assert_allclose(first_ref[1], load_case('nominal', 'abs').scenario.trajectory.at(0.0)[0],
                                   atol=1e-12)
        # the watch starts with the trajectory: no silence of the references or the commands
        # before the go (the drivers' end, before the Ctrl-C, is a silence of the sensors). After
        # it a silence is a pause of the loop this test is not about: once, a 280 ms pause of the
        # observer 0.24 s after the go stopped the commands for 0.6 s (its estimate 0.110 s old,
        # the controller said; docs/reliability.md "Not covered"), and the first command and
        # the count above are the go's own checks
        before_go = text.split('start (Enter): the trajectory begins')[0]
        assert 'no /uwv/reference' not in before_go and 'no /uwv/wrench_cmd' not in before_go, text
        log = (Path(f'{bag}.logs') / 'uwv_trajectory.log').read_text()
        assert "/uwv/start: 'Enter on run_vehicle'" in log, log
    finally:
        _stop(proc, bag, driver)


GO_SCRIPT = """
import sys, time
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('operator_go')
pub = node.create_publisher(String, '/uwv/start', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                                              durability=DurabilityPolicy.VOLATILE))
end = time.monotonic() + 30
while pub.get_subscription_count() < 2 and time.monotonic() < end:  # the trajectory and the supervisor
    rclpy.spin_once(node, timeout_sec=0.05)
pub.publish(String(data=sys.argv[1]))
end = time.monotonic() + 0.5
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
sys.exit(0 if pub.get_subscription_count() >= 2 else 1)
"""


@ALONE
def test_run_vehicle_starts_the_trajectory_on_a_message_from_any_publisher(ros_env, tmp_path):
    """--start topic: an operator's own tool (here a plain rclpy script) publishes the go on
    /uwv/start; the trajectory starts then, and the supervisor says who gave it."""
    out = tmp_path / 'driver.json'
    env = dict(ros_env, FASTRTPS_DEFAULT_PROFILES_FILE=str(DEFAULT_PROFILE))
    driver = _driver(ros_env, out, '--wall', '--start-now', '--steps', '400', '--wait-for', ','.join(LOOP))
    proc, bag, err = _start_vehicle(ros_env, tmp_path, '--start', 'topic')
    try:
        _wait_for_text(err, 'the trajectory starts at a message on /uwv/start', proc, 60)
        time.sleep(0.5)
        assert 'the trajectory begins' not in err.read_text()
        go_ns = time.time_ns()
        go = subprocess.run([sys.executable, '-c', GO_SCRIPT, 'joystick'], env=env, capture_output=True, text=True,
                            timeout=60)
        assert go.returncode == 0, go.stderr
        _wait_for_text(err, 'start (joystick): the trajectory begins', proc, 10)
        assert driver.wait(timeout=120) == 0, driver.stderr.read()
        cmds = json.loads(out.read_text())['commands']
        assert len(cmds) >= 100 and min(c['stamp_ns'] for c in cmds) >= go_ns - 20_000_000
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 0, err.read_text()
        log = (Path(f'{bag}.logs') / 'uwv_trajectory.log').read_text()
        assert "/uwv/start: 'joystick'" in log, log
    finally:
        _stop(proc, bag, driver)


REFERENCE_LISTENER = """
import json, sys, time, rclpy
from trajectory_msgs.msg import MultiDOFJointTrajectory
from uwv_ros import graph
from uwv_sim.nodes.recorder_node import cdr_stamp_ns
rclpy.init(); n = rclpy.create_node('reference_plot')
got = []
n.create_subscription(MultiDOFJointTrajectory, '/uwv/reference',
                      lambda raw: got.append((cdr_stamp_ns(raw), time.time_ns())), graph.DATA_QOS, raw=True)
end = time.monotonic() + float(sys.argv[1])
while time.monotonic() < end:
    rclpy.spin_once(n, timeout_sec=0.01)
print(json.dumps(got), flush=True)
"""


@ALONE
def test_the_wall_clock_trajectory_sends_the_steps_a_hiccup_missed_back_to_its_catch_up(ros_env, tmp_path):
    """On the wall clock the trajectory publishes each step's reference LEAD periods ahead. A
    hiccup of its own (here SIGSTOP; in the suite, creating its /uwv/odom reader held its timer
    for 18-51 ms) used to leave the steps of the gap without a reference of their own: the
    controller then tracked an older set point for them, and the bag lacked them. Now the
    steps missed in the last CATCH_UP_S (0.1 s) come late, and none older (no backlog after a
    long stop). A 60 ms stop: every step has its reference. A 400 ms stop: the steps of its last
    0.1 s have theirs, those older than that none."""
    from uwv_sim.nodes.trajectory_node import CATCH_UP_S, LEAD

    listener = subprocess.Popen([sys.executable, '-c', REFERENCE_LISTENER, '6'], env=ros_env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    log = open(tmp_path / 'uwv-trajectory.log', 'w')
    traj = subprocess.Popen(_cmd('uwv-trajectory', '-p', 'use_sim_time:=false', '-p', 'time_origin:=first',
                                 '-p', 'expect_recorder:=false'),
                            env=ros_env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    stops = []
    try:
        _wait_for_text(tmp_path / 'uwv-trajectory.log', 'the trajectory starts at', traj, 60)
        time.sleep(1.5)  # the listener matched and hearing it
        for length in (0.06, 0.4):
            t0 = time.time_ns()
            traj.send_signal(signal.SIGSTOP)
            time.sleep(length)
            t1 = time.time_ns()
            traj.send_signal(signal.SIGCONT)
            stops.append((t0, t1))
            time.sleep(1.0)
        out, err = listener.communicate(timeout=60)
        assert listener.returncode == 0, err
    finally:
        for p in (traj, listener):
            if p.poll() is None:
                p.send_signal(signal.SIGCONT)
                p.kill()
                p.wait(timeout=10)
        log.close()
    got = json.loads(out)
    stamps = sorted({s for s, _ in got})
    assert len(stamps) > 200, f'{len(stamps)} references heard'
    have = set(stamps)
    (a0, a1), (b0, b1) = stops
    # the 60 ms stop: every step from the first heard to the second stop has its reference
    short = [s for s in range(stamps[0], b0 // PERIOD * PERIOD, PERIOD) if s not in have]
    assert short == [], f'{len(short)} steps without a reference around the 60 ms stop: {short[:5]}'
    # some of them came late, after the stop (as a catch-up, not ahead of their step)
    late = [s for s, arrived in got if a0 <= s <= a1 and arrived > s]
    assert late, 'no reference of the 60 ms stop came after its step'
    # the 400 ms stop: nothing was sent while stopped beyond what was ahead at its start; on
    # resuming, the steps of its last CATCH_UP_S come late, and the older ones never
    catch = round(CATCH_UP_S * 1e9 / PERIOD) * PERIOD
    ahead = b0 // PERIOD * PERIOD + (LEAD + 1) * PERIOD  # sent before the stop took hold
    missing_old = [s for s in range(ahead + PERIOD, b1 - catch - 2 * PERIOD, PERIOD) if s in have]
    assert missing_old == [], f'{len(missing_old)} references older than the catch-up sent after the 400 ms stop'
    recent = [s for s in range(b1 // PERIOD * PERIOD - catch + 2 * PERIOD, b1 // PERIOD * PERIOD, PERIOD)]
    assert all(s in have for s in recent), [s for s in recent if s not in have][:5]


def _pwm_map():
    from uwv_dynamics.paramfile import load_params_file
    from uwv_thrusters.allocation import ThrusterConfig
    from uwv_thrusters.pwm import EscSpec, PwmMap

    return PwmMap(EscSpec.from_mapping(load_params_file(ROOT / 'params/esc.yaml')['esc']),
                  ThrusterConfig.from_mapping(load_params_file(ROOT / 'params/vehicle.yaml')['thrusters']))


def test_run_vehicle_pwm_gives_the_escs_each_commands_widths_and_neutral_without_commands(ros_env, tmp_path):
    """``--pwm``: uwv-thruster-pwm turns every command into pulse widths for the ESCs (the
    stand-in drivers take them as an ESC driver would). Before the first command and after
    esc.command_timeout (0.25 s) without one (the drivers stopped, so the loop did), every ESC
    at neutral, again every 50 ms; the widths of each command in between, in order, and its
    last word at Ctrl-C neutral too. With sensors but nothing that takes the widths, the loop
    does not connect (the bridge takes no command) and the script says what is missing. The
    bag records the widths; the observer has the bridge's timeout as the drivers' failsafe."""
    out = tmp_path / 'driver.json'
    proc, bag, err = _start_vehicle(ros_env, tmp_path, '--pwm', '--ready-timeout', '2')
    early = None
    try:
        # the sensors, but no thrusters' driver (the stand-in drivers with --no-commands): nothing
        # takes the widths, so the bridge takes no command, the allocator is not matched, and the
        # loop does not connect
        early = _driver(ros_env, tmp_path / 'no_esc.json', '--wall', '--steps', '600', '--start-now', '--no-commands')
        text = _wait_for_text(err, 'nothing but the recorder takes /uwv/thrusters/pwm', proc, 60)
        assert 'the loop runs' not in text and 'uwv_allocator' in text.split('not announced: ')[1], text
        assert early.wait(timeout=60) == 0, early.stderr.read()
        assert 'the loop runs' not in err.read_text()
        run_standin_driver(ros_env, out, '--wall', '--steps', str(STEPS), '--wait-for', ','.join(LOOP), '--pwm')
        result = json.loads(out.read_text())
        cmds, widths = result['commands'], result['pwm']
        assert len(cmds) >= 0.9 * STEPS, f'{len(cmds)} commands'
        m = _pwm_map()
        neutral = [1500] * 6
        assert [c['names'] for c in cmds[:1]] == [list(m.names)]
        expected = [m.pulses(np.array(c['effort'])).tolist() for c in cmds]
        assert sum(e != neutral for e in expected) >= 0.9 * len(cmds)  # (the vertical ones hold 11 N of buoyancy)
        first, last = cmds[0]['t'], cmds[-1]['t']
        before = [w['data'] for w in widths if w['t'] < first - 0.005]
        assert all(w == neutral for w in before), before[:5]
        # every command's widths, in order; between them only neutral (a gap of the loop over the
        # timeout on a loaded machine: the failsafe, as it should)
        j = 0
        for w in widths:
            if j < len(expected) and w['data'] == expected[j]:
                j += 1
            else:
                assert w['data'] == neutral, (j, w)
        assert j == len(expected), f'{j} of {len(expected)} commands found among the widths'
        after = [w for w in widths if w['t'] > last + 0.02]
        assert after and all(w['data'] == neutral for w in after), after[:3]
        assert after[0]['t'] - last <= 0.25 + 0.25, after[0]['t'] - last  # the timeout, and a slow moment
        keep = [w for w in after if last + 0.35 < w['t'] < last + 0.95]
        assert len(keep) >= 6, len(keep)  # neutral every 50 ms while no command comes
        assert proc.poll() is None, err.read_text()
        # (the stand-in takes the forces too, to compare: said, as a driver of forces would be)
        assert ('run_vehicle: /standin_driver takes /uwv/thrusters/cmd (forces [N]) beside uwv-thruster-pwm: if it '
                'drives thrusters, they are commanded twice over') in err.read_text(), err.read_text()
        assert 'another loop' not in err.read_text(), err.read_text()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 0, err.read_text()
        from uwv_bringup.launch import bag_counts

        counts = bag_counts(bag)
        assert counts['/uwv/thrusters/pwm'] >= counts['/uwv/thrusters/cmd'] >= len(cmds)
        with AnyReader([bag]) as reader:
            recorded = [list(reader.deserialize(raw, c.msgtype).data) for c, _t, raw in reader.messages()
                        if c.topic == '/uwv/thrusters/pwm']
        assert recorded[-1] == neutral  # its last word, at the end of the run
        log = (Path(f'{bag}.logs') / 'uwv_thruster_pwm.log').read_text()
        assert 'failsafe: no /uwv/thrusters/cmd for' in log and 'every ESC left at neutral' in log, log
        commands = dict(ln.split(' ', 1) for ln in (Path(f'{bag}.logs') / 'commands').read_text().splitlines())
        assert 'command_timeout:=0.25' in shlex.split(commands['uwv_observer']), commands['uwv_observer']
        assert json.loads((Path(f'{bag}.logs') / 'run.json').read_text())['pwm'] is True
    finally:
        _stop(proc, bag, early)
