"""Serialised (CDR) ROS 2 messages of the uwv topics, read and written without ROS.

rclpy's deserialisation builds nested Python objects (about 100 us for an Odometry); the
nodes subscribe with ``raw=True`` and read the few fields they need here (a few us), and the
offline analysis reads recorded bags the same way. Plain Python (struct + numpy): no ROS
import, so the core and ``uwv-analyze`` can use it. The
layout is XCDR1 (the ROS 2 default): a 4-byte encapsulation header, then each primitive
aligned to its size relative to the end of that header; strings and sequences carry a
uint32 length. Tests compare every parser with rclpy's own deserialisation.
"""

from __future__ import annotations

import math
import struct
from functools import cache

import numpy as np

from uwv_dynamics.errors import UWVError


class MessageError(UWVError, ValueError):
    """A message that must be rejected (non-finite value, wrong size, truncated)."""


def euler_to_quaternion(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of q_z(psi) q_y(theta) q_x(phi)."""
    cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
    cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def quaternion_to_euler(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """zyx Euler angles (phi, theta, psi) of a unit quaternion."""
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    theta = math.asin(s)
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi


class CdrReader:
    __slots__ = ('buf', 'pos', 'end')

    def __init__(self, buf: bytes) -> None:
        if len(buf) < 4:
            raise MessageError('message shorter than its CDR header')
        if buf[1] not in (0, 1):
            raise MessageError('unknown CDR encapsulation')
        self.buf = buf
        self.pos = 4
        self.end = '<' if buf[1] == 1 else '>'

    def align(self, n: int) -> None:
        r = (self.pos - 4) % n
        if r:
            self.pos += n - r

    def u32(self) -> int:
        self.align(4)
        (v,) = struct.unpack_from(self.end + 'I', self.buf, self.pos)
        self.pos += 4
        return v

    def i32(self) -> int:
        self.align(4)
        (v,) = struct.unpack_from(self.end + 'i', self.buf, self.pos)
        self.pos += 4
        return v

    def string(self) -> str:
        n = self.u32()
        s = self.buf[self.pos:self.pos + n - 1].decode()
        self.pos += n
        return s

    def doubles(self, n: int) -> tuple:
        if n == 0:  # an empty sequence has no element to align
            return ()
        self.align(8)
        v = struct.unpack_from(f'{self.end}{n}d', self.buf, self.pos)
        self.pos += 8 * n
        return v

    def stamp_ns(self) -> int:
        sec = self.i32()
        nsec = self.u32()
        return sec * 1_000_000_000 + nsec

    def header(self) -> int:
        ns = self.stamp_ns()
        self.string()
        return ns


def _finite(v, topic: str, what: str) -> np.ndarray:
    """v as a float array; MessageError naming the first non-finite entry."""
    if not all(map(math.isfinite, v)):
        i = next(k for k, x in enumerate(v) if not math.isfinite(x))
        raise MessageError(f'{topic}: non-finite {what}[{i}] = {v[i]}')
    return np.asarray(v, dtype=float)


_U32 = struct.Struct('<I')
_D7 = struct.Struct('<7d')
_D6 = struct.Struct('<6d')


def _a4(p: int) -> int:
    return p + (-(p - 4)) % 4


def _a8(p: int) -> int:
    return p + (-(p - 4)) % 8


def _skip_string(buf: bytes, p: int) -> int:
    p = _a4(p)
    return p + 4 + _U32.unpack_from(buf, p)[0]


def _after_names(raw: bytes, p: int) -> int:
    """Offset after a sequence<string> that starts at p."""
    p = _a4(p)
    (n,) = _U32.unpack_from(raw, p)
    p += 4
    for _ in range(n):
        p = _skip_string(raw, p)
    return p


# Offsets of the double blocks of little-endian messages, from their strings and counts:
# lists of (offset, count). The per-message parsers below and the bulk bag reader share them.
def odometry_blocks(raw: bytes) -> list[tuple[int, int]]:
    p = _a8(_skip_string(raw, _skip_string(raw, 12)))  # header.frame_id, child_frame_id
    return [(p, 7), (p + 56 + 288, 6)]  # pose (position, orientation); twist after the covariance


def imu_blocks(raw: bytes) -> list[tuple[int, int]]:
    p = _a8(_skip_string(raw, 12))  # header.frame_id
    return [(p, 4), (p + 32 + 72, 3)]  # orientation; angular_velocity after the orientation's covariance


def wrench_blocks(raw: bytes) -> list[tuple[int, int]]:
    return [(_a8(_skip_string(raw, 12)), 6)]


def reference_blocks(raw: bytes) -> list[tuple[int, int]]:
    """transform (7), velocity (6), acceleration (6) of a one-point MultiDOFJointTrajectory;
    raises MessageError when the point or one of its sequences is not of length one."""
    p = _a4(_after_names(raw, _skip_string(raw, 12)))
    if struct.unpack_from('<II', raw, p) != (1, 1):
        raise MessageError('expected one point with one transform')
    tr = _a8(p + 8)
    p = _a4(tr + 56)
    if _U32.unpack_from(raw, p)[0] != 1:
        raise MessageError('expected one velocity')
    vel = _a8(p + 4)
    p = _a4(vel + 48)
    if _U32.unpack_from(raw, p)[0] != 1:
        raise MessageError('expected one acceleration')
    return [(tr, 7), (vel, 6), (_a8(p + 4), 6)]


def effort_blocks(raw: bytes) -> list[tuple[int, int]]:
    """effort of a JointState (after names, position, velocity)."""
    p = _after_names(raw, _skip_string(raw, 12))
    for _ in range(2):  # position, velocity
        p = _a4(p)
        (n,) = _U32.unpack_from(raw, p)
        p = (_a8(p + 4) + 8 * n) if n else p + 4
    p = _a4(p)
    (m,) = _U32.unpack_from(raw, p)
    return [(_a8(p + 4), m)]


def float64_multiarray_blocks(raw: bytes) -> list[tuple[int, int]]:
    """data of a std_msgs/Float64MultiArray (after the layout's dims and data_offset)."""
    r = CdrReader(raw)
    for _ in range(r.u32()):  # layout.dim: label, size, stride
        r.string()
        r.u32()
        r.u32()
    r.u32()  # data_offset
    n = r.u32()
    if n:
        r.align(8)
    return [(r.pos, n)]


def _little(raw: bytes) -> bool:
    return len(raw) >= 16 and raw[1] == 1


def odometry(raw: bytes, topic: str = '/uwv/odom') -> tuple[int, np.ndarray, np.ndarray]:
    """(stamp ns, eta, nu) of a serialised nav_msgs/Odometry (little-endian CDR)."""
    if not _little(raw):
        return _odometry_slow(raw, topic)
    try:
        sec, nsec = _STAMP.unpack_from(raw, 4)
        (p_pose, _), (p_tw, _) = odometry_blocks(raw)
        pose = _D7.unpack_from(raw, p_pose)
        tw = _D6.unpack_from(raw, p_tw)
    except struct.error:
        raise MessageError(f'{topic}: truncated message') from None
    return _odometry_values(sec * 1_000_000_000 + nsec, pose, tw, topic)


def _odometry_slow(raw: bytes, topic: str):
    try:
        r = CdrReader(raw)
        ns = r.header()
        r.string()  # child_frame_id
        pose = r.doubles(7)
        r.doubles(36)
        tw = r.doubles(6)
    except struct.error:
        raise MessageError(f'{topic}: truncated message') from None
    return _odometry_values(ns, pose, tw, topic)


def _odometry_values(ns: int, pose, tw, topic: str):
    _finite(pose, topic, 'pose')
    q = pose[3:7]
    norm = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) ** 0.5
    if abs(norm - 1.0) > 1e-6:
        raise MessageError(f'{topic}: orientation quaternion is not unit (|q| = {norm:.6g})')
    eta = np.empty(6)
    eta[:3] = pose[:3]
    eta[3:] = quaternion_to_euler(*q)
    return ns, eta, _finite(tw, topic, 'twist')


def wrench_stamped(raw: bytes, topic: str) -> tuple[int, np.ndarray]:
    """(stamp ns, [force, torque]) of a serialised geometry_msgs/WrenchStamped."""
    if _little(raw):
        try:
            sec, nsec = _STAMP.unpack_from(raw, 4)
            w = _D6.unpack_from(raw, wrench_blocks(raw)[0][0])
        except struct.error:
            raise MessageError(f'{topic}: truncated message') from None
        return sec * 1_000_000_000 + nsec, _finite(w, topic, 'wrench')
    try:
        r = CdrReader(raw)
        ns = r.header()
        w = r.doubles(6)
    except struct.error:
        raise MessageError(f'{topic}: truncated message') from None
    return ns, _finite(w, topic, 'wrench')


def joint_efforts(raw: bytes, n: int, topic: str) -> tuple[int, np.ndarray]:
    """(stamp ns, effort) of a JointState that must have ``n`` efforts."""
    ns, effort = joint_efforts_any(raw, topic)
    if effort.size != n:
        raise MessageError(f'{topic}: expected {n} efforts, got {effort.size}')
    return ns, effort


def reference(raw: bytes, topic: str = '/uwv/reference'):
    """(stamp ns, eta_d, eta_d_dot, eta_d_ddot) of a one-point MultiDOFJointTrajectory."""
    if not _little(raw):
        raise MessageError(f'{topic}: expected a little-endian CDR message')
    try:
        sec, nsec = _STAMP.unpack_from(raw, 4)
        (p_tr, _), (p_v, _), (p_a, _) = reference_blocks(raw)
        tr = _D7.unpack_from(raw, p_tr)
        vel = _D6.unpack_from(raw, p_v)
        acc = _D6.unpack_from(raw, p_a)
    except MessageError as exc:
        raise MessageError(f'{topic}: {exc}') from None
    except struct.error:
        raise MessageError(f'{topic}: truncated message') from None
    _finite(tr, topic, 'transform')
    eta_d = np.empty(6)
    eta_d[:3] = tr[:3]
    eta_d[3:] = quaternion_to_euler(*tr[3:7])
    return sec * 1_000_000_000 + nsec, eta_d, _finite(vel, topic, 'velocities'), _finite(acc, topic, 'accelerations')


def fluid_pressure(raw: bytes, topic: str = '/uwv/sensors/depth') -> tuple[int, float]:
    """(stamp ns, fluid_pressure [Pa]) of a serialised sensor_msgs/FluidPressure."""
    try:
        r = CdrReader(raw)
        ns = r.header()
        p, _variance = r.doubles(2)
    except struct.error:
        raise MessageError(f'{topic}: truncated message') from None
    return ns, float(_finite((p,), topic, 'fluid_pressure')[0])


def header_frame_id(raw: bytes, topic: str) -> str:
    """header.frame_id of a serialised message that begins with a std_msgs/Header."""
    try:
        r = CdrReader(raw)
        r.stamp_ns()
        n = r.u32()
    except struct.error:
        raise MessageError(f'{topic}: truncated message') from None
    if n < 1 or r.pos + n > len(raw):
        raise MessageError(f'{topic}: truncated message')
    try:
        return raw[r.pos:r.pos + n - 1].decode()
    except UnicodeDecodeError:
        raise MessageError(f'{topic}: header.frame_id is not UTF-8') from None


HEADER_FRAME_AT = 4 + 8  # the byte where a Header's frame_id begins: after the encapsulation and the stamp


def frame_prefix(frame: str) -> bytes:
    """The bytes a little-endian message whose header names ``frame`` has at HEADER_FRAME_AT:
    the string's length (with its NUL) and the string; what :func:`header_frame_id` decodes."""
    b = frame.encode()
    return struct.pack('<I', len(b) + 1) + b + b'\0'


def imu(raw: bytes, topic: str = '/uwv/sensors/imu') -> tuple[int, np.ndarray, np.ndarray]:
    """(stamp ns, orientation (x, y, z, w), angular_velocity) of a serialised sensor_msgs/Imu."""
    try:
        r = CdrReader(raw)
        ns = r.header()
        q = r.doubles(4)
        r.doubles(9)
        w = r.doubles(3)
    except struct.error:
        raise MessageError(f'{topic}: truncated message') from None
    q = _finite(q, topic, 'orientation')
    norm = float(np.sqrt(np.sum(q * q)))
    if abs(norm - 1.0) > 1e-6:
        raise MessageError(f'{topic}: orientation quaternion is not unit (|q| = {norm:.6g})')
    return ns, q, _finite(w, topic, 'angular_velocity')


# ---------------------------------------------------------------------------------------
# Writing: the nodes publish the serialised bytes (rclpy's publish accepts them), which
# skips rclpy's Python-to-C message conversion. Each message type with its constant strings
# is laid out once (:class:`_Writer` records where the stamp and the double blocks go) and
# then filled with struct.pack_into. Padding bytes are zero.
# ---------------------------------------------------------------------------------------

_HDR = b'\x00\x01\x00\x00'  # CDR little-endian encapsulation


class _Writer:
    """Builds a layout: the bytes, the stamp offsets and the (offset, count) of double blocks."""

    def __init__(self) -> None:
        self.buf = bytearray(_HDR)
        self.stamps: list[int] = []
        self.blocks: list[tuple[int, int]] = []

    def align(self, a: int) -> None:
        r = (len(self.buf) - 4) % a
        if r:
            self.buf += b'\x00' * (a - r)

    def u32(self, v: int) -> None:
        self.align(4)
        self.buf += struct.pack('<I', v)

    def stamp(self) -> None:
        self.align(4)
        self.stamps.append(len(self.buf))
        self.buf += b'\x00' * 8

    def string(self, s: str) -> None:
        b = s.encode() + b'\x00'
        self.u32(len(b))
        self.buf += b

    def doubles(self, n: int) -> None:
        if n:
            self.align(8)
            self.blocks.append((len(self.buf), n))
            self.buf += b'\x00' * (8 * n)

    def seq_doubles(self, n: int) -> None:
        self.u32(n)
        self.doubles(n)


class _Layout:
    __slots__ = ('template', 'stamps', 'blocks')

    def __init__(self, w: _Writer) -> None:
        self.template = bytes(w.buf)
        self.stamps = list(w.stamps)
        self.blocks = [(off, struct.Struct(f'<{n}d')) for off, n in w.blocks]

    def fill(self, ns: int, *blocks) -> bytes:
        buf = bytearray(self.template)
        _STAMP.pack_into(buf, self.stamps[0], ns // 1_000_000_000, ns % 1_000_000_000)
        for (off, st), values in zip(self.blocks, blocks):
            if values:  # an empty tuple leaves the block at zero (covariances)
                st.pack_into(buf, off, *values)
        return bytes(buf)


_STAMP = struct.Struct('<iI')


@cache
def _odometry_layout(frame: str, child: str) -> _Layout:
    w = _Writer()
    w.stamp()
    w.string(frame)
    w.string(child)
    w.doubles(7)  # pose: position, orientation
    w.doubles(36)  # pose covariance (zeros)
    w.doubles(6)  # twist
    w.doubles(36)  # twist covariance (zeros)
    return _Layout(w)


@cache
def _wrench_layout(frame: str) -> _Layout:
    w = _Writer()
    w.stamp()
    w.string(frame)
    w.doubles(6)
    return _Layout(w)


@cache
def _joint_layout(frame: str, names: tuple[str, ...]) -> _Layout:
    w = _Writer()
    w.stamp()
    w.string(frame)
    w.u32(len(names))
    for n in names:
        w.string(n)
    w.seq_doubles(0)  # position
    w.seq_doubles(0)  # velocity
    w.seq_doubles(len(names))  # effort
    return _Layout(w)


@cache
def _reference_layout(frame: str, joint: str) -> _Layout:
    w = _Writer()
    w.stamp()
    w.string(frame)
    w.u32(1)
    w.string(joint)
    w.u32(1)  # points
    w.u32(1)  # transforms
    w.doubles(7)
    w.u32(1)  # velocities
    w.doubles(6)
    w.u32(1)  # accelerations
    w.doubles(6)
    w.stamp()  # time_from_start (zero)
    return _Layout(w)


@cache
def _fluid_pressure_layout(frame: str) -> _Layout:
    w = _Writer()
    w.stamp()
    w.string(frame)
    w.doubles(2)  # fluid_pressure, variance
    return _Layout(w)


@cache
def _imu_layout(frame: str) -> _Layout:
    w = _Writer()
    w.stamp()
    w.string(frame)
    w.doubles(4 + 9 + 3 + 9 + 3 + 9)  # orientation, cov, angular velocity, cov, linear acc., cov
    return _Layout(w)


@cache
def _gains_layout(labels: tuple[tuple[str, int, int], ...], n: int) -> tuple[bytes, int, struct.Struct]:
    w = _Writer()
    w.u32(len(labels))
    for label, size, stride in labels:
        w.string(label)
        w.u32(size)
        w.u32(stride)
    w.u32(0)  # data_offset
    w.seq_doubles(n)
    off, count = w.blocks[0]
    return bytes(w.buf), off, struct.Struct(f'<{count}d')


def _floats(v) -> tuple:
    return tuple(map(float, v))


def write_odometry(ns: int, eta, nu, frame: str = 'world_ned', child: str = 'base_link_frd') -> bytes:
    """Serialised nav_msgs/Odometry: pose (eta as position + zyx quaternion), twist nu."""
    q = euler_to_quaternion(float(eta[3]), float(eta[4]), float(eta[5]))
    pose = (float(eta[0]), float(eta[1]), float(eta[2]), *q)
    return _odometry_layout(frame, child).fill(ns, pose, (), _floats(nu))


def write_wrench(ns: int, values, frame: str) -> bytes:
    return _wrench_layout(frame).fill(ns, _floats(values))


def write_joint_efforts(ns: int, names, efforts, frame: str = 'base_link_frd') -> bytes:
    layout = _joint_layout(frame, tuple(names))
    return layout.fill(ns, _floats(efforts))


def write_fluid_pressure(ns: int, pressure: float, variance: float, frame: str = 'depth_sensor') -> bytes:
    """Serialised sensor_msgs/FluidPressure [Pa, Pa^2]."""
    return _fluid_pressure_layout(frame).fill(ns, (float(pressure), float(variance)))


def imu_values(quaternion, angular_velocity, orientation_variance: float, rate_variance: float) -> tuple:
    """The 37 doubles of a sensor_msgs/Imu after its header: no linear acceleration is given,
    so its covariance[0] is -1 (REP 145 / the message's own comment)."""
    ocov = (orientation_variance, 0.0, 0.0, 0.0, orientation_variance, 0.0, 0.0, 0.0, orientation_variance)
    wcov = (rate_variance, 0.0, 0.0, 0.0, rate_variance, 0.0, 0.0, 0.0, rate_variance)
    acov = (-1.0,) + (0.0,) * 8
    return (*_floats(quaternion), *ocov, *_floats(angular_velocity), *wcov, 0.0, 0.0, 0.0, *acov)


def write_imu(ns: int, quaternion, angular_velocity, orientation_variance: float, rate_variance: float,
              frame: str = 'base_link_frd') -> bytes:
    """Serialised sensor_msgs/Imu: orientation (x, y, z, w), body rates, covariances."""
    return _imu_layout(frame).fill(ns, imu_values(quaternion, angular_velocity, orientation_variance,
                                                  rate_variance))


def imu_all(raw: bytes, topic: str) -> tuple[int, str, tuple]:
    """(stamp ns, header.frame_id, the 37 doubles in their order: orientation (x, y, z, w), its
    covariance, angular velocity, its covariance, linear acceleration, its covariance) of a
    serialised sensor_msgs/Imu, as they are (uwv-imu-rep103 converts and passes them on; the
    estimator's :func:`imu` checks what it takes)."""
    try:
        r = CdrReader(raw)
        ns = r.stamp_ns()
        frame = r.string()
        values = r.doubles(37)
    except struct.error:
        raise MessageError(f'{topic}: truncated message') from None
    except UnicodeDecodeError:
        raise MessageError(f'{topic}: header.frame_id is not UTF-8') from None
    return ns, frame, values


def write_imu_all(ns: int, values, frame: str) -> bytes:
    """Serialised sensor_msgs/Imu of the 37 doubles of :func:`imu_all`."""
    return _imu_layout(frame).fill(ns, tuple(values))


def write_clock(ns: int) -> bytes:
    return _HDR + _STAMP.pack(ns // 1_000_000_000, ns % 1_000_000_000)


def write_reference(ns: int, eta_d, deta_d, ddeta_d, frame: str = 'world_ned', joint: str = 'base_link_frd') -> bytes:
    """Serialised one-point trajectory_msgs/MultiDOFJointTrajectory (see conversions.reference)."""
    q = euler_to_quaternion(float(eta_d[3]), float(eta_d[4]), float(eta_d[5]))
    tr = (float(eta_d[0]), float(eta_d[1]), float(eta_d[2]), *q)
    return _reference_layout(frame, joint).fill(ns, tr, _floats(deta_d), _floats(ddeta_d))


def write_gains(values, labels=(('k1_k2', 2, 12), ('dof', 6, 6))) -> bytes:
    """Serialised std_msgs/Float64MultiArray with the given layout dims."""
    values = _floats(values)
    template, off, st = _gains_layout(tuple(labels), len(values))
    buf = bytearray(template)
    st.pack_into(buf, off, *values)
    return bytes(buf)


def joint_efforts_any(raw: bytes, topic: str) -> tuple[int, np.ndarray]:
    """(stamp ns, effort) of a JointState with any number of joints."""
    try:
        if _little(raw):
            sec, nsec = _STAMP.unpack_from(raw, 4)
            ((p, m),) = effort_blocks(raw)
            ns = sec * 1_000_000_000 + nsec
            effort = struct.unpack_from(f'<{m}d', raw, p) if m else ()
        else:
            r = CdrReader(raw)
            ns = r.header()
            for _ in range(r.u32()):
                r.string()
            for _ in range(2):
                r.doubles(r.u32())
            effort = r.doubles(r.u32())
    except struct.error:
        raise MessageError(f'{topic}: truncated message') from None
    return ns, _finite(effort, topic, 'effort')


def joint_names(raw: bytes, topic: str) -> tuple[str, ...]:
    """The names of a JointState."""
    try:
        r = CdrReader(raw)
        r.header()
        return tuple(r.string() for _ in range(r.u32()))
    except (struct.error, UnicodeDecodeError):
        raise MessageError(f'{topic}: truncated message') from None


def parameter_event_changes(raw: bytes) -> bool:
    """Whether an rcl_interfaces/ParameterEvent changes or deletes parameters (a set at run
    time), not only declares new ones (every node's start: one event per declaration)."""
    try:
        r = CdrReader(raw)
        r.header()  # stamp, node
        if r.u32():  # new_parameters: a declaration (a set never declares)
            return False
        return r.u32() > 0 or r.u32() > 0  # changed_parameters, deleted_parameters
    except (struct.error, UnicodeDecodeError):
        raise MessageError('/parameter_events: truncated message') from None


def float64_multiarray(raw: bytes, topic: str) -> np.ndarray:
    """data of a std_msgs/Float64MultiArray."""
    try:
        ((p, n),) = float64_multiarray_blocks(raw)
        data = struct.unpack_from(f'{"<" if raw[1] == 1 else ">"}{n}d', raw, p)
    except struct.error:
        raise MessageError(f'{topic}: truncated message') from None
    return _finite(data, topic, 'data')


def clock_ns(raw: bytes) -> int:
    """The stamp of a serialised rosgraph_msgs/Clock."""
    return CdrReader(raw).stamp_ns()
