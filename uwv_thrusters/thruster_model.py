"""Thruster dynamics: dead band, asymmetric force limits and a first-order lag.

For a command u_i [N]: the set-point is s_i = 0 when |u_i| < dead_band, else
clip(u_i, f_min_i, f_max_i); the produced force follows T f_dot = s - f, integrated exactly
for a set-point held over each step: f <- s + (f - s) exp(-h / T).
"""

from __future__ import annotations

import math

import numpy as np

from uwv_dynamics._jit import jit

__all__ = ['thrust_setpoint', 'thrust_lag_step', 'ThrusterModel']


@jit
def thrust_setpoint(u: np.ndarray, f_min: np.ndarray, f_max: np.ndarray, dead_band: float) -> np.ndarray:
    """Dead band, then saturation, per thruster."""
    s = np.empty(u.size)
    for i in range(u.size):
        if abs(u[i]) < dead_band:
            s[i] = 0.0
        else:
            s[i] = min(max(u[i], f_min[i]), f_max[i])
    return s


@jit
def thrust_lag_step(f: np.ndarray, s: np.ndarray, h: float, time_constant: float) -> np.ndarray:
    """Exact step of T f_dot = s - f over h with s held; T = 0 means no lag."""
    if time_constant <= 0.0:
        return s.copy()
    a = math.exp(-h / time_constant)
    return s + (f - s) * a


class ThrusterModel:
    """Stateful thruster set: ``step(command, h)`` returns the force produced after h."""

    def __init__(self, config) -> None:
        self.config = config
        self.force = np.zeros(config.count)

    def reset(self) -> None:
        self.force = np.zeros(self.config.count)

    def step(self, command: np.ndarray, h: float) -> np.ndarray:
        c = self.config
        s = thrust_setpoint(np.asarray(command, dtype=float), c.force_min, c.force_max, c.dead_band)
        self.force = thrust_lag_step(self.force, s, float(h), float(c.time_constant))
        return self.force
