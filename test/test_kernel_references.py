"""Every compiled kernel against a plain numpy reference written from the book and the paper.

The references below share no code with the kernels: rotation matrices are built as products
of elementary rotations, C(nu) by Fossen's m2c (Eq. 6.43) in matrix form, J_dot by central
differences, and the laws and observer straight from Eqs. (14), (47)-(48), (49), (64), (66),
(80). Inputs are seeded random states, references and gains. Allocation is checked against
scipy's bounded least squares in test/uwv_thrusters/test_allocation.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from test.conftest import PARAMS
from uwv_control.controllers import (
    AdaptiveBacksteppingGains,
    AdaptiveNonlinearPDGains,
)
from uwv_control.laws import backstepping_law, nonlinear_pd_law
from uwv_dynamics.model import disturbance_from_force
from uwv_observer.agsta_eso import AgstaEso, EsoGains, ObserverGains, eso_integrate
from uwv_sim.plant import ThrusterArrays, plant_advance
from uwv_thrusters.thruster_model import STOPPED_THRUST

# -- a plain numpy Fossen model ------------------------------------------------------------


def rot_zyx(phi, theta, psi):
    cx, sx, cy, sy = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cz, sz = math.cos(psi), math.sin(psi)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx  # Fossen Eq. 2.18


def t_zyx(phi, theta):
    cx, sx, cy, ty = math.cos(phi), math.sin(phi), math.cos(theta), math.tan(theta)
    return np.array([[1, sx * ty, cx * ty], [0, cx, -sx], [0, sx / cy, cx / cy]])  # Fossen Eq. 2.29


def jac(eta):
    out = np.zeros((6, 6))
    out[:3, :3] = rot_zyx(*eta[3:])
    out[3:, 3:] = t_zyx(eta[3], eta[4])
    return out


def jac_dot(eta, nu, h=1e-6):
    eta_dot = jac(eta) @ nu
    return (jac(eta + h * eta_dot) - jac(eta - h * eta_dot)) / (2 * h)


def skew(a):
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def m2c(M, nu):
    """Fossen's m2c (Eq. 6.43)."""
    M = 0.5 * (M + M.T)
    a = M[:3, :3] @ nu[:3] + M[:3, 3:] @ nu[3:]
    b = M[3:, :3] @ nu[:3] + M[3:, 3:] @ nu[3:]
    C = np.zeros((6, 6))
    C[:3, 3:] = -skew(a)
    C[3:, :3] = -skew(a)
    C[3:, 3:] = -skew(b)
    return C


