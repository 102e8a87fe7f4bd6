"""Controllers: tracking with an exact model, gain continuity, bad parameters."""

import math

import numpy as np
import pytest

from uwv_control import CONTROLLERS, make_controller, nlpd_gain
from uwv_dynamics import ConfigError
from uwv_sim import load_case, run_case

# computation only (no ROS, no clock): run beside the alone tests at the idle CPU priority (scripts/test.sh)
pytestmark = pytest.mark.background

EXACT = {
    # the plant is the nominal model, thrusters ideal (no lag, no dead band), no noise
    'realism': {'model': 'ideal'},
    'noise': {'eta_std': [0.0] * 6, 'nu_std': [0.0] * 6},
    'thrusters': {'time_constant': 0.0, 'dead_band': 0.0},
}


@pytest.mark.slow
@pytest.mark.parametrize('controller', CONTROLLERS)
def test_exact_model_tracks_nominal_references(controller):
    r = run_case(load_case('nominal', controller, overrides=EXACT))
    after = r.t >= 5.0
    e_z = np.abs(r.eta_true[after, 2] - r.eta_d[after, 2])
    e_psi = np.degrees(np.abs(r.eta_true[after, 5] - r.eta_d[after, 5]))
    assert e_z.max() < 1e-3, f'{controller}: max depth error {e_z.max() * 1000:.3f} mm'
    assert e_psi.max() < 0.1, f'{controller}: max yaw error {e_psi.max():.4f} deg'
    # the experiments leave x, y, phi, theta uncontrolled: their tau_eta is zero
    assert np.all(r.tau_eta[:, [0, 1, 3, 4]] == 0.0)


@pytest.mark.slow
@pytest.mark.parametrize('controller', ['bs', 'nlpd'])
def test_all_six_dof_controlled_hold_the_pose(controller):
    ov = dict(EXACT, controller={'controlled_dofs': ['x', 'y', 'z', 'phi', 'theta', 'psi']})
    case = load_case('nominal', controller, overrides=ov, duration=20.0)
    from dataclasses import replace

    # start away from the reference in x, y, roll and pitch
    sc = replace(case.scenario, initial_eta=np.array([0.1, -0.1, 0.0, 0.05, -0.05, 0.0]))
    r = run_case(replace(case, scenario=sc))
    last = r.t >= 15.0
    err = np.abs(r.eta_true[last] - r.eta_d[last])
    assert err[:, [0, 1]].max() < 5e-3
    assert np.degrees(err[:, [3, 4]]).max() < 0.5


@pytest.mark.parametrize('b, d, mu', [(20.0, 0.05, 0.1), (13.0, 0.25, 0.2), (4.5, 0.015, 0.2), (0.2, 0.15, 0.2)])
def test_nlpd_gains_continuous_at_threshold(b, d, mu):
    """Eqs. (70)-(71): both branches agree at |e| = d, and k(e) e is continuous and odd."""
    inside = nlpd_gain(b, d, mu, d)
    for eps in (1e-9, 1e-12):
        assert nlpd_gain(b, d, mu, d + eps) == pytest.approx(inside, rel=1e-6)
        assert nlpd_gain(b, d, mu, -(d + eps)) == pytest.approx(inside, rel=1e-6)
    assert inside == pytest.approx(b * d ** (mu - 1.0))
    # outside the band, k(e) e = b |e|^mu sgn(e)
    e = 3 * d
    assert nlpd_gain(b, d, mu, e) * e == pytest.approx(b * e**mu)


def test_table3_depth_stiffness():
    """k_p3 = 20 * 0.05^(0.1 - 1) = 296 N/m in the linear region (docs/design.md section 5)."""
    assert nlpd_gain(20.0, 0.05, 0.1, 0.0) == pytest.approx(296.4, abs=0.1)


def _gains(vehicle_case):
    return dict(vehicle_case.gains['controller'])


def test_unknown_controller_is_an_error(vehicle):
    case = load_case('nominal', 'bs')
    with pytest.raises(ConfigError, match="controller: unknown controller 'pid'"):
        make_controller('pid', case.gains['controller'], vehicle.packed)
    with pytest.raises(ConfigError, match='unknown controller'):
        load_case('nominal', 'pid')


