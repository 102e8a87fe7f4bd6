"""The true lumped disturbance of Eq. (9), M_eta_hat d (issue 9, item 5)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from test.conftest import random_state
from uwv_sim import load_case, run_case
from uwv_sim.plant import Plant, true_disturbance_force
from uwv_sim.scenarios import LoadConfig

# computation only (no ROS, no clock): run beside the alone tests at the idle CPU priority (scripts/test.sh)
pytestmark = pytest.mark.background


def test_zero_when_the_plant_is_the_model_and_the_thrusters_are_ideal(vehicle, rng):
    """d = 0 to rounding when the true plant is the nominal model and the wrench acting is the
    wrench the observer is told, at any state."""
    for _ in range(100):
        eta, nu = random_state(rng)
        eta[4] *= 0.5
        tau = rng.normal(0, 20, 6)
        x = np.concatenate([eta, nu])
        f = true_disturbance_force(x, tau, tau, vehicle.packed, vehicle.packed)
        assert np.abs(f).max() < 1e-9 * (1 + np.abs(tau).max())


def test_body_form_equals_the_earth_fixed_definition_of_eq_9(vehicle, rng):
    """M_eta_hat (eta_ddot_true - F_bar_hat - J M_hat^-1 tau_model), formed in the earth-fixed
    frame, equals the kernel's body form J^-T [M_hat nu_dot + C nu + D nu + g - tau_model]."""
    from uwv_dynamics.kinematics import J, J_dot
    from uwv_dynamics.model import body_acceleration, earth_fixed_form, regular_form

    true = vehicle.replaced(buoyancy=vehicle.buoyancy + 11.0, damping_linear=vehicle.damping_linear * 1.9)
    for _ in range(100):
        eta, nu = random_state(rng)
        eta[4] *= 0.5
        tau_true, tau_model = rng.normal(0, 20, 6), rng.normal(0, 20, 6)
        nu_dot = body_acceleration(eta, nu, tau_true, true.arrays)
        eta_ddot = J(eta) @ nu_dot + J_dot(eta, nu) @ nu
        F_bar, _ = regular_form(eta, nu, vehicle.arrays)
        d = eta_ddot - F_bar - J(eta) @ vehicle.arrays.M_inv @ tau_model
        ref = earth_fixed_form(eta, nu, vehicle.arrays)[0] @ d
        got = true_disturbance_force(np.concatenate([eta, nu]), tau_true, tau_model, true.packed, vehicle.packed)
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-9)


def test_a_buoyancy_change_at_rest_is_exactly_minus_the_change(vehicle):
    true = vehicle.replaced(buoyancy=vehicle.buoyancy + 11.0)
    x = np.zeros(12)
    f = true_disturbance_force(x, np.zeros(6), np.zeros(6), true.packed, vehicle.packed)
    np.testing.assert_allclose(f, [0, 0, -11.0, 0, 0, 0], atol=1e-9)  # up is -z in NED


def test_thruster_lag_shows_in_the_true_disturbance(vehicle, thrusters):
    """Right after a step command, the produced thrust lags: d = -(commanded - produced)."""
    c = replace(thrusters, time_constant=0.1, dead_band=0.0)
    plant = Plant(vehicle, c, LoadConfig(), 0.001, np.zeros(6), np.zeros(6))
    cmd = np.array([0, 0, 0, 10.0, 10.0, 10.0])  # 30 N down from the verticals
    plant.advance(cmd, 0.01)
    f = plant.disturbance_force(c.matrix @ cmd, vehicle)
    produced = (c.matrix @ plant.thrust)[2]
    assert f[2] == pytest.approx(produced - 30.0, rel=1e-6)  # at nu = ~0, theta = ~0
    assert f[2] < -20.0  # 10 ms into a 100 ms lag


def test_estimate_converges_to_the_truth_on_a_constant_disturbance():
    """Parametric case on the ideal plant (+11 N buoyancy): in the 0.30 m hold the mean estimate
    equals the truth to 1 %, for both observer gain sets."""
    for ctrl in ('abs', 'anlpd'):
        r = run_case(load_case('parametric', ctrl, overrides={'realism': {'model': 'ideal'}}))
        s = (r.t >= 17.0) & (r.t < 32.0)
        truth, est = r.d_true_force[s, 2].mean(), r.d_hat_force[s, 2].mean()
        assert truth == pytest.approx(-11.0, rel=1e-3)
        assert est == pytest.approx(truth, rel=0.01)
        m = r.metrics()
        assert 0.0 < m['est_rmse_z_n'] < 1.0 and np.isfinite(m['est_rmse_psi_nm'])
