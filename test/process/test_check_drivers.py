"""scripts/check_drivers.sh against the stand-in drivers (standin_driver.py, plain rclpy):
drivers that match the params pass with their figures reported; drivers with every mistake
the estimator stops at are named, all at once; no drivers, and bad arguments, are one line."""

from __future__ import annotations

import re
import subprocess

import pytest

from test.process.conftest import MOUNTED_PARAMS, ROOT, standin_driver

pytestmark = [pytest.mark.process, pytest.mark.ros]

SCRIPT = ROOT / 'scripts' / 'check_drivers.sh'


def _check(ros_env, tmp_path, *driver_args: str, duration: str = '3', params=None,
           check_args: tuple[str, ...] = ()) -> tuple[int, str]:
    """The check (with ``check_args``) for ``duration`` s beside stand-in drivers (None: no
    drivers), with a params file of ``params`` (its text) if given; (exit, stderr)."""
    driver = None
    if driver_args != (None,):
        # --start-now: they tick at once and for as long as the check listens (no command comes)
        driver = standin_driver(ros_env, tmp_path / 'driver.json', '--wall', '--start-now', '--steps', '100',
                                *driver_args)
    try:
        extra = []
        if params is not None:
            (tmp_path / 'mine.yaml').write_text(params)
            extra = ['--params', str(tmp_path / 'mine.yaml')]
        done = subprocess.run(['bash', str(SCRIPT), '--duration', duration, *extra, *check_args], env=ros_env,
                              capture_output=True, text=True, timeout=120)
    finally:
        if driver is not None:
            driver.kill()
            driver.wait(timeout=10)
    assert done.stdout == ''
    return done.returncode, done.stderr


def test_drivers_that_match_the_params_pass_and_their_figures_are_reported(ros_env, tmp_path):
    """Turning at 10 deg/s with the rates of the orientation's convention: one turn of 20 deg
    judged (ratio 1), the rates and delays the params state, the frame, the depth of 0.10 m,
    the publishers' best-effort QoS with the run_vehicle option it needs; exit 0."""
    rc, err = _check(ros_env, tmp_path, '--turn', '10')
    assert rc == 0, err
    assert 'nothing is sent' in [ln for ln in err.splitlines() if not ln.startswith('uwv:')][0]
    assert err.strip().splitlines()[-1] == 'check_drivers: every check passed', err
    assert re.search(r'\d+ readings, 100 Hz \(sensors\.imu\.rate 100 Hz\)', err), err
    assert re.search(r'\d+ readings, 50 Hz \(sensors\.depth\.rate 50 Hz\)', err), err
    assert "frames: 'base_link_frd' x" in err
    turns = re.search(r'rates against the orientation: (\d+) turn\(s\) of 20 deg judged, ratios ([\d.]+) to ([\d.]+)',
                      err)
    assert turns and int(turns.group(1)) >= 1, err
    assert [float(turns.group(2)), float(turns.group(3))] == pytest.approx([1.0, 1.0], abs=0.01)
    bias = re.search(r'gyro bias about the heading: ([+-][\d.]+) deg/s \(standard error [\d.]+\) over ([\d.]+) s', err)
    assert bias and abs(float(bias.group(1))) <= 0.001 and float(bias.group(2)) > 1.0, err
    assert 'depth now +0.1000 m' in err
    # 101325 Pa + 997 * 9.81 * 0.10 m: what to give as the surface pressure if the sensor were at the surface
    assert ('pressure now 102303 Pa: with the sensor at the surface, that is the sensors.depth.atmospheric_pressure '
            'to give (--params; now 101325 Pa)') in err, err
    assert err.count('/standin_driver (best effort); for a best-effort publisher, run_vehicle.sh --sensor-qos '
                     'best_effort') == 2, err
    assert ("check_drivers: /uwv/thrusters/cmd: 1 reader: /standin_driver (sensor_msgs/msg/JointState) (the "
            "thrusters' driver)") in err, err
    assert 'PROBLEM' not in err


