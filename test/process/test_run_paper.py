"""scripts/run_paper.sh as users run it: the 12 cases short with the defaults (composed, as
many at once as there are cores); a bad argument; every case failing; Ctrl-C with one process
per node."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from test.process.conftest import ROOT, alive
from uwv_analysis.bagio import BagError, read_bag

pytestmark = [pytest.mark.process, pytest.mark.ros]

PAPER = ROOT / 'scripts' / 'run_paper.sh'
CASES = [(s, c) for s in ('nominal', 'parametric', 'load_drop') for c in ('bs', 'abs', 'nlpd', 'anlpd')]


def _run(ros_env, *args: str, timeout: float = 300.0) -> subprocess.CompletedProcess:
    return subprocess.run(['bash', str(PAPER), *args], cwd=ROOT, env=ros_env, capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL)


def test_twelve_short_cases_with_the_defaults(ros_env, tmp_path):
    out = tmp_path / 'paper'
    res = _run(ros_env, '--out', str(out), '--duration', '0.3')
    assert res.returncode == 0, res.stdout + res.stderr
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith('[')]
    assert sorted(int(re.match(r'\[\s*(\d+)/12\]', ln).group(1)) for ln in lines) == list(range(1, 13))
    assert all('RMSE_z' in ln and 'FAILED' not in ln for ln in lines), res.stdout
    assert '12 cases in' in res.stdout and '0 failed' in res.stdout
    for scenario, controller in CASES:
        bag = read_bag(out / f'{scenario}_{controller}')
        assert bag.t.size == 30 and not bag.incomplete, (scenario, controller)
        pids = (out / f'{scenario}_{controller}.logs' / 'pids').read_text().split()[::2]
        assert pids == ['uwv_composed', 'uwv_recorder']  # composed by default (the recorder's bag writer last)
    # the command its last line gives reads the twelve bags (the logs beside them left out)
    assert f'(uwv-analyze {out} --report FILE: Tables 5-8)' in res.stdout.strip().splitlines()[-1]
    ana = subprocess.run([str(Path(sys.executable).parent / 'uwv-analyze'), str(out), '--json'], env=ros_env,
                         capture_output=True, text=True, timeout=120)
    assert ana.returncode == 0, ana.stderr
    assert sorted((r['scenario'], r['controller']) for r in json.loads(ana.stdout)) == sorted(CASES)


BROKEN_ESO = '''
from linear_eso import LinearEso


class BrokenEso(LinearEso):
    """The example observer with a bug: its constructor fails in every case."""

    NAME = 'broken_eso'

    def __init__(self, *args, **kwargs):
        raise RuntimeError('the sonar is not connected')
'''


def test_every_case_failing_is_counted_with_its_cause_and_the_script_fails(ros_env, tmp_path):
    """An observer plugin that imports (checked before any case) but fails when built: every
    case fails on its own, and each progress line ends with the case's cause, the node's
    own error, so that the user need not open twelve files."""
    (tmp_path / 'broken_eso.py').write_text(BROKEN_ESO)
    env = dict(ros_env, PYTHONPATH=os.pathsep.join((str(tmp_path), str(ROOT / 'examples'))))
    t0 = time.monotonic()
    res = _run(env, '--out', str(tmp_path / 'paper'), '--observer', 'broken_eso:BrokenEso', '--duration', '1',
               '--jobs', '3', timeout=180)
    assert res.returncode == 1, res.stdout + res.stderr
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith('[')]
    assert len(lines) == 12, res.stdout
    for ln in lines:
        assert re.search(r'FAILED: .*RuntimeError: the sonar is not connected \(see .*\.stderr\)$', ln), ln
    assert '12 failed' in res.stdout
    assert time.monotonic() - t0 < 120.0
    err = (tmp_path / 'paper' / 'nominal_bs.stderr').read_text()
    assert 'the sonar is not connected' in err


@pytest.mark.parametrize('args, text', [
    (['--jobs', '0'], "--jobs: expected an integer >= 1, got '0'"),
    (['--duration'], '--duration: expected a value'),
    (['--seed', 'abc'], "--seed: expected an integer >= 0, got 'abc'"),
    (['--duration', '0'], '--duration: expected'),
    (['--frobnicate'], 'unknown argument --frobnicate'),
    (['--observer', 'kalman'], "observer: unknown observer 'kalman'"),
    (['--cpu-latency', 'low'], "--cpu-latency: expected an integer number of microseconds in [0, 2000000000], "
                               "got 'low'"),
    (['--out', '/proc/uwv/paper'], '--out /proc/uwv/paper: cannot create the folder'),
])
def test_bad_argument_is_exit_2_before_anything_runs(ros_env, tmp_path, args, text):
    res = _run(ros_env, '--out', str(tmp_path / 'paper'), *args, timeout=60)
    assert res.returncode == 2
    assert text in res.stderr.strip().splitlines()[-1]
    assert not (tmp_path / 'paper').exists()


def test_help_is_exit_0_and_runs_nothing(ros_env, tmp_path):
    res = _run(ros_env, '--help', timeout=60)
    assert res.returncode == 0
    assert '--no-composed' in res.stdout and '--jobs N' in res.stdout


def test_ctrl_c_stops_every_running_case_and_exits_130(ros_env, tmp_path):
    """A terminal's Ctrl-C (SIGINT to the script's process group) while two cases run."""
    out = tmp_path / 'paper'
    proc = subprocess.Popen(['bash', str(PAPER), '--out', str(out), '--jobs', '2', '--no-composed'], cwd=ROOT,
                            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        end = time.monotonic() + 90
        while time.monotonic() < end and len(list(out.glob('*.logs/pids'))) < 2:
            time.sleep(0.1)
        time.sleep(2.0)  # both cases stepping
        pids = [int(line.split()[1]) for f in out.glob('*.logs/pids') for line in f.read_text().splitlines()]
        assert len(pids) >= 8
        os.killpg(proc.pid, signal.SIGINT)
        t0 = time.monotonic()
        proc.communicate(timeout=60)
        assert proc.returncode == 130
        assert time.monotonic() - t0 < 15.0
        time.sleep(0.5)
        assert not [p for p in pids if alive(p)]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        for f in out.glob('*.logs/pids'):  # the nodes have process groups of their own
            for line in f.read_text().splitlines():
                pid = int(line.split()[1])
                if alive(pid):
                    os.kill(pid, signal.SIGKILL)



FIRST_FAILS_ESO = '''
import os

from linear_eso import LinearEso


class FirstFailsEso(LinearEso):
    """The example observer with a bug in the first case built only (a marker file says which)."""

    NAME = 'first_fails_eso'

    def __init__(self, *args, **kwargs):
        try:
            os.close(os.open(os.environ['UWV_TEST_MARKER'], os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            return super().__init__(*args, **kwargs)
        raise RuntimeError('the sonar is not connected')
'''


def test_fail_fast_ends_at_the_first_failed_case(ros_env, tmp_path):
    """A failed case, with a second one running beside it: without ``--fail-fast`` the script
    goes on through the twelve (a plugin that hangs at its start costs each case the start
    limit: 3.5 min for 12 at the default 30 s, two at a time). With it the script ends at the
    first failed case, exit 1: the case running beside it is stopped as on Ctrl-C (its line
    says so, its bag is closed and readable), no more start, and nothing is left running."""
    (tmp_path / 'first_fails_eso.py').write_text(FIRST_FAILS_ESO)
    env = dict(ros_env, PYTHONPATH=os.pathsep.join((str(tmp_path), str(ROOT / 'examples'))),
               UWV_TEST_MARKER=str(tmp_path / 'marker'))
    out = tmp_path / 'paper'
    res = _run(env, '--out', str(out), '--observer', 'first_fails_eso:FirstFailsEso', '--duration', '60',
               '--jobs', '2', '--fail-fast', timeout=120)
    assert res.returncode == 1, res.stdout + res.stderr
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith('[')]
    assert len(lines) == 2, res.stdout
    failed, stopped = sorted(lines, key=lambda ln: 'stopped (--fail-fast)' in ln)
    assert re.search(r'FAILED: .*RuntimeError: the sonar is not connected \(see .*\.stderr\)$', failed), failed
    assert ' stopped (--fail-fast) after ' in stopped, stopped
    last = res.stdout.strip().splitlines()[-1]
    assert last == (f'run_paper: stopped at the first failed case (--fail-fast): 1 ended (1 failed), 1 stopped, '
                    f'10 not started; bags in {out}'), last
    name = stopped.split()[2] + '_' + stopped.split()[3]
    # stopped early, its bag closed whole (empty if the stop came while it was starting: the two
    # cases start together, and which one's observer is built first is theirs to race)
    assert (out / name / 'metadata.yaml').exists(), stopped
    try:
        bag = read_bag(out / name)
    except BagError as exc:
        assert 'empty bag (no messages)' in str(exc), exc
    else:
        assert bag.t.size < 6000 and not bag.incomplete
    pids = [int(line.split()[1]) for f in out.glob('*.logs/pids') for line in f.read_text().splitlines()]
    assert pids and not [p for p in pids if alive(p)]
