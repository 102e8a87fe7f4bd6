"""The simulated sensors have the statistics their specs state (seeded, with stated tolerances)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from uwv_estimation.estimator import quaternion_to_euler
from uwv_estimation.specs import SensorSpecs
from uwv_sim.sensors import LeonardSensors

T = 0.01
N = 20000  # 200 s of steps


def _collect(specs: SensorSpecs, x_of_k, seed: int = 3):
    s = LeonardSensors(specs, T, seed)
    depth, imu = [], []
    for k in range(N):
        d, i = s.readings(k, x_of_k(k))
        depth += [(k, r) for r in d]
        imu += [(k, r) for r in i]
    return depth, imu


def _still(z: float = 0.3, psi: float = 1.0):
    x = np.zeros(12)
    x[2], x[5] = z, psi
    return lambda k: x


def test_depth_rate_delay_noise_and_resolution():
    specs = SensorSpecs.from_mapping({'depth': {'rate': 25.0, 'delay': 0.03, 'noise_std': 0.002, 'resolution': 10.0}})
    depth, _ = _collect(specs, _still(0.3))
    # rate: one reading per 4 steps; delay: published 3 steps after its sample time
    assert len(depth) == specs.schedules(T)[0].count(N) == (N - 1 - 3) // 4 + 1
    for k, r in depth[:50]:
        assert r.stamp_ns == (k - 3) * 10_000_000
        assert (k - 3) % 4 == 0
    p = np.array([r.pressure for _, r in depth])
    # resolution: every reading is a whole number of 10 Pa
    assert np.allclose(p / 10.0, np.round(p / 10.0), atol=1e-9)
    z = np.array([specs.depth.depth(v) for v in p])
    # noise: 5000 readings; the sample std of N(0, 2 mm) plus 10 Pa quantisation (1 mm / sqrt(12))
    expect = math.hypot(0.002, 10.0 / (997.0 * 9.81) / math.sqrt(12.0))
    assert z.std() == pytest.approx(expect, rel=0.05)
    assert z.mean() == pytest.approx(0.3, abs=4 * expect / math.sqrt(z.size))


def test_imu_rate_delay_noise_bias_and_drift():
    specs = SensorSpecs.from_mapping({'imu': {'rate': 50.0, 'delay': 0.02, 'yaw_noise_std': 0.002,
                                              'yaw_drift': 1e-4, 'yaw_offset': 0.01, 'gyro_noise_density': 1e-4,
                                              'gyro_bias': [0.001, -0.002, 0.003]}})
    _, imu = _collect(specs, _still(0.3, 1.0))
    assert len(imu) == (N - 1 - 2) // 2 + 1
    t = np.array([r.stamp_ns * 1e-9 for _, r in imu])
    assert all((k - 2) * 10_000_000 == r.stamp_ns for k, r in imu)
    psi = np.array([quaternion_to_euler(r.quaternion)[2] for _, r in imu])
    # yaw = truth + offset + drift t + noise: the fitted line recovers offset and drift
    slope, icpt = np.polyfit(t, psi - 1.0, 1)
    assert slope == pytest.approx(1e-4, rel=0.02)
    assert icpt == pytest.approx(0.01, abs=2e-4)
    resid = psi - 1.0 - (slope * t + icpt)
    assert resid.std() == pytest.approx(0.002, rel=0.05)
    w = np.array([r.angular_velocity for _, r in imu])
    assert np.allclose(w.mean(axis=0), [0.001, -0.002, 0.003], atol=4 * 1e-4 * 5 / math.sqrt(len(imu)))
    assert w.std(axis=0) == pytest.approx(np.full(3, 1e-4 * math.sqrt(25.0)), rel=0.05)


def test_same_seed_same_readings_and_streams_independent():
    specs = SensorSpecs.from_mapping({})
    a = LeonardSensors(specs, T, 7)
    b = LeonardSensors(specs, T, 7)
    c = LeonardSensors(specs, T, 8)
    x = np.zeros(12)
    ra = [a.readings(k, x) for k in range(100)]
    rb = [b.readings(k, x) for k in range(100)]
    rc = [c.readings(k, x) for k in range(100)]
    pa = [r.pressure for d, _ in ra for r in d]
    assert pa == [r.pressure for d, _ in rb for r in d]
    assert pa != [r.pressure for d, _ in rc for r in d]


def test_rates_and_delays_must_be_whole_control_periods():
    from uwv_dynamics.errors import ConfigError

    with pytest.raises(ConfigError, match=r'sensors\.depth\.delay'):
        SensorSpecs.from_mapping({'depth': {'delay': 0.015}}).schedules(T)
    with pytest.raises(ConfigError, match=r'sensors\.imu\.rate'):
        SensorSpecs.from_mapping({'imu': {'rate': 30.0}}).schedules(T)
    with pytest.raises(ConfigError, match=r'sensors\.imu\.rate'):
        SensorSpecs.from_mapping({'imu': {'rate': 400.0}}).schedules(T)
    with pytest.raises(ConfigError, match=r'sensors\.depth\.nosie_std'):
        SensorSpecs.from_mapping({'depth': {'nosie_std': 0.1}})


@pytest.mark.parametrize('value, text', [('', "expected a frame name (no spaces around it), got ''"),
                                         (' base_link_frd', 'no spaces around it'),
                                         (7, 'expected a string, got 7')])
def test_a_bad_imu_frame_is_a_one_line_error_naming_it(value, text):
    from uwv_dynamics.errors import ConfigError

    assert SensorSpecs.from_mapping({}).imu.frame_id == 'base_link_frd'
    with pytest.raises(ConfigError, match=rf'^sensors\.imu\.frame_id: .*{re.escape(text)}'):
        SensorSpecs.from_mapping({'imu': {'frame_id': value}})


def test_a_pressure_no_vehicle_gives_is_named_and_the_weather_is_not():
    """DepthSensorSpec.implausible: more than 1 m above the surface. The weather's surface
    pressure (96-105 kPa) is taken; a pressure in hPa or kPa, a gauge pressure, and a site
    about 1000 m above the one atmospheric_pressure is for (89.9 kPa, ISA) are not."""
    d = SensorSpecs.from_mapping({}).depth
    for p in (96000.0, 101325.0, 105000.0, d.pressure(0.3), d.pressure(100.0), d.pressure(-0.99)):
        assert d.implausible(p) is None, p
    for p, above in ((1013.25, 10.26), (101.325, 10.35), (0.0, 10.36), (89875.0, 1.17)):
        why = d.implausible(p)
        assert why is not None and f'is {above:.2f} m above the surface' in why, (p, why)
        assert 'sensors.depth.atmospheric_pressure 101325 Pa' in why and 'absolute pressure in Pa' in why
