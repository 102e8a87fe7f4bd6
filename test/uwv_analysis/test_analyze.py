"""uwv-analyze on bags written inside the test (rosbags writer + the CDR writers; no ROS)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from uwv_analysis.analyze import main as analyze_main
from uwv_analysis.bagio import BagError, read_bag
from uwv_wire import cdr

# computation only (no ROS, no clock): run beside the alone tests at the idle CPU priority (scripts/test.sh)
pytestmark = pytest.mark.background

STEPS = 6000
T = np.arange(STEPS) * 0.01


def write_bag(path, z_true, z_ref, tau_z, psi_true=None, psi_ref=None, topics=None, scenario='nominal',
              controller='bs', observer=None, dz_ref=None, imu=None, events=None):
    """A bag of STEPS steps; ``imu``: a list of serialised sensor_msgs/Imu written besides,
    one a step while they last; ``events``: serialised rcl_interfaces/ParameterEvent, each
    written at its own stamp."""
    store = get_typestore(Stores.ROS2_JAZZY)
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    w.set_custom_data('uwv.scenario', scenario)
    w.set_custom_data('uwv.controller', controller)
    if observer is not None:
        w.set_custom_data('uwv.observer', observer)
    w.open()
    types = {
        '/uwv/odom': 'nav_msgs/msg/Odometry',  # the estimate: here equal to the truth
        '/uwv/ground_truth/odom': 'nav_msgs/msg/Odometry',
        '/uwv/reference': 'trajectory_msgs/msg/MultiDOFJointTrajectory',
        '/uwv/controller/tau_eta': 'geometry_msgs/msg/WrenchStamped',
        '/uwv/observer/gains': 'std_msgs/msg/Float64MultiArray',
    }
    topics = topics or list(types)
    conns = {t: w.add_connection(t, types[t], typestore=store) for t in topics}
    if imu is not None:
        conns['/uwv/sensors/imu'] = w.add_connection('/uwv/sensors/imu', 'sensor_msgs/msg/Imu', typestore=store)
    if events is not None:
        ev_conn = w.add_connection('/parameter_events', 'rcl_interfaces/msg/ParameterEvent', typestore=store)
        for raw in events:
            w.write(ev_conn, cdr.CdrReader(raw).stamp_ns(), raw)
    psi_true = np.zeros(STEPS) if psi_true is None else psi_true
    psi_ref = np.zeros(STEPS) if psi_ref is None else psi_ref
    dz_ref = np.zeros(STEPS) if dz_ref is None else dz_ref
    for k in range(STEPS):
        ns = k * 10_000_000
        eta = np.array([0, 0, z_true[k], 0, 0, psi_true[k]])
        ref = np.array([0, 0, z_ref[k], 0, 0, psi_ref[k]])
        data = {
            '/uwv/odom': cdr.write_odometry(ns, eta, np.zeros(6)),
            '/uwv/ground_truth/odom': cdr.write_odometry(ns, eta, np.zeros(6)),
            '/uwv/reference': cdr.write_reference(ns, ref, np.array([0, 0, dz_ref[k], 0, 0, 0]), np.zeros(6)),
            '/uwv/controller/tau_eta': cdr.write_wrench(ns, [0, 0, tau_z[k], 0, 0, 0.5], 'world_ned'),
            '/uwv/observer/gains': cdr.write_gains(np.full(12, 0.5 + k * 1e-4)),
        }
        for t in topics:
            w.write(conns[t], ns, data[t])
        if imu is not None and k < len(imu):
            w.write(conns['/uwv/sensors/imu'], ns, imu[k])
    w.close()
    return path


def test_constant_error_and_constant_input(tmp_path):
    e = -0.0123
    bag = write_bag(tmp_path / 'b', np.full(STEPS, 0.3 + e), np.full(STEPS, 0.3), np.full(STEPS, -11.6))
    m = read_bag(bag).metrics()
    assert m['rmse_z_m'] == pytest.approx(abs(e), rel=1e-12)
    assert m['rmse_z_true_m'] == pytest.approx(abs(e), rel=1e-12)
    assert m['int_z'] == pytest.approx(11.6 * 47.0, rel=1e-9)
    assert m['int_psi'] == pytest.approx(0.5 * 47.0, rel=1e-9)
    assert m['rmse_psi_deg'] == pytest.approx(0.0, abs=1e-12)


def test_sine_error_gives_amplitude_over_root_two(tmp_path):
    amp = 0.02
    err = amp * np.sin(2 * math.pi * 0.25 * T)  # 15 whole periods in 60 s
    yaw_err = math.radians(1.5) * np.sin(2 * math.pi * 0.5 * T)
    bag = write_bag(tmp_path / 'b', 0.2 + err, np.full(STEPS, 0.2), np.zeros(STEPS), yaw_err + 1.0, np.full(STEPS, 1.0))
    m = read_bag(bag).metrics()
    assert m['rmse_z_m'] == pytest.approx(amp / math.sqrt(2), rel=1e-6)
    assert m['rmse_psi_deg'] == pytest.approx(1.5 / math.sqrt(2), rel=1e-6)


def test_window_is_an_option_and_json_output(tmp_path, capsys):
    bag = write_bag(tmp_path / 'b', np.full(STEPS, 0.3), np.full(STEPS, 0.3), np.full(STEPS, 2.0))
    assert analyze_main([str(bag), '--json', '--t1', '10', '--t2', '20']) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows[0]['int_z'] == pytest.approx(20.0, rel=1e-9)
    assert rows[0]['scenario'] == 'nominal' and rows[0]['controller'] == 'bs'
    assert rows[0]['k1_z'] == pytest.approx(0.5 + 5999e-4)


def test_missing_topic_reported_and_the_rest_computed(tmp_path, capsys):
    bag = write_bag(tmp_path / 'b', np.full(STEPS, 0.31), np.full(STEPS, 0.3), np.zeros(STEPS),
                    topics=['/uwv/odom', '/uwv/ground_truth/odom', '/uwv/reference'])
    run = read_bag(bag)
    assert any('/uwv/controller/tau_eta' in p for p in run.problems)
    assert analyze_main([str(bag), '--csv', str(tmp_path / 'out.csv')]) == 0  # RMSE could be computed
    out = capsys.readouterr().out
    assert 'missing topics' in out and '/uwv/controller/tau_eta' in out
    assert 'n/a' in out  # INT not computable
    lines = (tmp_path / 'out.csv').read_text().splitlines()
    assert lines[0].startswith('bag,scenario,controller') and len(lines) == 2


def test_an_output_that_cannot_be_written_is_one_line_after_the_metrics(tmp_path, capsys):
    bag = write_bag(tmp_path / 'b', np.full(STEPS, 0.31), np.full(STEPS, 0.3), np.zeros(STEPS),
                    topics=['/uwv/odom', '/uwv/ground_truth/odom', '/uwv/reference'])
    for option, where in (('--csv', tmp_path / 'no' / 'out.csv'), ('--report', tmp_path / 'no' / 'r.md')):
        assert analyze_main([str(bag), option, str(where)]) == 1
        out, err = capsys.readouterr()
        assert 'RMSE_z' in out  # the metrics were printed before
        assert err.strip().splitlines()[-1] == f'uwv-analyze: cannot write {where} (No such file or directory)'


def test_nothing_computable_exits_non_zero(tmp_path, capsys):
    bag = write_bag(tmp_path / 'b', np.full(STEPS, 0.3), np.full(STEPS, 0.3), np.zeros(STEPS),
                    topics=['/uwv/observer/gains'])
    assert analyze_main([str(bag)]) == 1
    err = capsys.readouterr().err
    assert 'no /uwv/ground_truth/odom' in err and 'Traceback' not in err


def test_empty_bag_and_not_a_bag(tmp_path, capsys):
    store = get_typestore(Stores.ROS2_JAZZY)
    w = Writer(tmp_path / 'empty', version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    w.add_connection('/uwv/odom', 'nav_msgs/msg/Odometry', typestore=store)
    w.close()
    with pytest.raises(BagError, match='empty bag'):
        read_bag(tmp_path / 'empty')
    (tmp_path / 'folder').mkdir()
    (tmp_path / 'folder' / 'notes.txt').write_text('hello')
    assert analyze_main([str(tmp_path / 'folder'), str(tmp_path / 'missing')]) == 1
    err = capsys.readouterr().err
    assert 'not a bag (no .mcap file in the folder)' in err and 'no such bag' in err
    (tmp_path / 'x.mcap').write_bytes(b'not mcap at all')
    with pytest.raises(BagError, match='not a readable MCAP file'):
        read_bag(tmp_path / 'x.mcap')


def test_cut_short_bag_like_a_killed_recorder(tmp_path, capsys):
    """No metadata.yaml and the file cut mid-record: what was written before is recovered."""
    bag = write_bag(tmp_path / 'b', np.full(STEPS, 0.3), np.full(STEPS, 0.3), np.full(STEPS, 1.0))
    mcap = next(bag.glob('*.mcap'))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: int(len(data) * 0.6)])
    (bag / 'metadata.yaml').unlink()
    run = read_bag(bag)
    assert 0 < run.t.size < STEPS
    assert any('did not close the bag' in p for p in run.problems)
    assert any('ends inside a record' in p for p in run.problems)
    assert analyze_main([str(bag)]) == 0
    assert run.info.get('scenario') is None  # the label was in metadata.yaml; the folder name is not a case


def test_a_bag_still_being_recorded_says_so(tmp_path):
    """No metadata.yaml while a run's supervisor holds its bag's lock (``<bag>.logs/run.lock``,
    as ``claim_bag`` takes it): the note says the run is still going, with the supervisor's pid,
    not that the recorder was killed; once the lock is let go, the killed-recorder note again."""
    import fcntl

    from uwv_bringup.launch import claim_bag

    bag = write_bag(tmp_path / 'b', np.full(STEPS, 0.3), np.full(STEPS, 0.3), np.full(STEPS, 1.0))
    (bag / 'metadata.yaml').unlink()
    writing = tmp_path / 'live'
    claimed, lock = claim_bag(writing, named=True)
    try:
        bag.rename(writing)
        run = read_bag(writing)
        assert any(p.startswith(f'no metadata.yaml yet: the run is still going (supervisor pid {os.getpid()} holds '
                                f'{writing}.logs/run.lock)') for p in run.problems), run.problems
        assert run.t.size == STEPS
    finally:
        fcntl.flock(lock, fcntl.LOCK_UN)
        lock.close()
    assert any('did not close the bag (killed?)' in p for p in read_bag(writing).problems)


def test_analyze_cli_runs_as_a_process(tmp_path):
    bag = write_bag(tmp_path / 'nominal_abs_x', np.full(STEPS, 0.3), np.full(STEPS, 0.3), np.full(STEPS, 1.0))
    (bag / 'metadata.yaml').unlink()  # label falls back to the folder name
    out = subprocess.run([sys.executable, '-m', 'uwv_analysis.analyze', str(bag), '--report', str(tmp_path / 'r.md')],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert 'nominal' in out.stdout and 'abs' in out.stdout
    report = (tmp_path / 'r.md').read_text()
    assert 'Table 5' in report and 'Table 8' in report and '1 of 1 bags matched' in report


def _status(summary: dict) -> bytes:
    """A std_msgs/String 'done {...}' as the simulator publishes it (CDR, little-endian)."""
    import struct

    text = ('done ' + json.dumps(summary)).encode() + b'\0'
    return b'\x00\x01\x00\x00' + struct.pack('<I', len(text)) + text


def write_run_bag(path, steps: int, short: dict[str, int], mode: str = 'lockstep'):
    """A bag with the simulator's end-of-run record and `short` topics cut to fewer messages."""
    store = get_typestore(Stores.ROS2_JAZZY)
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    odom = w.add_connection('/uwv/ground_truth/odom', 'nav_msgs/msg/Odometry', typestore=store)
    tau = w.add_connection('/uwv/controller/tau_eta', 'geometry_msgs/msg/WrenchStamped', typestore=store)
    status = w.add_connection('/uwv/sim/status', 'std_msgs/msg/String', typestore=store)
    for k in range(steps):
        ns = k * 10_000_000
        if k < short.get('/uwv/ground_truth/odom', steps):
            w.write(odom, ns, cdr.write_odometry(ns, np.zeros(6), np.zeros(6)))
        if k < short.get('/uwv/controller/tau_eta', steps):
            w.write(tau, ns, cdr.write_wrench(ns, [0, 0, 1.0, 0, 0, 0], 'world_ned'))
    w.write(status, steps * 10_000_000, _status({'steps': steps, 'mode': mode}))
    w.close()
    return path


