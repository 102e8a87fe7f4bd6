"""AGSTA-ESO on the plain system sigma_dot = u(t) + d(t) (paper Eqs. 13-14, 47-48).

The true sigma is integrated finely (0.1 ms RK4-exact for these inputs); the observer gets it
sampled every 10 ms, with u known and d unknown, as the vehicle observer does.
"""

import math

import numpy as np
import pytest

from uwv_observer import AgstaEso, GstaEso, ObserverGains

# Test gains (stated): Lipschitz bound of the sine is A w = 0.5; the super-twisting term
# 1/2 mu1^2 k2 = 0.5 * 4 * 1.44 = 2.9 exceeds it, so the estimate converges in finite time.
GAINS = {
    'Lambda': [1.0], 'mu1': [2.0], 'mu2': [10.0], 'omega': [0.1], 'varsigma': [1.0],
    'epsilon': [0.1], 'beta': [1.0], 'delta': [0.01], 'k1_init': [2.0], 'substep': 0.001,
}
DT = 0.01
A = 1.0


def simulate(d_fun, t_end=20.0, gains=GAINS, u_fun=lambda t: 0.3 * math.cos(0.7 * t)):
    g = ObserverGains.from_mapping(gains, 'test', n=1)
    eso = GstaEso(g, 1)
    n = int(round(t_end / DT))
    fine = 100
    sigma = 0.4  # unknown initial condition
    t = 0.0
    out = {'t': [], 'd': [], 'd_hat': [], 'k1': [], 'k2': []}
    a_prev = np.array([u_fun(0.0)])
    eso.update(np.array([sigma]), a_prev, a_prev, DT)
    for _ in range(n):
        h = DT / fine
        for _ in range(fine):  # midpoint rule: exact enough for these smooth inputs
            tm = t + 0.5 * h
            sigma += h * (u_fun(tm) + d_fun(tm))
            t += h
        a_now = np.array([u_fun(t)])
        d_hat = eso.update(np.array([sigma]), a_prev, a_now, DT)
        a_prev = a_now
        out['t'].append(t)
        out['d'].append(d_fun(t))
        out['d_hat'].append(d_hat[0])
        out['k1'].append(eso.k1[0])
        out['k2'].append(eso.k2[0])
    return {k: np.array(v) for k, v in out.items()}, g


@pytest.mark.parametrize(
    'name, d_fun, settle',
    [
        ('step', lambda t: A if t >= 2.0 else 0.0, 4.0),  # settles within 2 s of the step
        ('sine', lambda t: A * math.sin(0.5 * t), 3.0),
    ],
)
def test_estimate_converges_to_disturbance(name, d_fun, settle):
    r, _ = simulate(d_fun)
    after = r['t'] >= settle
    err = np.abs(r['d_hat'][after] - r['d'][after])
    assert err.max() < 0.02 * A, f'{name}: max |d_hat - d| = {err.max():.4f} after t = {settle} s'


