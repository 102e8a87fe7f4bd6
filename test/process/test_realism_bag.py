"""Issue 9 in a real ROS run: `parametric abs --duration 40` through the seven processes.

The bag must hold what Leonard's drivers publish (FluidPressure, Imu) and the true disturbance
once per step; the observer's estimate must match the truth in the 0.30 m hold; the thrust the
simulator produces must lag the command as a real thruster does."""

from __future__ import annotations

import math
import os
import subprocess
import time

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from test.conftest import once_per_run
from uwv_analysis.bagio import read_bag
from uwv_wire import cdr

from .conftest import ROOT, reserve_domain

DURATION = 40.0
STEPS = int(DURATION / 0.01)


@pytest.fixture(scope='module')
def parametric_abs(tmp_path_factory):
    return once_per_run(tmp_path_factory, 'realism_parametric_abs', lambda: _run(tmp_path_factory))


def _run(tmp_path_factory):
    bag = tmp_path_factory.mktemp('realism') / 'bag'
    with reserve_domain(61) as dom:
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID=str(dom))
        t0 = time.monotonic()
        out = subprocess.run(['bash', str(ROOT / 'scripts/run_scenario.sh'), 'parametric', 'abs', '--duration',
                              str(DURATION), '--bag', str(bag)], cwd=ROOT, env=env, capture_output=True, text=True,
                             timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    msgs, types = {}, {}
    with AnyReader([bag]) as r:
        for c in r.connections:
            types[c.topic] = c.msgtype
        for c, _ts, data in r.messages():
            msgs.setdefault(c.topic, []).append(bytes(data))
    return bag, msgs, types, time.monotonic() - t0


pytestmark = pytest.mark.process


def test_the_bag_holds_the_sensor_topics_and_the_truth_once_per_step(parametric_abs):
    _, msgs, types, _ = parametric_abs
    assert types['/uwv/sensors/depth'] == 'sensor_msgs/msg/FluidPressure'
    assert types['/uwv/sensors/imu'] == 'sensor_msgs/msg/Imu'
    assert types['/uwv/ground_truth/disturbance'] == 'geometry_msgs/msg/WrenchStamped'
    assert len(msgs['/uwv/ground_truth/disturbance']) == STEPS
    # 50 Hz depth published 2 steps after sampling; 100 Hz IMU 1 step after
    assert len(msgs['/uwv/sensors/depth']) == (STEPS - 1 - 2) // 2 + 1
    assert len(msgs['/uwv/sensors/imu']) == STEPS - 1
    stamps = [cdr.fluid_pressure(m)[0] for m in msgs['/uwv/sensors/depth']]
    assert np.all(np.diff(stamps) == 20_000_000)
    p = np.array([cdr.fluid_pressure(m)[1] for m in msgs['/uwv/sensors/depth']])
    # absolute pressure at the pool's depths (the floating start breaks the surface by a few mm)
    assert 101325.0 - 997 * 9.81 * 0.05 < p.min() and p.max() < 101325.0 + 997 * 9.81 * 0.5
    q = np.array([cdr.imu(m)[1] for m in msgs['/uwv/sensors/imu']])
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-9)


def test_the_estimate_matches_the_true_disturbance_in_the_hold(parametric_abs):
    bag, _, _, _ = parametric_abs
    run = read_bag(bag)
    s = (run.t >= 17.0) & (run.t < 32.0)
    truth = run.series['d_true_force'][s, 2].mean()
    est = run.series['d_hat_force'][s, 2].mean()
    assert truth < -11.0  # +100 % floatability (11 N) beyond the model, and the trim error
    assert est == pytest.approx(truth, rel=0.10)


def test_the_produced_thrust_lags_the_command_by_at_least_40_ms(parametric_abs):
    """Fit f[k+1] = a f[k] + b u[k-d] + c per vertical thruster (d the best dead time in steps):
    the time constant -T / ln(a)."""
    bag, _, _, _ = parametric_abs
    run = read_bag(bag)
    u, f = run.series['f_cmd'], run.series['f_thrust']
    for i in (3, 4, 5):  # the vertical thrusters hold depth: never at zero, never saturated
        best = None
        for d in range(0, 6):
            y = f[d + 1:, i]
            X = np.column_stack([f[d:-1, i], u[:u.shape[0] - d - 1, i], np.ones(y.size)])
            coef, res, *_ = np.linalg.lstsq(X, y, rcond=None)
            err = float(np.sum((X @ coef - y) ** 2))
            if best is None or err < best[0]:
                best = (err, d, coef)
        _, d, (a, b, c) = best
        tau = -0.01 / math.log(a)
        assert tau >= 0.040, (i, d, a, tau)
        assert tau == pytest.approx(0.05, rel=0.1)  # params/vehicle.yaml, thrusters.time_constant


def test_the_default_gyro_gives_no_bias_warning(parametric_abs):
    """The default plant's gyro (0.006 deg/s on r), judged at 10 s of readings: no warning."""
    bag = parametric_abs[0]
    log = (bag.parent / (bag.name + '.logs') / 'uwv_estimator.log').read_text()
    assert '[INFO]' in log  # the node's log, with its lines
    assert 'gyro bias' not in log, log[-2000:]
    recorded = read_bag(bag)  # the bag's IMU readings: the simulated 0.006 deg/s, less the AHRS's drift
    assert abs(math.degrees(recorded.gyro_bias[0])) < 0.01 and recorded.gyro_problem is None


def test_a_biased_gyro_is_one_warning_and_the_run_goes_on(start_run, tmp_path):
    """0.5 deg/s on r (sensors.imu.gyro_bias), 12 s: the estimator warns once, at 10 s of IMU
    readings, with the bias measured; the run ends normally (exit 0, a complete bag)."""
    params = tmp_path / 'biased_gyro.yaml'
    params.write_text('/**:\n  ros__parameters:\n    sensors:\n      imu:\n'
                      f'        gyro_bias: [0.0, 0.0, {math.radians(0.5)!r}]\n')
    run = start_run('nominal', 'anlpd', '--duration', '12', '--params', str(params))
    assert run.wait() == 0, run.stderr
    log = (run.logs / 'uwv_estimator.log').read_text()
    warned = [ln for ln in log.splitlines() if 'gyro bias' in ln]
    assert len(warned) == 1, log[-2000:]
    assert warned[0].startswith('[WARN]') and '/uwv/sensors/imu: a gyro bias of +0.50 deg/s about the heading: in ' \
        '10.0 s the rates integrate to +5.0 deg more than the orientation turned' in warned[0], warned[0]
    assert warned[0].endswith('; the yaw loop pays for it'), warned[0]
    recorded = read_bag(run.bag)
    assert recorded.counts['/uwv/odom'] == 1200
    # and uwv-analyze's reading of the bag's IMU topic says the same
    assert math.degrees(recorded.gyro_bias[0]) == pytest.approx(0.5, abs=0.005)
    assert recorded.gyro_problem.startswith('a gyro bias of +0.50 deg/s about the heading: in 12.0 s ')
