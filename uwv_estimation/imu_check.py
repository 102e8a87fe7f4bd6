"""Whether an IMU's rates and its orientation tell the same turn.

A ``sensor_msgs/Imu`` carries two views of one motion: the orientation (an AHRS's fusion) and
the gyro's body rates. The estimator takes the heading from the first and the yaw rate from the
second, and the control laws use both. A driver that gives the rates in deg/s, or of the other
sign convention (REP 103's FLU rates beside a NED orientation, or an ENU orientation beside FRD
rates), passes every check of a single reading (frame name, finite values, a unit quaternion);
the yaw loop then gets a damping term 57 times too strong, or of the wrong sign, and no error.
Over a turn the two views can be compared: the heading's change should equal the integral of
the zyx Euler rate (Fossen Eq. 2.29)

    psi_dot = (sin(phi) q + cos(phi) r) / cos(theta).

``ImuRateCheck`` integrates both from an anchor reading, and once either has turned ``TURN``
(20 deg) it judges the ratio k = (integral of psi_dot) / (change of psi): 1 for a consistent
IMU, 57.3 for rates in deg/s, -1 for opposite conventions, near 0 for a z rate that reads
nothing. Outside ``BAND`` (0.5-2) it says why; the anchor then moves to the newest reading
and the check goes on. What keeps it from judging a consistent IMU wrong:

- a window is at most ``WINDOW_NS`` (5 s) long, so a gyro bias adds at most 5 s of it (1e-3
  rad/s, a poor MEMS gyro, gives 0.29 deg against the 20 deg turned: 1.4 %), and an AHRS's
  heading drift or magnetometer corrections as little;
- a gap in the readings of more than ``GAP_NS`` (0.5 s) or a pitch beyond ``PITCH_LIMIT``
  (60 deg: psi ill-conditioned) starts a new window;
- 20 deg is 400 times the simulated heading noise and 40 times the noisiest AHRS of
  docs/plant_realism.md (0.5 deg).

A vehicle that never turns 20 deg within 5 s is never judged (the check says nothing then).

``GyroBias`` measures what the ratio tolerates: a bias of the gyro's heading rate. The
difference y(t) = (integral of psi_dot) - (change of psi) grows as b t for a bias b, turning or
not, so b is the least-squares slope of y over every reading (pooled over the stretches that a
gap or a steep pitch cuts, as above), with its standard error from the residuals. White heading
noise averages out over the readings (0.5 deg over 10 s at 100 Hz: 0.005 deg/s). A boot
calibration leaves about 0.01 deg/s (docs/plant_realism.md, ``gyro_bias``, range +-0.06); the
simulated loop's yaw RMSE grows by half at 0.1 deg/s, and at 0.5 deg/s the adaptive laws lose
their yaw lead (docs/vehicle.md), so ``LIMIT`` is 0.1 deg/s.
"""

from __future__ import annotations

import math

__all__ = ['GyroBias', 'ImuRateCheck', 'tilt_problem']


def _wrap(a: float) -> float:
    return math.remainder(a, 2.0 * math.pi)