def test_every_mistake_of_the_drivers_is_named_at_once(ros_env, tmp_path):
    """A REP 103 frame name, FLU's rate sign, the IMU at 50 Hz and mounted upside down (unsaid),
    and the pressure in hPa: each is a PROBLEM line of the report (the estimator would stop at
    the first), exit 1."""
    rc, err = _check(ros_env, tmp_path, '--turn', '10', '--rate-scale', '-1', '--imu-every', '2', '--frame',
                     'base_link', '--pressure-scale', '0.01', '--upside-down', duration='3.5')
    assert rc == 1, err
    problems = [ln for ln in err.splitlines() if ln.startswith('check_drivers:   PROBLEM: ')]
    expected = ["readings in frame 'base_link', expected 'base_link_frd' (sensors.imu.frame_id)",
                'sensors.imu.rate: 100 Hz stated, the IMU readings come at 50 Hz',
                "the IMU's rates and its orientation disagree: in 2.00 s the orientation turned +20.0 deg in yaw, the "
                'rates integrate to -20.0 deg (ratio -1, expected 1): the rates and the orientation of opposite '
                'conventions',
                'readings the estimator rejects: 1023.03 Pa is 10.26 m above the surface',
                'the IMU reads roll +180.0, pitch +0.0 deg, beyond estimator.tilt_limit (60 deg): an ROV floats '
                'upright; an IMU mounted upside down or on its side needs sensors.imu.mount_rpy']
    for text in expected:
        assert any(text in p for p in problems), (text, err)
    assert len(problems) == len(expected), err
    assert err.strip().splitlines()[-1] == 'check_drivers: FAILED: see the problems above'


def test_an_imu_mounted_upside_down_passes_once_the_params_say_so(ros_env, tmp_path):
    """The IMU upside down at heading 30 deg, turning at 10 deg/s, with sensors.imu.mount_rpy
    pi 0 0 and the pressure port 0.2 m aft of and 0.1 m above the CG: the attitude is the
    body's (level, the heading from 30 deg on), the ratio 1, the origin's depth 0.1 m below the
    port's; every check passes, exit 0."""
    rc, err = _check(ros_env, tmp_path, '--upside-down', '--yaw', '30', '--turn', '10', params=MOUNTED_PARAMS)
    assert rc == 0, err
    assert err.strip().splitlines()[-1] == 'check_drivers: every check passed', err
    att = re.search(r'now roll ([+-][\d.]+), pitch ([+-][\d.]+), heading ([+-][\d.]+) deg of the body, the IMU '
                    r'mounted at roll \+180\.0, pitch \+0\.0, yaw \+0\.0 deg \(sensors\.imu\.mount_rpy\)', err)
    assert att and float(att.group(1)) == 0.0 and float(att.group(2)) == 0.0, err
    assert 30.0 < float(att.group(3)) < 90.0, err  # (turning at 10 deg/s from 30 deg for 3 s)
    turns = re.search(r'judged, ratios ([\d.]+) to ([\d.]+)', err)
    assert turns and [float(turns.group(1)), float(turns.group(2))] == pytest.approx([1.0, 1.0], abs=0.01), err
    assert ('depth now +0.1000 m, ' in err and "that is the pressure port's, at -0.2, +0, -0.1 m from the body "
            'origin (sensors.depth.position): the origin at +0.2000 m' in err), err
    assert 'PROBLEM' not in err


def test_a_gyro_bias_and_a_noisier_pressure_than_stated_are_measured_on_a_vehicle_at_rest(ros_env, tmp_path):
    """A gyro that reads 0.5 deg/s with the vehicle still (no turn to judge the ratio on), and a
    pressure sensor of a Bar30's 2 mm noise under the default Bar02's 0.16 mm: the bias is
    measured against the orientation, the noise from the readings' second differences
    (within 25 % of 2 mm over some 190 readings: 3.5 times the measure's spread), and they are
    the two PROBLEM lines, exit 1."""
    rc, err = _check(ros_env, tmp_path, '--gyro-bias', '0.5', '--depth-noise', '2', duration='4')
    assert rc == 1, err
    assert 'rates against the orientation: not judged' in err
    problems = [ln for ln in err.splitlines() if ln.startswith('check_drivers:   PROBLEM: ')]
    assert len(problems) == 2 and problems[0].startswith(
        'check_drivers:   PROBLEM: a gyro bias of +0.50 deg/s about the heading: in '), err
    noise = re.fullmatch(r"check_drivers:   PROBLEM: sensors\.depth\.noise_std: 0\.16 mm stated, the readings' noise "
                         r'is ([\d.]+) mm \(from their second differences, \d+ readings\): state the sensor\'s own '
                         r'\(a Bar30: 0\.002 m\), or the estimator trusts each reading \d+ times too much and its '
                         r'depth gate \(10 sigma\) may leave good readings out', problems[1])
    assert noise and float(noise.group(1)) == pytest.approx(2.0, rel=0.25), err


