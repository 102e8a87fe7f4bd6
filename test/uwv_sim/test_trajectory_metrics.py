"""Reference trajectories (C2 quintics) and the paper's metrics (Eqs. 81-82)."""

import math

import numpy as np
import pytest

from uwv_analysis.metrics import integral_abs, rmse, summary_lines, tracking_metrics
from uwv_dynamics import ConfigError
from uwv_sim.trajectory import Trajectory, Waypoints


def nominal_traj():
    return Trajectory.from_mapping(
        {'z': {'times': [0.0, 2.0, 12.0, 32.0, 38.0], 'values': [0.0, 0.0, 0.3, 0.3, 0.2]},
         'psi': {'times': [0.0, 2.0, 12.0, 32.0, 38.0], 'values': [0.0, 0.0, 1.047, 1.047, -1.047]}},
        np.array([1.0, 2.0, 0.0, 0.0, 0.0, 0.0]),
    )


def test_waypoints_and_holds():
    tr = nominal_traj()
    for t, z in [(0.0, 0.0), (2.0, 0.0), (12.0, 0.3), (20.0, 0.3), (32.0, 0.3), (38.0, 0.2), (60.0, 0.2)]:
        p, v, a = tr.at(t)
        assert p[2] == pytest.approx(z, abs=1e-12)
        assert v[2] == pytest.approx(0.0, abs=1e-12)
        assert a[2] == pytest.approx(0.0, abs=1e-12)
    p, _, _ = tr.at(30.0)
    assert p[0] == 1.0 and p[1] == 2.0  # DOF without way-points hold the initial pose


def test_derivatives_consistent_and_c2():
    tr = nominal_traj()
    t = np.linspace(0.0, 60.0, 60001)
    p, v, a = tr.sample(t)
    h = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(p[:, 2], h), v[:, 2], atol=2e-6)
    # (the quintic has a jerk jump at segment ends: central differences err by h * jump / 2 there)
    np.testing.assert_allclose(np.gradient(v[:, 5], h), a[:, 5], atol=2e-4)
    # C2: no jumps in acceleration anywhere (largest step between samples is tiny)
    assert np.abs(np.diff(a[:, 5])).max() < 1e-3
    # peak velocity of a quintic: 1.875 * distance / duration
    assert np.abs(v[:, 5]).max() == pytest.approx(1.875 * 2.094 / 6.0, rel=1e-3)


def test_bad_waypoints():
    with pytest.raises(ConfigError, match=r'trajectory\.z\.times: expected strictly increasing'):
        Waypoints.from_mapping({'times': [0.0, 2.0, 2.0], 'values': [0.0, 1.0, 2.0]}, 'trajectory.z')
    with pytest.raises(ConfigError, match=r'trajectory\.z\.values: expected 3 numbers'):
        Waypoints.from_mapping({'times': [0.0, 1.0, 2.0], 'values': [0.0, 1.0]}, 'trajectory.z')
    with pytest.raises(ConfigError, match=r'trajectory\.yaw: unknown parameter'):
        Trajectory.from_mapping({'yaw': {'times': [0.0], 'values': [0.0]}}, np.zeros(6))


def test_rmse_of_known_signals():
    t = np.arange(0.0, 60.0, 0.01)
    assert rmse(np.full(t.size, -0.02)) == pytest.approx(0.02, rel=1e-12)
    amp = 0.05
    assert rmse(amp * np.sin(2 * math.pi * 0.5 * t)) == pytest.approx(amp / math.sqrt(2), rel=1e-9)


def test_integral_of_constant_input():
    t = np.arange(0.0, 60.0, 0.01)
    assert integral_abs(t, np.full(t.size, -11.6)) == pytest.approx(11.6 * 47.0, rel=1e-9)
    # window is an option
    assert integral_abs(t, np.full(t.size, 2.0), 10.0, 20.0) == pytest.approx(20.0, rel=1e-9)
    # uneven sampling and an interval straddling t1
    t2 = np.array([0.0, 2.5, 3.5, 49.0, 51.0])
    assert integral_abs(t2, np.full(5, 1.0), period=1.0) == pytest.approx(47.0)


