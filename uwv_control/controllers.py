"""Controller classes: validated gains, explicit state, time passed in.

``make_controller(spec, gains_group, model)`` builds ``bs``, ``abs``, ``nlpd``, ``anlpd`` or a
plugin (``module:Class``, or a name registered through the ``uwv.controllers`` entry points).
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
from uwv_dynamics.schema import build, param
from uwv_dynamics.validation import check_keys, sub_mapping

from .laws import backstepping_law, nonlinear_pd_law
from .registry import CONTROLLERS, controller_class

__all__ = [
    'CONTROLLERS',
    'DOF_NAMES',
    'ControlOutput',
    'Controller',
    'Backstepping',
    'AdaptiveBackstepping',
    'NonlinearPD',
    'AdaptiveNonlinearPD',
    'BacksteppingGains',
    'AdaptiveBacksteppingGains',
    'NonlinearPDGains',
    'AdaptiveNonlinearPDGains',
    'make_controller',
    'dof_mask',
]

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
    """Base class of every law, ours and plugins alike.

    A law is a subclass with

    * ``NAME``: its key in the params files (its gains are the group ``controller.<NAME>``);
    * ``Gains``: a frozen dataclass whose fields are made with ``uwv_dynamics.schema.param``
      (key, kind, unit, description, bounds, default): the nodes declare the ROS parameters
      from it and the in-process runner validates the params files with it;
    * ``USES_DISTURBANCE``: whether ``step`` reads the observer's estimate ``d_hat``;
    * ``OBSERVER_SET``: the observer gain group (``observer.<set>``) its runs use;
    * ``__init__(gains, model, mask)`` and ``step(eta, nu, eta_d, deta_d, ddeta_d, d_hat, dt)``
      returning :class:`ControlOutput`; ``reset()`` restores the initial state;
    * ``set_gains(gains)`` (optional): new gains while it runs, the state kept (the base class
      sets ``self.gains``: a law that reads ``self.gains`` in ``step`` needs nothing more), and
      ``START_ONLY``, the gain keys that cannot change while it runs (initial values).

    ``model`` is the packed nominal model (``VehicleParams.packed``; ``unpack_model`` or
    ``earth_fixed_form`` read it) and ``mask`` is 1.0 for each controlled DOF.
    """

    NAME = ''
    Gains: type = object
    USES_DISTURBANCE = False
    OBSERVER_SET = 'abs'
    #: keys of the gains that are read at the start only (initial values of the law's state),
    #: with the reason a change while the law runs is refused (``uwv_ros.live``)
    START_ONLY: dict[str, str] = {}

    def __init__(self, gains, model: np.ndarray, mask: np.ndarray) -> None:
        self.gains = gains
        self.model = np.ascontiguousarray(model, dtype=float)
        self.mask = np.ascontiguousarray(mask, dtype=float)
        self.reset()

    @property
    def name(self) -> str:
        return self.NAME

    @property
    def uses_disturbance(self) -> bool:
        return self.USES_DISTURBANCE

    def reset(self) -> None:  # noqa: B027 - a law with no state needs no reset
        pass

    def set_gains(self, gains) -> None:
        """New gains (validated, of ``Gains``) while the law runs: a live parameter change of
        the controller node. The law's state is kept. A law that derives anything from its gains
        in ``__init__`` redoes that here."""
        self.gains = gains

    def step(self, eta, nu, eta_d, deta_d, ddeta_d, d_hat, dt) -> ControlOutput:  # pragma: no cover
        raise NotImplementedError


class _Compiled(Controller):
    """Our four laws: a compiled kernel and, for the adaptive ones, the sign gain K_hat
    (Eq. 50 / Eq. 67, explicit Euler after each step)."""

    _law = None  # the compiled kernel
    START_ONLY = {'K_hat0': 'the initial K_hat, read at the start only (K_hat itself is the state the '
                            'law adapts: Eq. 50 / Eq. 67)'}

    def __init__(self, gains, model: np.ndarray, mask: np.ndarray) -> None:
        self._out = np.zeros((2, 6))
        self._G = self._pack(gains)
        self.lam = getattr(gains, 'lam', 0.0)
        self.K0 = getattr(gains, 'K_hat0', 0.0)
        super().__init__(gains, model, mask)

    @staticmethod
    def _pack(gains) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def reset(self) -> None:
        self.K_hat = self.K0

    def set_gains(self, gains) -> None:
        super().set_gains(gains)
        self._G = self._pack(gains)
        self.lam = getattr(gains, 'lam', 0.0)

    def step(self, eta, nu, eta_d, deta_d, ddeta_d, d_hat, dt) -> ControlOutput:
        adaptive = self.USES_DISTURBANCE
        out = self._out
        n2 = type(self)._law(eta, nu, eta_d, deta_d, ddeta_d, self._G, d_hat if adaptive else _ZERO6,
                             self.K_hat if adaptive else 0.0, self.mask, self.model, out)
        if adaptive:
            self.K_hat += self.lam * n2 * dt
        return ControlOutput(out[0].copy(), out[1].copy())


_ZERO6 = np.zeros(6)
SIX = ' [x y z phi theta psi]'


@dataclass(frozen=True)
class BacksteppingGains:
    """Table 1, Eq. (64)."""

    Gamma: np.ndarray = param('gamma', 'floats', 'Gamma of Eq. (64)' + SIX, '1/s', size=6, minimum=0.0)
    Upsilon: np.ndarray = param('upsilon', 'floats', 'Upsilon of Eq. (64)' + SIX, '1/s', size=6, minimum=0.0)


@dataclass(frozen=True)
class AdaptiveBacksteppingGains(BacksteppingGains):
    """Table 1 with Eqs. (49)-(50)."""

    lam: float = param('lambda', 'float', 'adaptation rate lambda_1 of K_hat, Eq. (50)', minimum=0.0, default=0.0)
    K_hat0: float = param('K_hat0', 'float', 'initial K_hat', minimum=0.0, default=0.0)


class Backstepping(_Compiled):
    """BS, Eq. (64)."""

    NAME = 'bs'
    Gains = BacksteppingGains
    OBSERVER_SET = 'abs'
    _law = staticmethod(backstepping_law)

    @staticmethod
    def _pack(gains) -> np.ndarray:
        return np.ascontiguousarray(np.vstack([gains.Gamma, gains.Upsilon]))


class AdaptiveBackstepping(Backstepping):
    """ABS, Eqs. (49)-(50)."""

    NAME = 'abs'
    Gains = AdaptiveBacksteppingGains
    USES_DISTURBANCE = True


_NLPD_DOC = {'b_p': ('b_p of Eq. (70)', ''), 'd_p': ('d_p of Eq. (70)', 'm, rad'), 'mu_p': ('mu_p of Eq. (70)', ''),
             'b_d': ('b_d of Eq. (71)', ''), 'd_d': ('d_d of Eq. (71)', 'm/s, rad/s'), 'mu_d': ('mu_d of Eq. (71)', '')}


def _nlpd(key: str):
    doc, unit = _NLPD_DOC[key]
    if key.startswith('mu_'):
        return param(key, 'floats', doc + SIX, unit, size=6, minimum=0.0, maximum=1.0)
    return param(key, 'floats', doc + SIX, unit, size=6, minimum=0.0, strict_min=key.startswith('d_'))


@dataclass(frozen=True)
class NonlinearPDGains:
    """Table 3, Eqs. (70)-(71), (80)."""

    b_p: np.ndarray = _nlpd('b_p')
    d_p: np.ndarray = _nlpd('d_p')
    mu_p: np.ndarray = _nlpd('mu_p')
    b_d: np.ndarray = _nlpd('b_d')
    d_d: np.ndarray = _nlpd('d_d')
    mu_d: np.ndarray = _nlpd('mu_d')


@dataclass(frozen=True)
class AdaptiveNonlinearPDGains(NonlinearPDGains):
    """Table 3 with Eqs. (66)-(67)."""

    lam: float = param('lambda', 'float', 'adaptation rate lambda_2 of K_hat, Eq. (67)', minimum=0.0, default=0.0)
    K_hat0: float = param('K_hat0', 'float', 'initial K_hat', minimum=0.0, default=0.0)


class NonlinearPD(_Compiled):
    """NLPD, Eq. (80)."""

    NAME = 'nlpd'
    Gains = NonlinearPDGains
    OBSERVER_SET = 'anlpd'
    _law = staticmethod(nonlinear_pd_law)

    @staticmethod
    def _pack(gains) -> np.ndarray:
        return np.ascontiguousarray(np.vstack([gains.b_p, gains.d_p, gains.mu_p, gains.b_d, gains.d_d, gains.mu_d]))


class AdaptiveNonlinearPD(NonlinearPD):
    """ANLPD, Eqs. (66)-(67), (70)-(71)."""

    NAME = 'anlpd'
    Gains = AdaptiveNonlinearPDGains
    USES_DISTURBANCE = True


def make_controller(spec: str, gains: Mapping[str, Any], model: np.ndarray, where: str = 'controller') -> Controller:
    """Build a controller from the ``controller`` group of the params files.

    ``spec`` is a registered name (``bs``, ``abs``, ``nlpd``, ``anlpd``, or a name from the
    ``uwv.controllers`` entry points) or ``module:Class``. ``model`` is the packed nominal
    model, ``VehicleParams.packed``. The group holds ``controlled_dofs`` and one sub-group
    per law; only the chosen law's sub-group is read and validated (a law whose gains all
    have defaults may have none).
    """
    cls = controller_class(spec)
    known = set(CONTROLLERS) | {cls.NAME}
    check_keys(gains, ('controlled_dofs',), tuple(sorted(known)), where)
    mask = dof_mask(gains['controlled_dofs'], f'{where}.controlled_dofs')
    group = sub_mapping(gains, cls.NAME, where)
    return cls(build(cls.Gains, group, f'{where}.{cls.NAME}'), model, mask)
