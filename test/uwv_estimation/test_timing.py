"""The sensors' rates against the stated ones (uwv_estimation.timing.RateCheck)."""

from __future__ import annotations

import numpy as np
import pytest

from uwv_estimation.timing import DelayCheck, RateCheck


def _feed(check: RateCheck, stamps):
    """(the index of the reading that was judged, its result), or (None, None)."""
    for i, ns in enumerate(stamps):
        out = check.add(int(ns))
        if out is not None:
            return i, out
    return None, None


def test_the_stated_rate_with_jitter_and_lost_readings_passes(rng):
    """100 Hz with 1 ms of jitter on the stamps and 5 % of the readings lost: nothing said, and
    the measured rate within 1 % of 100 Hz."""
    k = np.arange(300)
    k = k[rng.random(k.size) > 0.05]
    stamps = np.sort(k * 10e6 + rng.normal(0.0, 1e6, k.size) + 3e9)
    check = RateCheck('IMU', 100.0, 'sensors.imu.rate')
    assert _feed(check, stamps) == (None, None)
    assert check.measured == pytest.approx(100.0, rel=0.01)
    assert check.add(0) is None  # judged once: nothing after


def test_half_the_stated_rate_is_an_error_naming_the_parameter():
    check = RateCheck('IMU', 100.0, 'sensors.imu.rate')
    i, (level, msg) = _feed(check, np.arange(200) * 20e6)
    assert i == RateCheck.READINGS - 1 and level == 'error'
    assert msg.startswith('sensors.imu.rate: 100 Hz stated, the IMU readings come at 50 Hz'), msg


def test_a_slow_sensor_is_judged_after_two_seconds():
    """A depth sensor at 10 Hz, stated 50 Hz: judged at its 21st reading (2 s), not its 100th (10 s)."""
    check = RateCheck('depth sensor', 50.0, 'sensors.depth.rate')
    i, (level, msg) = _feed(check, np.arange(200) * 100e6)
    assert i == 20 and level == 'error' and 'come at 10 Hz' in msg


@pytest.mark.parametrize('factor,expected', [(0.8, None), (1.2, None), (0.7, 'error'), (2.0, 'note')])
def test_the_band(factor, expected):
    """Within 0.75-1.25 times the stated rate nothing is said; slower is an error, faster a note."""
    check = RateCheck('IMU', 100.0, 'sensors.imu.rate')
    _, out = _feed(check, np.arange(200) * (10e6 / factor))
    assert (out[0] if out else None) == expected


def test_the_delay_is_noted_once_when_far_over_the_stated_one(rng):
    """Readings 10 ms +- 1 ms after their sample time (stated 10 ms): nothing. 1 s after (a
    clock behind): a note naming the parameter and the age. 0.99 s before (a clock ahead): the
    note says the drivers' clock is ahead. Once: nothing after the first 100."""
    stamps = np.arange(200) * 10_000_000
    for offset, expected in ((0.0, None), (1.0, 'arrive 1.01 s after'), (-1.0, 'ahead of this computer')):
        check = DelayCheck('IMU', 0.01, 'sensors.imu.delay', 0.01)
        notes = [check.add(int(s), int(s + 10e6 + offset * 1e9 + rng.normal(0.0, 1e6))) for s in stamps]
        said = [n for n in notes if n is not None]
        if expected is None:
            assert said == [] and check.measured == pytest.approx(0.01, abs=5e-4)
        else:
            assert len(said) == 1 and said[0].startswith('sensors.imu.delay: 0.01 s stated') and expected in said[0]
        assert notes[DelayCheck.READINGS:] == [None] * (len(stamps) - DelayCheck.READINGS)


def test_a_delay_within_the_margin_passes():
    """Stated 10 ms, control period 10 ms: up to 10 + max(20, 10) = 30 ms is not noted."""
    for age, noted in ((0.029, False), (0.031, True), (-0.009, False), (-0.011, True)):
        check = DelayCheck('IMU', 0.01, 'sensors.imu.delay', 0.01)
        said = [n for n in (check.add(k, k + int(age * 1e9)) for k in range(100)) if n]
        assert bool(said) == noted, age