def test_incomplete_bag_is_reported_per_topic_with_the_expected_count(tmp_path, capsys):
    # (tau_eta past t = 3 s: an INT to compute; one that ends before has none, and the run then
    # has no metric at all, exit 1)
    bag = write_run_bag(tmp_path / 'b', 500, {'/uwv/controller/tau_eta': 387})
    run = read_bag(bag)
    assert run.summary == {'steps': 500, 'mode': 'lockstep'}
    assert run.incomplete['/uwv/controller/tau_eta'] == (387, 500)
    assert '/uwv/ground_truth/odom' not in run.incomplete
    assert analyze_main([str(bag)]) == 0  # reported, not fatal
    out = capsys.readouterr().out
    assert 'incomplete bag' in out and '/uwv/controller/tau_eta 387 of 500' in out


def test_realtime_bag_expects_only_the_simulators_topics_per_step(tmp_path):
    complete = read_bag(write_run_bag(tmp_path / 'a', 200, {'/uwv/controller/tau_eta': 150}, mode='realtime'))
    assert '/uwv/controller/tau_eta' not in complete.incomplete
    short = read_bag(write_run_bag(tmp_path / 'b', 200, {'/uwv/ground_truth/odom': 199}, mode='realtime'))
    assert short.incomplete['/uwv/ground_truth/odom'] == (199, 200)


