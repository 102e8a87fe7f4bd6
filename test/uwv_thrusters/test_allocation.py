"""Bounded allocation and the thruster model."""

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from uwv_dynamics import ConfigError
from uwv_thrusters import (
    Allocator,
    ThrusterConfig,
    allocate_box_qp,
    configuration_matrix,
    thrust_lag_step,
    thrust_setpoint,
)


def test_option_b_matrix_matches_reference(thrusters):
    """docs/reference/vehicle_params.md section 5.2, Option B (rows X Y Z K M N)."""
    ref = np.array([
        [1, 1, 0, 0, 0, 0],
        [0, 0, 1, 0, 0, 0],
        [0, 0, 0, 1, 1, 1],
        [0, 0, 0, 0, 0.22, -0.22],
        [0, 0, 0, -0.28, 0.14, 0.14],
        [-0.22, 0.22, 0, 0, 0, 0],
    ])
    np.testing.assert_allclose(thrusters.matrix, ref, atol=1e-12)
    assert np.linalg.matrix_rank(thrusters.matrix) == 6
    assert np.linalg.cond(thrusters.matrix) == pytest.approx(5.6, abs=0.1)


def test_exact_inverse_when_nothing_saturates(thrusters, rng):
    alloc = Allocator(thrusters)
    Binv = np.linalg.inv(thrusters.matrix)
    n = 0
    for _ in range(500):
        tau = rng.normal(0.0, 8.0, 6)
        f_exact = Binv @ tau
        if np.any(f_exact > thrusters.force_max) or np.any(f_exact < thrusters.force_min):
            continue
        n += 1
        f, w = alloc.allocate(tau)
        np.testing.assert_allclose(f, f_exact, rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(w, tau, atol=1e-7)
    assert n > 100


def test_limits_hold_and_error_no_worse_than_lsq_linear(thrusters, rng):
    B = thrusters.matrix
    lb, ub = thrusters.force_min, thrusters.force_max
    alloc = Allocator(thrusters)
    saturated = 0
    for _ in range(400):
        tau = rng.normal(0.0, 60.0, 6)
        f, w = alloc.allocate(tau)
        assert np.all(f <= ub + 1e-12) and np.all(f >= lb - 1e-12)
        np.testing.assert_allclose(w, B @ f, atol=1e-12)
        ref = lsq_linear(B, tau, bounds=(lb, ub), method='bvls', tol=1e-12)
        ours = np.linalg.norm(B @ f - tau)
        theirs = np.linalg.norm(B @ ref.x - tau)
        assert ours <= theirs + 1e-6 * (1.0 + theirs)
        saturated += np.any(np.isclose(f, ub) | np.isclose(f, lb))
    assert saturated > 200  # the test really exercises the bounded case


def test_rank_deficient_option_a(rng):
    """Option A (4 vectored + 2 vertical, rank 5): limits hold, minimum-norm tie-break."""
    r = np.array([[0.25, 0.2, 0], [0.25, -0.2, 0], [-0.25, 0.2, 0], [-0.25, -0.2, 0], [0, 0.22, 0], [0, -0.22, 0]])
    e = np.array([[0.7071, -0.7071, 0], [0.7071, 0.7071, 0], [-0.7071, -0.7071, 0], [-0.7071, 0.7071, 0],
                  [0, 0, 1], [0, 0, 1]])
    B = configuration_matrix(r, e)
    assert np.linalg.matrix_rank(B) == 5
    lb, ub = np.full(6, -39.9), np.full(6, 51.5)
    for _ in range(100):
        tau = rng.normal(0.0, 40.0, 6)
        f, _ = allocate_box_qp(B, tau, lb, ub, 1e-9, 60)
        assert np.all(f <= ub + 1e-12) and np.all(f >= lb - 1e-12)
        ref = lsq_linear(B, tau, bounds=(lb, ub), method='bvls', tol=1e-12)
        assert np.linalg.norm(B @ f - tau) <= np.linalg.norm(B @ ref.x - tau) + 1e-5


def test_thruster_model_lag_limits_dead_band(thrusters):
    lb, ub = thrusters.force_min, thrusters.force_max
    s = thrust_setpoint(np.array([0.01, -0.01, 80.0, -80.0, 10.0, -5.0]), lb, ub, 0.05)
    np.testing.assert_allclose(s, [0.0, 0.0, 51.5, -39.9, 10.0, -5.0])
    # first-order lag: after one time constant, 1 - 1/e of a step
    f = np.zeros(6)
    tc, h = 0.1, 0.001
    for _ in range(100):
        f = thrust_lag_step(f, s, h, tc)
    np.testing.assert_allclose(f, s * (1 - np.exp(-1.0)), rtol=1e-12)
    np.testing.assert_array_equal(thrust_lag_step(f, s, h, 0.0), s)


@pytest.mark.parametrize(
    'change, match',
    [
        ({'positions': [0.0] * 17}, r'thrusters\.positions: expected 18 numbers'),
        ({'force_min': [-39.9, -39.9, 1.0, -39.9, -39.9, -39.9]}, r'thrusters\.force_min'),
        ({'force_max': [51.5] * 5}, r'thrusters\.force_max: expected 6 numbers'),
        ({'time_constant': -0.1}, r'thrusters\.time_constant'),
        ({'directions': [0.0] * 18}, r'thrusters\.directions: thruster H1 has a zero direction'),
        ({'gain': 1.0}, r'thrusters\.gain: unknown parameter'),
    ],
)
def test_bad_thruster_parameters_name_the_key(change, match):
    from test.conftest import PARAMS
    from uwv_dynamics import load_params_file

    d = dict(load_params_file(PARAMS / 'vehicle.yaml')['thrusters'], **change)
    with pytest.raises(ConfigError, match=match):
        ThrusterConfig.from_mapping(d)
