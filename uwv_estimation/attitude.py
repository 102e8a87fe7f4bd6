"""Attitude in plain Python floats: zyx Euler angles, quaternions (x, y, z, w), angle wrapping.

The estimator and the simulator's sensors call these once or a few times a step; numpy's
scalar math and a call into a compiled kernel both cost more than the arithmetic here.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ['TWO_PI', 'wrap', 'euler_to_quaternion', 'quaternion_to_euler']

TWO_PI = 2.0 * math.pi


def wrap(a: float) -> float:
    """An angle wrapped to (-pi, pi] (plain Python: uwv_dynamics.kinematics.wrap_angle is the
    compiled one, and a call into it from Python costs more than this)."""
    w = math.remainder(a, TWO_PI)
    return math.pi if w <= -math.pi else w


def euler_to_quaternion(phi: float, theta: float, psi: float) -> np.ndarray:
    """(x, y, z, w) of R_z(psi) R_y(theta) R_x(phi)."""
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    return np.array([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy])


def quaternion_to_euler(q: np.ndarray) -> tuple[float, float, float]:
    """zyx Euler angles (phi, theta, psi) of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q.tolist() if isinstance(q, np.ndarray) else q
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi
