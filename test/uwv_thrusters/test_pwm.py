"""Thrust -> pulse width (uwv_thrusters.pwm) against Blue Robotics' T200 data, and the failsafe's
state machine of uwv-thruster-pwm (PwmBridge), without ROS."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uwv_dynamics.errors import ConfigError
from uwv_dynamics.paramfile import load_params_file
from uwv_thrusters.allocation import ThrusterConfig
from uwv_thrusters.nodes.pwm_node import PwmBridge
from uwv_thrusters.pwm import EscSpec, PwmMap

ROOT = Path(__file__).resolve().parents[2]
KGF = 9.80665
# T200 at 16 V, bollard thrust vs pulse width (../shared/reference/vehicle_params.md section 2.3)
TABLE_US = [1100, 1200, 1300, 1400, 1600, 1700, 1800, 1900]
TABLE_KGF = [-4.07, -2.71, -1.44, -0.48, 0.60, 1.82, 3.42, 5.25]


def _config(**esc):
    thrusters = ThrusterConfig.from_mapping(load_params_file(ROOT / 'params/vehicle.yaml')['thrusters'])
    doc = dict(load_params_file(ROOT / 'params/esc.yaml')['esc'], **esc)
    return EscSpec.from_mapping(doc), thrusters


def _map(**esc) -> PwmMap:
    return PwmMap(*_config(**esc))


def test_the_curve_is_the_t200_data_within_the_fits_error():
    """The shipped curve at the table's pulse widths gives the table's thrust within 0.04 kgf
    forward and 0.03 kgf reverse (the fit's stated error), and the full pulses the limits."""
    m = _map()
    for width, kgf in zip(TABLE_US, TABLE_KGF):
        got = m.thrust(np.full(6, width))[0] / KGF
        assert abs(got - kgf) <= (0.04 if width > 1500 else 0.03), (width, got, kgf)
    assert m.thrust(np.full(6, 1900)) == pytest.approx(m.force_max, abs=1e-12)
    assert m.thrust(np.full(6, 1100)) == pytest.approx(m.force_min, abs=1e-12)
    assert np.all(m.thrust(np.array([1472, 1500, 1528, 1510, 1490, 1500])) == 0.0)  # the dead band


def test_a_force_becomes_the_pulse_width_of_the_t200_data_within_4_us():
    m = _map()
    for width, kgf in zip(TABLE_US, TABLE_KGF):
        assert abs(int(m.pulses(np.full(6, kgf * KGF))[0]) - width) <= 4, (width, kgf)


def test_pulses_invert_the_curve_to_the_rounding_of_a_microsecond(rng):
    """Over 2000 random forces within the limits: the curve at the pulse is the force to the
    curve's slope times half a microsecond (the rounding), and the pulse is whole and within
    1100-1900, on the force's side of neutral, outside the dead band."""
    m = _map()
    for _ in range(2000):
        f = rng.uniform(m.force_min, m.force_max)
        f[np.abs(f) < 0.5] = 0.5  # (clear of the allocator's 0.05 N zero band)
        p = m.pulses(f)
        assert p.dtype == np.uint16 and np.all((p >= 1100) & (p <= 1900))
        assert np.all(np.sign(p.astype(int) - 1500) == np.sign(f))
        assert np.all(np.abs(p.astype(int) - 1500) >= 28)  # d = 0.07 of 400 us: just outside the band
        back = m.thrust(p)
        # N per us there: the steeper side (the curve is monotone, and flat beyond full thrust)
        slope = np.maximum(np.abs(m.thrust(p + 1) - back), np.abs(back - m.thrust(p - 1)))
        assert np.all(np.abs(back - f) <= 0.5 * slope + 1e-9), (f, p, back)


def test_zero_small_too_large_and_reversed_thrusters():
    """Below thrusters.dead_band: neutral; beyond the limits: the full pulse; a thruster whose
    positive force is its propeller's reverse: the pulse below neutral, on the reverse curve."""
    m = _map()
    assert m.pulses(np.array([0.0, 0.04, -0.04, 80.0, -80.0, 0.0])).tolist() == [1500, 1500, 1500, 1900, 1100, 1500]
    flipped = _map(positive_force=['forward'] * 5 + ['reverse'])
    f = np.array([10.0, -10.0, 5.0, 20.0, -3.0, 10.0])
    p, q = m.pulses(f), flipped.pulses(f)
    assert p[:5].tolist() == q[:5].tolist()
    assert q[5] < 1500 and p[5] > 1500  # the same force, the other way of the propeller
    assert flipped.thrust(q)[5] == pytest.approx(10.0, abs=0.5 * 0.2)  # on the reverse branch, to the rounding
    with pytest.raises(ValueError, match='not finite'):
        m.pulses(np.array([0.0, np.nan, 0.0, 0.0, 0.0, 0.0]))


@pytest.mark.parametrize('esc, message', [
    ({'positive_force': ['forward'] * 5}, r'esc.positive_force: expected 6 entries'),
    ({'positive_force': ['forward'] * 5 + ['backward']}, r"esc.positive_force: expected each entry forward or reverse, "
                                                         r"got 'backward'"),
    ({'dead_band': 0.7}, r'esc.dead_band: expected'),
    ({'range': 1600.0}, r'esc.range: expected at most esc.neutral'),
    ({'command_timeout': 0.0}, r'esc.command_timeout: expected'),
    ({'exponent_forward': -1.0}, r'esc.exponent_forward: expected'),
    ({'neutral_us': 1500.0}, r'esc.neutral_us: unknown parameter'),
])
def test_bad_esc_values_are_errors_that_name_them(esc, message):
    with pytest.raises(ConfigError, match=message):
        _map(**esc)


def test_the_in_process_loader_validates_an_esc_group_too(tmp_path):
    """A vehicle's own params file with its esc group runs in process as it does on the vehicle
    (the group is checked, not refused as unknown)."""
    from uwv_sim.scenarios import load_case

    ok = {'esc': {'positive_force': ['forward'] * 6, 'command_timeout': 0.3}}
    load_case('nominal', 'abs', duration=1.0, overrides=ok)
    with pytest.raises(ConfigError, match='esc.positive_force: expected 6 entries'):
        load_case('nominal', 'abs', duration=1.0, overrides={'esc': {'positive_force': ['forward']}})


def test_the_failsafe_arms_engages_after_the_timeout_and_ends_with_a_command():
    """PwmBridge on a made-up clock: neutral before the first command (an ESC arms on it), the
    widths of each command, neutral once esc.command_timeout has passed without one (engaged
    once, said once), the widths again at the next command with the time it lasted."""
    m = _map()
    b = PwmBridge(m, 0.25, now=0.0)
    names = m.names
    assert b.check(0.1) == (True, False)  # arming
    widths, back = b.command(np.array([0.0, 0.0, 0.0, 10.0, 10.0, 10.0]), names, now=1.0)
    assert widths.tolist() == [1500, 1500, 1500, *m.pulses(np.full(6, 10.0))[3:].tolist()] and back is None
    assert b.check(1.25) == (False, False)  # 0.25 s: not yet
    assert b.check(1.2501) == (True, True)  # engaged, said once
    assert b.check(1.3) == (True, False)
    _, back = b.command(np.zeros(6), names, now=2.0)
    assert back == pytest.approx(0.7499) and b.episodes == 1 and b.failsafe_total == pytest.approx(0.7499)
    # the commands' names in another order are matched by name; other names stop the node
    shuffled = tuple(reversed(names))
    f = np.arange(6.0) + 1.0
    assert b.command(f[::-1], shuffled, now=2.01)[0].tolist() == m.pulses(f).tolist()
    with pytest.raises(ConfigError, match='the allocator runs with other params files'):
        b.command(np.zeros(6), ('A', 'B', 'C', 'D', 'E', 'F'), now=2.02)
