"""Where the sensors sit on the vehicle: an IMU mounted rotated, a pressure port off the origin.

The estimator's state is the body frame's (FRD axes at the body origin, the CG in
params/vehicle.yaml). A sensor measures at its own place and in its own axes:

**The IMU's mount** (``sensors.imu.mount_rpy``): the zyx Euler angles (phi_m, theta_m, psi_m)
of R_bs, the rotation of the IMU's FRD axes in the body's (Fossen Eq. 2.18's form: a vector of
components v_s in the IMU's axes has v_b = R_bs v_s in the body's). The IMU's orientation
reading is R_ns, so

    R_nb = R_ns R_bs^T,  as quaternions  q_nb = q_ns * conj(q_bs)    (Hamilton, (x, y, z, w))
    omega_b = R_bs omega_s

and the rates need no lever arm: every point of a rigid body turns at the same rate. An IMU
mounted upside down (rolled 180 deg) is (pi, 0, 0); one turned to face starboard, (0, 0, pi/2).

**The pressure port** (``sensors.depth.position``): r_p in the body's FRD axes, from the
origin. The pressure is the port's depth,

    z_p = z + [R_nb r_p]_z = z - sin(theta) x_p + cos(theta) sin(phi) y_p
                                 + cos(theta) cos(phi) z_p_body                (Eq. 2.18, third row)

so the estimator takes z = z_p - [R_nb r_p]_z with its attitude; a port 0.1 m above the CG
(z_p_body = -0.1) reads 0.1 m shallower than the CG is, and one 0.2 m aft of it 17 mm deeper at
5 deg of nose-up pitch. Zero (the default) puts both sensors at the body origin, in its axes:
then nothing here runs, and the readings are used as they come.
"""

from __future__ import annotations

import math

import numpy as np

from .attitude import euler_to_quaternion
from .rep103 import hamilton

__all__ = ['ImuMount', 'DepthPort', 'rotation_matrix']


def rotation_matrix(phi: float, theta: float, psi: float) -> tuple[tuple[float, float, float], ...]:
    """R = R_z(psi) R_y(theta) R_x(phi) (Fossen Eq. 2.18), as rows of Python floats.
    (``uwv_dynamics.kinematics.rotation_zyx`` is the compiled one; calling it would load numba
    into the estimator node and check_drivers, which have none.)"""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return ((cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st),
            (sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf),
            (-st, ct * sf, ct * cf))


class ImuMount:
    """The IMU's axes in the body's: readings to the body's axes (the estimator) and back (the
    simulator's IMU). ``identity`` when the mount is zero: then the readings need nothing."""

    def __init__(self, rpy) -> None:
        phi, theta, psi = (float(a) for a in rpy)
        self.rpy = (phi, theta, psi)
        self.identity = phi == 0.0 and theta == 0.0 and psi == 0.0
        self.q = tuple(euler_to_quaternion(phi, theta, psi).tolist())  # q_bs
        self.q_conj = (-self.q[0], -self.q[1], -self.q[2], self.q[3])
        self.R = rotation_matrix(phi, theta, psi)  # R_bs

    def to_body(self, q_ns, omega_s) -> tuple[np.ndarray, np.ndarray]:
        """An IMU reading (orientation R_ns, rates in the IMU's axes) in the body's axes."""
        (a, b, c), (d, e, f), (g, h, i) = self.R
        x, y, z = float(omega_s[0]), float(omega_s[1]), float(omega_s[2])
        return (np.array(hamilton(q_ns, self.q_conj)),
                np.array([a * x + b * y + c * z, d * x + e * y + f * z, g * x + h * y + i * z]))

    def to_sensor(self, q_nb, omega_b) -> tuple[np.ndarray, np.ndarray]:
        """The body's orientation and rates as the IMU reads them: q_ns = q_nb * q_bs,
        omega_s = R_bs^T omega_b."""
        (a, b, c), (d, e, f), (g, h, i) = self.R
        x, y, z = float(omega_b[0]), float(omega_b[1]), float(omega_b[2])
        return (np.array(hamilton(q_nb, self.q)),
                np.array([a * x + d * y + g * z, b * x + e * y + h * z, c * x + f * y + i * z]))


class DepthPort:
    """The pressure port at r_p (body FRD, from the origin): its depth below the origin's for an
    attitude. ``at_origin`` when r_p is zero."""

    def __init__(self, position) -> None:
        self.r = tuple(float(v) for v in position)
        self.at_origin = all(v == 0.0 for v in self.r)

    def below_origin(self, phi: float, theta: float) -> float:
        """[R_nb r_p]_z: how far the port is below the origin (negative: above it)."""
        x, y, z = self.r
        ct = math.cos(theta)
        return -math.sin(theta) * x + ct * math.sin(phi) * y + ct * math.cos(phi) * z
