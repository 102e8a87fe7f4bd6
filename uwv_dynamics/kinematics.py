"""Kinematics of a marine craft in zyx Euler angles (Fossen 2021, Ch. 2).

eta = [x, y, z, phi, theta, psi]: position in ``world_ned`` [m] and zyx Euler angles [rad].
nu  = [u, v, w, p, q, r]: body velocities in ``base_link_frd`` [m/s, rad/s].
Paper Eq. (1): eta_dot = J(eta) nu.

T(Theta) is singular at theta = +-90 deg (paper Assumption 1); every function that needs
T or its inverse raises :class:`SingularityError` when |cos(theta)| < ``COS_THETA_MIN``.
"""

# ruff: noqa: N802, N803, N806
from __future__ import annotations

import math

import numpy as np

from ._jit import jit
from .errors import SingularityError
from .small import mm, mv

__all__ = [
    'COS_THETA_MIN',
    'skew',
    'rotation_zyx',
    't_zyx',
    'J',
    'J_inv',
    'J_dot',
    'eta_rate_trig',
    'wrap_angle',
]

#: |cos(theta)| below this (theta within about 0.06 deg of +-90 deg) is treated as singular.
COS_THETA_MIN = 1e-3


@jit
def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    w = a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))
    if w <= -math.pi:
        return math.pi
    return w


@jit
def skew(a: np.ndarray) -> np.ndarray:
    """S(a) with S(a) b = a x b (Fossen Eq. 2.9)."""
    S = np.zeros((3, 3))
    S[0, 1] = -a[2]
    S[0, 2] = a[1]
    S[1, 0] = a[2]
    S[1, 2] = -a[0]
    S[2, 0] = -a[1]
    S[2, 1] = a[0]
    return S


@jit
def rotation_zyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """R_b^n(Theta) = R_z(psi) R_y(theta) R_x(phi), body to NED (Fossen Eq. 2.18)."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    R = np.empty((3, 3))
    R[0, 0] = cpsi * cth
    R[0, 1] = -spsi * cphi + cpsi * sth * sphi
    R[0, 2] = spsi * sphi + cpsi * cphi * sth
    R[1, 0] = spsi * cth
    R[1, 1] = cpsi * cphi + sphi * sth * spsi
    R[1, 2] = -cpsi * sphi + sth * spsi * cphi
    R[2, 0] = -sth
    R[2, 1] = cth * sphi
    R[2, 2] = cth * cphi
    return R


@jit
def check_theta(cth: float) -> None:
    if abs(cth) < COS_THETA_MIN:
        raise SingularityError(
            'J(eta): pitch theta is within 0.06 deg of +-90 deg, where the zyx Euler '
            'kinematics are singular (paper Assumption 1)'
        )


@jit
def t_zyx(phi: float, theta: float) -> np.ndarray:
    """T_Theta(Theta): Euler-angle rates from body rates (Fossen Eq. 2.29)."""
    cth = math.cos(theta)
    check_theta(cth)
    cphi, sphi = math.cos(phi), math.sin(phi)
    tth = math.tan(theta)
    T = np.zeros((3, 3))
    T[0, 0] = 1.0
    T[0, 1] = sphi * tth
    T[0, 2] = cphi * tth
    T[1, 1] = cphi
    T[1, 2] = -sphi
    T[2, 1] = sphi / cth
    T[2, 2] = cphi / cth
    return T


@jit
def J(eta: np.ndarray) -> np.ndarray:
    """J(eta) = diag(R(Theta), T(Theta)), paper Eq. (1), Fossen Eq. 2.40."""
    Jm = np.zeros((6, 6))
    Jm[:3, :3] = rotation_zyx(eta[3], eta[4], eta[5])
    Jm[3:, 3:] = t_zyx(eta[3], eta[4])
    return Jm


@jit
def J_inv(eta: np.ndarray) -> np.ndarray:
    """J(eta)^-1 = diag(R^T, T^-1), T^-1 in closed form (Fossen Eq. 2.31); defined for all theta."""
    phi, theta = eta[3], eta[4]
    cth, sth = math.cos(theta), math.sin(theta)
    cphi, sphi = math.cos(phi), math.sin(phi)
    Ji = np.zeros((6, 6))
    Ji[:3, :3] = rotation_zyx(phi, theta, eta[5]).T
    Ji[3, 3] = 1.0
    Ji[3, 5] = -sth
    Ji[4, 4] = cphi
    Ji[4, 5] = cth * sphi
    Ji[5, 4] = -sphi
    Ji[5, 5] = cth * cphi
    return Ji


@jit
def J_dot(eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Time derivative of J(eta) along eta_dot = J(eta) nu.

    R_dot = R S(omega) with omega = [p, q, r] (Fossen Eq. 2.56); T_dot by differentiating
    Eq. 2.29 with phi_dot and theta_dot.
    """
    Jm = J(eta)
    eta_dot = mv(Jm, nu)
    phi, theta = eta[3], eta[4]
    dphi, dth = eta_dot[3], eta_dot[4]
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    tth = sth / cth
    sec2 = 1.0 / (cth * cth)
    Jd = np.zeros((6, 6))
    Jd[:3, :3] = mm(Jm[:3, :3], skew(nu[3:]))
    Jd[3, 4] = cphi * tth * dphi + sphi * sec2 * dth
    Jd[3, 5] = -sphi * tth * dphi + cphi * sec2 * dth
    Jd[4, 4] = -sphi * dphi
    Jd[4, 5] = -cphi * dphi
    Jd[5, 4] = cphi / cth * dphi + sphi * sth * sec2 * dth
    Jd[5, 5] = -sphi / cth * dphi + cphi * sth * sec2 * dth
    return Jd


@jit
def eta_rate_trig(cphi, sphi, cth, sth, cpsi, spsi, nu: np.ndarray, out: np.ndarray) -> None:
    """out[:6] = J(eta) nu from the sines and cosines of (phi, theta, psi); no matrix formed."""
    u, v, w, p, q, r = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    out[0] = cpsi * cth * u + (-spsi * cphi + cpsi * sth * sphi) * v + (spsi * sphi + cpsi * cphi * sth) * w
    out[1] = spsi * cth * u + (cpsi * cphi + sphi * sth * spsi) * v + (-cpsi * sphi + sth * spsi * cphi) * w
    out[2] = -sth * u + cth * sphi * v + cth * cphi * w
    out[3] = p + (sphi * q + cphi * r) * sth / cth
    out[4] = cphi * q - sphi * r
    out[5] = (sphi * q + cphi * r) / cth
