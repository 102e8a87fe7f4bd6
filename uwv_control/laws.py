"""The four control laws as compiled kernels, in the earth-fixed frame of paper Eq. (3).

Common notation: e1 = e = eta - eta_d (angles wrapped to (-pi, pi]), e_dot = eta_dot -
eta_d_dot with eta_dot = J(eta) nu, d_hat the AGSTA-ESO estimate of d = M_eta^-1 d_bar
(an acceleration). Every law returns tau_eta (earth-fixed) and the body wrench
tau = J(eta)^T tau_eta (tau_eta = J^-T tau, Fossen Eq. 7.190). ``mask`` is 1 for a
controlled DOF and 0 for one left uncontrolled (its tau_eta component is zero, as in the
paper's depth-and-yaw experiments).
"""

# ruff: noqa: N802, N803, N806
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from uwv_dynamics._jit import jit, jit_inline
from uwv_dynamics.kinematics import J, wrap_angle
from uwv_dynamics.model import earth_fixed_form, unpack_model
from uwv_dynamics.small import mtv, mv

__all__ = ['tracking_error', 'backstepping_law', 'nlpd_gain', 'nonlinear_pd_law', 'BacksteppingRows', 'NonlinearPDRows']


class BacksteppingRows(NamedTuple):
    """The packed gains of BS/ABS as named rows (``Backstepping._pack`` stacks them)."""

    Gamma: np.ndarray
    Upsilon: np.ndarray


class NonlinearPDRows(NamedTuple):
    """The packed gains of NLPD/ANLPD as named rows (``NonlinearPD._pack`` stacks them)."""

    b_p: np.ndarray
    d_p: np.ndarray
    mu_p: np.ndarray
    b_d: np.ndarray
    d_d: np.ndarray
    mu_d: np.ndarray


@jit_inline
def _bs_rows(G: np.ndarray) -> BacksteppingRows:
    return BacksteppingRows(G[0], G[1])


@jit_inline
def _nlpd_rows(G: np.ndarray) -> NonlinearPDRows:
    return NonlinearPDRows(G[0], G[1], G[2], G[3], G[4], G[5])


@jit
def tracking_error(eta: np.ndarray, eta_d: np.ndarray) -> np.ndarray:
    """e = eta - eta_d with the three angle errors wrapped to (-pi, pi]."""
    e = eta - eta_d
    for i in range(3, 6):
        e[i] = wrap_angle(e[i])
    return e


@jit
def _sgn(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@jit
def backstepping_law(
    eta: np.ndarray,
    nu: np.ndarray,
    eta_d: np.ndarray,
    deta_d: np.ndarray,
    ddeta_d: np.ndarray,
    gains: np.ndarray,
    d_hat: np.ndarray,
    K_hat: float,
    mask: np.ndarray,
    P: np.ndarray,
    out: np.ndarray,
) -> float:
    """BS, paper Eq. (64), and ABS, Eq. (49) (ABS when d_hat and K_hat are used).

    tau_eta = G^-1 [eta_d_ddot - e1 - F_bar + Gamma (Gamma e1 - e2) - Upsilon e2
                    - d_hat - K_hat Sign(e2)]
    with e2 = e1_dot + Gamma e1, G^-1 = M_eta and -G^-1 F_bar = C_eta eta_dot + D_eta eta_dot
    + g_eta. ``gains`` rows: Gamma, Upsilon; ``P`` the packed nominal model. Writes tau_eta to
    out[0] and tau to out[1]; returns ||e2|| over the controlled DOF (for Eq. 50).
    """
    p = unpack_model(P)
    Gamma, Upsilon = _bs_rows(gains)
    Jm = J(eta)
    eta_dot = mv(Jm, nu)
    e1 = tracking_error(eta, eta_d)
    e2 = (eta_dot - deta_d) + Gamma * e1
    v = ddeta_d - e1 + Gamma * (Gamma * e1 - e2) - Upsilon * e2 - d_hat
    n2 = 0.0
    for i in range(6):
        v[i] -= K_hat * _sgn(e2[i])
        n2 += mask[i] * e2[i] * e2[i]
    M_eta, C_eta, D_eta, g_eta = earth_fixed_form(eta, nu, p)
    tau_eta = mv(M_eta, v) + mv(C_eta + D_eta, eta_dot) + g_eta
    tau_eta = tau_eta * mask
    out[0] = tau_eta
    out[1] = mtv(Jm, tau_eta)
    return math.sqrt(n2)


@jit
def nlpd_gain(b: float, d: float, mu: float, x: float) -> float:
    """Eqs. (70)-(71): b |x|^(mu-1) for |x| > d, else b d^(mu-1); continuous at |x| = d."""
    ax = abs(x)
    if ax > d:
        return b * ax ** (mu - 1.0)
    return b * d ** (mu - 1.0)


@jit
def nonlinear_pd_law(
    eta: np.ndarray,
    nu: np.ndarray,
    eta_d: np.ndarray,
    deta_d: np.ndarray,
    ddeta_d: np.ndarray,
    gains: np.ndarray,
    d_hat: np.ndarray,
    K_hat: float,
    mask: np.ndarray,
    P: np.ndarray,
    out: np.ndarray,
) -> float:
    """NLPD, paper Eq. (80), and ANLPD, Eq. (66) (ANLPD when d_hat and K_hat are used).

    tau_eta = M_eta eta_d_ddot + C_eta(nu, eta) eta_d_dot + D_eta(nu, eta) eta_d_dot + g_eta
              - K_p(e) e - K_d(e_dot) e_dot - M_eta d_hat - K_hat Sign(e_dot)
    The damping feed-forward multiplies eta_d_dot: Eqs. (65), (66) and (80) print
    "D_zeta zeta1_d" (a position), a typo for the velocity (docs/paper_choices.md).
    ``gains`` rows: b_p, d_p, mu_p, b_d, d_d, mu_d; ``P`` the packed nominal model. Writes
    tau_eta to out[0] and tau to out[1]; returns ||e_dot|| over the controlled DOF (Eq. 67).
    """
    p = unpack_model(P)
    b_p, d_p, mu_p, b_d, d_d, mu_d = _nlpd_rows(gains)
    Jm = J(eta)
    eta_dot = mv(Jm, nu)
    e = tracking_error(eta, eta_d)
    e_dot = eta_dot - deta_d
    M_eta, C_eta, D_eta, g_eta = earth_fixed_form(eta, nu, p)
    tau_eta = mv(M_eta, ddeta_d - d_hat) + mv(C_eta + D_eta, deta_d) + g_eta
    n2 = 0.0
    for i in range(6):
        kp = nlpd_gain(b_p[i], d_p[i], mu_p[i], e[i])
        kd = nlpd_gain(b_d[i], d_d[i], mu_d[i], e_dot[i])
        tau_eta[i] -= kp * e[i] + kd * e_dot[i] + K_hat * _sgn(e_dot[i])
        n2 += mask[i] * e_dot[i] * e_dot[i]
    tau_eta = tau_eta * mask
    out[0] = tau_eta
    out[1] = mtv(Jm, tau_eta)
    return math.sqrt(n2)