def test_bag_without_end_of_run_record_says_counts_unchecked(tmp_path):
    bag = write_bag(tmp_path / 'b', np.full(STEPS, 0.3), np.full(STEPS, 0.3), np.zeros(STEPS))
    run = read_bag(bag)
    assert run.summary is None and not run.incomplete
    assert any('no end-of-run record' in p for p in run.problems)


def write_vehicle_bag(path, z, z_ref, tau_z, t0_ns: int, lead: int = 3):
    """A bag as ``run_vehicle.sh`` records it on a vehicle's drivers: no simulator topics (the
    channels exist, as the recorder opens them, but hold nothing), wall-clock stamps, the
    trajectory's first reference at ``t0_ns`` and the first state ``lead`` steps later (the
    estimator's first step with both sensors heard)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    w.set_custom_data('uwv.scenario', 'nominal')
    w.set_custom_data('uwv.controller', 'abs')
    w.open()
    types = {'/uwv/odom': 'nav_msgs/msg/Odometry', '/uwv/reference': 'trajectory_msgs/msg/MultiDOFJointTrajectory',
             '/uwv/controller/tau_eta': 'geometry_msgs/msg/WrenchStamped',
             '/uwv/ground_truth/odom': 'nav_msgs/msg/Odometry', '/uwv/sim/status': 'std_msgs/msg/String',
             '/uwv/ground_truth/disturbance': 'geometry_msgs/msg/WrenchStamped',
             '/uwv/thrusters/state': 'sensor_msgs/msg/JointState'}
    conns = {t: w.add_connection(t, ty, typestore=store) for t, ty in types.items()}
    for k in range(z_ref.size):
        ns = t0_ns + k * 10_000_000
        w.write(conns['/uwv/reference'], ns, cdr.write_reference(ns, np.array([0, 0, z_ref[k], 0, 0, 0.0]),
                                                                 np.zeros(6), np.zeros(6)))
        if k >= lead:
            w.write(conns['/uwv/odom'], ns, cdr.write_odometry(ns, np.array([0, 0, z[k], 0, 0, 0.0]), np.zeros(6)))
            w.write(conns['/uwv/controller/tau_eta'], ns, cdr.write_wrench(ns, [0, 0, tau_z[k], 0, 0, 0.25],
                                                                           'world_ned'))
    w.close()
    return path


def test_a_vehicle_bag_is_analysed_on_its_estimated_state_from_the_first_reference(tmp_path, capsys):
    """A pool run has no ground truth and a clock that does not start at 0: the steps are the
    odometry's, t = 0 is the trajectory's first reference, and the paper's metrics come from
    the estimated state (as the paper computed them), with the INT window [3, 50] s counted
    from that t = 0. The numbers are checked against a direct computation on the arrays."""
    rng = np.random.default_rng(7)
    n, lead, t0 = 4000, 3, 1_765_800_123_450_000_000  # 40 s; a wall clock in ns
    z_ref = 0.3 + 0.1 * np.sin(np.arange(n) * 0.01)
    z = z_ref + rng.normal(0.0, 0.004, n)
    tau = rng.normal(-10.0, 2.0, n)
    run = read_bag(write_vehicle_bag(tmp_path / 'pool_run1', z, z_ref, tau, t0, lead))
    assert run.origin_ns == t0 and not run.has_truth and run.state_source == 'estimated'
    np.testing.assert_allclose(run.t, np.arange(lead, n) * 0.01, atol=1e-9)
    m = run.metrics()
    assert m['rmse_z_m'] == pytest.approx(np.sqrt(np.mean((z[lead:] - z_ref[lead:]) ** 2)), rel=1e-12)
    k3 = 300  # t = 3 s, from the first reference; the window ends with the 40 s run
    assert m['int_z'] == pytest.approx(np.sum(np.abs(tau[k3:])) * 0.01, rel=1e-9)
    assert m['int_psi'] == pytest.approx(0.25 * 37.0, rel=1e-9)
    assert math.isnan(m['rmse_z_true_m']) and math.isnan(m['est_rmse_z_n'])
    # what it says: a run without the simulator, and nothing missing or disagreeing that a
    # vehicle cannot have (the empty simulator channels agree with the file's summary)
    text = '; '.join(run.problems)
    assert 'a run without uwv-sim' in text and 'disagrees' not in text
    missing = next(p for p in run.problems if p.startswith('missing topics'))  # this bag has three topics
    assert '/uwv/wrench_cmd' in missing
    assert not any(t in missing for t in ('/uwv/ground_truth/odom', '/uwv/ground_truth/disturbance',
                                          '/uwv/thrusters/state'))
    assert analyze_main([str(tmp_path / 'pool_run1'), '--json']) == 0
    row = json.loads(capsys.readouterr().out)[0]
    assert row['state'] == 'estimated' and row['scenario'] == 'nominal' and row['controller'] == 'abs'
    assert row['max_error_z_m'] == pytest.approx(np.max(np.abs(z[lead:] - z_ref[lead:])), rel=1e-12)


def test_a_simulator_bag_keeps_its_own_clock_and_the_true_state(tmp_path):
    bag = write_bag(tmp_path / 'b', np.full(STEPS, 0.31), np.full(STEPS, 0.3), np.zeros(STEPS))
    run = read_bag(bag)
    assert run.has_truth and run.state_source == 'true' and run.origin_ns == 0
    assert run.t[0] == 0.0 and run.t[-1] == pytest.approx(59.99)


def test_the_report_keeps_each_observers_runs_apart(tmp_path):
    """Bags of the same paper case with two observers (run_paper.sh --observer): one set of
    tables per observer, each with its own run's numbers, never one standing in for the other."""
    a = write_bag(tmp_path / 'a', np.full(STEPS, 0.31), np.full(STEPS, 0.3), np.full(STEPS, 2.0),
                  scenario='parametric', controller='abs', observer='agsta_eso')
    b = write_bag(tmp_path / 'b', np.full(STEPS, 0.32), np.full(STEPS, 0.3), np.full(STEPS, 2.0),
                  scenario='parametric', controller='abs', observer='my_leso:LinearEso')
    assert analyze_main([str(a), str(b), '--report', str(tmp_path / 'r.md')]) == 0
    report = (tmp_path / 'r.md').read_text()
    agsta, leso = report.split('## With the observer `my_leso:LinearEso`')
    assert "## With the AGSTA-ESO (the paper's)" in agsta
    assert '0.0100 / 0.0031' in agsta and '0.0200 / 0.0031' in leso  # RMSE_z of each run / the paper's ABS
    assert analyze_main([str(a), '--report', str(tmp_path / 'one.md')]) == 0
    assert '## With' not in (tmp_path / 'one.md').read_text()  # the paper's observer alone: as before


