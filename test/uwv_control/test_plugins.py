"""Controller plugins (issue 8): a law added without touching uwv, from a copy outside the repo.

``examples/pid_controller.py`` is copied to a temporary folder as ``my_pid.py`` and named as
``my_pid:PidController``; the same folder also gets an installed-package record so that the
``uwv.controllers`` entry point ``pid`` resolves to it.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from uwv_control.controllers import Controller, make_controller
from uwv_control.registry import REGISTRY, controller_class, info
from uwv_dynamics.errors import ConfigError

# computation only (no ROS, no clock): run beside the alone tests at the idle CPU priority (scripts/test.sh)
pytestmark = pytest.mark.background

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def plugin_dir(tmp_path, monkeypatch):
    shutil.copy(ROOT / 'examples' / 'pid_controller.py', tmp_path / 'my_pid.py')
    dist = tmp_path / 'my_pid-0.1.dist-info'
    dist.mkdir()
    (dist / 'METADATA').write_text('Metadata-Version: 2.1\nName: my-pid\nVersion: 0.1\n')
    (dist / 'entry_points.txt').write_text('[uwv.controllers]\npid = my_pid:PidController\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def _batch(plugin_dir: Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(plugin_dir))
    return subprocess.run([sys.executable, '-m', 'uwv_sim.batch', *args], capture_output=True, text=True,
                          env=env, timeout=300, cwd=plugin_dir)


def test_registry_table_agrees_with_the_classes():
    for name, entry in REGISTRY.items():
        cls = controller_class(name)
        assert cls.NAME == name
        assert cls.USES_DISTURBANCE == entry.uses_disturbance
        assert cls.OBSERVER_SET == entry.observer_set
        assert REGISTRY[entry.partner].partner == name  # partners pair up


def test_module_class_and_entry_point_name_resolve_to_the_plugin(plugin_dir):
    cls = controller_class('my_pid:PidController')
    assert cls.NAME == 'pid' and issubclass(cls, Controller)
    assert controller_class('pid') is cls  # through the uwv.controllers entry point
    i = info('my_pid:PidController')
    assert not i.uses_disturbance and i.observer_set == 'abs'


def test_plugin_in_process_tracks_depth_within_5_cm(plugin_dir):
    out = _batch(plugin_dir, 'nominal', 'my_pid:PidController', '--json')
    assert out.returncode == 0, out.stderr
    row = json.loads(out.stdout)
    assert row['controller'] == 'my_pid:PidController'
    assert row['rmse_z_m'] < 0.05 and np.isfinite(row['rmse_psi_deg'])


def test_plugin_gains_are_parameters_read_from_a_params_file(plugin_dir, tmp_path):
    extra = tmp_path / 'soft.yaml'
    extra.write_text('/**:\n  ros__parameters:\n    controller:\n      pid:\n'
                     '        kp: [20.0, 20.0, 30.0, 5.0, 5.0, 16.0]\n')
    base = json.loads(_batch(plugin_dir, 'nominal', 'pid', '--json', '--duration', '20').stdout)
    soft = json.loads(_batch(plugin_dir, 'nominal', 'pid', '--json', '--duration', '20', '--params', str(extra)).stdout)
    assert soft['rmse_z_m'] > 1.5 * base['rmse_z_m']  # a 5x softer depth loop tracks worse
    extra.write_text('/**:\n  ros__parameters:\n    controller:\n      pid:\n        kp_typo: [1.0]\n')
    bad = _batch(plugin_dir, 'nominal', 'pid', '--params', str(extra))
    assert bad.returncode == 2 and 'controller.pid.kp_typo: unknown parameter' in bad.stderr


@pytest.mark.parametrize('spec, text', [
    ('no_such_module:Law', "cannot import 'no_such_module'"),
    ('json:JSONDecoder', 'is not a subclass of uwv_control.controllers.Controller'),
    ('nonsense', "unknown controller 'nonsense'"),
])
def test_bad_plugin_names_are_one_line_errors(spec, text):
    with pytest.raises(ConfigError, match=text):
        controller_class(spec)


def test_a_law_with_defaults_needs_no_gains_group(plugin_dir, vehicle):
    law = make_controller('my_pid:PidController', {'controlled_dofs': ['z', 'psi']}, vehicle.packed)
    z = np.zeros(6)
    out = law.step(z, z, np.array([0, 0, 0.1, 0, 0, 0.0]), z, z, z, 0.01)
    assert out.tau_eta[2] == pytest.approx(150.0 * 0.1 + 45.0 * 0.1 * 0.01)
    assert np.all(out.tau_eta[[0, 1, 3, 4]] == 0.0)
