"""A depth and yaw PID in plain numpy: the worked example of adding a controller to uwv.

Copy this file anywhere on ``PYTHONPATH`` (say as ``my_pid.py``) and name the class where
uwv takes a controller; nothing of uwv is edited:

    PYTHONPATH=/path/to/folder uwv-batch nominal my_pid:PidController --json
    PYTHONPATH=/path/to/folder scripts/run_scenario.sh nominal my_pid:PidController --duration 10

The gains are parameters like ours: the fields of ``PidGains`` say their key, unit,
description, bounds and default, so the nodes declare ``controller.pid.kp`` and the others as
typed ROS parameters and validate them, and the in-process runner validates them the same
way. Override them in a params file (``--params my_pid.yaml``, with ``controller: pid: kp:
[...]`` under ``/**: ros__parameters:``) or with ``-p controller.pid.kp:=[...]`` on a node.

The law, per controlled DOF i (``controller.controlled_dofs``, the paper's z and psi), in the
earth-fixed frame of the paper's Eq. (3):

    e = eta_d - eta (angles wrapped),  e_dot = eta_d_dot - J(eta) nu,
    tau_eta_i = kp_i e_i + ki_i integral(e_i) + kd_i e_dot_i,   |ki_i integral(e_i)| <= i_max_i,
    tau = J(eta)^T tau_eta.

It does not read the disturbance estimate (``USES_DISTURBANCE = False``); its runs use the
Table 2 observer gains (``OBSERVER_SET = 'abs'``) for the estimate that is still recorded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uwv_control.controllers import Controller, ControlOutput
from uwv_dynamics.kinematics import J
from uwv_dynamics.schema import param

SIX = ' [x y z phi theta psi]'


@dataclass(frozen=True)
class PidGains:
    """Gains of the PID, with defaults for a Leonard-like ROV (about 1.5 rad/s in heave, 3 rad/s in yaw)."""

    kp: np.ndarray = param('kp', 'floats', 'proportional gain' + SIX, 'N/m, N m/rad', size=6, minimum=0.0,
                           default=[20.0, 20.0, 150.0, 5.0, 5.0, 16.0])
    ki: np.ndarray = param('ki', 'floats', 'integral gain' + SIX, 'N/(m s), N m/(rad s)', size=6, minimum=0.0,
                           default=[0.0, 0.0, 45.0, 0.0, 0.0, 5.0])
    kd: np.ndarray = param('kd', 'floats', 'derivative gain' + SIX, 'N s/m, N m s/rad', size=6, minimum=0.0,
                           default=[20.0, 20.0, 170.0, 2.0, 2.0, 10.0])
    i_max: np.ndarray = param('i_max', 'floats', 'anti-windup bound of the integral term' + SIX, 'N, N m',
                              size=6, minimum=0.0, default=[0.0, 0.0, 40.0, 0.0, 0.0, 5.0])


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


class PidController(Controller):
    """Depth and yaw PID (plain numpy; the worked example of a controller plugin)."""

    NAME = 'pid'
    Gains = PidGains
    USES_DISTURBANCE = False
    OBSERVER_SET = 'abs'

    def reset(self) -> None:
        self.integral = np.zeros(6)

    def step(self, eta, nu, eta_d, deta_d, ddeta_d, d_hat, dt) -> ControlOutput:
        g = self.gains
        Jm = J(np.asarray(eta, dtype=float))
        e = np.asarray(eta_d, dtype=float) - eta
        e[3:] = _wrap(e[3:])
        e_dot = np.asarray(deta_d, dtype=float) - Jm @ nu
        # integrate, then clamp the integral term to +-i_max (anti-windup)
        self.integral += e * dt
        limit = np.divide(g.i_max, g.ki, out=np.zeros(6), where=g.ki > 0.0)
        self.integral = np.clip(self.integral, -limit, limit)
        tau_eta = self.mask * (g.kp * e + g.ki * self.integral + g.kd * e_dot)
        return ControlOutput(tau_eta, Jm.T @ tau_eta)
