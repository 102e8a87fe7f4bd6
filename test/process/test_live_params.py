"""Parameters set while the nodes run: taken live (the controller's gains) or refused with the
reason, never "successful" and ignored; recorded in the bag; read by uwv-analyze.

First the guard (``uwv_ros.live``) on a node in this process, then ``scripts/param.sh`` against
``run_vehicle.sh`` on the stand-in drivers, as a user tunes the gains in the pool.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from test.process.conftest import ROOT, standin_driver
from test.process.test_vehicle_side import LOOP, _start_vehicle, _stop, _wait_for_text

pytestmark = [pytest.mark.process, pytest.mark.ros]

rclpy = pytest.importorskip('rclpy')
PARAM = ROOT / 'scripts' / 'param.sh'


def test_the_guard_takes_the_live_group_checked_and_refuses_the_rest_with_the_reason(context):
    """Only the live group is taken, each call checked whole before anything is applied; a
    start-only key, any other parameter, a bad value and a failing apply are refusals that
    say why, and change neither the stored value nor what was applied."""
    from rclpy.parameter import Parameter

    from uwv_dynamics.errors import ConfigError
    from uwv_ros.live import LiveGroup, guard

    node = rclpy.create_node('uwv_demo', namespace='uwv', context=context)
    try:
        node.declare_parameter('gain.k', [1.0, 2.0])
        node.declare_parameter('gain.k0', 0.5)
        node.declare_parameter('other.mass', 11.5)
        applied: list = []

        def check(values):
            if any(v < 0 for v in values['k']):
                raise ConfigError('gain.k: expected every entry >= 0')
            return tuple(values['k'])

        def apply(checked, new):
            if checked[0] == 99.0:
                raise RuntimeError('the law could not take it')
            applied.append((checked, new))

        guard(node, [LiveGroup('gain.', check, apply, {'k0': 'the initial value, read at the start only'})])

        def set_(*pairs):
            return node.set_parameters_atomically([Parameter(n, value=v) for n, v in pairs])

        r = set_(('gain.k', [3.0, 4.0]))
        assert r.successful and applied == [((3.0, 4.0), {'gain.k': [3.0, 4.0]})]
        assert list(node.get_parameter('gain.k').value) == [3.0, 4.0]
        for pairs, reason in (
            ([('gain.k0', 1.0)], 'gain.k0: the initial value, read at the start only'),
            ([('other.mass', 12.0)], 'other.mass: read at the start of uwv_demo only; restart it with the new value '
                                     'in a params file (taken while it runs: gain.* (less k0))'),
            ([('gain.k', [1.0, 1.0]), ('other.mass', 12.0)], 'other.mass: read at the start'),  # whole: nothing applied
            ([('gain.k', [-1.0, 1.0])], 'gain.k: expected every entry >= 0'),
            ([('gain.k', [99.0, 1.0])], 'failed: RuntimeError: the law could not take it'),
        ):
            r = set_(*pairs)
            assert not r.successful and r.reason.startswith(reason), (pairs, r.reason)
        assert len(applied) == 1 and list(node.get_parameter('gain.k').value) == [3.0, 4.0]
        assert node.get_parameter('other.mass').value == 11.5
        node.declare_parameter('later.one', 2.0)  # a declaration is no change: let through
        assert node.get_parameter('later.one').value == 2.0
    finally:
        node.destroy_node()


def _param_start(ros_env, *args: str) -> subprocess.Popen:
    return subprocess.Popen(['bash', str(PARAM), *args], env=ros_env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _param(ros_env, *args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(['bash', str(PARAM), *args], env=ros_env, capture_output=True, text=True, timeout=timeout)


def test_gains_set_in_the_pool_act_at_once_are_recorded_and_the_rest_is_refused(ros_env, tmp_path):
    """run_vehicle.sh (ABS) on the stand-in drivers: ``param.sh set`` of two gains is one
    atomic change the controller takes between two steps (its log says when), and the
    observer takes its Table 2 the same way; a start-only gain (K_hat0, k1_init), a parameter
    read at the start, an invalid value and the other Table are refused with the reason, exit
    1; a value of the wrong type is exit 2; ``load`` sends only what differs, and ``dump``
    writes the tuned gains as a params file that the next run takes. The bag holds the
    accepted changes, stamped on the loop's clock inside the run, and uwv-analyze lists them
    with RMSE between them."""
    proc, bag, err = _start_vehicle(ros_env, tmp_path)
    driver = None
    try:
        # (more steps than the test takes: stopped after the last change)
        driver = standin_driver(ros_env, tmp_path / 'driver.json', '--wall', '--steps', '6000',
                                '--wait-for', ','.join(LOOP))
        _wait_for_text(err, 'the loop runs', proc, 60)
        got = _param(ros_env, 'get', 'controller', 'controller.abs.gamma')
        assert got.returncode == 0 and got.stdout.strip() == '[1, 1, 3, 2, 2, 16.34]', got
        ok = _param(ros_env, 'set', 'controller', 'controller.abs.gamma', '[1, 1, 4, 2, 2, 16.34]',
                    'controller.abs.upsilon', '[1.0, 1.0, 2.5, 2.0, 2.0, 6.0]')
        assert ok.returncode == 0, ok
        assert ok.stdout.splitlines() == ['/uwv/uwv_controller: controller.abs.gamma = [1, 1, 4, 2, 2, 16.34]',
                                          '/uwv/uwv_controller: controller.abs.upsilon = [1, 1, 2.5, 2, 2, 6]']
        # the refusals change nothing, so they go at once (each command spends most of its second
        # starting rclpy and discovering the node)
        refusals = (
            (('controller', 'controller.abs.K_hat0', '1'), 'controller.abs.K_hat0: the initial K_hat'),
            (('controller', 'vehicle.mass', '12'), 'vehicle.mass: read at the start of uwv_controller only'),
            (('controller', 'controller.abs.gamma', '[1, 1, -3, 2, 2, 16.34]'),
             'controller.abs.gamma: expected every entry >= 0, got -3 at index 2'),
            (('observer', 'observer.abs.k1_init', '[1, 1, 1, 1, 1, 1]'), 'observer.abs.k1_init: the initial k1'),
            (('observer', 'observer.anlpd.Lambda', '[1, 1, 1, 1, 1, 1]'),  # Table 4: not the gains of an ABS run
             'observer.anlpd.Lambda: read at the start of uwv_observer only'),
            (('estimator', 'estimator.tilt_limit', '0.5'), 'estimator.tilt_limit: read at the start of uwv_estimator'),
        )
        running = [_param_start(ros_env, 'set', *args) for args, _ in refusals]
        running.append(_param_start(ros_env, 'set', 'controller', 'controller.abs.gamma', 'abc'))
        done = [p.communicate(timeout=60) + (p.returncode,) for p in running]
        for (args, reason), (_out, stderr, rc) in zip(refusals, done):
            assert rc == 1 and f'refused: {reason}' in stderr, (args, rc, stderr)
        assert done[-1][2] == 2 and 'controller.abs.gamma: the node has a double array, got' in done[-1][1], done[-1]
        eso = _param(ros_env, 'set', 'observer', 'observer.abs.Lambda', '[2, 2, 2.5, 3.5, 3.5, 3.5]')
        assert eso.returncode == 0, eso
        mine = tmp_path / 'tuned.yaml'
        mine.write_text('/**:\n  ros__parameters:\n    controller:\n      abs:\n'
                        '        gamma: [1.0, 1.0, 4.0, 2.0, 2.0, 16.34]\n'
                        '        upsilon: [1.0, 1.0, 1.9, 2.0, 2.0, 6.0]\n')
        loaded = _param(ros_env, 'load', 'controller', str(mine))
        assert loaded.returncode == 0 and loaded.stdout.splitlines() == [
            '/uwv/uwv_controller: controller.abs.upsilon = [1, 1, 1.9, 2, 2, 6]'], loaded  # gamma was so already
        listed = _param(ros_env, 'list', 'controller', 'controller.abs.')
        assert listed.returncode == 0 and 'controller.abs.upsilon: [1, 1, 1.9, 2, 2, 6]' in listed.stdout, listed
        # the tuned gains saved for the next run: a params file rcl reads back with these values
        dumped = _param(ros_env, 'dump', 'controller', 'controller.abs.')
        assert dumped.returncode == 0, dumped
        saved = tmp_path / 'saved.yaml'
        saved.write_text(dumped.stdout)
        from uwv_bringup.launch import check_params_files
        from uwv_dynamics.paramfile import load_params_file

        check_params_files([saved])  # the check run_vehicle.sh --params makes, rcl's parser included
        assert load_params_file(saved) == {'controller': {'abs': {
            'gamma': [1.0, 1.0, 4.0, 2.0, 2.0, 16.34], 'upsilon': [1.0, 1.0, 1.9, 2.0, 2.0, 6.0],
            'lambda': 0.0, 'K_hat0': 0.0}}}, dumped.stdout
        time.sleep(0.5)  # a few steps after the last change
        driver.send_signal(signal.SIGINT)
        driver.wait(timeout=60)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 0, err.read_text()
    finally:
        _stop(proc, bag, driver)
    # on the console as each is taken, every one (not once a kind, as the warnings are)
    console = err.read_text()
    assert console.count('run_vehicle: uwv_controller: gains changed at t = ') == 2, console
    assert console.count('run_vehicle: uwv_observer: gains changed at t = ') == 1, console
    # the script's summary at Ctrl-C: each change, and RMSE between them
    printed = (tmp_path / 'run_vehicle.out').read_text()
    assert printed.count('  parameter set at t = ') == 4 and printed.count('  between changes, t in [') == 4, printed
    log = (Path(f'{bag}.logs') / 'uwv_controller.log').read_text()
    changed = [ln.split('gains changed at t = ')[1] for ln in log.splitlines() if 'gains changed at t = ' in ln]
    assert len(changed) == 2, log
    assert changed[0].endswith('s: controller.abs.gamma = [1, 1, 4, 2, 2, 16.34]; '
                               'controller.abs.upsilon = [1, 1, 2.5, 2, 2, 6]'), changed
    out = subprocess.run([str(Path(sys.executable).parent / 'uwv-analyze'), str(bag), '--json'],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    [row] = json.loads(out.stdout)
    changes = row['parameter_changes']
    assert [(c['node'], c['name']) for c in changes] == [
        ('/uwv/uwv_controller', 'controller.abs.gamma'), ('/uwv/uwv_controller', 'controller.abs.upsilon'),
        ('/uwv/uwv_observer', 'observer.abs.Lambda'), ('/uwv/uwv_controller', 'controller.abs.upsilon')], changes
    assert changes[1]['value'] == [1.0, 1.0, 2.5, 2.0, 2.0, 6.0] and changes[3]['value'][2] == 1.9
    assert changes[2]['value'][2] == 2.5
    # stamped on the loop's clock (the drivers'), inside the run: t from the trajectory's start
    assert changes[0]['t_s'] == changes[1]['t_s'] and 0.0 < changes[0]['t_s'] < changes[2]['t_s']
    assert changes[2]['t_s'] < changes[3]['t_s'] < row['duration_s']
    eso_log = (Path(f'{bag}.logs') / 'uwv_observer.log').read_text()
    assert 's: observer.abs.Lambda = [2, 2, 2.5, 3.5, 3.5, 3.5]' in eso_log, eso_log
    segs = row['between_changes']
    assert len(segs) == 4 and sum(s['steps'] for s in segs) >= 0.9 * row['steps'], segs
    assert all(s['rmse_z_m'] >= 0.0 for s in segs)


def test_param_sh_bad_starts_are_one_line_and_exit_2(ros_env, tmp_path):
    """No domain, a bag with no run beside it, an odd NAME VALUE list and a node nobody runs:
    one line each, exit 2."""
    env = dict(ros_env)
    env.pop('ROS_DOMAIN_ID')
    cases = (
        (env, ('get', 'controller', 'x'), "param: ROS_DOMAIN_ID: not set"),
        (ros_env, ('--run', str(tmp_path / 'nobag'), 'get', 'controller', 'x'),
         f'param: --run: {tmp_path}/nobag.logs/run.json: cannot read the run\'s domain'),
        (ros_env, ('set', 'controller', 'controller.abs.gamma'), 'param: set: expected NAME VALUE pairs'),
        (ros_env, ('--timeout', '1', 'get', 'nosuch', 'x'),
         f'param: nosuch: no such node on ROS_DOMAIN_ID={ros_env["ROS_DOMAIN_ID"]} within 1 s (looked for nosuch or '
         'uwv_nosuch); a run_scenario.sh run: give --run BAG'),
    )
    for e, args, line in cases:
        t0 = time.monotonic()
        r = subprocess.run(['bash', str(PARAM), *args], env=e, capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and r.stderr.strip().splitlines()[-1].startswith(line), (args, r)
        assert time.monotonic() - t0 < 30


@pytest.mark.parametrize('composed', [False, True])
def test_param_sh_reaches_a_simulated_run_in_its_partition_by_its_bag(start_run, ros_env, composed):
    """A run_scenario.sh run is on a domain and in a DDS partition of its own: ``--run BAG``
    finds both beside the bag, and the change is in the bag. (Realtime, so that the run lasts
    while the command starts; its pacing is not judged here.) In composed mode the controller
    is one node among seven in a process, and takes it the same way."""
    env = dict(ros_env)
    env.pop('ROS_DOMAIN_ID')  # the run reserves one, as a user's does
    run = start_run('nominal', 'anlpd', '--realtime', '--duration', '6', *(['--composed'] if composed else []))
    run.wait_running()
    r = _param(env, '--run', str(run.bag), 'set', 'controller', 'controller.anlpd.b_p', '[20, 20, 25, 4.5, 4.5, 6.75]')
    assert r.returncode == 0 and r.stdout.strip() == (
        '/uwv/uwv_controller: controller.anlpd.b_p = [20, 20, 25, 4.5, 4.5, 6.75]'), r
    run.wait()
    from uwv_analysis.bagio import read_bag

    b = read_bag(run.bag)
    [c] = b.parameter_changes
    assert (c['node'], c['name'], c['value'][2]) == ('/uwv/uwv_controller', 'controller.anlpd.b_p', 25.0)
    assert 0.0 < c['t_s'] < b.t[-1], c  # on the run's clock, inside it
    assert b.counts['/parameter_events'] == 1  # the change, not the declarations of the start


def test_a_bridge_beside_the_drivers_refuses_every_change(ros_env):
    """uwv-imu-rep103 (a standalone node, not of the loop's graph) takes nothing while it runs:
    a set is refused with the reason, and the bridge goes on (exit 0 at SIGINT)."""
    from test.process.conftest import imu_bridge

    with imu_bridge(ros_env) as bridge:
        r = _param(ros_env, '--timeout', '20', 'set', 'imu_rep103', 'sensors.imu.frame_id', 'imu_link')
        assert r.returncode == 1, r
        assert ('param: /uwv_imu_rep103 refused: sensors.imu.frame_id: read at the start of uwv_imu_rep103 only; '
                'restart it with the new value in a params file (taken while it runs: none)') in r.stderr, r
        assert bridge.poll() is None
    assert bridge.returncode == 0, bridge.err
