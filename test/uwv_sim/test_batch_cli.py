"""The uwv-batch command, run as a process."""

import json
import subprocess
import sys
from pathlib import Path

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
    (('--paper', '--workers', '0'), '--workers: expected an integer >= 1'),
])
def test_bad_arguments_one_line_error(args, text):
    out = run(*args)
    assert out.returncode == 2
    assert text in out.stderr
    assert 'Traceback' not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_an_imu_whose_rates_contradict_its_orientation_is_a_one_line_error(tmp_path):
    """A simulated gyro with 0.1 rad/s of bias on r (5.7 deg/s, a gyro not calibrated): the
    estimator's rate check stops the run in process as it would the node, one line, exit 2."""
    extra = tmp_path / 'bias.yaml'
    extra.write_text('/**:\n  ros__parameters:\n    sensors:\n      imu:\n        gyro_bias: [0.0, 0.0, 0.1]\n')
    out = run('nominal', 'abs', '--duration', '10', '--params', str(extra))
    assert out.returncode == 2, out.stderr
    assert 'Traceback' not in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert out.stderr.startswith("uwv-batch: the IMU's rates and its orientation disagree: ") and \
        'a gyro bias of +5.7' in out.stderr, out.stderr


@pytest.mark.background  # computation only: beside the alone tests, at the idle CPU priority
def test_paper_over_seeds_json_has_one_object_per_case_and_seed():
    """24 runs go to a local Dask cluster of one worker process per core by default; they give
    the same bits, in the same order, as the runs one after another in the command's process
    (5 s runs: the load drop at 40 s is not reached, which the test does not need)."""
    out = run('--paper', '--seeds', '2-3', '--json', '--duration', '5', timeout=600)
    assert out.returncode == 0, out.stderr
    serial = run('--paper', '--seeds', '2-3', '--json', '--duration', '5', '--workers', '1', timeout=600)
    assert serial.returncode == 0, serial.stderr
    assert out.stdout == serial.stdout
    rows = json.loads(out.stdout)
    assert len(rows) == 24
    scenarios, controllers = ('nominal', 'parametric', 'load_drop'), ('bs', 'abs', 'nlpd', 'anlpd')
    assert {(r['scenario'], r['controller'], r['seed']) for r in rows} == {
        (s, c, k) for s in scenarios for c in controllers for k in (2, 3)}
    for r in rows:
        assert set(r) >= {'rmse_z_m', 'rmse_psi_deg', 'int_z', 'int_psi', 'rmse_z_true_m', 'rmse_psi_true_deg',
                          'est_rmse_z_n', 'est_rmse_psi_nm'}
    a = {(r['scenario'], r['controller'], r['seed']): r['rmse_z_m'] for r in rows}
    assert a[('parametric', 'bs', 2)] != a[('parametric', 'bs', 3)]  # the seed reaches the noise


def test_seeds_median_matches_the_runs():
    from uwv_analysis.report import aggregate_seeds

    rows = [{'scenario': 'nominal', 'controller': 'bs', 'seed': s, 'paper': {}, 'rmse_z_m': v, 'rmse_psi_deg': v,
             'int_z': v, 'int_psi': v} for s, v in ((1, 1.0), (2, 5.0), (3, 2.0))]
    (agg,) = aggregate_seeds(rows)
    assert agg['rmse_z_m'] == 2.0 and agg['spread']['int_z'] == (1.0, 5.0) and agg['seeds'] == 3


@pytest.mark.parametrize('text', ['3-1', 'a-b', '1,,2', ''])
def test_bad_seeds_are_one_line_errors(text):
    out = run('--paper', '--seeds', text)
    assert out.returncode == 2 and '--seeds: expected' in out.stderr and 'Traceback' not in out.stderr


@pytest.mark.background  # computation only: beside the alone tests, at the idle CPU priority
def test_paper_takes_the_params_files(tmp_path):
    """``--paper --params FILE`` runs the 12 cases on the merged parameters (it once ignored
    them): +1.6 N of trim error moves BS's nominal depth hold by 1.6 N over its depth
    stiffness M_z (1 + gamma_3 upsilon_3) = 435 N/m times the thrust gain (0.97), about 3.8 mm
    shallower (docs/plant_realism.md section 6)."""
    extra = tmp_path / 'trim.yaml'
    extra.write_text('/**:\n  ros__parameters:\n    realism:\n      net_buoyancy_offset: 2.0\n')

    def hold(*more):
        out = run('--paper', '--seed', '1', '--duration', '32', '--json', *more, timeout=600)
        assert out.returncode == 0, out.stderr
        return {(r['scenario'], r['controller']): r['hold_offset_z_m'] for r in json.loads(out.stdout)}

    base, trimmed = hold(), hold('--params', str(extra))
    shift = trimmed[('nominal', 'bs')] - base[('nominal', 'bs')]
    assert shift == pytest.approx(-1.6 / (435.0 * 0.97), rel=0.25)
    assert abs(trimmed[('nominal', 'abs')] - base[('nominal', 'abs')]) < 0.3e-3  # the observer takes it out