def test_no_drivers_is_said_for_each_sensor(ros_env, tmp_path):
    rc, err = _check(ros_env, tmp_path, None, duration='1.5')
    assert rc == 1, err
    lines = err.splitlines()
    for topic in ('/uwv/sensors/imu', '/uwv/sensors/depth'):
        at = lines.index(f'check_drivers: {topic}: 0 publishers')  # its report, the problem under it, once
        assert lines[at + 1] == ('check_drivers:   PROBLEM: no reading heard and no publisher (the drivers running, '
                                 f'on ROS_DOMAIN_ID={ros_env["ROS_DOMAIN_ID"]}?)'), err
    assert err.count('no reading heard') == 2, err
    at = lines.index('check_drivers: /uwv/thrusters/cmd: 0 readers (the thrusters\' driver)')
    assert lines[at + 1] == ('check_drivers:   PROBLEM: nothing takes /uwv/thrusters/cmd (sensor_msgs/msg/JointState): '
                             'the thrusters\' driver (running, on ROS_DOMAIN_ID='
                             f'{ros_env["ROS_DOMAIN_ID"]}?); the loop does not connect without it'), err


@pytest.mark.parametrize('drivers', ['forces', 'widths'])
def test_with_pwm_the_thrusters_driver_must_take_the_widths(ros_env, tmp_path, drivers):
    """``check_drivers.sh --pwm``: drivers that take forces only (/uwv/thrusters/cmd) are a
    problem that names their reader and the option they need; drivers that take the widths too
    (the stand-in's --pwm) pass, with their reader of /uwv/thrusters/pwm in the report."""
    extra = ('--pwm',) if drivers == 'widths' else ()
    rc, err = _check(ros_env, tmp_path, *extra, duration='1.5', check_args=('--pwm',))
    problems = [ln for ln in err.splitlines() if 'PROBLEM' in ln and 'thrusters' in ln]
    if drivers == 'forces':
        assert rc == 1, err
        assert problems == [
            'check_drivers:   PROBLEM: nothing takes /uwv/thrusters/pwm (std_msgs/msg/UInt16MultiArray): the '
            f"thrusters' driver (running, on ROS_DOMAIN_ID={ros_env['ROS_DOMAIN_ID']}?); the loop does not connect "
            'without it; /standin_driver takes /uwv/thrusters/cmd: run_vehicle.sh without --pwm (and this check '
            'without --pwm)'], err
    else:
        assert ("check_drivers: /uwv/thrusters/pwm: 1 reader: /standin_driver (std_msgs/msg/UInt16MultiArray) (the "
                "thrusters' driver)") in err, err
        assert problems == [], err


@pytest.mark.parametrize('args,env_drop,expected', [
    (('--duration', '0'), False, 'check_drivers: --duration: expected seconds > 0, got 0'),
    (('--params', '/nonexistent.yaml'), False, 'check_drivers: /nonexistent.yaml: cannot read the params file'),
    ((), True, "check_drivers: ROS_DOMAIN_ID: not set; set it to the domain of the vehicle's drivers"),
])
def test_a_bad_start_is_one_line_and_exit_2(ros_env, args, env_drop, expected):
    env = {k: v for k, v in ros_env.items() if not (env_drop and k == 'ROS_DOMAIN_ID')}
    done = subprocess.run(['bash', str(SCRIPT), *args], env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2, done.stderr
    lines = [ln for ln in done.stderr.splitlines() if not ln.startswith('uwv:')]
    assert len(lines) == 1 and lines[0].startswith(expected), done.stderr
