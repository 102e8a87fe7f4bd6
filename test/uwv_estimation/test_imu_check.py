"""The IMU's rates against its orientation: a consistent IMU is judged and passes; rates in
deg/s, of the other sign convention, of a dead axis or of an uncalibrated gyro are stopped
within the first turn, with a line that says which. The gyro's bias is measured against the
orientation (``GyroBias``), turning or at rest, and with a noisy AHRS."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uwv_dynamics.errors import SensorError
from uwv_estimation.estimator import EstimatorGains, StateEstimator, euler_to_quaternion, quaternion_to_euler
from uwv_estimation.imu_check import GyroBias, ImuRateCheck
from uwv_estimation.specs import ImuReading, SensorSpecs
from uwv_sim.sensors import LeonardSensors

T = 0.01
NS = 10_000_000


def _turns(t: float) -> np.ndarray:
    """A vehicle that turns 60 deg (quintic, 5 s), holds, turns to -60 deg: the paper's yaw profile,
    with a small roll and pitch oscillation, so the Euler-rate relation is exercised."""
    x = np.zeros(12)

    def quintic(s):  # 0 -> 1 over s in [0, 1], and its rate
        s = min(max(s, 0.0), 1.0)
        return 10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4

    a, da = quintic((t - 2.0) / 5.0)
    b, db = quintic((t - 15.0) / 6.0)
    x[5] = math.radians(60.0) * a - math.radians(120.0) * b
    psi_dot = math.radians(60.0) * da / 5.0 - math.radians(120.0) * db / 6.0
    phi, theta = 0.1 * math.sin(1.3 * t), 0.08 * math.sin(0.7 * t)
    phi_dot, theta_dot = 0.13 * math.cos(1.3 * t), 0.056 * math.cos(0.7 * t)
    x[3], x[4] = phi, theta
    # body rates of the Euler rates (Fossen Eq. 2.29 inverted)
    x[9] = phi_dot - math.sin(theta) * psi_dot
    x[10] = math.cos(phi) * theta_dot + math.sin(phi) * math.cos(theta) * psi_dot
    x[11] = -math.sin(phi) * theta_dot + math.cos(phi) * math.cos(theta) * psi_dot
    return x


def _at_rest(t: float) -> np.ndarray:
    return np.zeros(12)


def _readings(n: int, seed: int = 3, motion=_turns, **imu):
    specs = SensorSpecs.from_mapping({'imu': imu} if imu else {})
    sensors = LeonardSensors(specs, T, seed)
    for k in range(n):
        depth, readings = sensors.readings(k, motion(k * T))
        yield k, depth, readings


def _ratio(why: str) -> float:
    return float(why.split('(ratio ')[1].split(',')[0])


def _run(n: int, transform=None, gains: EstimatorGains | None = None, motion=_turns, **imu):
    """The estimator on the sensors' readings of ``motion``, each IMU reading through ``transform``;
    (the estimator, the step it stopped at or None, the error)."""
    est = StateEstimator(gains or EstimatorGains(), SensorSpecs.from_mapping({'imu': imu} if imu else {}), T)
    for k, depth, readings in _readings(n, motion=motion, **imu):
        if transform is not None:
            readings = [transform(r) for r in readings]
        try:
            est.update(k * NS, depth, readings)
        except SensorError as e:
            return est, k, str(e)
    return est, None, None


def test_a_consistent_imu_is_judged_on_every_turn_and_passes():
    """The simulator's IMU (its noise, bias and drift), the paper's turns: judged, never stopped.
    Tolerance: the ratio of every window judged within 2 % of 1 (the check's band is 0.5-2)."""
    check = ImuRateCheck()
    ratios = []
    for _, _, readings in _readings(3000):
        for r in readings:
            judged = check.judged
            assert check.add(r.stamp_ns, *quaternion_to_euler(r.quaternion), *r.angular_velocity.tolist()) is None
            if check.judged > judged:
                ratios.append(check.ratio)
    # 60 deg and 120 deg of turning: 3 + 6 windows of 20 deg
    assert len(ratios) >= 7
    assert ratios == pytest.approx([1.0] * len(ratios), abs=0.02)


def test_the_estimator_runs_the_paper_turns_with_the_check_on():
    est, stopped, why = _run(3000)
    assert stopped is None, why
    assert est.rate_check.judged >= 7


def _scaled(factor):
    return lambda r: ImuReading(r.stamp_ns, r.quaternion, r.angular_velocity * factor)


def test_rates_in_deg_per_s_stop_the_estimator_within_the_first_degree_of_turn():
    est, stopped, why = _run(3000, _scaled(180.0 / math.pi))
    assert stopped is not None
    # the turn starts at 2 s; 20 deg of integrated deg/s rates is 0.35 deg of heading
    heading = math.degrees(_turns(stopped * T)[5])
    assert 0.0 < heading < 1.0
    # 57.3 on the turn, more with the 2 s at rest before it (the residual bias, in deg/s too)
    assert 'deg/s (sensor_msgs/Imu gives rad/s)' in why and 40.0 < _ratio(why) < 80.0


@pytest.mark.parametrize('case', ['flu_rates', 'enu_orientation'])
def test_opposite_conventions_stop_the_estimator_within_the_first_turn(case):
    if case == 'flu_rates':  # FLU body rates: p, -q, -r
        def transform(r):
            p, q, r_ = r.angular_velocity
            return ImuReading(r.stamp_ns, r.quaternion, np.array([p, -q, -r_]))
    else:  # an orientation to ENU: heading pi/2 - psi, beside the FRD rates
        def transform(r):
            phi, theta, psi = quaternion_to_euler(r.quaternion)
            return ImuReading(r.stamp_ns, euler_to_quaternion(phi, -theta, math.pi / 2 - psi), r.angular_velocity)
    est, stopped, why = _run(3000, transform)
    assert stopped is not None
    heading = math.degrees(_turns(stopped * T)[5])
    assert 19.0 < heading < 22.0
    assert 'opposite conventions' in why and _ratio(why) == pytest.approx(-1.0, abs=0.05)


def test_a_dead_z_axis_is_named():
    def transform(r):
        p, q, _ = r.angular_velocity
        return ImuReading(r.stamp_ns, r.quaternion, np.array([p, q, 0.0]))
    _, stopped, why = _run(3000, transform)
    assert stopped is not None and 'does not follow the heading' in why


def test_an_uncalibrated_gyro_at_rest_is_named_with_its_bias():
    """5 deg/s of bias on r (an MEMS gyro before its calibration: up to 20 deg/s): 20 deg in 4 s
    of a vehicle at rest. 3 deg/s on the paper's turns: stopped in the first window (2 s at rest,
    then the start of the turn: ratio 2.1). (1-2 deg/s pass there: ratios 0.94-0.97 on the turns.)"""
    _, stopped, why = _run(1500, motion=_at_rest, gyro_bias=[0.0, 0.0, math.radians(5.0)])
    assert stopped is not None and stopped * T == pytest.approx(4.0, abs=0.05)
    assert 'a gyro bias of +5.0' in why
    _, stopped, why = _run(3000, gyro_bias=[0.0, 0.0, math.radians(3.0)])
    assert stopped is not None and 'a gyro bias of +' in why


def test_a_poor_calibrated_gyro_and_a_noisy_ahrs_pass():
    """The ends of the ranges: 1e-3 rad/s of bias on every axis, 0.5 deg of heading noise, a
    heading drift ten times the default: judged, never stopped (seeds 1-5)."""
    for seed in range(1, 6):
        specs = {'gyro_bias': [1e-3, -1e-3, 1e-3], 'yaw_noise_std': math.radians(0.5), 'yaw_drift': 2.1e-4}
        est = StateEstimator(EstimatorGains(), SensorSpecs.from_mapping({'imu': specs}), T)
        for k, depth, readings in _readings(3000, seed=seed, **specs):
            est.update(k * NS, depth, readings)
        assert est.rate_check.judged >= 7


def test_the_check_can_be_turned_off():
    est, stopped, _ = _run(3000, _scaled(180.0 / math.pi), EstimatorGains(check_imu_rates=False))
    assert stopped is None and est.rate_check is None


def test_a_gap_or_a_steep_pitch_starts_a_new_window():
    check = ImuRateCheck()
    r = math.radians(30.0)  # 30 deg/s, rates in deg/s-like nonsense: 10x the heading's rate
    psi = 0.0
    for k in range(40):  # 0.4 s at 3 deg/s of heading, 30 deg/s of rate: 12 deg integrated
        psi += math.radians(3.0) * T
        assert check.add(k * NS, 0.0, 0.0, psi, 0.0, 0.0, r) is None
    # a gap of 0.6 s: the 12 deg integrated so far are dropped
    t = 100 * NS
    for k in range(40):
        psi += math.radians(3.0) * T
        assert check.add(t + k * NS, 0.0, 0.0, psi, 0.0, 0.0, r) is None
    # pitch beyond 60 deg: the window starts again after it
    assert check.add(t + 40 * NS, 0.0, math.radians(70.0), psi, 0.0, 0.0, r) is None
    for k in range(41, 81):
        psi += math.radians(3.0) * T
        assert check.add(t + k * NS, 0.0, 0.0, psi, 0.0, 0.0, r) is None
    assert check.judged == 0
    for k in range(81, 140):  # the window of this third part reaches 20 deg of rate: judged, ratio 10
        psi += math.radians(3.0) * T
        why = check.add(t + k * NS, 0.0, 0.0, psi, 0.0, 0.0, r)
        if why:
            break
    assert check.judged == 1 and 'ratio 10' in why


def _bias_of(n: int, motion=_turns, seed: int = 3, **imu) -> tuple[float, float, float] | None:
    """GyroBias over the simulated IMU's readings of ``motion``: (bias, its error, span), deg/s and s."""
    gb = GyroBias()
    for _, _, readings in _readings(n, seed=seed, motion=motion, **imu):
        for r in readings:
            gb.add(r.stamp_ns, *quaternion_to_euler(r.quaternion), *r.angular_velocity.tolist())
    est = gb.estimate()
    return None if est is None else (math.degrees(est[0]), math.degrees(est[1]), est[2])


@pytest.mark.parametrize('motion', [_turns, _at_rest], ids=['turns', 'at_rest'])
@pytest.mark.parametrize('bias_deg_s', [0.0, 0.05, 0.3, -1.0])
def test_the_gyro_bias_is_measured_turning_or_at_rest(motion, bias_deg_s):
    """The simulated AHRS (its heading noise 0.003 deg and drift 0.0012 deg/s, gyro noise), 30 s,
    a bias on r: the estimate within 0.003 deg/s + 1 % (the heading's drift, and cos(phi)/cos(theta)
    of the turns' roll and pitch), its standard error under 0.001 deg/s."""
    b, se, span = _bias_of(3000, motion, gyro_bias=[0.0, 0.0, math.radians(bias_deg_s)])
    assert span == pytest.approx(29.99, abs=0.02)
    assert b == pytest.approx(bias_deg_s, abs=0.003 + 0.01 * abs(bias_deg_s))
    assert se < 0.001


def test_the_gyro_bias_of_a_noisy_ahrs_is_measured_in_10_s():
    """0.5 deg of heading noise (the noisiest AHRS of docs/plant_realism.md), 10 s at rest, seeds
    1-5: the estimate within 0.02 deg/s of 0.2 deg/s (theory: 0.005 deg/s), the error said
    0.003-0.01 deg/s; judged against GyroBias.LIMIT (0.1 deg/s) it is clear either way."""
    for seed in range(1, 6):
        b, se, _ = _bias_of(1000, _at_rest, seed=seed, gyro_bias=[0.0, 0.0, math.radians(0.2)],
                            yaw_noise_std=math.radians(0.5))
        assert b == pytest.approx(0.2, abs=0.02) and 0.003 < se < 0.01, (seed, b, se)


def test_no_gyro_bias_before_a_second_and_a_gap_or_a_steep_pitch_costs_only_its_offset():
    gb = GyroBias()
    bias = math.radians(0.5)
    psi, t, k = 0.0, 0, 0

    def feed(steps, theta=0.0):
        nonlocal psi, t, k
        for _ in range(steps):
            psi += math.radians(3.0) * T
            gb.add(t + k * NS, 0.0, theta, psi, 0.0, 0.0, math.radians(3.0) + bias)
            k += 1

    feed(100)
    assert gb.estimate() is None  # 0.99 s of readings
    feed(50)
    t += 700 * NS  # a gap of 0.7 s, the heading 40 deg on: a new stretch, its own offset
    psi += math.radians(40.0)
    feed(100)
    feed(1, theta=math.radians(70.0))  # a steep pitch: left out, and the stretch ends
    feed(100)
    b, se, span = gb.estimate()
    assert span == pytest.approx(1.49 + 0.99 + 0.99, abs=1e-9)
    assert b == pytest.approx(bias, rel=1e-6) and se < 1e-9