def test_a_folder_of_bags_stands_for_its_bags_and_the_logs_beside_them_are_no_bags(tmp_path, capsys):
    """run_paper.sh writes bags/paper_<time>/<case> and <case>.logs beside each: the folder
    stands for its bags, and the README's glob (paper_*/*_*, which matches the logs too) reads
    the bags alone. Before, both failed: 'not a bag (no .mcap file in the folder)', exit 1."""
    paper = tmp_path / 'paper_20261218T040219Z'
    paper.mkdir()
    for name, z in (('nominal_bs', 0.31), ('nominal_abs', 0.305)):
        write_bag(paper / name, np.full(STEPS, z), np.full(STEPS, 0.3), np.zeros(STEPS), controller=name[8:])
        (paper / f'{name}.logs').mkdir()
        (paper / f'{name}.logs' / 'uwv_sim.log').write_text('[INFO] ...')
    assert analyze_main([str(paper), '--json']) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r['controller'] for r in rows] == ['abs', 'bs']  # in name order
    assert [r['rmse_z_m'] for r in rows] == [pytest.approx(0.005, rel=1e-9), pytest.approx(0.01, rel=1e-9)]
    assert analyze_main([*map(str, sorted(paper.glob('*_*'))), '--json']) == 0
    assert len(json.loads(capsys.readouterr().out)) == 2
    assert analyze_main([str(paper / 'nominal_bs.logs')]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"uwv-analyze: {paper / 'nominal_bs.logs'}: a run's node logs, not a bag "
                   f"(the run's bag is {paper / 'nominal_bs'})"], err


