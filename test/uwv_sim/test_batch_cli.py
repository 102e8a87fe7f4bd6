"""The uwv-batch command, run as a process."""

import json
import subprocess
import sys

import pytest


def run(*args, timeout=300):
    return subprocess.run([sys.executable, '-m', 'uwv_sim.batch', *args], capture_output=True, text=True,
                          timeout=timeout)


def test_single_case_json():
    out = run('nominal', 'abs', '--duration', '6', '--json')
    assert out.returncode == 0, out.stderr
    m = json.loads(out.stdout)
    assert m['scenario'] == 'nominal' and m['controller'] == 'abs'
    assert set(m) >= {'rmse_z_m', 'rmse_psi_deg', 'int_z', 'int_psi'}
    assert 0.0 < m['rmse_z_m'] < 0.01


@pytest.mark.parametrize('args, text', [
    (('nominal', 'pid'), "unknown controller 'pid'"),
    (('storm', 'bs'), "unknown scenario 'storm'"),
])
def test_bad_arguments_one_line_error(args, text):
    out = run(*args)
    assert out.returncode == 2
    assert text in out.stderr
    assert 'Traceback' not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
