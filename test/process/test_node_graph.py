"""Real processes over DDS: run_scenario.sh, the bag it writes, lockstep equivalence, faults.

Marked ``process``: each test starts the seven nodes (or one) as separate processes.
"""

from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import time

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from test.conftest import once_per_run
from test.process.conftest import ROOT, node_cmd, reserve_domain
from uwv_analysis.bagio import read_bag
from uwv_sim import load_case, run_case

pytestmark = [pytest.mark.process, pytest.mark.ros]

DESIGN_TOPICS = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/uwv/odom': 'nav_msgs/msg/Odometry',
    '/uwv/ground_truth/odom': 'nav_msgs/msg/Odometry',
    '/uwv/reference': 'trajectory_msgs/msg/MultiDOFJointTrajectory',
    '/uwv/disturbance_estimate': 'geometry_msgs/msg/WrenchStamped',
    '/uwv/observer/gains': 'std_msgs/msg/Float64MultiArray',
    '/uwv/wrench_cmd': 'geometry_msgs/msg/WrenchStamped',
    '/uwv/thrusters/cmd': 'sensor_msgs/msg/JointState',
    '/uwv/wrench_allocated': 'geometry_msgs/msg/WrenchStamped',
    '/uwv/thrusters/state': 'sensor_msgs/msg/JointState',
    '/uwv/ground_truth/disturbance': 'geometry_msgs/msg/WrenchStamped',
}
DURATION = 3.0


def raw_messages(bag):
    """topic -> list of (log time, raw bytes), and topic -> type."""
    out, types = {}, {}
    with AnyReader([bag]) as r:
        for c in r.connections:
            types[c.topic] = c.msgtype
        for conn, t, data in r.messages():
            out.setdefault(conn.topic, []).append((t, bytes(data)))
    return out, types


@pytest.fixture(scope='module')
def two_runs(tmp_path_factory):
    """Two lockstep runs of the same case and seed, on domains of their own."""
    return once_per_run(tmp_path_factory, 'node_graph_two_runs', lambda: _two_runs(tmp_path_factory))


def _two_runs(tmp_path_factory):
    runs = []
    for i in range(2):
        bag = tmp_path_factory.mktemp(f'run{i}') / 'bag'
        with reserve_domain(37) as dom:
            env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID=str(dom))
            t0 = time.monotonic()
            out = subprocess.run(['bash', str(ROOT / 'scripts/run_scenario.sh'), 'nominal', 'anlpd', '--duration',
                                  str(DURATION), '--seed', '7', '--bag', str(bag)], cwd=ROOT, env=env,
                                 capture_output=True, text=True, timeout=240)
        runs.append((out, bag, time.monotonic() - t0))
    return runs


def test_all_seven_processes_exit_zero_and_metrics_printed(two_runs):
    out, bag, _ = two_runs[0]
    assert out.returncode == 0, out.stderr
    codes = dict(line.split() for line in (bag.parent / 'bag.logs' / 'exit_codes').read_text().splitlines())
    assert codes == {n: '0' for n in ('uwv_sim', 'uwv_estimator', 'uwv_trajectory', 'uwv_observer',
                                      'uwv_controller', 'uwv_allocator', 'uwv_recorder')}
    for key in ('RMSE_z', 'RMSE_psi', 'INT_z', 'INT_psi', str(bag)):
        assert key in out.stdout
    assert (bag / 'metadata.yaml').exists() and len(list(bag.glob('*.mcap'))) == 1
    # each forked process's command line, which /proc does not show: its console script, the
    # params files, its own arguments (the recorder at its nice level, writing this bag)
    commands = dict(line.split(' ', 1) for line in (bag.parent / 'bag.logs' / 'commands').read_text().splitlines())
    assert set(commands) == set(codes), commands
    recorder = shlex.split(commands['uwv_recorder'])
    assert recorder[:3] == ['nice', '-n', '10'] and recorder[3].endswith('/uwv-recorder'), recorder
    assert f'output:={bag}' in recorder and '--params-file' in recorder, recorder
    assert shlex.split(commands['uwv_sim'])[0].endswith('/uwv-sim'), commands['uwv_sim']


