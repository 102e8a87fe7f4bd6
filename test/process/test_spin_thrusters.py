"""scripts/spin_thrusters.sh against the stand-in drivers (standin_driver.py, which take the
commands, and with --pwm the widths, as a thrusters' driver would): each thruster in turn at
its force, with the line of what the vehicle should do; the refusals (another commander, no
reader, no terminal, too much thrust) each one line."""

from __future__ import annotations

import itertools
import json
import subprocess
import time

import numpy as np
import pytest

from test.process.conftest import ROOT, alive, standin_driver

pytestmark = [pytest.mark.process, pytest.mark.ros]

SCRIPT = ROOT / 'scripts' / 'spin_thrusters.sh'
QUICK = ('--yes', '--seconds', '0.3', '--pause', '0.2')  # 30 commands on, 20 off (100 Hz)


def _runs(seq: list) -> list[tuple]:
    """[(value, how many in a row)] of a sequence."""
    return [(k, len(list(g))) for k, g in itertools.groupby(seq)]


@pytest.mark.parametrize('pwm', [False, True])
def test_each_thruster_spins_in_turn_with_the_motion_its_params_give(ros_env, tmp_path, pwm):
    """Every thruster of thrusters.names at +5 N for 0.3 s, the others at zero, then all at zero
    for 0.2 s (0.3 s before the first and after the last), in order; each announced with its motion from the
    configuration matrix; exit 0. With --pwm the widths of each are the curve's for 5 N, the
    rest neutral, and the last neutral."""
    from uwv_bringup.spin_thrusters import motion
    from uwv_dynamics.paramfile import load_params_file
    from uwv_thrusters.allocation import ThrusterConfig

    thrusters = ThrusterConfig.from_mapping(load_params_file(ROOT / 'params/vehicle.yaml')['thrusters'])
    out = tmp_path / 'driver.json'
    extra = ('--pwm',) if pwm else ()
    # it ticks once a commander and (--pwm) the bridge publish, for 4 s, and writes what it took
    driver = standin_driver(ros_env, out, '--wall', '--steps', '400', *extra)
    try:
        done = subprocess.run(['bash', str(SCRIPT), *QUICK, *extra], env=ros_env, capture_output=True, text=True,
                              timeout=120, stdin=subprocess.DEVNULL)
        assert done.returncode == 0, done.stderr
        _, stderr = driver.communicate(timeout=60)
        assert driver.returncode == 0, stderr
    finally:
        if driver.poll() is None:
            driver.kill()
            driver.wait()
    err = done.stderr
    for i, name in enumerate(thrusters.names):
        assert f'spin_thrusters: {name} +5.0 N for 0.3 s: {motion(thrusters.matrix[:, i], 5.0)}' in err, err
    assert 'spin_thrusters: V1 +5.0 N for 0.3 s: pushes the vehicle down (+Z 5.00 N), pitches it nose down (-M 1.40 ' \
           'N m)' in err, err  # (V1 0.28 m forward of the CG, pushing down: the nose goes down)
    assert '/standin_driver' in err.split('taken by ')[1].splitlines()[0] or pwm, err
    result = json.loads(out.read_text())
    efforts = [tuple(c['effort']) for c in result['commands']]
    assert all(c['names'] == list(thrusters.names) for c in result['commands'])
    runs = _runs(efforts)
    spun = [(k, n) for k, n in runs if any(k)]
    assert [k for k, _ in spun] == [tuple(5.0 * (j == i) for j in range(6)) for i in range(6)], runs
    assert all(n == 30 for _, n in spun), runs
    # at the control rate, not in bursts: the 30 stamps of a spin span its 29 periods (0.29 s; a
    # loaded moment may stretch them)
    stamps = [c['stamp_ns'] * 1e-9 for c in result['commands']]
    at = 0
    for k, n in runs:
        if any(k):
            assert 0.27 <= stamps[at + n - 1] - stamps[at] <= 0.6, (k, stamps[at:at + n])
        at += n
    # the first spin's baseline, the pauses, and the zeros at the end
    assert [n for k, n in runs if not any(k)] == [30] + [20] * 5 + [30], runs
    if pwm:
        from uwv_thrusters.pwm import EscSpec, PwmMap

        m = PwmMap(EscSpec.from_mapping(load_params_file(ROOT / 'params/esc.yaml')['esc']), thrusters)
        widths = _runs([tuple(w['data']) for w in result['pwm']])
        nonneutral = [k for k, _ in widths if k != (1500,) * 6]
        assert nonneutral == [tuple(m.pulses(np.array(e))) for e, _ in spun], widths
        assert widths[-1][0] == (1500,) * 6


