"""The controller node's adaptation step after a gap (issue: the vehicle side)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip('rclpy')

from uwv_control.nodes.controller_node import adaptation_dt  # noqa: E402
from uwv_sim import load_case  # noqa: E402

pytestmark = pytest.mark.ros

PERIOD_NS = 10_000_000


def test_adaptation_dt_is_the_period_in_lockstep_and_after_a_gap():
    assert adaptation_dt(None, 0, PERIOD_NS) == 0.01  # the first step: one period
    assert adaptation_dt(5 * PERIOD_NS, 6 * PERIOD_NS, PERIOD_NS) == 0.01  # the in-process T, to the bit
    assert adaptation_dt(5 * PERIOD_NS, 155 * PERIOD_NS, PERIOD_NS) == 0.01  # a 1.5 s gap: still one period
    assert adaptation_dt(0, 4_000_000, PERIOD_NS) == pytest.approx(0.004, abs=1e-15)  # an early step: its time


def test_a_gap_adds_to_K_hat_what_one_step_does():
    """K_hat (Eq. 50) only grows: after 1.5 s without commands the vehicle is off its path, and
    integrating that error over the whole gap would add 150 steps' worth at once. (The paper's
    runs take lambda -> 0, Remark 7; a user's lambda > 0 is what this guards.)"""
    case = load_case('nominal', 'abs')
    law = case.make_controller()
    law.lam = 0.5
    law.reset()
    eta, nu, z = np.array([0, 0, 0.05, 0, 0, 0.2]), np.zeros(6), np.zeros(6)
    k0 = law.K_hat
    law.step(eta, nu, z, z, z, z, adaptation_dt(0, 150 * PERIOD_NS, PERIOD_NS))
    one_gap = law.K_hat - k0
    law.reset()
    law.step(eta, nu, z, z, z, z, 0.01)
    assert one_gap == law.K_hat - k0 > 0.0
