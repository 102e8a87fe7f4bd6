"""Adaptive generalized super-twisting extended state observer (AGSTA-ESO).

Paper Sec. 3.1. With zeta1 = eta, zeta2 = eta_dot and the regular form of Eq. (9):

    sigma = zeta2 + Lambda zeta1                                     (11)
    sigma_dot = F(zeta) + G(zeta) tau_eta + chi,  chi_dot = h(t)       (12)-(13)
    F = F_bar + Lambda zeta2

    sigma_hat_dot = F + G tau_eta - K1 Phi1(sigma_tilde) + chi_hat     (14)
    chi_hat_dot   = -K2 Phi2(sigma_tilde),  sigma_tilde = sigma_hat - sigma
    phi1 = mu1 |s|^(1/2) sgn(s) + mu2 s
    phi2 = 1/2 mu1^2 sgn(s) + 3/2 mu1 mu2 |s|^(1/2) sgn(s) + mu2^2 s

Gains, real-sliding adaptation of Remark 2:

    k1_dot = 0 if |sigma_tilde_i| < delta_i, else omega_i sqrt(varsigma_i / 2)   (47)
    k2 = 2 eps k1 + beta + 4 eps^2                                                (48)

Choices where the paper is ambiguous (docs/paper_choices.md):

* Eq. (14) writes the time derivatives of the *errors* sigma_tilde and chi_tilde on the left;
  from Eq. (17) they are the observer's internal states sigma_hat and chi_hat.
* The paper's mu is two things. The GSTA shape constants of Phi1/Phi2 are ``mu1`` and ``mu2``
  here. The "mu" of Tables 2 and 4 (0.1, "the main parameter to modify the value of k1") is
  the adaptation rate of Eq. (47), called ``omega`` here as in Eq. (15).
* d_hat = chi_hat estimates d = M_eta^-1 d_bar, an acceleration [m/s^2, rad/s^2]; the force
  published is M_eta d_hat.

Integration: the observer runs at the control period dt but integrates its own states with
explicit Euler on ``n_sub`` sub-steps (1 ms by default), so that the |s|^(1/2) and sgn terms
stay stable. Over the sub-steps the measured sigma and the model term F + G tau_eta are
interpolated linearly between the previous and the current measurement (each sub-step takes
its mid-point); the body wrench applied over the interval is held.
"""

# ruff: noqa: N802, N803, N806
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from uwv_dynamics._jit import jit, jit_inline
from uwv_dynamics.errors import DimensionError
from uwv_dynamics.kinematics import J
from uwv_dynamics.model import ModelArrays, earth_fixed_form, unpack_model
from uwv_dynamics.schema import Spec
from uwv_dynamics.small import mm, mv
from uwv_dynamics.validation import as_vector, check_keys

from .base import Observer, ObserverOutput

__all__ = [
    'EsoGains',
    'ObserverGains',
    'OBSERVER_PARAMS',
    'eso_integrate',
    'GstaEso',
    'AgstaEso',
    'ObserverOutput',
]

# The constants of one observer gain group (``observer.abs`` = Table 2, ``observer.anlpd`` =
# Table 4), in EsoGains order, then the sub-step. The tables' "mu" is omega (docs/paper_choices.md).
OBSERVER_PARAMS: tuple[Spec, ...] = (
    Spec('Lambda', 'floats', 'Lambda of Eq. (11)', '1/s', minimum=0.0, strict_min=True),
    Spec('mu1', 'floats', 'GSTA shape constant mu1 of Phi1/Phi2', minimum=0.0),
    Spec('mu2', 'floats', 'GSTA shape constant mu2 of Phi1/Phi2', minimum=0.0),
    Spec('omega', 'floats', "adaptation rate of k1, Eq. (47) (the tables' mu)", minimum=0.0, strict_min=True),
    Spec('varsigma', 'floats', 'varsigma of Eq. (47)', minimum=0.0, strict_min=True),
    Spec('epsilon', 'floats', 'epsilon of Eq. (48)', minimum=0.0, strict_min=True),
    Spec('beta', 'floats', 'beta of Eq. (48)', minimum=0.0, strict_min=True),
    Spec('delta', 'floats', 'real-sliding band delta of Eq. (47)', minimum=0.0, strict_min=True),
    Spec('k1_init', 'floats', 'initial k1', minimum=0.0),
    Spec('substep', 'float', 'observer integration sub-step', 's', minimum=0.0, strict_min=True, default=0.001),
)
_GAIN_KEYS = tuple(sp.key for sp in OBSERVER_PARAMS if sp.kind == 'floats')