@pytest.mark.parametrize('move_end, says', [
    (20.0, 'settling after moves [s] 2.00'),  # the move ends at 20 s, the error is in the band from 22 s
    (None, 'settling after moves [s] none (the run ends before a move is over)'),
    (False, 'settling after moves [s] none (no move)'),
])
def test_settling_says_whether_a_move_ended_in_the_run(tmp_path, capsys, move_end, says):
    """A depth move from 10 s: ending at 20 s (the error leaves the 2 mm band until 22 s),
    still going when the run ends, or no move at all; the hold before it is one hold in each."""
    if move_end is False:
        z_ref, dz = np.full(STEPS, 0.3), np.zeros(STEPS)
    else:
        end = 60.0 if move_end is None else move_end
        dz = np.where((T >= 10.0) & (T < end), 0.01, 0.0)
        z_ref = 0.3 + 0.01 * np.clip(T - 10.0, 0.0, end - 10.0)
    z = z_ref + np.where((T >= 10.0) & (T < 22.0), 0.005, 0.0)
    bag = write_bag(tmp_path / 'b', z, z_ref, np.zeros(STEPS), dz_ref=dz)
    assert analyze_main([str(bag)]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.strip().startswith('z:'))
    assert says in line, line


def _turning_imu(bias_deg_s: float, n: int = STEPS) -> list[bytes]:
    """IMU readings of a vehicle turning at 10 deg/s (the heading wrapping through +-180 deg),
    the gyro reading the turn plus ``bias_deg_s``; readings 100-109 are left out (a gap under
    the 0.5 s that starts a new stretch), and reading 50 has a quaternion that is not unit."""
    out = []
    for k in range(n):
        if 100 <= k < 110:
            continue
        psi = math.radians(10.0 * k * 0.01)
        q = [0.0, 0.0, math.sin(psi / 2), math.cos(psi / 2)]
        if k == 50:
            q = [0.0, 0.0, 0.5, 0.5]
        out.append(cdr.write_imu(k * 10_000_000, q, [0.0, 0.0, math.radians(10.0 + bias_deg_s)], 0.0, 0.0))
    return out