class ImuRateCheck:
    """``add(stamp_ns, phi, theta, psi, p, q, r)`` per reading, in stamp order: None, or why the
    rates and the orientation disagree (once per window judged outside ``BAND``)."""

    TURN = math.radians(20.0)  # [rad] judged once the heading or the integrated rate has turned this far
    WINDOW_NS = 5_000_000_000  # the longest window
    GAP_NS = 500_000_000  # a longer gap between readings starts a new window
    PITCH_LIMIT = math.radians(60.0)
    BAND = (0.5, 2.0)  # the ratio of a consistent IMU

    def __init__(self) -> None:
        self.last: tuple[int, float, float] | None = None  # stamp, psi, psi_dot of the newest reading
        self.anchor_ns = 0
        self.turned = 0.0  # the heading's change since the anchor (unwrapped)
        self.integral = 0.0  # the integral of psi_dot since the anchor
        self.judged = 0  # windows judged (within the band or not)
        self.ratio: float | None = None  # the ratio of the window judged last

    def _anchor(self, stamp_ns: int, psi: float, psi_dot: float) -> None:
        self.last = (stamp_ns, psi, psi_dot)
        self.anchor_ns = stamp_ns
        self.turned = self.integral = 0.0

    def add(self, stamp_ns: int, phi: float, theta: float, psi: float,
            p: float, q: float, r: float) -> str | None:
        del p  # (the heading's rate has no roll-rate term)
        if abs(theta) > self.PITCH_LIMIT:
            self.last = None
            return None
        psi_dot = (math.sin(phi) * q + math.cos(phi) * r) / math.cos(theta)  # Fossen Eq. 2.29
        last = self.last
        if last is None or stamp_ns - last[0] > self.GAP_NS or stamp_ns - self.anchor_ns > self.WINDOW_NS:
            self._anchor(stamp_ns, psi, psi_dot)
            return None
        if stamp_ns <= last[0]:  # a reading older than the newest one: not in this window
            return None
        self.turned += _wrap(psi - last[1])
        self.integral += 0.5 * (psi_dot + last[2]) * (stamp_ns - last[0]) * 1e-9  # trapezoid
        self.last = (stamp_ns, psi, psi_dot)
        if max(abs(self.turned), abs(self.integral)) < self.TURN:
            return None
        turned, integral, span = self.turned, self.integral, (stamp_ns - self.anchor_ns) * 1e-9
        self._anchor(stamp_ns, psi, psi_dot)
        self.judged += 1
        k = integral / turned if turned != 0.0 else math.copysign(math.inf, integral)
        self.ratio = k
        if self.BAND[0] <= k <= self.BAND[1]:
            return None
        bias = f'a gyro bias of {math.degrees((integral - turned) / span):+.2f} deg/s (a gyro not calibrated)'
        if abs(k) >= 10.0:
            hint = f'angular_velocity in deg/s (sensor_msgs/Imu gives rad/s), or {bias}?'
        elif -self.BAND[1] <= k <= -self.BAND[0]:
            hint = ('the rates and the orientation of opposite conventions: FLU body rates (REP 103) beside '
                    'an orientation to NED, or an orientation to ENU beside FRD rates?')
        elif k > self.BAND[1]:
            hint = f'{bias}, or rates of another scale?'
        else:
            hint = 'a z rate that does not follow the heading: rates of other axes, or a gyro axis that reads nothing?'
        return (f"the IMU's rates and its orientation disagree: in {span:.2f} s the orientation turned "
                f'{math.degrees(turned):+.1f} deg in yaw, the rates integrate to {math.degrees(integral):+.1f} '
                f'deg (ratio {k:.3g}, expected 1): {hint} (docs/vehicle.md; estimator.check_imu_rates: '
                'false turns this check off)')


