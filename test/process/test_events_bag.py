"""Scheduled events through the ROS pipeline: the simulator node applies the scenario's
``events`` exactly as the in-process runner does (lockstep), and the bag shows them."""

from __future__ import annotations

import os
import subprocess

import numpy as np
import pytest
import yaml

from uwv_analysis.bagio import read_bag
from uwv_sim import load_case, run_case

from .conftest import ROOT, reserve_domain

pytestmark = pytest.mark.process

# an earth-fixed push at the origin, and from 1.5 s a body-fixed 5 N push to starboard at the
# bow (0.3 m forward): its lever arm turns the vehicle (N = 0.3 x 5 = 1.5 N m)
EVENTS = {'wrench': {'start': [1.0, 1.5], 'end': [2.0, 2.0],
                     'value': [0.0, 0.0, 10.0, 0.0, 0.0, 1.0, 0.0, 5.0, 0.0, 0.0, 0.0, 0.0],
                     'point': [0.0, 0.0, 0.0, 0.3, 0.0, 0.0], 'frame': ['earth', 'body']},
          'thruster': {'name': ['V2'], 'start': [2.5], 'end': [4.0], 'efficiency': [0.0]}}


def test_ros_run_with_events_equals_in_process_run(tmp_path):
    doc = yaml.safe_load((ROOT / 'params' / 'nominal.yaml').read_text())
    body = doc['/**']['ros__parameters']
    body['scenario'].update(name='events_short', duration=4.0)
    body['events'] = EVENTS
    scenario = tmp_path / 'events_short.yaml'
    scenario.write_text(yaml.safe_dump(doc))
    bag = tmp_path / 'bag'
    with reserve_domain(71) as dom:
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID=str(dom))
        out = subprocess.run(['bash', str(ROOT / 'scripts/run_scenario.sh'), str(scenario), 'abs', '--bag', str(bag)],
                             cwd=ROOT, env=env, capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stderr[-3000:]
    b = read_bag(bag)
    r = run_case(load_case(scenario, 'abs'))
    assert b.t.size == r.t.size == 400
    assert np.abs(b.eta_true - r.eta_true).max() <= 1e-6
    np.testing.assert_allclose(b.series['d_true_force'], r.d_true_force, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.series['f_thrust'], r.f_thrust, rtol=0, atol=1e-9)
    # the bag shows both events: the push in the true disturbance (at the step it starts, the
    # state is still the unpushed one, so the jump is the push as the model's inertia sees it,
    # M_hat M_true^-1 10 N, plus one step's drift), V2 delivering nothing
    t = b.t
    k = int(np.flatnonzero(t >= 1.0 - 1e-9)[0])
    d = b.series['d_true_force'][:, 2]
    case = load_case(scenario, 'abs')
    inertia = (case.nominal.mass_matrix() @ np.linalg.inv(case.plant_vehicle.mass_matrix()))[2, 2]
    drift = abs(d[k - 1] - d[k - 2])
    assert d[k] - d[k - 1] == pytest.approx(10.0 * inertia, abs=drift + 0.05), (d[k - 2:k + 1], inertia)
    k = int(np.flatnonzero(t >= 1.5 - 1e-9)[0])  # the pull at the bow: a yaw moment as well
    jump = b.series['d_true_force'][k, 5] - b.series['d_true_force'][k - 1, 5]
    assert 1.0 < jump < 2.0, jump
    assert np.all(b.series['f_thrust'][t >= 2.5 - 1e-9, 4] == 0.0)
    assert np.abs(b.series['f_cmd'][t >= 2.5 - 1e-9, 4]).max() > 0.1


def test_a_bad_event_ends_the_script_with_one_line_naming_it(tmp_path):
    """What a user runs: run_scenario.sh with a scenario whose event is out of range stops
    every node, exits 2, and its last line is the simulator's own error naming the key."""
    text = (ROOT / 'examples' / 'scenarios' / 'push_and_thruster_fault.yaml').read_text()
    bad = tmp_path / 'bad_events.yaml'
    bad.write_text(text.replace('efficiency: [0.0]', 'efficiency: [1.5]'))
    with reserve_domain(73) as dom:
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID=str(dom))
        out = subprocess.run(['bash', str(ROOT / 'scripts/run_scenario.sh'), str(bad), 'abs', '--bag',
                              str(tmp_path / 'bag')], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr[-2000:]
    last = out.stderr.strip().splitlines()[-1]
    assert last == 'uwv_sim: events.thruster.efficiency: expected every entry in [0, 1], got 1.5', last
