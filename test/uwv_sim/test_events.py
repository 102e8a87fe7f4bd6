"""Scheduled events of the true plant (``events`` in a scenario file): external wrenches and
thruster faults that the controllers and the observer are not told about."""

from __future__ import annotations

import numpy as np
import pytest

from uwv_dynamics.errors import ConfigError
from uwv_dynamics.kinematics import J_inv
from uwv_sim import load_case, run_case
from uwv_sim.plant import external_force, true_disturbance_force
from uwv_sim.scenarios import EventSchedule

from ..conftest import ROOT

# computation only (no ROS, no clock): run beside the alone tests at the idle CPU priority (scripts/test.sh)
pytestmark = pytest.mark.background

EXAMPLE = ROOT / 'examples' / 'scenarios' / 'push_and_thruster_fault.yaml'


def test_an_external_wrench_is_the_true_disturbance_it_adds():
    """With the true plant equal to the model, the disturbance of Eq. (9) grows by exactly the
    external wrench in its own terms: J^-T of its body wrench, so the earth-fixed force comes
    back unchanged at any attitude (R R^T F = F) and the moment as T(Theta)^-T R^T M."""
    rng = np.random.default_rng(3)
    P = load_case('nominal', 'abs').nominal.packed
    for _ in range(20):
        x = np.concatenate([rng.normal(0, 0.3, 6), rng.normal(0, 0.2, 6)])
        w = rng.normal(0, 10.0, 6)
        tau = rng.normal(0, 20.0, 6)
        base = true_disturbance_force(x, tau, tau, P, P)
        pushed = true_disturbance_force(x, tau + external_force(x, w), tau, P, P)
        np.testing.assert_allclose(pushed[:3] - base[:3], w[:3], rtol=0, atol=1e-9)
        body = external_force(x, w)
        np.testing.assert_allclose(pushed - base, J_inv(x[:6]).T @ body, rtol=0, atol=1e-9)
    assert not external_force(np.zeros(12), np.zeros(6)).any()


def test_a_force_at_a_point_adds_its_lever_arm_moment():
    """events.wrench.point: the body moment of earth-fixed forces F_i at body-fixed points r_i
    is R^T M + sum_i r_i x (R^T F_i) at any attitude (seeded), the force is unchanged; a
    forward pull of 10 N on a line 0.3 m to starboard, heading 0, turns the bow to port:
    N = -3 N m."""
    ev = EventSchedule.from_mapping({'wrench': {'start': [0.0, 0.0], 'end': [1.0, 1.0],
                                                'value': [10.0, 0, 0, 0, 0, 0, 0, 5.0, 2.0, 0, 0, 1.0],
                                                'point': [0, 0.3, 0, 0.2, -0.1, 0.05]}})
    w = ev.action_at(0.0)
    assert w.size == 21 and not w[15:].any()  # no body-fixed event
    np.testing.assert_array_equal(w[:6], ev.wrench_at(0.0))
    np.testing.assert_allclose(external_force(np.zeros(12), EventSchedule.from_mapping(
        {'wrench': {'start': [0.0], 'end': [1.0], 'value': [10.0, 0, 0, 0, 0, 0], 'point': [0, 0.3, 0]}}
    ).action_at(0.0)), [10, 0, 0, 0, 0, -3], rtol=0, atol=1e-12)
    from uwv_dynamics.kinematics import rotation_zyx
    rng = np.random.default_rng(5)
    for _ in range(20):
        x = np.concatenate([rng.normal(0, 0.5, 6), np.zeros(6)])
        R = rotation_zyx(*x[3:6])
        want = np.concatenate([R.T @ w[:3], R.T @ w[3:6]])
        for r, F in ((ev.wrench_point[i], ev.wrench_value[i, :3]) for i in range(2)):
            want[3:] += np.cross(r, R.T @ F)
        np.testing.assert_allclose(external_force(x, w), want, rtol=0, atol=1e-12)
    assert not ev.action_at(1.0).any()  # over: nothing, the lever arms neither