@pytest.mark.parametrize('bias', [0.0, 0.5])
def test_the_gyro_bias_over_a_bags_imu_readings_is_reported(tmp_path, capsys, bias):
    """The gyro's bias about the heading, from the bag's IMU readings (60 s turning, so 600 deg:
    the heading wraps): measured to 1e-6 deg/s, in the JSON; beyond 0.1 deg/s a note."""
    bag = write_bag(tmp_path / 'b', np.full(STEPS, 0.3), np.full(STEPS, 0.3), np.full(STEPS, -11.6),
                    imu=_turning_imu(bias))
    run = read_bag(bag)
    b, se, span = run.gyro_bias
    # (the non-unit reading left out, or its heading jump would show in the error)
    assert math.degrees(b) == pytest.approx(bias, abs=1e-6) and se < 1e-9
    assert span == pytest.approx(59.99, abs=1e-6)  # one stretch: the 0.11 s gap is under 0.5 s
    assert analyze_main([str(bag), '--json']) == 0
    row = json.loads(capsys.readouterr().out)[0]
    assert row['gyro_bias_deg_s'] == pytest.approx(bias, abs=1e-6)
    notes = [p for p in row['problems'] if p.startswith('/uwv/sensors/imu: ')]
    if bias:
        assert len(notes) == 1 and notes[0].startswith('/uwv/sensors/imu: a gyro bias of +0.50 deg/s about the heading')
        assert run.gyro_problem and run.gyro_problem in notes[0]
    else:
        assert notes == [] and run.gyro_problem is None