class GyroBias:
    """``add(stamp_ns, phi, theta, psi, p, q, r)`` per reading, in stamp order; ``estimate()``:
    (bias [rad/s], its standard error [rad/s], seconds of readings) or None before ``MIN_SPAN_S``
    of them. The bias is that of psi_dot (Fossen Eq. 2.29) against the orientation's heading."""

    LIMIT = math.radians(0.1)  # [rad/s] beyond a boot calibration (module docstring)
    MIN_SPAN_S = 1.0  # [s] of readings before an estimate (its standard error says how good)
    GAP_NS = ImuRateCheck.GAP_NS
    PITCH_LIMIT = ImuRateCheck.PITCH_LIMIT

    def __init__(self) -> None:
        self._last: tuple[int, float, float] | None = None  # stamp, psi, psi_dot of the newest reading
        self._seg: list[float] | None = None  # the stretch now: [t0_ns, y, n, St, Sy, Stt, Sty, Syy]
        self._done = [0.0, 0.0, 0.0, 0.0]  # the stretches ended: n - 2 per stretch, Sxx, Sxy, Syy (centred)
        self.span_s = 0.0

    @staticmethod
    def _centred(seg: list[float] | None) -> tuple[float, float, float, float]:
        """A stretch's degrees of freedom (n - 2) and centred sums Sxx, Sxy, Syy; zeros for a
        stretch of fewer than 3 readings (no line through it)."""
        if seg is None or seg[2] < 3:
            return 0.0, 0.0, 0.0, 0.0
        n, st, sy, stt, sty, syy = seg[2:]
        return n - 2, stt - st * st / n, sty - st * sy / n, syy - sy * sy / n

    def _close(self) -> None:
        self._done = [a + b for a, b in zip(self._done, self._centred(self._seg))]
        self._seg = None

    def add(self, stamp_ns: int, phi: float, theta: float, psi: float, p: float, q: float, r: float) -> None:
        del p
        if abs(theta) > self.PITCH_LIMIT:
            self._close()
            self._last = None
            return
        psi_dot = (math.sin(phi) * q + math.cos(phi) * r) / math.cos(theta)  # Fossen Eq. 2.29
        last = self._last
        if last is not None and stamp_ns <= last[0]:
            return  # a reading older than the newest one
        if last is None or stamp_ns - last[0] > self.GAP_NS:
            self._close()
            self._seg = [float(stamp_ns), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
            y = 0.0
        else:
            dt = (stamp_ns - last[0]) * 1e-9
            y = self._seg[1] + 0.5 * (psi_dot + last[2]) * dt - _wrap(psi - last[1])  # trapezoid
            self.span_s += dt
        self._last = (stamp_ns, psi, psi_dot)
        seg = self._seg
        t = (stamp_ns - seg[0]) * 1e-9
        seg[1] = y
        seg[2] += 1.0
        seg[3] += t
        seg[4] += y
        seg[5] += t * t
        seg[6] += t * y
        seg[7] += y * y

    def estimate(self) -> tuple[float, float, float] | None:
        dof, sxx, sxy, syy = (a + b for a, b in zip(self._done, self._centred(self._seg)))
        if self.span_s < self.MIN_SPAN_S or sxx <= 0.0 or dof < 1:
            return None
        b = sxy / sxx
        residual = max(syy - b * sxy, 0.0)  # the sum of squared residuals about the pooled line
        return b, math.sqrt(residual / dof / sxx), self.span_s

    def problem(self) -> str | None:
        """Why the bias is too large (beyond ``LIMIT`` by more than twice its standard error), or
        None (within, or not measured yet)."""
        est = self.estimate()
        if est is None or abs(est[0]) - 2.0 * est[1] <= self.LIMIT:
            return None
        b, span = math.degrees(est[0]), est[2]
        return (f'a gyro bias of {b:+.2f} deg/s about the heading: in {span:.1f} s the rates integrate to '
                f'{b * span:+.1f} deg more than the orientation turned (a boot calibration leaves about 0.01 '
                f'deg/s; {math.degrees(self.LIMIT):g} taken): calibrate the gyro, the vehicle still while the '
                "AHRS starts, or turn on the AHRS's own bias estimate; or, if the heading moves with no turn, "
                "it is the AHRS's heading (its magnetometer near steel?) (docs/vehicle.md)")


def tilt_problem(phi: float, theta: float, limit: float) -> str | None:
    """Why a roll or pitch beyond ``limit`` [rad] (``estimator.tilt_limit``) is no ROV's, or None.

    An ROV floats upright: its centre of buoyancy above its centre of gravity (3 cm on Leonard,
    params/vehicle.yaml) rights it in roll and pitch, and the paper's laws control depth and yaw
    on that. A reading of the vehicle rolled 180 deg is an IMU mounted upside down, and one of
    about 90 deg an IMU mounted on its side, with ``sensors.imu.mount_rpy`` not saying so. The
    ratio check cannot see it, since such an IMU's orientation and rates agree with each other;
    but the state would be of a vehicle upside down: the heave rate and the body's yaw rate of
    the other sign, the restoring terms of the model and the thrust's direction in depth turned.
    """
    if abs(phi) <= limit and abs(theta) <= limit:
        return None
    return (f'the IMU reads roll {math.degrees(phi):+.1f}, pitch {math.degrees(theta):+.1f} deg, beyond '
            f'estimator.tilt_limit ({math.degrees(limit):.3g} deg): an ROV floats upright; an IMU mounted upside '
            'down or on its side needs sensors.imu.mount_rpy (upside down: pi 0 0; docs/vehicle.md)')
