"""Controller classes: validated gains, explicit state, time passed in.

``make_controller(name, gains_group, model)`` builds ``bs``, ``abs``, ``nlpd`` or ``anlpd``.
Every controller has ``step(eta, nu, eta_d, deta_d, ddeta_d, d_hat, dt) -> ControlOutput``
and ``reset()``; ``uses_disturbance`` says whether it reads d_hat. The adaptive sign gain
K_hat follows Eq. (50) (ABS) or Eq. (67) (ANLPD) by explicit Euler after each step.
"""

# ruff: noqa: N802, N803, N806
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from uwv_dynamics.errors import ConfigError
from uwv_dynamics.validation import as_float, as_vector, check_keys

from .laws import backstepping_law, nonlinear_pd_law

__all__ = [
    'CONTROLLERS',
    'DOF_NAMES',
    'ControlOutput',
    'Controller',
    'Backstepping',
    'NonlinearPD',
    'make_controller',
    'dof_mask',
]

from .registry import CONTROLLERS, info  # noqa: E402 - the one list of laws

DOF_NAMES = ('x', 'y', 'z', 'phi', 'theta', 'psi')


class ControlOutput(NamedTuple):
    tau_eta: np.ndarray  # (6,) earth-fixed generalized force [N, N m]
    tau: np.ndarray  # (6,) body wrench J^T tau_eta [N, N m]


def dof_mask(names: Any, where: str) -> np.ndarray:
    """1.0 for each DOF named in ``names`` (from x y z phi theta psi), else 0.0."""
    if isinstance(names, str) or not isinstance(names, Sequence) or not names:
        raise ConfigError(f'{where}: expected a non-empty list from {", ".join(DOF_NAMES)}')
    mask = np.zeros(6)
    for n in names:
        if n not in DOF_NAMES:
            raise ConfigError(f'{where}: unknown DOF {n!r}; expected names from {", ".join(DOF_NAMES)}')
        mask[DOF_NAMES.index(n)] = 1.0
    return mask


class Controller:
    """Base class: holds the nominal model, the DOF mask and the adaptive gain K_hat."""

    name = ''
    uses_disturbance = False

    def __init__(self, model: np.ndarray, mask: np.ndarray, lam: float, K0: float) -> None:
        self.model = np.ascontiguousarray(model, dtype=float)  # VehicleParams.packed
        self._out = np.zeros((2, 6))
        self.mask = np.ascontiguousarray(mask, dtype=float)
        self.lam = lam
        self.K0 = K0
        self.reset()

    def reset(self) -> None:
        self.K_hat = self.K0

    def step(self, eta, nu, eta_d, deta_d, ddeta_d, d_hat, dt) -> ControlOutput:  # pragma: no cover
        raise NotImplementedError

    def _adapt(self, norm: float, dt: float) -> None:
        if self.uses_disturbance:
            self.K_hat += self.lam * norm * dt


_ZERO6 = np.zeros(6)


@dataclass(frozen=True)
class BacksteppingGains:
    Gamma: np.ndarray
    Upsilon: np.ndarray
    lam: float = 0.0
    K_hat0: float = 0.0

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], where: str, adaptive: bool) -> BacksteppingGains:
        opt = ('lambda', 'K_hat0') if adaptive else ()
        check_keys(d, ('gamma', 'upsilon'), opt, where)
        return cls(
            as_vector(d['gamma'], 6, f'{where}.gamma', minimum=0.0),
            as_vector(d['upsilon'], 6, f'{where}.upsilon', minimum=0.0),
            as_float(d.get('lambda', 0.0), f'{where}.lambda', minimum=0.0),
            as_float(d.get('K_hat0', 0.0), f'{where}.K_hat0', minimum=0.0),
        )