@pytest.mark.parametrize('command, option', [('uwv-tune --law nlpd', '--json'), ('uwv-sensitivity', '--out')])
def test_a_result_file_that_cannot_be_written_is_named_before_the_runs(tmp_path, capsys, command, option):
    """Minutes of runs are not spent for a result that cannot be kept: a missing folder, a
    folder in place of the file, or a place no one can write (a pseudo file system)."""
    import importlib
    from pathlib import Path

    from uwv_sim.batch import output_problem

    prog, *args = command.split()
    module = importlib.import_module({'uwv-tune': 'uwv_sim.tune', 'uwv-sensitivity': 'uwv_sim.sensitivity'}[prog])
    for bad, text in ((tmp_path / 'no' / 'r.json', f'{tmp_path / "no"}: no such folder'),
                      (tmp_path, f'{tmp_path} is a folder, not a file'),
                      (Path('/proc/uwv-r.json'), 'cannot write /proc/uwv-r.json (')):
        assert module.main([*args, option, str(bad)]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f'{prog}: {option}: ') and text in err, err
        assert 'objective' not in err and 'variants' not in err  # no run began
    good = tmp_path / 'r.json'
    assert output_problem(good, option) is None and not good.exists()  # the probe leaves nothing behind


def _plugin_env(tmp_path) -> dict:
    import os

    from test.uwv_sim.test_sweep import _deep_hang_plugin

    return dict(os.environ, PYTHONPATH=str(_deep_hang_plugin(tmp_path)) + os.pathsep + os.environ.get('PYTHONPATH', ''))


@pytest.mark.parametrize('mode', ['one case', 'paper'])
def test_a_case_that_never_returns_ends_the_command_at_its_limit_naming_the_case(tmp_path, mode):
    """A plugin law whose step never returns once deeper than 0.25 m (as in the sweep's test):
    without a limit uwv-batch waits for ever; with ``--case-timeout`` the command ends at the
    limit, exit 1, one line naming the case. ``--paper`` runs the paper's four laws, so there the
    plugin that hangs is the observer (every case hangs; the first to reach its limit is named)."""
    import time

    env = _plugin_env(tmp_path)
    args: tuple[str, ...] = ('nominal', 'deep_hang:DeepHang', '--duration', '20')
    if mode == 'paper':
        (tmp_path / 'plugins' / 'hang_eso.py').write_text(HANG_ESO)
        args = ('--paper', '--duration', '20', '--observer', 'hang_eso:HangEso', '--workers', '1')
    t0 = time.monotonic()
    out = subprocess.run([sys.executable, '-m', 'uwv_sim.batch', *args, '--case-timeout', '3'], env=env,
                         capture_output=True, text=True, timeout=120)
    took = time.monotonic() - t0
    assert out.returncode == 1, out.stderr
    lines = out.stderr.strip().splitlines()
    assert 'Traceback' not in out.stderr, out.stderr
    case = 'nominal deep_hang:DeepHang seed 1' if mode == 'one case' else 'hang_eso:HangEso'
    assert lines[-1].startswith('uwv-batch: the case ') and case in lines[-1], lines[-1]
    assert lines[-1].endswith(': timeout: no result after 3 s (its process was killed); nothing was written')
    assert took < 40.0, took  # the limit, the start (and a cluster's), not for ever
    assert out.stdout == ''


HANG_ESO = '''
from uwv_observer.agsta_eso import AgstaEso


class HangEso(AgstaEso):
    """The AGSTA-ESO with a bug: its update never returns once the vehicle is deeper than 0.25 m."""

    def update(self, eta, nu, tau, dt):
        while eta[2] > 0.25:
            pass
        return super().update(eta, nu, tau, dt)
'''


@pytest.mark.parametrize('bad', ['0', '-1', 'nan', 'inf'])
def test_a_bad_case_timeout_is_a_one_line_error(bad):
    out = run('nominal', 'abs', '--case-timeout', bad)
    assert out.returncode == 2 and 'Traceback' not in out.stderr
    assert out.stderr.strip().splitlines() == [f'uwv-batch: --case-timeout: expected a number of seconds > 0, '
                                               f'got {float(bad):g}']