def test_a_second_commander_no_reader_no_terminal_and_too_much_thrust_are_one_line_each(ros_env, tmp_path):
    """With one spin_thrusters.sh running (waiting for a reader), a second ends at once naming it
    (the vehicle's loop lock, which run_vehicle.sh takes too); the first ends after its
    --ready-timeout with nothing taking the commands, exit 1; without a terminal and --yes, and
    with a thrust over half the weakest limit: exit 2, one line, nothing sent."""
    first = subprocess.Popen(['bash', str(SCRIPT), '--yes', '--ready-timeout', '4'], env=ros_env,
                             stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(2.0)  # (its start: the environment, the lock, rclpy)
        assert first.poll() is None, first.communicate()[1]
        second = subprocess.run(['bash', str(SCRIPT), '--yes'], env=ros_env, capture_output=True, text=True,
                                timeout=60, stdin=subprocess.DEVNULL)
        assert second.returncode == 2, second.stderr
        assert second.stderr.strip().splitlines()[-1].startswith(
            f'spin_thrusters: ROS_DOMAIN_ID={ros_env["ROS_DOMAIN_ID"]}: spin_thrusters.sh (PID '), second.stderr
        assert 'spins the thrusters on this domain: the two would both command them' in second.stderr
        _, err = first.communicate(timeout=60)
        assert first.returncode == 1, err
        assert err.strip().splitlines()[-1] == (
            'spin_thrusters: FAILED: nothing takes /uwv/thrusters/cmd after 4 s (the thrusters\' driver: running, on '
            f'ROS_DOMAIN_ID={ros_env["ROS_DOMAIN_ID"]}?); nothing sent'), err
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    for args, line in (((), 'spin_thrusters: no terminal to press Enter on: give --yes to spin the thrusters without '
                            'it'),
                       (('--yes', '--thrust', '30'), 'spin_thrusters: --thrust: at most 19.95 N (half the weakest '
                                                     'limit of thrusters.force_max / force_min), got 30: this is a '
                                                     'check, not a run')):
        done = subprocess.run(['bash', str(SCRIPT), *args], env=ros_env, capture_output=True, text=True, timeout=60,
                              stdin=subprocess.DEVNULL)
        assert done.returncode == 2 and done.stderr.strip().splitlines()[-1] == line, done.stderr
    assert not alive(first.pid)


@pytest.mark.parametrize('vehicle', ['as_params', 'v1_reversed'])
def test_the_judge_reads_each_spin_on_the_gyro_and_the_depth(ros_env, tmp_path, vehicle):
    """The stand-in drivers' vehicle moves with the commands (heave, roll, pitch and yaw from a
    thruster layout, Leonard's inertia with added mass, a linear damping and BG's restoring):
    with the params' own layout every judged response is as its line says, exit 0; with V1
    mounted the other way round on the vehicle (its column of the other sign), V1's depth and
    pitch are PROBLEM lines against it, H1's yaw and V2's roll still as expected, exit 1."""
    from uwv_dynamics.model import VehicleParams
    from uwv_dynamics.paramfile import load_params_file
    from uwv_thrusters.allocation import ThrusterConfig

    doc = load_params_file(ROOT / 'params/vehicle.yaml')
    thrusters = ThrusterConfig.from_mapping(doc['thrusters'])
    vp = VehicleParams.from_mapping(doc['vehicle'])
    m = np.diag(vp.mass_matrix())
    columns = [thrusters.matrix[:, i].tolist() for i in range(thrusters.count)]
    if vehicle == 'v1_reversed':
        columns[3] = [-v for v in columns[3]]
    lin, quad = np.array(doc['vehicle']['damping_linear']), np.array(doc['vehicle']['damping_quadratic'])
    damping = lin + 0.1 * quad  # (linear about 0.1 m/s and rad/s)
    bg = 0.03 * doc['vehicle']['buoyancy']  # [N m/rad] BG 3 cm
    body = {'columns': columns, 'mass': [m[2], m[3], m[4], m[5]],
            'damping': [damping[2], damping[3], damping[4], damping[5]], 'restoring': [bg, bg]}
    (tmp_path / 'body.json').write_text(json.dumps(body))
    driver = standin_driver(ros_env, tmp_path / 'driver.json', '--wall', '--steps', '700', '--respond',
                            str(tmp_path / 'body.json'))
    try:
        done = subprocess.run(['bash', str(SCRIPT), '--yes', '--thrust', '10', '--seconds', '0.8', '--pause', '0.6',
                               '--only', 'H1,V1,V2'], env=ros_env, capture_output=True, text=True, timeout=120,
                              stdin=subprocess.DEVNULL)
    finally:
        driver.kill()
        driver.wait(timeout=10)
    err = done.stderr
    seen = [ln for ln in err.splitlines() if ln.startswith('spin_thrusters:   seen: ')]
    problems = [ln for ln in err.splitlines() if 'PROBLEM' in ln]
    assert seen[0].startswith('spin_thrusters:   seen: yaw rate -') and '(to port): as its line says' in seen[0], err
    assert 'roll rate +' in seen[-1] and '(starboard side down)' in seen[-1], err  # V2
    if vehicle == 'as_params':
        assert done.returncode == 0, err
        assert len(seen) == 3 and not problems, err
        assert 'depth +' in seen[1] and 'pitch rate -' in seen[1] and '(nose down)' in seen[1], err  # V1
    else:
        assert done.returncode == 1, err
        assert len(seen) == 2 and len(problems) == 2, err
        assert 'V1: depth -' in problems[0] and '(shallower), where deeper was expected' in problems[0], err
        assert 'V1: pitch rate +' in problems[1] and '(nose up), where nose down was expected' in problems[1], err
        assert err.strip().splitlines()[-1].startswith('spin_thrusters: FAILED: 2 response(s) against the params'), err