class EsoGains(NamedTuple):
    """Per-DOF observer constants as arrays, the form the compiled kernel takes."""

    Lambda: np.ndarray
    mu1: np.ndarray
    mu2: np.ndarray
    omega: np.ndarray
    varsigma: np.ndarray
    epsilon: np.ndarray
    beta: np.ndarray
    delta: np.ndarray
    k1_init: np.ndarray


@jit_inline
def unpack_gains(G: np.ndarray) -> EsoGains:
    """A (9, n) array, rows in EsoGains field order, as EsoGains of row views."""
    return EsoGains(G[0], G[1], G[2], G[3], G[4], G[5], G[6], G[7], G[8])


@dataclass(frozen=True)
class ObserverGains:
    """Validated AGSTA-ESO constants (one group of ``observer.*`` in ``params/gains.yaml``)."""

    gains: EsoGains
    substep: float  # integration sub-step [s]

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], where: str, n: int = 6) -> ObserverGains:
        """Validate a group against OBSERVER_PARAMS (each vector of ``n`` entries)."""
        check_keys(d, _GAIN_KEYS, ('substep',), where)
        arrays = {}
        for sp in OBSERVER_PARAMS:
            if sp.kind == 'floats':
                arrays[sp.key] = as_vector(d[sp.key], n, f'{where}.{sp.key}', minimum=sp.minimum,
                                           strict_min=sp.strict_min)
        sub = OBSERVER_PARAMS[-1]
        substep = sub.read(d.get('substep', sub.default), f'{where}.substep')
        return cls(EsoGains(**arrays), substep)

    @property
    def packed(self) -> np.ndarray:
        """(9, n) array, rows in EsoGains field order (for the compiled update)."""
        return np.ascontiguousarray(np.vstack(self.gains))

    def k2(self, k1: np.ndarray) -> np.ndarray:
        """Eq. (48)."""
        return k2_of(k1, self.gains.epsilon, self.gains.beta)


@jit_inline
def k2_of(k1, epsilon, beta):
    """k2 = 2 epsilon k1 + beta + 4 epsilon^2, Eq. (48) (scalars or arrays alike)."""
    return 2.0 * epsilon * k1 + beta + 4.0 * epsilon * epsilon


@jit
def eso_integrate(
    sig_hat: np.ndarray,
    chi_hat: np.ndarray,
    k1: np.ndarray,
    sigma_prev: np.ndarray,
    sigma_now: np.ndarray,
    a_prev: np.ndarray,
    a_now: np.ndarray,
    dt: float,
    n_sub: int,
    g: EsoGains,
):
    """Integrate Eqs. (14), (47), (48) over one measurement interval of length dt.

    ``a`` is the known model term F + G tau_eta of Eq. (14) (for a plain sigma_dot = u + d
    system, a = u). Returns new (sig_hat, chi_hat, k1, k2) as copies.
    """
    sh = sig_hat.copy()
    ch = chi_hat.copy()
    kk = k1.copy()
    h = dt / n_sub
    n = sh.size
    rate = g.omega * np.sqrt(0.5 * g.varsigma)
    for j in range(n_sub):
        s = (j + 0.5) / n_sub
        for i in range(n):
            sigma = sigma_prev[i] + s * (sigma_now[i] - sigma_prev[i])
            a = a_prev[i] + s * (a_now[i] - a_prev[i])
            st = sh[i] - sigma
            sg = 1.0 if st > 0.0 else (-1.0 if st < 0.0 else 0.0)
            r = math.sqrt(abs(st))
            mu1 = g.mu1[i]
            mu2 = g.mu2[i]
            phi1 = mu1 * r * sg + mu2 * st
            phi2 = 0.5 * mu1 * mu1 * sg + 1.5 * mu1 * mu2 * r * sg + mu2 * mu2 * st
            k2 = k2_of(kk[i], g.epsilon[i], g.beta[i])  # (48)
            sh[i] += h * (a - kk[i] * phi1 + ch[i])  # (14)
            ch[i] += h * (-k2 * phi2)  # (14)
            if abs(st) >= g.delta[i]:  # (47)
                kk[i] += h * rate[i]
    return sh, ch, kk, k2_of(kk, g.epsilon, g.beta)


