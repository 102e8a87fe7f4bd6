"""check_drivers' measure of the pressure readings' white noise (uwv_bringup.check_drivers)."""

from __future__ import annotations

import numpy as np
import pytest

from uwv_bringup.check_drivers import reading_noise


@pytest.mark.parametrize('sigma', [0.00016, 0.002, 0.02])
def test_the_noise_of_readings_on_a_vehicle_lowered_by_hand_with_a_glitch(rng, sigma):
    """500 readings at 50 Hz of a vehicle lowered at 0.2 m/s (hand speed), white noise sigma and
    one reading 3 m off: the measure is sigma within 15 % (its spread over 500 readings is about
    4.5 %; the ramp adds 4 mm a reading, which a plain standard deviation over a second, 2.9 cm
    here, or the first differences would count)."""
    t = np.arange(500) / 50.0
    z = 0.1 + 0.2 * t + rng.normal(0.0, sigma, t.size)
    z[250] += 3.0
    assert reading_noise(z.tolist()) == pytest.approx(sigma, rel=0.15)
    assert reading_noise(z[:19].tolist()) is None


def test_the_measures_spread_over_190_readings_is_seven_percent(rng):
    """What the check_drivers test's tolerance rests on: over 2000 sets of 190 readings of white
    noise the measure's standard deviation is 7 % of sigma (within 6-8.5 %), its mean within 3 %."""
    got = np.array([reading_noise(list(rng.normal(0.0, 1.0, 190))) for _ in range(2000)])
    assert 0.06 < got.std() < 0.085 and abs(got.mean() - 1.0) < 0.03
