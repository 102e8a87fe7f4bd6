"""Properties of the 6-DOF model: mass matrix, Coriolis skew-symmetry, passivity, frames."""

import math

import numpy as np
import pytest

from test.conftest import random_state
from uwv_dynamics import (
    J,
    J_dot,
    J_inv,
    SingularityError,
    coriolis,
    damping,
    earth_fixed_form,
    kinetic_energy,
    regular_form,
    restoring,
    state_derivative,
    t_zyx,
    wrap_angle,
)
from uwv_dynamics.model import body_acceleration, coriolis_force, pack_model, unpack_model


def test_mass_matrix_symmetric_positive_definite(vehicle):
    M = vehicle.mass_matrix()
    np.testing.assert_allclose(M, M.T, atol=0.0)
    assert np.min(np.linalg.eigvalsh(M)) > 0.0
    # heave: m + |Z_w_dot| = 28 + 37 kg
    assert M[2, 2] == pytest.approx(65.0)


def test_mass_matrix_with_offset_cg_is_spd(vehicle):
    v = vehicle.replaced(r_g=np.array([0.02, -0.01, 0.05]))
    M = v.mass_matrix()
    np.testing.assert_allclose(M, M.T, atol=1e-15)
    assert np.min(np.linalg.eigvalsh(M)) > 0.0


def test_coriolis_is_skew_in_nu(vehicle, rng):
    M = vehicle.mass_matrix()
    for _ in range(200):
        nu = rng.normal(0.0, 1.0, 6)
        C = coriolis(M, nu)
        assert abs(nu @ C @ nu) < 1e-9
        np.testing.assert_allclose(C, -C.T, atol=1e-12)  # Fossen's m2c form is skew
        np.testing.assert_allclose(coriolis_force(M, nu), C @ nu, rtol=1e-12, atol=1e-12)


def test_coriolis_of_rigid_body_matches_fossen_closed_form(vehicle, rng):
    """With r_g = 0, m2c (Fossen Eq. 6.43): C_RB = [[0, -m S(nu1)], [-m S(nu1), -S(I nu2)]];
    its product with nu equals that of the Eq. 6.44 form [[m S(nu2), 0], [0, -S(I nu2)]]."""
    M_RB = vehicle.rigid_body_mass()
    m = vehicle.mass
    I = np.asarray(vehicle.inertia)
    for _ in range(20):
        nu = rng.normal(0.0, 1.0, 6)
        S = lambda a: np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])  # noqa: E731
        ref = np.block([[np.zeros((3, 3)), -m * S(nu[:3])], [-m * S(nu[:3]), -S(I @ nu[3:])]])
        np.testing.assert_allclose(coriolis(M_RB, nu), ref, atol=1e-12)
        alt = np.block([[m * S(nu[3:]), np.zeros((3, 3))], [np.zeros((3, 3)), -S(I @ nu[3:])]])
        np.testing.assert_allclose(coriolis(M_RB, nu) @ nu, alt @ nu, atol=1e-12)


def test_kinetic_energy_never_increases_without_input(vehicle, rng):
    """tau = 0, B = W, r_b = r_g: g(eta) = 0, so dT/dt = -nu^T D(nu) nu <= 0."""
    v = vehicle.replaced(buoyancy=vehicle.weight, r_b=np.zeros(3))
    p = v.arrays
    x = np.concatenate([np.zeros(6), [0.6, -0.4, 0.3, 0.8, -0.5, 1.2]])
    tau = np.zeros(6)
    h = 0.001
    energy = [kinetic_energy(x[6:], p.M)]
    for _ in range(5000):
        k1 = state_derivative(x, tau, p)
        k2 = state_derivative(x + 0.5 * h * k1, tau, p)
        k3 = state_derivative(x + 0.5 * h * k2, tau, p)
        k4 = state_derivative(x + h * k3, tau, p)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        energy.append(kinetic_energy(x[6:], p.M))
    e = np.array(energy)
    assert np.all(np.diff(e) <= 1e-12 * e[0])
    assert e[-1] < 0.5 * e[0]  # and the damping really dissipates


