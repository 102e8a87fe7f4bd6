"""The sensors' rates against the stated ones (uwv_estimation.timing.RateCheck)."""

from __future__ import annotations

import numpy as np
import pytest

from uwv_estimation.timing import RateCheck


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