class GstaEso:
    """The AGSTA-ESO on a plain system sigma_dot = a(t) + d(t), n channels.

    ``update(sigma, a, dt)`` takes the measurement at the end of the interval and the known
    input over it (a at the start and at the end), and returns chi_hat = d_hat.
    """

    def __init__(self, gains: ObserverGains, n: int | None = None) -> None:
        self.gains = gains
        self.n = gains.gains.Lambda.size if n is None else n
        self.reset()

    def reset(self) -> None:
        self._started = False
        self.sigma_hat = np.zeros(self.n)
        self.chi_hat = np.zeros(self.n)
        self.k1 = self.gains.gains.k1_init.astype(float).copy()
        self.k2 = self.gains.k2(self.k1)
        self._sigma_prev = np.zeros(self.n)
        self._a_prev = np.zeros(self.n)

    def n_sub(self, dt: float) -> int:
        return max(1, int(round(dt / self.gains.substep)))

    def update(self, sigma: np.ndarray, a_prev: np.ndarray, a_now: np.ndarray, dt: float) -> np.ndarray:
        sigma = np.ascontiguousarray(sigma, dtype=float)
        if not self._started:
            self.sigma_hat = sigma.copy()
            self._sigma_prev = sigma.copy()
            self._started = True
            return self.chi_hat.copy()
        self.sigma_hat, self.chi_hat, self.k1, self.k2 = eso_integrate(
            self.sigma_hat,
            self.chi_hat,
            self.k1,
            self._sigma_prev,
            sigma,
            np.ascontiguousarray(a_prev, dtype=float),
            np.ascontiguousarray(a_now, dtype=float),
            float(dt),
            self.n_sub(dt),
            self.gains.gains,
        )
        self._sigma_prev = sigma
        return self.chi_hat.copy()


# (the interface every observer gives: uwv_observer.base; d_hat here is chi_hat)


@jit
def _vehicle_terms(eta: np.ndarray, nu: np.ndarray, Lambda: np.ndarray, p: ModelArrays):
    """sigma (11), F = F_bar + Lambda eta_dot (12), J M^-1 (G tau_eta = J M^-1 tau), M_eta.

    F_bar and G as in :func:`uwv_dynamics.model.regular_form`, sharing one earth-fixed form.
    """
    Jm = J(eta)
    eta_dot = mv(Jm, nu)
    M_eta, C_eta, D_eta, g_eta = earth_fixed_form(eta, nu, p)
    JMi = mm(Jm, p.M_inv)
    G = mm(JMi, Jm.T.copy())
    F_bar = -mv(G, mv(C_eta + D_eta, eta_dot) + g_eta)
    sigma = eta_dot + Lambda * eta
    F = F_bar + Lambda * eta_dot
    return sigma, F, JMi, M_eta


@jit
def _unwrap_like(eta: np.ndarray, eta_ref: np.ndarray) -> np.ndarray:
    """eta with its angles shifted by multiples of 2 pi to lie within pi of eta_ref."""
    out = eta.copy()
    for i in range(3, 6):
        d = out[i] - eta_ref[i]
        out[i] -= 2.0 * math.pi * math.floor((d + math.pi) / (2.0 * math.pi))
    return out


# Rows of the observer's state buffer S (6 columns each).
_ETA_PREV, _F_PREV, _SIGMA_PREV, _SIG_HAT, _CHI_HAT, _K1, _K2, _FORCE = range(8)