def test_a_body_fixed_wrench_turns_with_the_vehicle():
    """events.wrench.frame: body: the force and moment are the body wrench at any attitude,
    the lever arm r x F added (a 10 N forward push 0.2 m to starboard: N = -2 N m), beside an
    earth-fixed event at the same time."""
    ev = EventSchedule.from_mapping({'wrench': {'start': [0.0, 0.0], 'end': [1.0, 1.0],
                                                'value': [10.0, 0, 0, 0, 0, 0.5, 0, 0, 4.0, 0, 0, 0],
                                                'point': [0, 0.2, 0, 0, 0, 0], 'frame': ['body', 'earth']}})
    w = ev.action_at(0.0)
    np.testing.assert_array_equal(w[:6], [0, 0, 4.0, 0, 0, 0])  # the earth-fixed one only
    np.testing.assert_allclose(w[15:], [10, 0, 0, 0, 0, 0.5 - 2.0], rtol=0, atol=1e-12)
    from uwv_dynamics.kinematics import rotation_zyx
    rng = np.random.default_rng(6)
    for _ in range(10):
        x = np.concatenate([rng.normal(0, 0.5, 6), np.zeros(6)])
        R = rotation_zyx(*x[3:6])
        want = np.concatenate([R.T @ [0, 0, 4.0], np.zeros(3)]) + w[15:]
        np.testing.assert_allclose(external_force(x, w), want, rtol=0, atol=1e-12)


def test_events_switch_on_the_control_grid_add_and_multiply():
    ev = EventSchedule.from_mapping({
        'wrench': {'start': [20.0, 22.0], 'end': [25.0, 23.0], 'value': [0, 0, 10.0, 0, 0, 0, 1.0, 0, 0, 0, 0, 2.0]},
        'thruster': {'name': ['V2', 'V2', 'H1'], 'start': [45.0, 50.0, 0.0], 'end': [60.0, 60.0, 1.0],
                     'efficiency': [0.5, 0.5, 0.0]}})
    assert not ev.wrench_at(19.99).any()
    np.testing.assert_array_equal(ev.wrench_at(20.0), [0, 0, 10, 0, 0, 0])
    np.testing.assert_array_equal(ev.wrench_at(22.0), [1, 0, 10, 0, 0, 2])  # overlapping: they add
    np.testing.assert_array_equal(ev.wrench_at(24.99), [0, 0, 10, 0, 0, 0])
    assert not ev.wrench_at(25.0).any()  # [start, end)
    names = ('H1', 'H2', 'H3', 'V1', 'V2', 'V3')
    np.testing.assert_array_equal(ev.efficiency_at(0.5, names), [0, 1, 1, 1, 1, 1])
    np.testing.assert_array_equal(ev.efficiency_at(47.0, names), [1, 1, 1, 1, 0.5, 1])
    np.testing.assert_array_equal(ev.efficiency_at(55.0, names), [1, 1, 1, 1, 0.25, 1])  # faults multiply
    assert EventSchedule().empty and not ev.empty


