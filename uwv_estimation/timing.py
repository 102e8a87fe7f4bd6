"""Whether a sensor's readings come at the rate ``params/sensors.yaml`` states.

On a vehicle the drivers' rates are what they are, and the params file says what the
estimator is to expect: the IMU reading is the control tick (a slower IMU makes a slower loop,
each step of the observer and the laws then integrating over the longer interval), and the
realtime ``sensor_timeout`` is checked against ``1/rate + delay``. A rate stated wrongly gives
no error of its own: a loop at half its rate, or odometry that stops between two depth
readings and resumes at the next.

``RateCheck`` takes the sample stamps of the first ``READINGS`` readings of one sensor (100:
1 s of the IMU, 2 s of the depth sensor), or of its first ``SPAN_NS`` (2 s) if that comes
first (a sensor slower than stated is judged as soon), and compares the median interval
between consecutive stamps with 1/rate. The median, so that a driver's hiccup or a lost reading does not count.
Slower than ``SLOW`` (0.75) times the stated rate is an error (the params file is wrong, or the
sensor is not configured as it says); faster than ``FAST`` (1.25) times it is only a note,
since a rate above one reading per control period cannot be stated (the readings in one
period are taken together) and a faster sensor loses nothing.
"""

from __future__ import annotations

import statistics

__all__ = ['RateCheck', 'DelayCheck', 'sensor_checks']


class RateCheck:
    """``add(stamp_ns)`` per reading: None until ``READINGS`` have come, then once
    ``(level, message)`` (level 'error' or 'note') if the rate is off, or nothing; after that,
    None for ever."""

    READINGS = 100
    SPAN_NS = 2_000_000_000
    MIN_READINGS = 5
    SLOW = 0.75
    FAST = 1.25

    def __init__(self, name: str, rate: float, where: str) -> None:
        self.name = name  # 'IMU', 'depth sensor'
        self.rate = rate  # [Hz] stated
        self.where = where  # the parameter, e.g. 'sensors.imu.rate'
        self.stamps: list[int] | None = []
        self.measured: float | None = None  # [Hz] once judged

    def add(self, stamp_ns: int) -> tuple[str, str] | None:
        stamps = self.stamps
        if stamps is None:
            return None
        stamps.append(stamp_ns)
        if len(stamps) < self.READINGS and not (len(stamps) >= self.MIN_READINGS
                                                and max(stamps) - min(stamps) >= self.SPAN_NS):
            return None
        self.stamps = None
        ordered = sorted(set(stamps))
        intervals = [b - a for a, b in zip(ordered, ordered[1:])]
        if not intervals:
            return None
        interval = statistics.median(intervals) * 1e-9
        self.measured = measured = 1.0 / interval
        what = (f'{self.where}: {self.rate:g} Hz stated, the {self.name} readings come at {measured:.3g} Hz (the '
                f'median interval of the first {len(stamps)} sample stamps: {interval * 1e3:.3g} ms)')
        if measured < self.SLOW * self.rate:
            return 'error', (f'{what}: state the rate the sensor gives in a params file (--params), or set the '
                             'driver to the stated rate')
        if measured > self.FAST * self.rate:
            return 'note', f'{what}: the readings within one control period are taken together'
        return None


class DelayCheck:
    """Realtime: how long after their sample time a sensor's readings arrive, against
    ``sensors.*.delay``. The estimator brings each reading forward over its age at the step it
    names, which the stated delay sets, so a reading that arrives much later than stated is
    older than the estimator takes it to be. ``add(stamp_ns, now_ns)`` per reading (``now_ns``
    the node's clock at its arrival): None until ``READINGS`` have come, then once a note if
    the median of (arrival - sample time) is more than ``max(2 control periods, the stated
    delay)`` over the stated one (a transport delay not stated, or the drivers' clock behind
    this computer's), or more than a control period before the sample time (their clock ahead).
    A note, not an error: the loop runs, on older readings."""

    READINGS = 100

    def __init__(self, name: str, delay: float, where: str, control_period: float) -> None:
        self.name = name
        self.delay = delay  # [s] stated
        self.where = where  # 'sensors.imu.delay'
        self.period = control_period
        self.ages: list[int] | None = []
        self.measured: float | None = None  # [s] the median age at arrival, once judged

    def add(self, stamp_ns: int, now_ns: int) -> str | None:
        ages = self.ages
        if ages is None:
            return None
        ages.append(now_ns - stamp_ns)
        if len(ages) < self.READINGS:
            return None
        self.ages = None
        self.measured = age = statistics.median(ages) * 1e-9
        what = (f'{self.where}: {self.delay:g} s stated, the {self.name} readings arrive {age:.3g} s after their '
                f'sample time (the median of the first {len(ages)})')
        if age > self.delay + max(2.0 * self.period, self.delay):
            return (f'{what}: the estimator brings them forward over the stated delay only; state the delay of '
                    "the drivers' link, or synchronise the drivers' clock with this computer's (chrony, PTP)")
        if age < -self.period:
            return (f"{what}: before they were sampled, so the drivers' clock is ahead of this computer's; "
                    'synchronise them (chrony, PTP)')
        return None


def sensor_checks(sensors, control_period: float) -> dict[str, tuple[RateCheck, DelayCheck]]:
    """{'imu' | 'depth': (its RateCheck, its DelayCheck)} for a ``SensorSpecs``: the estimator's
    and ``scripts/check_drivers.sh``'s."""
    out = {}
    for name, label in (('imu', 'IMU'), ('depth', 'depth sensor')):
        spec = getattr(sensors, name)
        out[name] = (RateCheck(label, spec.rate, f'sensors.{name}.rate'),
                     DelayCheck(label, spec.delay, f'sensors.{name}.delay', control_period))
    return out