def test_k1_grows_only_outside_delta_band():
    """With one sub-step per update, k1 grows by h omega sqrt(varsigma/2) exactly when the
    mid-interval |sigma_tilde| >= delta (Eq. 47), and stays put otherwise."""
    gains = dict(GAINS, substep=DT, mu2=[5.0], k1_init=[1.0])
    g = ObserverGains.from_mapping(gains, 'test', n=1)
    eso = GstaEso(g, 1)
    rng = np.random.default_rng(7)
    sigma = np.array([0.0])
    eso.update(sigma, np.zeros(1), np.zeros(1), DT)
    rate = 0.1 * math.sqrt(0.5)
    grew = held = 0
    for k in range(3000):
        d = 0.8 if (k // 500) % 2 else -0.3  # steps make |sigma_tilde| large for a while
        new_sigma = sigma + DT * d + rng.normal(0.0, 0.002, 1)
        s_tilde = eso.sigma_hat[0] - 0.5 * (sigma[0] + new_sigma[0])
        k1_before = eso.k1[0]
        eso.update(new_sigma, np.zeros(1), np.zeros(1), DT)
        dk = eso.k1[0] - k1_before
        if abs(s_tilde) >= 0.01:
            assert dk == pytest.approx(DT * rate, rel=1e-12)
            grew += 1
        else:
            assert dk == 0.0
            held += 1
        sigma = new_sigma
    assert grew > 10 and held > 100  # both branches exercised


def test_k2_follows_eq48_at_every_step():
    r, g = simulate(lambda t: A * math.sin(0.5 * t), t_end=5.0)
    eps, beta = 0.1, 1.0
    np.testing.assert_allclose(r['k2'], 2 * eps * r['k1'] + beta + 4 * eps**2, rtol=0, atol=1e-12)
    assert np.all(np.diff(r['k1']) >= 0.0)  # k1 never decreases


def test_vehicle_observer_recovers_a_constant_force(vehicle):
    """Vehicle at rest, nominal model, extra 11 N of buoyancy: d_hat_force_z -> -11 N."""
    from uwv_sim.plant import ThrusterArrays, plant_advance

    true = vehicle.replaced(buoyancy=vehicle.buoyancy + 11.0)
    gains = ObserverGains.from_mapping(
        {k: (v * 6 if isinstance(v, list) else v) for k, v in GAINS.items()}, 'test'
    )
    obs = AgstaEso(gains, vehicle.packed)
    x = np.zeros(12)
    f = np.zeros(6)
    B = np.eye(6)
    tau_hold = np.array([0.0, 0.0, vehicle.net_buoyancy, 0.0, 0.0, 0.0])  # what the nominal model needs
    thr = ThrusterArrays(B, -np.full(6, 1e3), np.full(6, 1e3), 0.0, 0.0, np.concatenate([np.ones(6), np.zeros(7)]))
    for _ in range(300):
        out = obs.update(x[:6].copy(), x[6:].copy(), tau_hold, DT)
        plant_advance(x, f, tau_hold, 10, 0.001, true.packed, thr, np.zeros(3), np.zeros(5), np.zeros(6),
                      np.ones(f.size))
    # x drifts up under the extra 11 N; the estimate of the extra force converges
    assert out.force[2] == pytest.approx(-11.0, abs=0.05 * 11.0)


def test_bad_observer_gains_name_the_key():
    from uwv_dynamics import ConfigError

    bad = dict(GAINS, beta=[-1.0])
    with pytest.raises(ConfigError, match=r'obs\.beta'):
        ObserverGains.from_mapping(bad, 'obs', n=1)
    with pytest.raises(ConfigError, match=r'obs\.Lambda'):
        ObserverGains.from_mapping(dict(GAINS, Lambda=[1.0, 2.0]), 'obs', n=1)
    with pytest.raises(ConfigError, match=r'obs\.gain_typo'):
        ObserverGains.from_mapping(dict(GAINS, gain_typo=[1.0]), 'obs', n=1)
    with pytest.raises(ConfigError, match=r'obs\.delta'):
        ObserverGains.from_mapping(dict(GAINS, delta=[float('nan')]), 'obs', n=1)


def test_force_to_disturbance_round_trip(vehicle, rng):
    """The controller recovers d_hat from the published force M_eta d_hat (to 1e-12)."""
    from uwv_dynamics import earth_fixed_form
    from uwv_dynamics.model import disturbance_from_force

    for _ in range(20):
        eta = rng.uniform(-1, 1, 6)
        nu = rng.normal(0, 0.5, 6)
        d = rng.normal(0, 0.2, 6)
        force = earth_fixed_form(eta, nu, vehicle.arrays)[0] @ d
        np.testing.assert_allclose(disturbance_from_force(eta, nu, force, vehicle.packed), d, rtol=0, atol=1e-12)


def test_gains_set_while_running_take_effect_at_the_next_update_with_the_state_kept(vehicle):
    """``set_gains`` (a live parameter change of the observer node): the estimate and the
    adapted k1, k2 are kept, and from the next update the observer goes on as one with the new
    constants from that same state would (to the bit); the new constants change the update."""
    six = {k: (v * 6 if isinstance(v, list) else v) for k, v in GAINS.items()}
    gains = ObserverGains.from_mapping(six, 'test')
    rng = np.random.default_rng(11)
    steps = [(rng.normal(size=6) * 0.1, rng.normal(size=6) * 0.05, rng.normal(size=6) * 5.0) for _ in range(40)]
    running = AgstaEso(gains, vehicle.packed)
    for eta, nu, tau in steps[:30]:
        running.update(eta, nu, tau, DT)
    state = running._S.copy(), running._JMi_prev.copy()
    new = ObserverGains.from_mapping(dict(six, Lambda=[3.0] * 6, epsilon=[0.2] * 6, substep=0.0005), 'test')
    running.set_gains(new)
    assert np.array_equal(running._S, state[0])  # nothing of the state changed at the change
    twin = AgstaEso(new, vehicle.packed)
    twin._S[:], twin._JMi_prev[:], twin._started = state[0], state[1], True
    old = AgstaEso(gains, vehicle.packed)
    old._S[:], old._JMi_prev[:], old._started = state[0], state[1], True
    for eta, nu, tau in steps[30:]:
        a, b, c = running.update(eta, nu, tau, DT), twin.update(eta, nu, tau, DT), old.update(eta, nu, tau, DT)
        assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a.d_hat, c.d_hat)
    assert 'k1_init' in AgstaEso.START_ONLY
