"""A controller plugin through the real nodes (issue 8): examples/pid_controller.py copied
outside the repository, named ``my_pid:PidController``, with PYTHONPATH pointing at it."""

from __future__ import annotations

import shutil

import pytest

from test.process.conftest import ROOT
from uwv_analysis.bagio import read_bag

pytestmark = [pytest.mark.process, pytest.mark.ros]


@pytest.fixture
def plugin_env(tmp_path):
    folder = tmp_path / 'plugins'
    folder.mkdir()
    shutil.copy(ROOT / 'examples' / 'pid_controller.py', folder / 'my_pid.py')
    return folder


def test_plugin_runs_through_the_nodes_with_its_gains_declared(start_run, plugin_env, tmp_path):
    gains = tmp_path / 'pid.yaml'
    gains.write_text('/**:\n  ros__parameters:\n    controller:\n      pid:\n'
                     '        kp: [20.0, 20.0, 150.0, 5.0, 5.0, 16.0]\n')
    run = start_run('nominal', 'my_pid:PidController', '--duration', '5', '--params', str(gains),
                    env_extra={'PYTHONPATH': str(plugin_env)})
    assert run.wait() == 0, run.stderr
    b = read_bag(run.bag)
    assert b.controller == 'my_pid:PidController'
    assert not b.incomplete and b.t.size == 500
    assert b.metrics()['rmse_z_m'] < 0.05


def test_plugin_gain_typo_is_a_one_line_error_naming_it(start_run, plugin_env, tmp_path):
    gains = tmp_path / 'pid.yaml'
    gains.write_text('/**:\n  ros__parameters:\n    controller:\n      pid:\n        kq: [1.0]\n')
    run = start_run('nominal', 'my_pid:PidController', '--duration', '5', '--params', str(gains),
                    env_extra={'PYTHONPATH': str(plugin_env)})
    assert run.wait() == 2, run.stderr
    assert 'controller.pid.kq: unknown parameter' in run.stderr.strip().splitlines()[-1]