def test_bag_has_every_design_topic_with_its_type(two_runs):
    _, bag, _ = two_runs[0]
    msgs, types = raw_messages(bag)
    for topic, typ in DESIGN_TOPICS.items():
        assert types.get(topic) == typ, topic
        assert len(msgs.get(topic, [])) >= DURATION / 0.01, topic


def test_clock_steps_10ms_without_gap_and_every_cmd_has_its_odom(two_runs):
    _, bag, _ = two_runs[0]
    run = read_bag(bag)
    msgs, _ = raw_messages(bag)
    from uwv_sim.nodes.recorder_node import cdr_stamp_ns

    clock = np.array([cdr_stamp_ns(d) for _, d in msgs['/clock']])
    steps = int(round(DURATION / 0.01))
    np.testing.assert_array_equal(clock, np.arange(steps) * 10_000_000)
    odom = {cdr_stamp_ns(d) for _, d in msgs['/uwv/odom']}
    cmd = [cdr_stamp_ns(d) for _, d in msgs['/uwv/thrusters/cmd']]
    assert len(cmd) == steps and all(s in odom for s in cmd)
    assert run.t.size == steps


def test_ros_run_equals_in_process_run(two_runs):
    _, bag, _ = two_runs[0]
    b = read_bag(bag)
    r = run_case(load_case('nominal', 'anlpd', duration=DURATION, seed=7))
    assert b.t.size == r.t.size
    dz = np.abs(b.eta_true[:, 2] - r.eta_true[:, 2]).max()
    dpsi = np.abs(b.eta_true[:, 5] - r.eta_true[:, 5]).max()
    assert dz <= 1e-6 and dpsi <= 1e-6, (dz, dpsi)
    # the true disturbance the simulator publishes is the in-process one
    np.testing.assert_allclose(b.series['d_true_force'], r.d_true_force, rtol=0, atol=1e-9)
    for k, v in b.metrics().items():
        assert v == pytest.approx(r.metrics()[k], rel=1e-6, abs=1e-12, nan_ok=True)


def test_two_ros_runs_record_identical_data(two_runs):
    (_, bag_a, _), (out_b, bag_b, _) = two_runs
    assert out_b.returncode == 0, out_b.stderr
    a, _ = raw_messages(bag_a)
    b, _ = raw_messages(bag_b)
    # /uwv/sim/status carries the run's wall time; every data topic must match byte for byte
    for topic in DESIGN_TOPICS:
        assert [d for _, d in a[topic]] == [d for _, d in b[topic]], topic


