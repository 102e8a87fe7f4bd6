"""Where the sensors sit: an IMU mounted rotated, a pressure port off the body origin
(uwv_estimation.mounting; sensors.imu.mount_rpy, sensors.depth.position)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from uwv_dynamics.errors import ConfigError
from uwv_estimation.attitude import euler_to_quaternion, quaternion_to_euler
from uwv_estimation.estimator import EstimatorGains, StateEstimator
from uwv_estimation.mounting import DepthPort, ImuMount, rotation_matrix
from uwv_estimation.specs import SensorSpecs
from uwv_sim import load_case, run_case
from uwv_sim.sensors import LeonardSensors

T = 0.01
QUIET = {'depth': {'noise_std': 0.0, 'resolution': 0.0},
         'imu': {'roll_pitch_noise_std': 0.0, 'yaw_noise_std': 0.0, 'yaw_drift': 0.0, 'gyro_noise_density': 0.0,
                 'gyro_bias': [0.0, 0.0, 0.0]}}


def _with(sensors: dict, mount=None, position=None) -> dict:
    out = {'depth': dict(sensors.get('depth', {})), 'imu': dict(sensors.get('imu', {}))}
    if mount is not None:
        out['imu']['mount_rpy'] = list(mount)
    if position is not None:
        out['depth']['position'] = list(position)
    return out


def _scipy(rpy) -> Rotation:
    """R_z(psi) R_y(theta) R_x(phi), built by scipy from the angles (intrinsic zyx)."""
    return Rotation.from_euler('ZYX', [rpy[2], rpy[1], rpy[0]])


def test_the_rotation_matrix_is_fossens_and_scipys(rng):
    for _ in range(200):
        rpy = rng.uniform([-math.pi, -math.pi / 2, -math.pi], [math.pi, math.pi / 2, math.pi])
        assert np.allclose(rotation_matrix(*rpy), _scipy(rpy).as_matrix(), atol=1e-12)


def test_a_reading_of_a_mounted_imu_turned_into_the_bodys_axes_against_scipy(rng):
    """R_nb = R_ns R_bs^T and omega_b = R_bs omega_s, checked with scipy's rotations over 500
    random attitudes and mounts; to_sensor is the inverse of to_body."""
    worst = 0.0
    for _ in range(500):
        body = rng.uniform([-1.4, -1.4, -3.1], [1.4, 1.4, 3.1])
        mount = rng.uniform([-math.pi, -math.pi / 2, -math.pi], [math.pi, math.pi / 2, math.pi])
        omega_b = rng.normal(0.0, 0.5, 3)
        R_nb, R_bs = _scipy(body), _scipy(mount)
        R_ns = R_nb * R_bs
        omega_s = R_bs.inv().apply(omega_b)
        m = ImuMount(mount)
        q_b, w_b = m.to_body(R_ns.as_quat(), omega_s)
        worst = max(worst, (Rotation.from_quat(q_b) * R_nb.inv()).magnitude())
        assert np.allclose(w_b, omega_b, atol=1e-12)
        q_s, w_s = m.to_sensor(euler_to_quaternion(*body), omega_b)
        assert (Rotation.from_quat(q_s) * R_ns.inv()).magnitude() < 1e-9
        assert np.allclose(w_s, omega_s, atol=1e-12)
    assert worst < 1e-9


def test_known_mounts():
    """Upside down (rolled pi): a level vehicle's IMU reads roll pi, and the body's yaw rate
    comes out of its z axis negated. Turned to face starboard (yaw pi/2): heading 30 deg reads
    120 deg, and the body's roll rate is the IMU's -y."""
    up = ImuMount([math.pi, 0.0, 0.0])
    q_s, w_s = up.to_sensor(euler_to_quaternion(0.0, 0.0, math.radians(30.0)), [0.0, 0.0, 0.2])
    phi, theta, psi = quaternion_to_euler(q_s)
    assert abs(abs(phi) - math.pi) < 1e-12 and abs(theta) < 1e-12
    assert w_s == pytest.approx([0.0, 0.0, -0.2], abs=1e-15)
    side = ImuMount([0.0, 0.0, math.pi / 2])
    q_s, w_s = side.to_sensor(euler_to_quaternion(0.0, 0.0, math.radians(30.0)), [0.1, 0.0, 0.0])
    assert math.degrees(quaternion_to_euler(q_s)[2]) == pytest.approx(120.0, abs=1e-9)
    assert w_s == pytest.approx([0.0, -0.1, 0.0], abs=1e-15)
    assert ImuMount([0.0, 0.0, 0.0]).identity and not side.identity


def test_the_ports_depth_below_the_origin():
    """Fossen Eq. 2.18's third row: a port 0.1 m above the CG is 0.1 m shallower level; one
    0.2 m aft is 17.4 mm deeper at 5 deg nose up; one 0.1 m to starboard 17.4 mm deeper at 10 deg
    of roll to starboard."""
    assert DepthPort([0.0, 0.0, -0.1]).below_origin(0.0, 0.0) == pytest.approx(-0.1, abs=1e-15)
    assert DepthPort([-0.2, 0.0, 0.0]).below_origin(0.0, math.radians(5.0)) == pytest.approx(
        0.2 * math.sin(math.radians(5.0)), abs=1e-15)
    assert DepthPort([0.0, 0.1, 0.0]).below_origin(math.radians(10.0), 0.0) == pytest.approx(
        0.1 * math.sin(math.radians(10.0)), abs=1e-15)
    assert DepthPort([0.0, 0.0, 0.0]).at_origin


def _moving(t: float) -> np.ndarray:
    """Heave, roll, pitch and yaw all moving, with body rates consistent with the Euler rates
    (the inverse of Fossen Eq. 2.29)."""
    ph, th, ps = 0.05 * math.sin(2 * t), 0.08 * math.cos(t), math.sin(0.5 * t)
    dph, dth, dps = 0.1 * math.cos(2 * t), -0.08 * math.sin(t), 0.5 * math.cos(0.5 * t)
    x = np.zeros(12)
    x[2], x[8] = 0.3 + 0.1 * math.sin(t), 0.1 * math.cos(t)  # (w ~ z_dot at these small angles)
    x[3:6] = ph, th, ps
    x[9] = dph - math.sin(th) * dps
    x[10] = math.cos(ph) * dth + math.sin(ph) * math.cos(th) * dps
    x[11] = -math.sin(ph) * dth + math.cos(ph) * math.cos(th) * dps
    return x


def _estimate(sensors: dict, n: int = 3000, seed: int = 4) -> np.ndarray:
    specs = SensorSpecs.from_mapping(sensors)
    sim, est = LeonardSensors(specs, T, seed), StateEstimator(EstimatorGains(), specs, T)
    out = []
    for k in range(n):
        eta, nu = est.update(k * 10_000_000, *sim.readings(k, _moving(k * T)))
        out.append(np.concatenate([eta, nu]))
    return np.array(out)


def test_a_mounted_imu_and_an_offset_port_give_the_estimate_of_sensors_at_the_origin():
    """Noise-free sensors on a vehicle heaving, rolling, pitching and turning for 30 s: the IMU
    upside down and turned, the port aft, to port and above the CG. The estimate equals that of
    sensors at the origin in the body's axes: attitude and rates to 1e-14 rad (rad/s), depth and
    its rate to 1e-12 (the port's attitude is that of the IMU reading sampled with the pressure),
    and the rate check of the estimator is satisfied throughout (it raises otherwise)."""
    ref = _estimate(QUIET)
    mounted = _estimate(_with(QUIET, [math.pi, 0.3, -2.0], [-0.2, -0.05, -0.1]))
    err = np.abs(mounted - ref).max(axis=0)
    assert err[[3, 4, 5, 9, 10, 11]].max() < 1e-14
    assert err[2] < 1e-12 and err[8] < 1e-12
    assert np.abs(ref[:, 2] - mounted[:, 2]).max() > 0.0  # (the depth did go through the port)


def test_an_unconverted_mount_or_port_is_wrong_by_the_mount_itself():
    """The same readings with the estimator told nothing of the mount: the heading is off by the
    mount's yaw, and the depth by the port's height above the CG. (What the parameters are for.)"""
    mount, port = [0.0, 0.0, math.pi / 2], [0.0, 0.0, -0.1]
    specs_true = SensorSpecs.from_mapping(_with(QUIET, mount, port))
    specs_told = SensorSpecs.from_mapping(QUIET)
    sim = LeonardSensors(specs_true, T, 4)
    est = StateEstimator(EstimatorGains(check_imu_rates=False), specs_told, T)
    x = np.zeros(12)
    x[2], x[5] = 0.3, 0.2
    for k in range(200):
        eta, _ = est.update(k * 10_000_000, *sim.readings(k, x))
    assert eta[5] == pytest.approx(0.2 + math.pi / 2, abs=1e-12)
    assert eta[2] == pytest.approx(0.3 - 0.1, abs=1e-6)


def test_the_closed_loop_with_mounted_sensors_is_the_closed_loop_with_sensors_at_the_origin():
    """The nominal ANLPD run (10 s, noise-free sensors) with the IMU mounted upside down and
    turned and the port 0.15 m aft and 0.08 m above the CG: the true depth and heading follow
    those of the run with sensors at the origin to 1e-7 m and 1e-8 rad."""
    runs = [run_case(load_case('nominal', 'anlpd', duration=10.0, overrides={'sensors': s})).x_true
            for s in (QUIET, _with(QUIET, [math.pi, 0.0, math.pi / 2], [-0.15, 0.0, -0.08]))]
    assert np.abs(runs[0][:, 2] - runs[1][:, 2]).max() < 1e-7
    assert np.abs(runs[0][:, 5] - runs[1][:, 5]).max() < 1e-8


@pytest.mark.parametrize('group, key, value, text', [
    ('imu', 'mount_rpy', [0.0, 0.0, 90.0], r'sensors\.imu\.mount_rpy: expected roll and yaw in \[-pi, pi\] .*'
                                            r'if those are degrees: \[0\.0, 0\.0, 1\.570796\] rad'),
    ('imu', 'mount_rpy', [0.0, 2.0, 0.0], r'sensors\.imu\.mount_rpy: .*pitch in \[-pi/2, pi/2\]'),
    ('imu', 'mount_rpy', [0.0, 0.0], r'sensors\.imu\.mount_rpy'),
    ('depth', 'position', [0.0, 0.0, -12.0], r'sensors\.depth\.position: expected each of x y z within 3 m .*'
                                              r'\(mm or cm\?\)'),
    ('depth', 'position', 'aft', r'sensors\.depth\.position'),
])
def test_a_bad_mount_or_position_is_a_one_line_error_naming_it(group, key, value, text):
    with pytest.raises(ConfigError, match=text) as info:
        SensorSpecs.from_mapping({group: {key: value}})
    assert '\n' not in str(info.value)


def _upside_down_readings(n: int = 50):
    """A level vehicle at heading 30 deg turning at 0.1 rad/s, its IMU mounted upside down."""
    specs = SensorSpecs.from_mapping(_with(QUIET, [math.pi, 0.0, 0.0]))
    sim = LeonardSensors(specs, T, 4)
    for k in range(n):
        x = np.zeros(12)
        x[2], x[5], x[11] = 0.3, math.radians(30.0) + 0.1 * k * T, 0.1
        yield k, sim.readings(k, x)


def test_an_imu_upside_down_that_the_params_do_not_mention_stops_the_estimator_at_its_first_reading():
    """Its orientation and rates agree with each other (the rate check passes: an upside-down
    vehicle turning), so the tilt check is what stops it: roll 180 deg, with the parameter to
    set. Told of the mount, the same readings give the level vehicle and its rates; with
    tilt_limit pi the check is off."""
    from uwv_dynamics.errors import SensorError

    told = StateEstimator(EstimatorGains(), SensorSpecs.from_mapping(_with(QUIET, [math.pi, 0.0, 0.0])), T)
    untold = StateEstimator(EstimatorGains(), SensorSpecs.from_mapping(QUIET), T)
    off = StateEstimator(EstimatorGains(tilt_limit=math.pi), SensorSpecs.from_mapping(QUIET), T)
    raised = None
    for k, (depth, imu) in _upside_down_readings():
        eta, nu = told.update(k * 10_000_000, depth, imu)
        eta_off, nu_off = off.update(k * 10_000_000, depth, imu)
        if imu and raised is None:
            with pytest.raises(SensorError) as info:
                untold.update(k * 10_000_000, depth, imu)
            raised = str(info.value)
    assert abs(eta[3]) < 1e-12 and nu[5] == pytest.approx(0.1, abs=1e-12)
    assert abs(abs(eta_off[3]) - math.pi) < 1e-12 and nu_off[5] == pytest.approx(-0.1, abs=1e-12)  # (what it does)
    assert re.fullmatch(r'the IMU reads roll [+-]180\.0, pitch [+-]0\.0 deg, beyond estimator\.tilt_limit \(60 deg\): '
                        r'an ROV floats upright; an IMU mounted upside down or on its side needs '
                        r'sensors\.imu\.mount_rpy \(upside down: pi 0 0; docs/vehicle\.md\)', raised), raised


@pytest.mark.parametrize('value', [0.0, 3.5, -1.0])
def test_a_tilt_limit_out_of_its_range_is_named(value):
    with pytest.raises(ConfigError, match=r'^estimator\.tilt_limit: expected a number'):
        EstimatorGains.from_mapping({'tilt_limit': value})


def test_a_rep103_imu_mounted_rotated_through_the_bridge_and_the_mount(rng):
    """A REP 103 IMU whose FLU axes are turned by zyx angles (a, b, c) in the body's FLU axes:
    after the bridge's conversion its FRD axes are turned by (a, -b, -c) in the body's FRD axes
    (B R B with B = R_x(pi); docs/vehicle.md), and with that mount the estimator's reading is the
    body's own attitude and rates, over 200 random attitudes and mounts."""
    from uwv_estimation.rep103 import Q_FLU_FRD, Q_NED_ENU, orientation_to_ned_frd, vector_to_frd

    B = Rotation.from_quat(Q_FLU_FRD)
    A = Rotation.from_quat(Q_NED_ENU)
    for _ in range(200):
        body = rng.uniform([-1.0, -1.0, -3.1], [1.0, 1.0, 3.1])
        a, b, c = rng.uniform([-math.pi, -1.5, -math.pi], [math.pi, 1.5, math.pi])
        omega_b = rng.normal(0.0, 0.5, 3)
        R_nb = _scipy(body)  # NED <- body FRD
        R_enu_flu_body = A.inv() * R_nb * B.inv()  # the body's own FLU axes in ENU
        M_flu = _scipy([a, b, c])  # the IMU's FLU axes in the body's FLU axes
        q_reading = (R_enu_flu_body * M_flu).as_quat()  # what the REP 103 driver gives
        w_reading = M_flu.inv().apply(B.inv().apply(omega_b))  # body rates in the IMU's FLU axes
        q_frd, w_frd = orientation_to_ned_frd(q_reading), vector_to_frd(w_reading)
        q_b, w_b = ImuMount([a, -b, -c]).to_body(q_frd, w_frd)
        assert (Rotation.from_quat(q_b) * R_nb.inv()).magnitude() < 1e-9
        assert np.allclose(w_b, omega_b, atol=1e-12)