def test_a_run_that_ends_before_the_window_has_no_int_and_the_lines_say_the_window_covered():
    """Eq. 82's window is t in [3, 50] s. A 2 s run has no INT (it printed 'INT_z 0.0 N s
    (t in [3, 50] s)'); a 20 s run has the integral over [3, 20] s, and says so (it printed
    [3, 50] too)."""
    t = np.arange(0.0, 2.0, 0.01)
    assert math.isnan(integral_abs(t, np.ones(t.size)))
    t = np.arange(0.0, 3.0, 0.01)  # the last sample held to 3.0 s: still nothing inside
    assert math.isnan(integral_abs(t, np.ones(t.size)))
    t = np.arange(0.0, 20.0, 0.01)
    assert integral_abs(t, np.ones(t.size)) == pytest.approx(17.0, rel=1e-9)
    m = {'rmse_z_m': 0.001234, 'rmse_psi_deg': 0.01, 'int_z': 17.0, 'int_psi': 1.5}
    assert summary_lines(m, 60.0) == ['  RMSE_z   0.00123 m', '  RMSE_psi 0.0100 deg',
                                      '  INT_z    17.0 N s       (t in [3, 50] s)', '  INT_psi  1.5 N m s']
    assert summary_lines(m, 20.0)[2] == '  INT_z    17.0 N s       (t in [3, 20] s: the run ends before 50 s)'
    short = summary_lines(dict(m, int_z=math.nan, int_psi=math.nan), 2.0)
    assert short[2:] == ['  INT_z    n/a            (none: the run ends at 2 s, the window is t in [3, 50] s)',
                         '  INT_psi  n/a']


def test_tracking_metrics_yaw_in_degrees_and_wrapped():
    t = np.arange(0.0, 60.0, 0.01)
    eta = np.zeros((t.size, 6))
    ref = np.zeros((t.size, 6))
    eta[:, 5] = math.radians(179.0)
    ref[:, 5] = math.radians(-179.0)  # 2 deg apart across +-180
    m = tracking_metrics(t, eta, ref, np.zeros((t.size, 6)))
    assert m['rmse_psi_deg'] == pytest.approx(2.0, rel=1e-9)


def test_scalar_path_equals_vectorised():
    tr = nominal_traj()
    t = np.linspace(-1.0, 61.0, 2001)
    P, V, A = tr.sample(t)
    for k in range(0, t.size, 7):
        p, v, a = tr.at(float(t[k]))
        np.testing.assert_allclose(p, P[k], rtol=0, atol=1e-12)  # same formula, other rounding
        np.testing.assert_allclose(v, V[k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(a, A[k], rtol=0, atol=1e-12)


def test_shifted_trajectory_is_the_same_moves_from_another_start():
    """origin_pose:=odometry: eta_d(t) + offset, the same velocity and acceleration (to the
    rounding of the shifted way-points), every DOF, the held ones too, at random times and
    offsets (seeded)."""
    rng = np.random.default_rng(4)
    traj = nominal_traj()
    offset = rng.normal(size=6)
    moved = traj.shifted(offset)
    t = rng.uniform(-1.0, 45.0, 200)
    p0, v0, a0 = traj.sample(t)
    p1, v1, a1 = moved.sample(t)
    np.testing.assert_allclose(p1 - p0, np.broadcast_to(offset, p0.shape), rtol=0, atol=1e-12)
    np.testing.assert_allclose(v1, v0, rtol=0, atol=1e-12)  # (v1 + o) - (v0 + o): the last bits
    np.testing.assert_allclose(a1, a0, rtol=0, atol=1e-12)
    for ti in t[:20]:
        p, v, a = moved.at(float(ti))
        q, w, b = traj.at(float(ti))
        np.testing.assert_allclose(p - q, offset, rtol=0, atol=1e-12)
        np.testing.assert_allclose(v, w, rtol=0, atol=1e-12)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