def test_earth_fixed_form_matches_body_form(vehicle, rng):
    """M_eta eta_ddot + C_eta eta_dot + D_eta eta_dot + g_eta = J^-T (M nu_dot + C nu + D nu + g)."""
    p = vehicle.arrays
    for _ in range(200):
        eta, nu = random_state(rng)
        nu_dot = rng.normal(0.0, 1.0, 6)
        Jm = J(eta)
        eta_dot = Jm @ nu
        eta_ddot = Jm @ nu_dot + J_dot(eta, nu) @ nu
        M_eta, C_eta, D_eta, g_eta = earth_fixed_form(eta, nu, p)
        lhs = M_eta @ eta_ddot + C_eta @ eta_dot + D_eta @ eta_dot + g_eta
        body = p.M @ nu_dot + coriolis(p.M, nu) @ nu + damping(p.D_lin, p.D_quad, nu) @ nu + restoring(
            eta, p.W, p.B, p.r_g, p.r_b
        )
        rhs = np.linalg.solve(Jm.T, body)
        np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-9 * max(1.0, np.abs(rhs).max()))


def test_regular_form(vehicle, rng):
    """G = M_eta^-1 and zeta2_dot = F_bar + G tau_eta reproduces the body dynamics."""
    p = vehicle.arrays
    for _ in range(50):
        eta, nu = random_state(rng)
        tau = rng.normal(0.0, 20.0, 6)
        F_bar, G = regular_form(eta, nu, p)
        M_eta = earth_fixed_form(eta, nu, p)[0]
        np.testing.assert_allclose(G @ M_eta, np.eye(6), atol=1e-9)
        tau_eta = np.linalg.solve(J(eta).T, tau)
        eta_ddot = J(eta) @ body_acceleration(eta, nu, tau, p) + J_dot(eta, nu) @ nu
        np.testing.assert_allclose(F_bar + G @ tau_eta, eta_ddot, atol=1e-9)


def test_J_inverse_and_derivative(rng):
    for _ in range(50):
        eta, nu = random_state(rng)
        np.testing.assert_allclose(J_inv(eta) @ J(eta), np.eye(6), atol=1e-12)
        # J_dot by central differences along eta_dot = J nu
        h = 1e-6
        ed = J(eta) @ nu
        fd = (J(eta + h * ed) - J(eta - h * ed)) / (2 * h)
        np.testing.assert_allclose(J_dot(eta, nu), fd, atol=1e-6)
        R = J(eta)[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)


def test_singularity_near_ninety_degrees():
    with pytest.raises(SingularityError, match='theta'):
        t_zyx(0.1, math.pi / 2 - 1e-5)
    with pytest.raises(SingularityError):
        J(np.array([0, 0, 0, 0.0, -math.pi / 2, 0.0]))
    t_zyx(0.1, math.radians(89.0))  # still fine


def test_restoring_sign_convention(vehicle):
    """B - W = 11 N > 0: g_z = -(W - B) = +11 N, so holding depth needs tau_z = +11 N (down)."""
    p = vehicle.arrays
    g = restoring(np.zeros(6), p.W, p.B, p.r_g, p.r_b)
    assert g[2] == pytest.approx(vehicle.buoyancy - vehicle.weight)
    assert vehicle.net_buoyancy == pytest.approx(11.0, abs=0.01)
    # CB above CG: a positive roll produces a restoring (positive) moment in g, K = B z_b... sign
    g_roll = restoring(np.array([0, 0, 0, 0.1, 0, 0]), p.W, p.B, p.r_g, p.r_b)
    assert g_roll[3] > 0.0  # g enters the left side: M nu_dot = -g, so the roll is pushed back


def test_wrap_angle():
    for a, w in [(0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi), (3 * math.pi, math.pi), (7.0, 7.0 - 2 * math.pi)]:
        assert wrap_angle(a) == pytest.approx(w)


def test_pack_roundtrip(vehicle):
    P = pack_model(vehicle.arrays)
    q = unpack_model(P)
    for a, b in zip(vehicle.arrays, q):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
