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


def test_an_observer_plugin_runs_through_the_nodes_as_in_process(start_run, tmp_path, monkeypatch):
    """examples/linear_eso.py copied outside the repository as ``my_leso``: run_scenario.sh
    --observer my_leso:LinearEso gives the in-process run's numbers (lockstep), its gains are
    ROS parameters of the observer node (a params file sets them), and the bag says which
    observer ran."""
    import numpy as np

    from uwv_sim import load_case, run_case

    folder = tmp_path / 'observers'
    folder.mkdir()
    shutil.copy(ROOT / 'examples' / 'linear_eso.py', folder / 'my_leso.py')
    gains = tmp_path / 'leso.yaml'
    gains.write_text('/**:\n  ros__parameters:\n    observer:\n      leso:\n'
                     '        omega: [4.0, 4.0, 6.0, 4.0, 4.0, 6.0]\n')
    run = start_run('parametric', 'abs', '--duration', '3', '--observer', 'my_leso:LinearEso', '--params', str(gains),
                    env_extra={'PYTHONPATH': str(folder)})
    assert run.wait() == 0, run.stderr
    b = read_bag(run.bag)
    assert b.info['observer'] == 'my_leso:LinearEso' and not b.incomplete
    monkeypatch.syspath_prepend(str(folder))
    from uwv_dynamics.paramfile import load_params_file

    r = run_case(load_case('parametric', 'abs', duration=3.0, observer='my_leso:LinearEso',
                           overrides=load_params_file(gains)))
    np.testing.assert_allclose(b.series['d_hat_force'], r.d_hat_force, rtol=0, atol=1e-9)
    assert np.abs(b.eta_true - r.eta_true).max() <= 1e-6
    np.testing.assert_array_equal(b.series['gains'][-1, :6], 2.0 * np.array([4.0, 4.0, 6.0, 4.0, 4.0, 6.0]))


def test_an_unknown_observer_is_a_one_line_error_before_anything_starts(start_run):
    run = start_run('nominal', 'abs', '--observer', 'kalman')
    assert run.wait() == 2, run.stderr
    assert "observer: unknown observer 'kalman'" in run.stderr.strip().splitlines()[-1]
