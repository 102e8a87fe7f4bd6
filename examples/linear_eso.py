"""A linear extended state observer in plain numpy: the worked example of adding an observer.

Copy this file anywhere on ``PYTHONPATH`` (say as ``my_leso.py``) and name the class where uwv
takes an observer; nothing of uwv is edited:

    PYTHONPATH=/path/to/folder uwv-batch parametric abs --observer my_leso:LinearEso
    PYTHONPATH=/path/to/folder scripts/run_scenario.sh parametric abs --observer my_leso:LinearEso

It is the classical baseline the AGSTA-ESO is measured against: a bandwidth-parameterised
linear ESO (Gao, "Scaling and bandwidth-parameterization based controller tuning", ACC 2003),
here of reduced order on the measured earth-fixed velocity, per DOF i:

    a = d/dt (J(eta) nu) of the nominal model under the applied wrench (paper Eq. 3),
    e = J(eta) nu - v_hat,
    v_hat' = a + d_hat + 2 omega_i e,
    d_hat' = omega_i^2 e,

so that both error poles sit at -omega_i. d_hat is the lumped disturbance of the paper's
Eq. (9) (an earth-fixed acceleration) and M_eta d_hat the force the controllers take. Over a
control period the measurement and the model's acceleration are interpolated linearly from
the previous step to this one, and integrated in ``substep`` steps (as the AGSTA-ESO does). Its
gains are fixed: k1 = 2 omega, k2 = omega^2 on /uwv/observer/gains. The parameters are
``observer.leso.omega`` and ``observer.leso.substep`` (ROS parameters on the observer node,
validated like ours).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uwv_dynamics.kinematics import J, J_dot
from uwv_dynamics.model import body_acceleration, earth_fixed_form, unpack_model
from uwv_dynamics.schema import param
from uwv_observer.base import Observer, ObserverOutput

SIX = ' [x y z phi theta psi]'


@dataclass(frozen=True)
class LesoGains:
    """Observer bandwidth per DOF and the integration sub-step."""

    omega: np.ndarray = param('omega', 'floats', 'observer bandwidth (both error poles at -omega)' + SIX, 'rad/s',
                              size=6, minimum=0.0, strict_min=True, default=[4.0, 4.0, 8.0, 4.0, 4.0, 8.0])
    substep: float = param('substep', 'float', 'integration sub-step', 's', minimum=0.0, strict_min=True,
                           default=0.001)


class LinearEso(Observer):
    """Linear extended state observer on the velocity (plain numpy; the worked example of an observer plugin)."""

    NAME = 'leso'
    Gains = LesoGains

    def reset(self) -> None:
        self._v_hat = None  # earth-fixed velocity estimate (starts at the first measurement)
        self._d_hat = np.zeros(6)
        self._last = None  # the previous step's (eta, nu)

    def _velocity_and_acceleration(self, eta, nu, tau):
        """J(eta) nu and its rate under the nominal model with the body wrench tau (Eqs. 1-3)."""
        p = unpack_model(self.model)
        nu_dot = body_acceleration(eta, nu, np.ascontiguousarray(tau, dtype=float), p)
        Jm = J(eta)
        return Jm @ nu, Jm @ nu_dot + J_dot(eta, nu) @ nu

    def update(self, eta, nu, tau_applied, dt) -> ObserverOutput:
        v, a_now = self._velocity_and_acceleration(eta, nu, tau_applied)
        w = np.asarray(self.gains.omega, dtype=float)
        if self._v_hat is None:
            self._v_hat = v.copy()
        else:  # over [t_k-1, t_k]: the previous state under the wrench applied since, to this one
            v_prev, a_prev = self._velocity_and_acceleration(*self._last, tau_applied)
            n = max(1, int(round(dt / self.gains.substep)))
            h = dt / n
            for i in range(n):
                s = (i + 0.5) / n  # the middle of the sub-step
                e = (1.0 - s) * v_prev + s * v - self._v_hat
                self._v_hat = self._v_hat + h * ((1.0 - s) * a_prev + s * a_now + self._d_hat + 2.0 * w * e)
                self._d_hat = self._d_hat + h * (w * w * e)
        self._last = (eta.copy(), nu.copy())
        M_eta = earth_fixed_form(eta, nu, unpack_model(self.model))[0]
        return ObserverOutput(self._d_hat.copy(), M_eta @ self._d_hat, 2.0 * w, w * w)