@pytest.mark.parametrize('events, text', [
    ({'wrench': {'start': [1.0], 'end': [1.0], 'value': [0.0] * 6}}, r'events\.wrench\.end: expected each end after'),
    ({'wrench': {'start': [1.0], 'end': [2.0], 'value': [0.0] * 5}}, r'events\.wrench\.value: expected 6 numbers'),
    ({'wrench': {'start': [1.0], 'end': [2.0], 'value': [0.0] * 6, 'point': [0.0] * 2}},
     r'events\.wrench\.point: expected 3 numbers'),
    ({'wrench': {'start': [1.0], 'end': [2.0], 'value': [0.0] * 6, 'frame': ['ship']}},
     r"events\.wrench\.frame: expected 1 of earth or body, one per event, got \['ship'\]"),
    ({'wrench': {'start': [-1.0], 'end': [2.0], 'value': [0.0] * 6}}, r'events\.wrench\.start: expected every'),
    ({'wrench': {'start': [1.0], 'value': [0.0] * 6}}, r'events\.wrench\.end'),
    ({'thruster': {'name': ['V2'], 'start': [1.0], 'end': [2.0], 'efficiency': [1.5]}},
     r'events\.thruster\.efficiency: expected every entry in \[0, 1\]'),
    ({'thruster': {'name': ['V2', 'V1'], 'start': [1.0], 'end': [2.0], 'efficiency': [0.0]}},
     r'events\.thruster\.name: expected 1 thruster name'),
    ({'thruster': {'name': ['V9'], 'start': [1.0], 'end': [2.0], 'efficiency': [0.0]}},
     r"events\.thruster\.name: unknown thruster 'V9'"),
    ({'current': {'speed': [0.1]}}, r'events\.current: unknown parameter'),
])
def test_a_bad_event_is_an_error_naming_its_key(events, text):
    with pytest.raises(ConfigError, match=text):
        run_case(load_case('nominal', 'abs', duration=0.05, overrides={'events': events}))


@pytest.fixture(scope='module')
def example_runs():
    return {c: run_case(load_case(EXAMPLE, c)) for c in ('bs', 'abs')}


def test_a_push_is_disturbance_that_the_observer_removes(example_runs):
    """The example's 10 N downward push during the 0.30 m hold (20-25 s): the true disturbance
    grows by about 10 N (exactly 10 at zero roll and pitch, a little more here: the thrusters'
    lag and the vehicle's tilt move too), ABS's estimate follows it, and ABS holds the depth
    where BS is pushed down by about F / (M_z (1 + gamma_3 upsilon_3)) = 10 / 435 m."""
    for c, r in example_runs.items():
        t, e = r.t, r.eta_true[:, 2] - r.eta_d[:, 2]
        before, during = (t >= 15) & (t < 20), (t >= 22) & (t < 25)
        jump = r.d_true_force[during, 2].mean() - r.d_true_force[before, 2].mean()
        assert jump == pytest.approx(10.0, rel=0.1), (c, jump)
        if c == 'abs':
            assert abs(e[during].mean()) < 1e-3, e[during].mean()
            assert np.abs(r.d_hat_force[during, 2] - r.d_true_force[during, 2]).mean() < 3.0
        else:
            assert e[during].mean() == pytest.approx(10.0 / 435.0, rel=0.2)  # 22 mm measured


def test_a_failed_thruster_delivers_nothing_and_the_adaptive_law_holds_depth(example_runs):
    """V2 fails at 45 s: its produced thrust (what /uwv/thrusters/state says) is 0 while it is
    still commanded; the depth loop loses a third of its vertical thrust. ABS holds the 0.20 m
    hold within 1 mm on average; BS, which does not know, is off by more than 5 mm."""
    for c, r in example_runs.items():
        t = r.t
        fault = t >= 45.0 - 1e-9
        assert np.all(r.f_thrust[fault, 4] == 0.0) and np.abs(r.f_thrust[~fault & (t > 40), 4]).max() > 0.1
        assert np.abs(r.f_cmd[fault, 4]).max() > 1.0  # commanded, not produced
        e = r.eta_true[:, 2] - r.eta_d[:, 2]
        late = t >= 50.0
        if c == 'abs':
            assert abs(e[late].mean()) < 1e-3, e[late].mean()
        else:
            assert abs(e[late].mean()) > 5e-3, e[late].mean()  # -13 mm measured


def test_no_events_leave_the_plant_as_it_was():
    """The paper's scenarios have no events: the plant gets zero wrench and unit efficiencies,
    and the produced thrust is the motors' own array."""
    case = load_case('nominal', 'abs', duration=0.1)
    assert case.scenario.events.empty
    plant = case.make_plant()
    assert plant.events is None and plant.produced is plant.thrust
    assert not plant.external_wrench().any() and np.all(plant.efficiency() == 1.0)