def test_two_runs_at_once_on_the_same_domain_stay_apart(two_runs, ros_env, tmp_path):
    """Same ROS_DOMAIN_ID, same case, at the same time: each records exactly its solo run."""
    cmd = ['bash', str(ROOT / 'scripts/run_scenario.sh'), 'nominal', 'anlpd', '--duration', str(DURATION),
           '--seed', '7']
    procs = [subprocess.Popen(cmd + ['--bag', str(tmp_path / f'same{i}')], cwd=ROOT, env=ros_env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for i in range(2)]
    outs = []
    try:
        for p in procs:
            outs.append((p.communicate(timeout=240), p.returncode))
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
    solo, _ = raw_messages(two_runs[0][1])
    for i, ((_, err), rc) in enumerate(outs):
        assert rc == 0, err
        got, _ = raw_messages(tmp_path / f'same{i}')
        for topic in DESIGN_TOPICS:
            assert [d for _, d in got[topic]] == [d for _, d in solo[topic]], topic
    parts = {json.loads((tmp_path / f'same{i}.logs' / 'run.json').read_text())['dds_partition'] for i in range(2)}
    assert len(parts) == 2


def _one_line_error(proc_out: subprocess.CompletedProcess, name: str) -> str:
    lines = [ln for ln in proc_out.stderr.splitlines() if ln.startswith(name)]
    assert proc_out.returncode == 2, proc_out.stderr
    assert 'Traceback' not in proc_out.stderr
    assert len(lines) == 1, proc_out.stderr
    return lines[0]


@pytest.mark.parametrize('node, args, text', [
    ('uwv-controller', ['-p', 'vehicle.mass:=28'], 'vehicle.mass: expected a double'),
    ('uwv-controller', ['-p', 'controller.anlpd.b_p:=[20.0, 20.0]'], 'controller.anlpd.b_p: expected 6 numbers'),
    ('uwv-controller', ['-p', 'controller:=pid'], "controller: unknown controller 'pid'"),
    ('uwv-allocator', ['-p', 'thrusters.force_max:=[51.5]'], 'thrusters.force_max: expected 6 numbers'),
    ('uwv-sim', ['-p', 'scenario.duration:=-1.0'], 'scenario.duration: expected a number > 0'),
    ('uwv-observer', ['-p', 'observer.anlpd.mu2:=[5.0, 5.0, 5.0, 5.0, 5.0, .nan]'],
     'observer.anlpd.mu2: expected finite'),
    ('uwv-observer', ['-p', 'observer:=kalman'], "observer: unknown observer 'kalman'"),
    ('uwv-sim', ['-p', "events.thruster.name:=['V9']", '-p', 'events.thruster.start:=[1.0]', '-p',
                 'events.thruster.end:=[2.0]', '-p', 'events.thruster.efficiency:=[0.5]'],
     "events.thruster.name: unknown thruster 'V9'"),
    ('uwv-sim', ['-p', 'events.wrench.start:=[1.0]', '-p', 'events.wrench.end:=[2.0]'],
     'events.wrench.value: missing required parameter'),
    # a list rcl's parser refuses (an integer among doubles): rcl's error, the parameter named
    ('uwv-estimator', ['--params-file', '@mixed'], 'ROS 2 could not start: @mixed: sensors.imu.mount_rpy: ROS 2 '
     "cannot read this params file (Sequence should be of same type. Value type 'integer' do not belong at "
     'line_num 5): every entry of a list must be of one type (write 0.0, not 0'),
    ('uwv-estimator', ['-p', 'sensors.imu.mount_rpy:=[3.14, 0, 0]'], 'ROS 2 could not start: failed to initialize '
     'rcl'),
])
def test_bad_parameter_stops_the_node_with_one_line(ros_env, tmp_path, node, args, text):
    mixed = tmp_path / 'mixed.yaml'
    mixed.write_text('/**:\n  ros__parameters:\n    sensors:\n      imu:\n        mount_rpy: [3.14, 0, 0]\n')
    args = [str(mixed) if a == '@mixed' else a for a in args]
    text = text.replace('@mixed', str(mixed))
    out = subprocess.run(node_cmd(node, *args), env=ros_env, capture_output=True, text=True, timeout=120)
    line = _one_line_error(out, node.replace('-', '_'))
    assert text in line


def test_unknown_controller_in_the_script(ros_env, tmp_path):
    out = subprocess.run(['bash', str(ROOT / 'scripts/run_scenario.sh'), 'nominal', 'pid',
                          '--bag', str(tmp_path / 'b')],
                         cwd=ROOT, env=ros_env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "unknown controller 'pid'" in out.stderr
    assert not (tmp_path / 'b').exists()


def test_non_finite_odometry_is_rejected_and_nothing_goes_non_finite(start_run, ros_env):
    """A rogue publisher floods /uwv/odom with NaN poses during a run."""
    inject = (
        'import time, numpy as np, rclpy\n'
        'from uwv_ros import graph\n'
        'from uwv_wire import cdr\n'
        'from nav_msgs.msg import Odometry\n'
        'rclpy.init(); n = rclpy.create_node("rogue")\n'
        'p = n.create_publisher(Odometry, "/uwv/odom", graph.DATA_QOS)\n'
        'eta = np.array([0.0, 0.0, float("nan"), 0.0, 0.0, 0.0])\n'
        'end = time.monotonic() + 60; sent = 0; k = 0\n'
        'while time.monotonic() < end and sent < 300:\n'
        '    p.publish(cdr.write_odometry((k % 500) * 10_000_000, eta, np.zeros(6))); k += 1\n'
        '    if p.get_subscription_count() >= 3: sent += 1\n'
        '    time.sleep(0.002)\n'
        'print(sent, flush=True)\n'
    )
    # 30 s: 6-10 s of stepping after the start, time for the rogue to start, match the run's
    # readers and send its 300 (2-3 s)
    run = start_run('nominal', 'anlpd', '--duration', '30')
    run.wait_running()
    # the rogue joins the run's own DDS partition (outside it, it would reach nobody)
    env = dict(ros_env, FASTRTPS_DEFAULT_PROFILES_FILE=str(run.logs / 'fastdds_profile.xml'))
    rogue = subprocess.Popen([os.sys.executable, '-c', inject], env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.DEVNULL, text=True)
    try:
        sent = int(rogue.communicate(timeout=90)[0].strip() or 0)
        rc = run.wait()
    finally:
        if rogue.poll() is None:
            rogue.kill()
    assert sent >= 300, 'the rogue publisher never reached the nodes'
    # the run completes, and then fails: its bag holds messages no node of the run published
    assert rc == 1, run.stderr
    last = run.stderr.strip().splitlines()[-1]
    assert 'from a foreign publisher' in last and '/uwv/odom' in last, last
    for node in ('uwv_observer', 'uwv_controller'):
        log = (run.logs / f'{node}.log').read_text()
        assert 'rejected: /uwv/odom: non-finite pose[2] = nan' in log, node
    b = read_bag(run.bag)
    assert b.rejected > 0  # the NaN messages were on the wire and in the bag, and are skipped
    for name in ('x_true', 'tau', 'tau_eta', 'f_cmd', 'd_hat_force'):
        assert np.all(np.isfinite(b.series[name])), name


def test_killed_controller_stops_the_run_naming_it(start_run):
    run = start_run('nominal', 'anlpd', '--duration', '60', '--timeout', '2')
    run.wait_running()
    time.sleep(1.0)
    os.kill(run.pids()['uwv_controller'], signal.SIGKILL)
    t0 = time.monotonic()
    rc = run.wait(timeout=60)
    assert rc != 0
    assert 'uwv_controller died (killed by signal 9)' in run.stderr
    assert time.monotonic() - t0 < 30
    sim_log = (run.logs / 'uwv_sim.log').read_text()
    # either the script stopped the sim first, or the sim timed out on the silent topic
    assert 'stopped by signal' in sim_log or 'no /uwv/thrusters/cmd' in sim_log
    b = read_bag(run.bag)  # readable up to that point
    assert b.t.size > 50


@pytest.mark.alone  # every process gone within 5 s, the nice-10 recorder closing the bag
@pytest.mark.parametrize('composed', [False, True])
def test_sigint_stops_everything_within_5s_and_keeps_the_bag(start_run, composed):
    """Ctrl-C: every process gone within 5 s, exit 130, the bag complete; composed too, where
    the recorder node hands the rest to its bag writer through the pipe before it closes."""
    run = start_run('nominal', 'anlpd', '--duration', '60', *(('--composed',) if composed else ()))
    run.wait_running()
    time.sleep(1.0)
    pids = run.pids()
    assert len(pids) == (2 if composed else 7)
    t0 = time.monotonic()
    run.proc.send_signal(signal.SIGINT)
    rc = run.wait(timeout=30)
    elapsed = time.monotonic() - t0
    assert elapsed < 5.0, elapsed
    assert rc == 130
    for pid in pids.values():
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    b = read_bag(run.bag)  # complete: metadata written, readable, indexed
    assert (run.bag / 'metadata.yaml').exists()
    assert b.t.size > 50


@pytest.mark.alone  # realtime: paced by the wall clock, its silences measured
def test_realtime_mode_reports_command_delay(start_run, tmp_path):
    trace = tmp_path / 'trace'
    run = start_run('nominal', 'bs', '--duration', '3', '--realtime', env_extra={'UWV_TRACE': str(trace)})
    rc = run.wait()
    assert rc == 0, run.stderr
    line = next(ln for ln in (run.logs / 'uwv_sim.log').read_text().splitlines() if ln.startswith('uwv_sim: {'))
    summary = json.loads(line.split(': ', 1)[1])
    assert summary['mode'] == 'realtime'
    assert 0.0 < summary['delay_p99_ms'] < 100.0
    assert 0.8 < summary['realtime_factor'] < 1.2  # paced by the wall clock
    # The ground truth is published after the step's command (off the sensors -> command path),
    # still once per step with the step's stamp; the odometry once per step.
    with AnyReader([run.bag]) as reader:
        stamps: dict[str, list[int]] = {}
        for conn, t, _raw in reader.messages():
            stamps.setdefault(conn.topic, []).append(t)
    steps = [k * 10_000_000 for k in range(300)]
    for topic in ('/uwv/ground_truth/odom', '/uwv/thrusters/state', '/uwv/ground_truth/disturbance', '/uwv/odom'):
        assert sorted(stamps[topic]) == steps, topic
    # The estimator goes on the IMU reading that names the step, not on /clock: /uwv/odom is
    # published inside the IMU callback (trace events R ... P ... r) in nearly every step.
    events = [ln.split(' ', 2) for ln in (trace / 'uwv_estimator.trace').read_text().splitlines()]
    inside, callback = 0, None
    for _t, ev, topic in events:
        if ev == 'R':
            callback = topic
        elif ev == 'r':
            callback = None
        elif ev == 'P' and topic == '/uwv/odom':
            inside += callback == '/uwv/sensors/imu'
    assert inside >= 0.95 * 300, inside
    sim = [ln.split(' ', 2) for ln in (trace / 'uwv_sim.trace').read_text().splitlines()]
    order = [topic for _t, ev, topic in sim if ev in 'PR' and topic in ('/uwv/thrusters/cmd', '/uwv/ground_truth/odom')]
    after = sum(a == '/uwv/thrusters/cmd' and b == '/uwv/ground_truth/odom' for a, b in zip(order, order[1:]))
    assert after >= 0.9 * 300, after  # the truth of step k follows the command of step k


# -- offline analysis of the recorded bags (issue 4) ------------------------------------


def test_uwv_analyze_metrics_equal_in_process(two_runs):
    _, bag, _ = two_runs[0]
    out = subprocess.run([os.sys.executable, '-m', 'uwv_analysis.analyze', str(bag), '--json'], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    row = json.loads(out.stdout)[0]
    assert row['scenario'] == 'nominal' and row['controller'] == 'anlpd'
    assert row['command_gaps'] == [] and row['longest_command_gap_s'] == 0.0  # lockstep: a command every step
    ref = run_case(load_case('nominal', 'anlpd', duration=DURATION, seed=7)).metrics()
    for k, v in ref.items():
        assert row[k] == pytest.approx(v, rel=1e-6, abs=1e-12, nan_ok=True), k  # est_*: NaN for a 3 s run


def test_figures_from_a_short_run(two_runs, tmp_path):
    from uwv_analysis.figures import axes_count

    _, bag, _ = two_runs[0]
    out = subprocess.run([os.sys.executable, '-m', 'uwv_analysis.analyze', str(bag), '--figures', str(tmp_path)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    expected = {'tracking_nominal.png': 6, 'gains_anlpd.png': 4, 'disturbance_anlpd.png': 2}
    from PIL import Image

    for name, n in expected.items():
        png = tmp_path / name
        with Image.open(png) as im:
            im.load()  # decodes
            assert im.size[0] > 400 and im.size[1] > 200
        assert axes_count(png) == n, name


def test_recorder_killed_with_sigkill_bag_still_analysable(start_run):
    run = start_run('nominal', 'abs', '--duration', '60', '--timeout', '2')
    run.wait_running()
    # killed once the bag on disk holds about 4 s of the run (the recorder's chunks reach the
    # disk at least every second, ~0.35 MB per simulated second), not after a fixed wall time:
    # beside other tests the nice-10 recorder can be that far behind the loop. Past 1.5 MB a
    # whole chunk is on disk: a chunk closes at 1 MiB at the most (rosbags' writer), and a
    # recorder catching up can fill one before its once-a-second close; at 1,000,000 bytes the
    # file was once exactly 1,048,576 bytes, the first chunk cut by a buffered write, nothing to
    # analyse (exit 1, as it should for a bag with no complete chunk)
    end = time.monotonic() + 60
    while sum(f.stat().st_size for f in run.bag.glob('*.mcap')) < 1_500_000:
        assert time.monotonic() < end and run.proc.poll() is None, 'the bag never reached 1.5 MB on disk'
        time.sleep(0.1)
    os.kill(run.pids()['uwv_recorder'], signal.SIGKILL)
    rc = run.wait(timeout=60)
    assert rc != 0 and 'uwv_recorder died (killed by signal 9)' in run.stderr
    assert not (run.bag / 'metadata.yaml').exists()
    out = subprocess.run([os.sys.executable, '-m', 'uwv_analysis.analyze', str(run.bag)], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr  # something could be computed
    assert 'did not close the bag' in out.stdout
    b = read_bag(run.bag)
    assert b.t.size > 100 and np.isfinite(b.metrics()['rmse_z_m'])