def gvec(eta, v):
    """Fossen Eq. 4.6."""
    W, B = v.weight, v.buoyancy
    (xg, yg, zg), (xb, yb, zb) = v.r_g, v.r_b
    sth, cth, sph, cph = math.sin(eta[4]), math.cos(eta[4]), math.sin(eta[3]), math.cos(eta[3])
    return np.array([(W - B) * sth, -(W - B) * cth * sph, -(W - B) * cth * cph,
                     -(yg * W - yb * B) * cth * cph + (zg * W - zb * B) * cth * sph,
                     (zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cph,
                     -(xg * W - xb * B) * cth * sph - (yg * W - yb * B) * sth])


def dmat(nu, v):
    return np.diag(v.damping_linear + v.damping_quadratic * np.abs(nu))


def earth_fixed(eta, nu, v):
    """(M_eta, C_eta, D_eta, g_eta) of paper Eq. (3)."""
    M = v.mass_matrix()
    Ji = np.linalg.inv(jac(eta))
    M_eta = Ji.T @ M @ Ji
    C_eta = Ji.T @ (m2c(M, nu) - M @ Ji @ jac_dot(eta, nu)) @ Ji
    D_eta = Ji.T @ dmat(nu, v) @ Ji
    return M_eta, C_eta, D_eta, Ji.T @ gvec(eta, v)


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def random_state(rng):
    eta = np.concatenate([rng.normal(0, 1, 3), rng.uniform(-0.6, 0.6, 2), rng.uniform(-3, 3, 1)])
    return eta, rng.normal(0, 0.5, 6)


# -- the plant step --------------------------------------------------------------------------


def plant_reference(x, f, f_cmd, n_sub, h, v, Bm, c, load, ext=None, eff=None, levers=(), body=None):
    """The plant over n_sub RK4 steps; ``ext`` an earth-fixed [F, M] acting at the origin (body
    wrench [R^T F, R^T M]), ``levers`` pairs (r, F) of earth-fixed forces whose body-fixed
    points r add the moment r x (R^T F), ``body`` a body-fixed wrench, ``eff`` the thrusters'
    efficiencies (delivered thrust eff * f)."""
    w, z_touch, width = load
    eff = np.ones(len(f)) if eff is None else eff
    ext = np.zeros(6) if ext is None else ext
    s = np.where(np.abs(f_cmd) < c.dead_band, 0.0, np.clip(f_cmd, c.force_min, c.force_max))

    def rhs(x, tau):
        eta, nu = x[:6], x[6:]
        F = w * (1 - min(max((eta[2] - z_touch) / width + 0.5, 0.0), 1.0)) if w else 0.0
        tau = tau + rot_zyx(*eta[3:]).T @ np.array([0, 0, F]) @ np.eye(3, 6) if w else tau
        R = rot_zyx(*eta[3:])
        tau = tau + np.concatenate([R.T @ ext[:3], R.T @ ext[3:6]])
        for r, F_i in levers:
            tau = tau + np.concatenate([np.zeros(3), np.cross(r, R.T @ F_i)])
        if body is not None:
            tau = tau + body
        nu_dot = np.linalg.solve(v.mass_matrix(), tau - m2c(v.mass_matrix(), nu) @ nu - dmat(nu, v) @ nu - gvec(eta, v))
        return np.concatenate([jac(eta) @ nu, nu_dot])

    for _ in range(n_sub):
        tau = Bm @ (eff * f)
        k1 = rhs(x, tau)
        k2 = rhs(x + 0.5 * h * k1, tau)
        k3 = rhs(x + 0.5 * h * k2, tau)
        k4 = rhs(x + h * k3, tau)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        f = s + (f - s) * math.exp(-h / c.time_constant) if c.time_constant > 0 else s.copy()
        f = np.where((s == 0.0) & (np.abs(f) < STOPPED_THRUST), 0.0, f)
    return x, f


@pytest.mark.parametrize('with_load, with_events', [(False, False), (True, False), (False, True)])
def test_plant_step_matches_reference(vehicle, thrusters, rng, with_load, with_events):
    from dataclasses import replace

    c = replace(thrusters, time_constant=0.05) if thrusters.time_constant == 0 else thrusters
    load = np.array([8.6, 0.3, 0.01]) if with_load else np.array([0.0, 0.3, 0.01])
    for _ in range(20):
        eta, nu = random_state(rng)
        if with_load:
            eta[2] = rng.uniform(0.28, 0.32)  # around the touch-down depth
        x0 = np.concatenate([eta, nu])
        f0 = rng.uniform(-30, 40, c.count)
        cmd = rng.uniform(-60, 60, c.count)
        cmd[0] = 0.01  # inside the dead band
        x, f = x0.copy(), f0.copy()
        identity = np.concatenate([np.ones(c.count), np.zeros(c.count), [0.0]])  # the ideal thrust curve
        thr = ThrusterArrays(np.ascontiguousarray(c.matrix), c.force_min, c.force_max, float(c.dead_band),
                             float(c.time_constant), identity)
        # a scheduled external wrench and a thruster fault (a scenario's events), or none
        ext = rng.normal(0.0, 10.0, 6) if with_events else np.zeros(6)
        eff = rng.uniform(0.0, 1.0, c.count) if with_events else np.ones(c.count)
        levers, body = (), np.zeros(6)
        if with_events:  # two of the forces at body-fixed points (events.wrench.point), and one
            # body-fixed wrench (events.wrench.frame: body)
            levers = [(rng.normal(0.0, 0.3, 3), rng.normal(0.0, 10.0, 3)) for _ in range(2)]
            G = sum(np.outer(r, F_i) for r, F_i in levers)
            body = rng.normal(0.0, 5.0, 6)
            ext = np.concatenate([ext[:3] + sum(F_i for _r, F_i in levers), ext[3:], G.ravel(), body])
        plant_advance(x, f, cmd, 10, 0.001, vehicle.packed, thr, load, np.zeros(5), ext, eff)
        xr, fr = plant_reference(x0, f0, cmd, 10, 0.001, vehicle, c.matrix, c, load, ext, eff, levers, body)
        np.testing.assert_allclose(x, xr, rtol=1e-9, atol=1e-11)
        np.testing.assert_allclose(f, fr, rtol=1e-12, atol=1e-12)


# -- the laws --------------------------------------------------------------------------------


def sgn(x):
    return np.sign(x)


def bs_reference(eta, nu, eta_d, deta_d, ddeta_d, g, d_hat, K, mask, v):
    """Eq. (64) / (49): tau_eta = M_eta [eta_d_ddot - e1 + Gamma(Gamma e1 - e2) - Upsilon e2 - d_hat
    - K Sign(e2)] + C_eta eta_dot + D_eta eta_dot + g_eta."""
    M_eta, C_eta, D_eta, g_eta = earth_fixed(eta, nu, v)
    eta_dot = jac(eta) @ nu
    e1 = eta - eta_d
    e1[3:] = wrap(e1[3:])
    e2 = eta_dot - deta_d + g.Gamma * e1
    v_ = ddeta_d - e1 + g.Gamma * (g.Gamma * e1 - e2) - g.Upsilon * e2 - d_hat - K * sgn(e2)
    tau_eta = mask * (M_eta @ v_ + (C_eta + D_eta) @ eta_dot + g_eta)
    return tau_eta, jac(eta).T @ tau_eta, np.linalg.norm(mask * e2)


def gain(b, d, mu, x):
    """Eqs. (70)-(71)."""
    return np.where(np.abs(x) > d, b * np.abs(x) ** (mu - 1), b * d ** (mu - 1))


def nlpd_reference(eta, nu, eta_d, deta_d, ddeta_d, g, d_hat, K, mask, v):
    """Eq. (80) / (66), with D_eta eta_d_dot (docs/paper_choices.md)."""
    M_eta, C_eta, D_eta, g_eta = earth_fixed(eta, nu, v)
    e = eta - eta_d
    e[3:] = wrap(e[3:])
    e_dot = jac(eta) @ nu - deta_d
    tau_eta = (M_eta @ (ddeta_d - d_hat) + (C_eta + D_eta) @ deta_d + g_eta
               - gain(g.b_p, g.d_p, g.mu_p, e) * e - gain(g.b_d, g.d_d, g.mu_d, e_dot) * e_dot - K * sgn(e_dot))
    tau_eta = mask * tau_eta
    return tau_eta, jac(eta).T @ tau_eta, np.linalg.norm(mask * e_dot)


def _random_gains(rng, cls):
    from uwv_dynamics.schema import specs

    kw = {}
    for name, sp in specs(cls):
        if sp.kind == 'floats':
            lo = 0.05 if sp.strict_min else 0.0
            kw[name] = rng.uniform(lo, 1.0 if sp.maximum else 5.0, 6)
        else:
            kw[name] = float(rng.uniform(0, 1))
    return cls(**kw)


@pytest.mark.parametrize('law', ['bs', 'nlpd'])
def test_control_laws_match_reference(vehicle, rng, law):
    from uwv_control.controllers import AdaptiveBackstepping, AdaptiveNonlinearPD

    for _ in range(50):
        eta, nu = random_state(rng)
        eta_d, deta_d, ddeta_d = rng.normal(0, 1, 6), rng.normal(0, 0.5, 6), rng.normal(0, 0.5, 6)
        d_hat = rng.normal(0, 0.3, 6)
        K = float(rng.uniform(0, 0.5))
        mask = (rng.uniform(size=6) > 0.3).astype(float)
        out = np.zeros((2, 6))
        if law == 'bs':
            g = _random_gains(rng, AdaptiveBacksteppingGains)
            n = backstepping_law(eta, nu, eta_d, deta_d, ddeta_d, AdaptiveBackstepping._pack(g), d_hat, K, mask,
                                 vehicle.packed, out)
            ref = bs_reference(eta, nu, eta_d, deta_d, ddeta_d, g, d_hat, K, mask, vehicle)
        else:
            g = _random_gains(rng, AdaptiveNonlinearPDGains)
            n = nonlinear_pd_law(eta, nu, eta_d, deta_d, ddeta_d, AdaptiveNonlinearPD._pack(g), d_hat, K, mask,
                                 vehicle.packed, out)
            ref = nlpd_reference(eta, nu, eta_d, deta_d, ddeta_d, g, d_hat, K, mask, vehicle)
        scale = 1.0 + np.abs(ref[0]).max()
        np.testing.assert_allclose(out[0], ref[0], rtol=0, atol=1e-6 * scale)
        np.testing.assert_allclose(out[1], ref[1], rtol=0, atol=1e-6 * scale)
        assert n == pytest.approx(ref[2], rel=1e-12, abs=1e-15)


# -- the observer ----------------------------------------------------------------------------


def eso_reference(sh, ch, k1, sig0, sig1, a0, a1, dt, n_sub, g: EsoGains):
    """Eqs. (14), (47), (48) by explicit Euler, sigma and a interpolated at the sub-step midpoints."""
    sh, ch, k1 = sh.copy(), ch.copy(), k1.copy()
    h = dt / n_sub
    for j in range(n_sub):
        s = (j + 0.5) / n_sub
        sigma = sig0 + s * (sig1 - sig0)
        a = a0 + s * (a1 - a0)
        st = sh - sigma
        phi1 = g.mu1 * np.sqrt(np.abs(st)) * np.sign(st) + g.mu2 * st
        phi2 = 0.5 * g.mu1**2 * np.sign(st) + 1.5 * g.mu1 * g.mu2 * np.sqrt(np.abs(st)) * np.sign(st) + g.mu2**2 * st
        k2 = 2 * g.epsilon * k1 + g.beta + 4 * g.epsilon**2
        sh, ch = sh + h * (a - k1 * phi1 + ch), ch + h * (-k2 * phi2)
        k1 = k1 + h * np.where(np.abs(st) >= g.delta, g.omega * np.sqrt(g.varsigma / 2), 0.0)
    return sh, ch, k1, 2 * g.epsilon * k1 + g.beta + 4 * g.epsilon**2


def test_observer_integration_matches_reference(rng):
    for _ in range(50):
        n = 6
        g = EsoGains(*(rng.uniform(0.05, 2.0, n) for _ in range(9)))
        args = [rng.normal(0, 1, n) for _ in range(7)]
        args[2] = np.abs(args[2])  # k1 >= 0
        got = eso_integrate(*args, 0.01, 10, g)
        ref = eso_reference(*args, 0.01, 10, g)
        for a, b in zip(got, ref):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_vehicle_observer_update_matches_the_regular_form_reference(vehicle, rng):
    """AgstaEso on the vehicle: sigma = eta_dot + Lambda eta (Eq. 11), a = F + G tau_eta (Eq. 12)
    with F = F_bar + Lambda eta_dot and G tau_eta = J M^-1 tau (the body wrench held over the
    interval), all from the reference model, then Eq. (14); the output force is M_eta chi_hat."""
    from uwv_dynamics.paramfile import load_params_file

    doc = load_params_file(PARAMS / 'gains.yaml')
    og = ObserverGains.from_mapping(doc['observer']['abs'], 'observer.abs')
    g = og.gains
    obs = AgstaEso(og, vehicle.packed)
    Minv = np.linalg.inv(vehicle.mass_matrix())
    eta, nu = random_state(rng)
    eta[3:5] *= 0.3
    eta[5] = 0.5
    sh = ch = None
    k1 = g.k1_init.copy()
    prev = None
    for _ in range(30):
        tau = rng.normal(0, 10, 6)
        eta = eta + 0.01 * jac(eta) @ nu
        nu = nu + rng.normal(0, 0.02, 6)
        out = obs.update(eta, nu, tau, 0.01)
        M_eta, C_eta, D_eta, g_eta = earth_fixed(eta, nu, vehicle)
        eta_dot = jac(eta) @ nu
        JMi = jac(eta) @ Minv
        F = -(JMi @ jac(eta).T) @ ((C_eta + D_eta) @ eta_dot + g_eta) + g.Lambda * eta_dot
        sigma = eta_dot + g.Lambda * eta
        if prev is None:
            sh, ch = sigma.copy(), np.zeros(6)
        else:
            sigma0, F0, JMi0 = prev
            sh, ch, k1, _ = eso_reference(sh, ch, k1, sigma0, sigma, F0 + JMi0 @ tau, F + JMi @ tau, 0.01, 10, g)
        prev = (sigma, F, JMi)
        np.testing.assert_allclose(out.d_hat, ch, rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(out.force, M_eta @ ch, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(out.k1, k1, rtol=1e-12)


def test_disturbance_from_force_matches_reference(vehicle, rng):
    for _ in range(50):
        eta, nu = random_state(rng)
        f = rng.normal(0, 10, 6)
        np.testing.assert_allclose(disturbance_from_force(eta, nu, f, vehicle.packed),
                                   np.linalg.solve(earth_fixed(eta, nu, vehicle)[0], f), rtol=1e-9, atol=1e-12)