@pytest.mark.parametrize(
    'name, change, match',
    [
        ('bs', {'gamma': [1.0] * 5}, r'controller\.bs\.gamma: expected 6 numbers'),
        ('bs', {'upsilon': [1.0, 1.0, -1.9, 1.0, 1.0, 1.0]}, r'controller\.bs\.upsilon'),
        ('abs', {'lambda': -0.1}, r'controller\.abs\.lambda'),
        ('nlpd', {'mu_p': [0.1, 0.1, 1.5, 0.2, 0.2, 0.2]}, r'controller\.nlpd\.mu_p'),
        ('nlpd', {'d_p': [0.05, 0.05, 0.0, 0.015, 0.015, 0.015]}, r'controller\.nlpd\.d_p'),
        ('anlpd', {'b_d': [13.0, 13.0, float('nan'), 0.2, 0.2, 0.2]}, r'controller\.anlpd\.b_d'),
        ('anlpd', {'kp_typo': [1.0] * 6}, r'controller\.anlpd\.kp_typo: unknown parameter'),
    ],
)
def test_bad_controller_gains_name_the_key(name, change, match):
    case = load_case('nominal', name)
    g = {k: (dict(v) if isinstance(v, dict) else v) for k, v in case.gains['controller'].items()}
    g[name].update(change)
    with pytest.raises(ConfigError, match=match):
        make_controller(name, g, case.nominal.packed)


def test_bad_controlled_dofs():
    case = load_case('nominal', 'bs')
    g = dict(case.gains['controller'], controlled_dofs=['z', 'yaw'])
    with pytest.raises(ConfigError, match=r"controller\.controlled_dofs: unknown DOF 'yaw'"):
        make_controller('bs', g, case.nominal.packed)


def test_angle_error_is_wrapped():
    """A reference at +179 deg and a vehicle at -179 deg differ by 2 deg, not 358."""
    case = load_case('nominal', 'bs', overrides=EXACT)
    c = case.make_controller()
    eta = np.array([0, 0, 0, 0, 0, math.radians(-179.0)])
    ref = np.array([0, 0, 0, 0, 0, math.radians(179.0)])
    out = c.step(eta, np.zeros(6), ref, np.zeros(6), np.zeros(6), np.zeros(6), 0.01)
    out2 = c.step(np.zeros(6), np.zeros(6), np.array([0, 0, 0, 0, 0, math.radians(-2.0)]),
                  np.zeros(6), np.zeros(6), np.zeros(6), 0.01)
    np.testing.assert_allclose(out.tau_eta[5], out2.tau_eta[5], rtol=1e-9)


@pytest.mark.parametrize('name', CONTROLLERS)
def test_gains_set_while_running_act_as_a_law_built_with_them_and_keep_the_state(name):
    """``set_gains`` (a live parameter change of the controller node): from the next step the
    law gives what a law built with the new gains gives from the same state, to the bit, and
    an adaptive law keeps its K_hat (the state it learnt), not K_hat0."""
    from uwv_dynamics.schema import build

    case = load_case('nominal', name)
    group = {k: (dict(v) if isinstance(v, dict) else v) for k, v in case.gains['controller'].items()}
    rng = np.random.default_rng(7)
    model = case.nominal.packed
    running = make_controller(name, group, model)
    if running.uses_disturbance:
        running.lam = 0.5  # learn something before the change
    args = [rng.normal(size=6) * s for s in (0.3, 0.2, 0.3, 0.1, 0.05, 5.0)]  # eta nu eta_d deta_d ddeta_d d_hat
    for _ in range(20):
        running.step(*args, 0.01)
    learnt = running.K_hat if running.uses_disturbance else None
    changed = dict(group[name])
    for key, v in list(changed.items()):
        if isinstance(v, list):
            changed[key] = [x * 0.5 for x in v] if not key.startswith('mu_') else [min(x * 1.5, 1.0) for x in v]
    if 'lambda' in changed:
        changed['lambda'] = 0.25
    gains = build(type(running).Gains, changed, f'controller.{name}')
    running.set_gains(gains)
    fresh = make_controller(name, dict(group, **{name: changed}), model)
    if learnt is not None:
        assert running.K_hat == learnt and learnt != 0.0  # kept through the change
        fresh.K_hat = learnt
    a, b = running.step(*args, 0.01), fresh.step(*args, 0.01)
    assert np.array_equal(a.tau, b.tau) and np.array_equal(a.tau_eta, b.tau_eta)
    before = make_controller(name, group, model)
    if learnt is not None:
        before.K_hat = learnt
    assert not np.array_equal(before.step(*args, 0.01).tau, a.tau)  # the change did change the output
    if learnt is not None:
        assert running.K_hat == fresh.K_hat  # the adaptation goes on at the new rate
    assert 'K_hat0' in type(running).START_ONLY or not running.uses_disturbance
