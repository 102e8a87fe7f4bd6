"""Closed-loop properties with known answers, on the ideal plant with one error added."""

from __future__ import annotations

import numpy as np
import pytest

from uwv_dynamics.model import restoring
from uwv_sim.runner import run_case
from uwv_sim.scenarios import load_case

# computation only (no ROS, no clock): run beside the alone tests at the idle CPU priority (scripts/test.sh)
pytestmark = pytest.mark.background

QUIET = {'realism': {'model': 'ideal'}, 'noise': {'eta_std': [0.0] * 6, 'nu_std': [0.0] * 6},
         'thrusters': {'time_constant': 0.0}}


def _hold(r, t0=20.0, t1=32.0):
    return (r.t >= t0) & (r.t < t1)


@pytest.mark.slow
def test_backstepping_depth_offset_under_a_trim_error_is_analytic():
    """BS in a hold, e1_dot = 0: Eq. (64) gives M_eta (-(1 + Gamma Upsilon) e1) = g_true - g_hat,
    so e1_z = -(g_true - g_hat)_z / (M_z (1 + gamma_3 upsilon_3)). A +1 N trim error (more
    buoyancy than the model) must hold the vehicle that much shallower."""
    nominal = load_case('nominal', 'bs', overrides=QUIET).nominal
    dB = 1.0
    trim = {'net_buoyancy_scale': 1.0 + dB / nominal.net_buoyancy}
    case = load_case('nominal', 'bs', overrides={**QUIET, 'plant': trim})
    r = run_case(case)
    s = _hold(r)
    e1 = r.eta_true[s, 2] - r.eta_d[s, 2]
    eta = np.zeros(6)
    p_true, p_hat = case.plant_vehicle.arrays, case.nominal.arrays
    dg = restoring(eta, p_true.W, p_true.B, p_true.r_g, p_true.r_b) - restoring(eta, p_hat.W, p_hat.B, p_hat.r_g,
                                                                                  p_hat.r_b)
    g = case.gains['controller']['bs']
    expect = -dg[2] / (case.nominal.mass_matrix()[2, 2] * (1.0 + g['gamma'][2] * g['upsilon'][2]))
    assert expect < 0.0  # shallower
    assert e1.mean() == pytest.approx(expect, rel=0.01)
    assert e1.std() < 0.01 * abs(expect)


@pytest.mark.slow
def test_observer_estimate_equals_the_true_disturbance_at_convergence():
    """A constant disturbance (+2 N of trim error): in the hold, the ABS observer's estimate
    M_eta d_hat equals the true M_eta d of Eq. (9) (within 1 %), and ABS removes the offset."""
    nominal = load_case('nominal', 'abs', overrides=QUIET).nominal
    trim = {'net_buoyancy_scale': 1.0 + 2.0 / nominal.net_buoyancy}
    case = load_case('nominal', 'abs', overrides={**QUIET, 'plant': trim})
    r = run_case(case)
    s = _hold(r)
    d_true = r.d_true_force[s, 2].mean()
    assert abs(d_true) == pytest.approx(2.0, rel=0.01)
    assert r.d_hat_force[s, 2].mean() == pytest.approx(d_true, rel=0.01)
    assert abs((r.eta_true[s, 2] - r.eta_d[s, 2]).mean()) < 1e-4