class Backstepping(Controller):
    """BS (Eq. 64) or, with ``adaptive=True``, ABS (Eqs. 49-50)."""

    def __init__(self, gains: BacksteppingGains, model: np.ndarray, mask: np.ndarray, adaptive: bool):
        self.gains = gains
        self._G = np.ascontiguousarray(np.vstack([gains.Gamma, gains.Upsilon]))
        self.uses_disturbance = adaptive
        self.name = 'abs' if adaptive else 'bs'
        super().__init__(model, mask, gains.lam, gains.K_hat0)

    def step(self, eta, nu, eta_d, deta_d, ddeta_d, d_hat, dt) -> ControlOutput:
        dh = d_hat if self.uses_disturbance else _ZERO6
        K = self.K_hat if self.uses_disturbance else 0.0
        out = self._out
        n2 = backstepping_law(eta, nu, eta_d, deta_d, ddeta_d, self._G, dh, K, self.mask, self.model, out)
        self._adapt(n2, dt)
        return ControlOutput(out[0].copy(), out[1].copy())


@dataclass(frozen=True)
class NonlinearPDGains:
    b_p: np.ndarray
    d_p: np.ndarray
    mu_p: np.ndarray
    b_d: np.ndarray
    d_d: np.ndarray
    mu_d: np.ndarray
    lam: float = 0.0
    K_hat0: float = 0.0

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], where: str, adaptive: bool) -> NonlinearPDGains:
        keys = ('b_p', 'd_p', 'mu_p', 'b_d', 'd_d', 'mu_d')
        opt = ('lambda', 'K_hat0') if adaptive else ()
        check_keys(d, keys, opt, where)
        v = {}
        for k in keys:
            strict = k.startswith('d_')
            v[k] = as_vector(d[k], 6, f'{where}.{k}', minimum=0.0, strict_min=strict)
            if k.startswith('mu_') and np.any(v[k] > 1.0):
                raise ConfigError(f'{where}.{k}: expected every entry in [0, 1] (Eqs. 70-71)')
        return cls(
            **v,
            lam=as_float(d.get('lambda', 0.0), f'{where}.lambda', minimum=0.0),
            K_hat0=as_float(d.get('K_hat0', 0.0), f'{where}.K_hat0', minimum=0.0),
        )


class NonlinearPD(Controller):
    """NLPD (Eq. 80) or, with ``adaptive=True``, ANLPD (Eqs. 66-67, 70-71)."""

    def __init__(self, gains: NonlinearPDGains, model: np.ndarray, mask: np.ndarray, adaptive: bool):
        self.gains = gains
        self._G = np.ascontiguousarray(np.vstack([gains.b_p, gains.d_p, gains.mu_p, gains.b_d, gains.d_d, gains.mu_d]))
        self.uses_disturbance = adaptive
        self.name = 'anlpd' if adaptive else 'nlpd'
        super().__init__(model, mask, gains.lam, gains.K_hat0)

    def step(self, eta, nu, eta_d, deta_d, ddeta_d, d_hat, dt) -> ControlOutput:
        dh = d_hat if self.uses_disturbance else _ZERO6
        K = self.K_hat if self.uses_disturbance else 0.0
        out = self._out
        n2 = nonlinear_pd_law(eta, nu, eta_d, deta_d, ddeta_d, self._G, dh, K, self.mask, self.model, out)
        self._adapt(n2, dt)
        return ControlOutput(out[0].copy(), out[1].copy())


def make_controller(name: str, gains: Mapping[str, Any], model: np.ndarray, where: str = 'controller') -> Controller:
    """Build a controller from the ``controller`` group of ``params/gains.yaml``.

    ``model`` is the packed nominal model, ``VehicleParams.packed``. The group holds
    ``controlled_dofs`` and one sub-group per law (``bs``, ``abs``, ``nlpd``,
    ``anlpd``); only the chosen law's sub-group is read and validated.
    """
    law = info(name)
    check_keys(gains, ('controlled_dofs', name), tuple(c for c in CONTROLLERS if c != name), where)
    mask = dof_mask(gains['controlled_dofs'], f'{where}.controlled_dofs')
    group = gains[name]
    adaptive = law.uses_disturbance
    if name in ('bs', 'abs'):
        return Backstepping(BacksteppingGains.from_mapping(group, f'{where}.{name}', adaptive), model, mask, adaptive)
    return NonlinearPD(NonlinearPDGains.from_mapping(group, f'{where}.{name}', adaptive), model, mask, adaptive)
