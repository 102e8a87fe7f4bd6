"""Message <-> numpy conversion, the one place that knows both (no math beyond frames).

Frames: pose in ``world_ned``, twist in ``base_link_frd`` (nav_msgs/Odometry convention:
twist in child_frame_id). Orientation quaternions follow the zyx Euler angles (phi, theta,
psi): q = q_z(psi) q_y(theta) q_x(phi). A reference point carries eta_d as a transform, and
eta_d_dot and eta_d_ddot as Twist values whose angular parts are Euler-angle rates
(phi_dot, theta_dot, psi_dot), not body rates.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Transform, Twist, WrenchStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

WORLD = 'world_ned'
BODY = 'base_link_frd'


from uwv_wire.cdr import MessageError, euler_to_quaternion, quaternion_to_euler  # noqa: E402,F401


def ns_to_time(ns: int) -> Time:
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def _stamp(t: Time, ns: int) -> None:
    t.sec = int(ns // 1_000_000_000)
    t.nanosec = int(ns % 1_000_000_000)


def time_to_ns(t: Time) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def _check(values: np.ndarray, topic: str, what: str) -> np.ndarray:
    if not np.all(np.isfinite(values)):
        i = int(np.flatnonzero(~np.isfinite(values))[0])
        raise MessageError(f'{topic}: non-finite {what}[{i}] = {values[i]}')
    return values


def odometry(ns: int, eta: np.ndarray, nu: np.ndarray, out: Odometry | None = None) -> Odometry:
    """An Odometry for (eta, nu) at ``ns``; fills ``out`` when given (a reused message)."""
    m = out if out is not None else Odometry()
    _stamp(m.header.stamp, ns)
    m.header.frame_id = WORLD
    m.child_frame_id = BODY
    p = m.pose.pose.position
    p.x, p.y, p.z = float(eta[0]), float(eta[1]), float(eta[2])
    q = m.pose.pose.orientation
    q.x, q.y, q.z, q.w = euler_to_quaternion(float(eta[3]), float(eta[4]), float(eta[5]))
    t = m.twist.twist
    t.linear.x, t.linear.y, t.linear.z = float(nu[0]), float(nu[1]), float(nu[2])
    t.angular.x, t.angular.y, t.angular.z = float(nu[3]), float(nu[4]), float(nu[5])
    return m


def from_odometry(m: Odometry, topic: str = '/uwv/odom') -> tuple[int, np.ndarray, np.ndarray]:
    """(stamp ns, eta, nu); raises MessageError on a non-finite value or a bad quaternion."""
    p = m.pose.pose.position
    q = m.pose.pose.orientation
    quat = _check(np.array([q.x, q.y, q.z, q.w]), topic, 'pose.orientation')
    norm = float(np.linalg.norm(quat))
    if abs(norm - 1.0) > 1e-6:
        raise MessageError(f'{topic}: orientation quaternion is not unit (|q| = {norm:.6g})')
    eta = np.empty(6)
    eta[:3] = _check(np.array([p.x, p.y, p.z]), topic, 'pose.position')
    eta[3:] = quaternion_to_euler(*quat)
    t = m.twist.twist
    nu = _check(np.array([t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z]), topic, 'twist')
    return time_to_ns(m.header.stamp), eta, nu


def _fill_twist(t: Twist, v: np.ndarray) -> None:
    t.linear.x, t.linear.y, t.linear.z = float(v[0]), float(v[1]), float(v[2])
    t.angular.x, t.angular.y, t.angular.z = float(v[3]), float(v[4]), float(v[5])


def _from_twist(t: Twist) -> np.ndarray:
    return np.array([t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z])


def reference(
    ns: int, eta_d: np.ndarray, deta_d: np.ndarray, ddeta_d: np.ndarray, out: MultiDOFJointTrajectory | None = None
) -> MultiDOFJointTrajectory:
    """A one-point MultiDOFJointTrajectory; fills ``out`` when given (a reused message)."""
    if out is None or len(out.points) != 1:
        out = MultiDOFJointTrajectory()
        out.header.frame_id = WORLD
        out.joint_names = [BODY]
        pt = MultiDOFJointTrajectoryPoint()
        pt.transforms = [Transform()]
        pt.velocities = [Twist()]
        pt.accelerations = [Twist()]
        out.points = [pt]
    m = out
    _stamp(m.header.stamp, ns)
    pt = m.points[0]
    tr = pt.transforms[0]
    tr.translation.x, tr.translation.y, tr.translation.z = float(eta_d[0]), float(eta_d[1]), float(eta_d[2])
    tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w = euler_to_quaternion(
        float(eta_d[3]), float(eta_d[4]), float(eta_d[5])
    )
    _fill_twist(pt.velocities[0], deta_d)
    _fill_twist(pt.accelerations[0], ddeta_d)
    return m


def from_reference(m: MultiDOFJointTrajectory, topic: str = '/uwv/reference'):
    """(stamp ns, eta_d, eta_d_dot, eta_d_ddot)."""
    if len(m.points) != 1 or len(m.points[0].transforms) != 1 or len(m.points[0].velocities) != 1 \
            or len(m.points[0].accelerations) != 1:
        raise MessageError(f'{topic}: expected one point with one transform, velocity and acceleration')
    pt = m.points[0]
    tr = pt.transforms[0]
    eta_d = np.empty(6)
    eta_d[:3] = _check(np.array([tr.translation.x, tr.translation.y, tr.translation.z]), topic, 'translation')
    q = _check(np.array([tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w]), topic, 'rotation')
    eta_d[3:] = quaternion_to_euler(*q)
    return (
        time_to_ns(m.header.stamp),
        eta_d,
        _check(_from_twist(pt.velocities[0]), topic, 'velocities'),
        _check(_from_twist(pt.accelerations[0]), topic, 'accelerations'),
    )


def wrench(ns: int, w: np.ndarray, frame: str, out: WrenchStamped | None = None) -> WrenchStamped:
    """A WrenchStamped; fills ``out`` when given (a reused message)."""
    m = out if out is not None else WrenchStamped()
    _stamp(m.header.stamp, ns)
    m.header.frame_id = frame
    m.wrench.force.x, m.wrench.force.y, m.wrench.force.z = float(w[0]), float(w[1]), float(w[2])
    m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z = float(w[3]), float(w[4]), float(w[5])
    return m


def from_wrench(m: WrenchStamped, topic: str) -> tuple[int, np.ndarray]:
    f, t = m.wrench.force, m.wrench.torque
    return time_to_ns(m.header.stamp), _check(np.array([f.x, f.y, f.z, t.x, t.y, t.z]), topic, 'wrench')


def joint_efforts(ns: int, names, efforts: np.ndarray, out: JointState | None = None) -> JointState:
    """A JointState with per-thruster forces in ``effort``; fills ``out`` when given."""
    m = out if out is not None else JointState()
    _stamp(m.header.stamp, ns)
    if out is None:
        m.header.frame_id = BODY
        m.name = list(names)
    m.effort = [float(e) for e in efforts]
    return m


def from_joint_efforts(m: JointState, n: int, topic: str) -> tuple[int, np.ndarray]:
    if len(m.effort) != n:
        raise MessageError(f'{topic}: expected {n} efforts, got {len(m.effort)}')
    return time_to_ns(m.header.stamp), _check(np.asarray(m.effort, dtype=float), topic, 'effort')