@jit
def agsta_eso_update(
    eta: np.ndarray,
    nu: np.ndarray,
    tau_applied: np.ndarray,
    dt: float,
    n_sub: int,
    started: bool,
    S: np.ndarray,
    JMi_prev: np.ndarray,
    G: np.ndarray,
    P: np.ndarray,
) -> None:
    """One observer update in one compiled call; updates the state buffer S in place.

    S rows: previous (unwrapped) eta, previous F, previous sigma, sigma_hat, chi_hat, k1, k2,
    and the output force M_eta chi_hat. JMi_prev is the previous J M^-1. G is the packed
    gains (:attr:`ObserverGains.packed`), P the packed nominal model (``VehicleParams.packed``).
    """
    g = unpack_gains(G)
    p = unpack_model(P)
    if started:
        eta = _unwrap_like(eta, S[_ETA_PREV])
    sigma, F, JMi, M_eta = _vehicle_terms(eta, nu, g.Lambda, p)
    if not started:
        S[_SIG_HAT] = sigma
    else:
        a_prev = S[_F_PREV] + mv(JMi_prev, tau_applied)
        a_now = F + mv(JMi, tau_applied)
        sh, ch, kk, k2 = eso_integrate(
            S[_SIG_HAT], S[_CHI_HAT], S[_K1], S[_SIGMA_PREV], sigma, a_prev, a_now, dt, n_sub, g
        )
        S[_SIG_HAT] = sh
        S[_CHI_HAT] = ch
        S[_K1] = kk
    S[_K2] = k2_of(S[_K1], g.epsilon, g.beta)
    S[_ETA_PREV] = eta
    S[_F_PREV] = F
    S[_SIGMA_PREV] = sigma
    S[_FORCE] = mv(M_eta, S[_CHI_HAT])
    JMi_prev[:, :] = JMi


class AgstaEso(Observer):
    """The AGSTA-ESO of paper Eq. (14) on the vehicle's regular form (9), six DOF.

    Each ``update`` takes the measurement at t_k and the body wrench applied over
    [t_{k-1}, t_k) (the allocator's output at t_{k-1}) and returns the estimate for t_k.
    ``G tau_eta`` is formed as J(eta) M^-1 tau with the body wrench held, so no J^-T of an
    older attitude is needed. Angles enter sigma unwrapped (continuous through +-pi). At the
    first update sigma_hat starts at the measured sigma and chi_hat at zero.
    """

    NAME = 'agsta_eso'  # its gains: observer.abs (Table 2) or observer.anlpd (Table 4)
    Gains = ObserverGains
    START_ONLY = {'k1_init': 'the initial k1, read at the start only (k1 itself is the state the observer '
                             'adapts: Eq. 47)'}

    def __init__(self, gains: ObserverGains, model: np.ndarray) -> None:
        """``model`` is the packed nominal model, ``VehicleParams.packed``."""
        self.gains = gains
        self.model = np.ascontiguousarray(model, dtype=float)
        self._G = gains.packed
        self.reset()

    def reset(self) -> None:
        self._started = False
        self._S = np.zeros((8, 6))
        self._S[_K1] = self.gains.gains.k1_init
        self._S[_K2] = self.gains.k2(self._S[_K1])
        self._JMi_prev = np.zeros((6, 6))

    def set_gains(self, gains: ObserverGains) -> None:
        """New constants from the next update on; sigma_hat, chi_hat, k1 and k2 kept (k2
        follows k1 by Eq. 48 with the new epsilon and beta from the next sub-step)."""
        self.gains = gains
        self._G = gains.packed

    @property
    def k1(self) -> np.ndarray:
        return self._S[_K1].copy()

    @property
    def k2(self) -> np.ndarray:
        return self._S[_K2].copy()

    @property
    def d_hat(self) -> np.ndarray:
        return self._S[_CHI_HAT].copy()

    @property
    def sigma_hat(self) -> np.ndarray:
        return self._S[_SIG_HAT].copy()

    def n_sub(self, dt: float) -> int:
        return max(1, int(round(dt / self.gains.substep)))

    def update(self, eta: np.ndarray, nu: np.ndarray, tau_applied: np.ndarray, dt: float) -> ObserverOutput:
        if eta.shape != (6,) or nu.shape != (6,) or tau_applied.shape != (6,):
            raise DimensionError('AgstaEso.update: eta, nu and tau must each have shape (6,)')
        agsta_eso_update(
            eta, nu, tau_applied, dt, self.n_sub(dt), self._started,
            self._S, self._JMi_prev, self._G, self.model,
        )
        self._started = True
        S = self._S
        return ObserverOutput(S[_CHI_HAT].copy(), S[_FORCE].copy(), S[_K1].copy(), S[_K2].copy())