@pytest.mark.parametrize('command, when', [
    (['-m', 'uwv_sim.batch', '--paper', '--seeds', '1-8', '--workers', '2'], 'running'),
    (['-m', 'uwv_sim.sweep', 'SPEC', '--out', 'OUT', '--workers', '2', '--no-progress'], 'running'),
    (['-m', 'uwv_sim.sweep', 'SPEC', '--out', 'OUT', '--workers', '2', '--no-progress'], 'workers_starting'),
    (['-m', 'uwv_sim.sweep', 'SPEC', '--out', 'OUT', '--workers', '2', '--no-progress'], 'fork_server_starting'),
])
def test_ctrl_c_in_a_terminal_ends_the_command_with_one_line(tmp_path, command, when):
    """Ctrl-C in a terminal sends SIGINT to the whole foreground process group: the Dask workers
    too. Each of them printed its own KeyboardInterrupt traceback (69 lines for two workers) and
    uwv-batch added its own. Now the workers leave it to the command: exit 130, one line of
    its own (after the progress lines), no traceback, nothing left running. The signal goes to
    the group once the cases run (the first progress line), while the worker processes are
    starting (``workers_starting``: forked, not yet workers), or while the fork server that forks
    them is still in its imports and warm-up (``fork_server_starting``, about 3 s here).
    (uwv-tune and uwv-sensitivity take the same path, uwv_sim.parallel, and the same one-line
    handler.)"""
    import os
    import signal
    import time

    import yaml

    from test.uwv_sim.test_sweep import _family, _kill, _left_running

    spec = {'scenarios': ['nominal'], 'controllers': ['abs', 'bs'], 'seeds': list(range(1, 41)), 'duration': 30.0}
    (tmp_path / 'spec.yaml').write_text(yaml.safe_dump(spec))
    command = [str(tmp_path / 'spec.yaml') if a == 'SPEC' else str(tmp_path / 'out') if a == 'OUT' else a
               for a in command]
    proc = subprocess.Popen([sys.executable, *command], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)  # its own group, as a terminal's job
    family: dict[int, int] = {}
    try:
        first = proc.stderr.readline() if 'uwv_sim.sweep' not in command else None
        if when == 'workers_starting':
            # the worker processes exist (the fork server's children), not yet workers: they
            # start with SIGINT blocked (QuietNanny) and discard it; before, each printed a
            # KeyboardInterrupt traceback from its imports (19-74 lines, at 0.1-0.5 s)
            end = time.monotonic() + 60
            while time.monotonic() < end and 2 not in _family(proc.pid).values():
                time.sleep(0.005)
            time.sleep(0.05)
        elif when == 'fork_server_starting':
            # the fork server exists, in its preload (uwv_sim._forkserver): it too has SIGINT
            # blocked, from the nanny's thread that started it, and then ignores it
            end = time.monotonic() + 60
            while time.monotonic() < end and not any(
                    'multiprocessing.forkserver' in _cmdline(p) for p in _family(proc.pid)):
                time.sleep(0.005)
            time.sleep(0.5)
            assert 2 not in _family(proc.pid).values(), 'the workers were forked already'
        elif first is None:  # the sweep prints no progress without its bar: its journal says when
            end = time.monotonic() + 90
            journal = tmp_path / 'out' / 'results.jsonl'
            while time.monotonic() < end and not (journal.exists() and journal.read_text().count('\n') >= 2):
                time.sleep(0.1)
        else:
            assert first, 'the command printed nothing'
        family = _family(proc.pid)
        assert len(family) >= 2, family  # the workers are running
        t0 = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)
        err = proc.communicate(timeout=60)[1]
        assert time.monotonic() - t0 < 15.0
        assert proc.returncode == 130, err
        assert 'Traceback' not in err and 'KeyboardInterrupt' not in err and 'WARNING' not in err, err
        last = err.strip().splitlines()[-1]
        prog = command[1].split('.')[-1]
        assert last.startswith(f'uwv-{prog}: interrupted'), err
        assert not _left_running(family)
    finally:
        _kill(proc.pid, *family)


def _cmdline(pid: int) -> str:
    try:
        return Path(f'/proc/{pid}/cmdline').read_bytes().replace(b'\0', b' ').decode(errors='replace')
    except OSError:
        return ''


def test_the_case_timeout_gives_the_same_bits():
    """Each case in a forked child (``--case-timeout``) gives the rows of the runs in the
    command's process, to the bit (on Dask workers: test_parallel.py)."""
    args = ('--paper', '--seed', '1', '--duration', '5', '--json')
    plain, limited = run(*args), run(*args, '--case-timeout', '60')
    assert plain.returncode == 0 and limited.returncode == 0, plain.stderr + limited.stderr
    assert limited.stdout == plain.stdout and len(json.loads(plain.stdout)) == 12


@pytest.mark.parametrize('how', ['params', 'scenario'])
def test_a_params_file_ros_would_refuse_is_refused_in_process_too(tmp_path, how):
    """An integer among the doubles of a list: PyYAML reads it, rcl's parser refuses it (every
    node would end at its start, and run_scenario.sh says so). uwv-batch says the same, one
    line naming the file and the parameter, exit 2, as --params and as a scenario file."""
    import shutil

    bad = tmp_path / 'mount.yaml'
    if how == 'params':
        bad.write_text('/**:\n  ros__parameters:\n    sensors:\n      imu:\n'
                       '        mount_rpy: [3.141592653589793, 0, 0]\n')
        out = run('nominal', 'abs', '--duration', '1', '--params', str(bad))
    else:
        shutil.copy(Path(__file__).resolve().parents[2] / 'params' / 'nominal.yaml', bad)
        bad.write_text(bad.read_text() + '    vehicle:\n      r_g: [0, 0.0, 0.0]\n')
        out = run(str(bad), 'abs', '--duration', '1')
    assert out.returncode == 2, out.stderr
    assert 'Traceback' not in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr
    key = 'sensors.imu.mount_rpy' if how == 'params' else 'vehicle.r_g'
    assert out.stderr.startswith(f'uwv-batch: {bad}: {key}: ROS 2 cannot read this params file (Sequence should be '
                                 'of same type.'), out.stderr