def test_a_bag_without_imu_readings_has_no_gyro_bias(tmp_path, capsys):
    bag = write_bag(tmp_path / 'b', np.full(STEPS, 0.3), np.full(STEPS, 0.3), np.full(STEPS, -11.6))
    assert read_bag(bag).gyro_bias is None
    assert analyze_main([str(bag), '--json']) == 0
    assert math.isnan(json.loads(capsys.readouterr().out)[0]['gyro_bias_deg_s'])


def _parameter_event(store, ns: int, node: str, changed=(), new=()):
    """A serialised rcl_interfaces/ParameterEvent: ``changed``/``new`` are (name, [doubles])."""
    from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
    from rosbags.typesys.stores.ros2_jazzy import rcl_interfaces__msg__Parameter as Param
    from rosbags.typesys.stores.ros2_jazzy import rcl_interfaces__msg__ParameterEvent as Event
    from rosbags.typesys.stores.ros2_jazzy import rcl_interfaces__msg__ParameterValue as Value

    def param(name, values):
        v = Value(type=8, bool_value=False, integer_value=0, double_value=0.0, string_value='',
                  byte_array_value=np.zeros(0, np.uint8), bool_array_value=np.zeros(0, bool),
                  integer_array_value=np.zeros(0, np.int64), double_array_value=np.asarray(values, float),
                  string_array_value=[])
        return Param(name=name, value=v)

    ev = Event(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), node=node,
               new_parameters=[param(*p) for p in new], changed_parameters=[param(*p) for p in changed],
               deleted_parameters=[])
    return bytes(store.serialize_cdr(ev, 'rcl_interfaces/msg/ParameterEvent'))


def test_parameter_changes_are_listed_and_the_rmse_between_them_is_each_parts_own(tmp_path, capsys):
    """Two gain changes at 20 s and 40 s, a constant depth error of 1, 3 and 2 cm in the three
    parts: each change listed with its node, name and value, and RMSE_z between them exactly
    those errors (the run's RMSE mixes them). A declaration event is not a change. The CDR check
    the recorder keeps events by agrees."""
    store = get_typestore(Stores.ROS2_JAZZY)
    err = np.where(T < 20.0, 0.01, np.where(T < 40.0, 0.03, 0.02))
    gamma, lam = ('controller.bs.gamma', [1, 1, 4, 2, 2, 9]), ('observer.abs.Lambda', [3.0] * 6)
    events = [_parameter_event(store, 20 * 10**9, '/uwv/uwv_controller', changed=[gamma]),
              _parameter_event(store, 40 * 10**9, '/uwv/uwv_observer', changed=[lam])]
    declared = _parameter_event(store, 10 * 10**9, '/uwv/uwv_x', new=[('a.b', [1.0])])
    assert [cdr.parameter_event_changes(e) for e in (*events, declared)] == [True, True, False]
    path = write_bag(tmp_path / 'b', 0.3 + err, np.full(STEPS, 0.3), np.zeros(STEPS), events=events)
    from uwv_analysis.analyze import analyze_run

    row = analyze_run(read_bag(path))
    assert [(c['t_s'], c['node'], c['name'], c['value'][2]) for c in row['parameter_changes']] == [
        (20.0, '/uwv/uwv_controller', 'controller.bs.gamma', 4.0),
        (40.0, '/uwv/uwv_observer', 'observer.abs.Lambda', 3.0)]
    segs = row['between_changes']
    assert [s['steps'] for s in segs] == [2000, 2000, 2000]
    assert [s['rmse_z_m'] for s in segs] == pytest.approx([0.01, 0.03, 0.02], abs=1e-12)
    assert analyze_main([str(path), '--figures', str(tmp_path / 'fig')]) == 0
    out = capsys.readouterr().out
    assert 'parameter set at t = 20.00 s: /uwv/uwv_controller controller.bs.gamma = [1, 1, 4, 2, 2, 9]' in out
    assert 'between changes, t in [20.00, 40.00] s: RMSE_z 0.03000 m' in out
    from uwv_analysis.figures import figure_counts

    # the tracking figure marks both times, on each of its 6 axes
    assert figure_counts(tmp_path / 'fig' / 'tracking_nominal.png') == {'axes': 6, 'marks': 2}
