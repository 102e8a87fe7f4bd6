"""uwv-sweep on Dask: rows, pairing, equality with uwv-batch, resume, bad specs, an external
scheduler started as separate processes (all on 127.0.0.1, short cases)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from uwv_dynamics.errors import ConfigError
from uwv_sim.sweep import cases, load_spec, overrides_for, run_sweep

pytestmark = pytest.mark.slow

SPEC = {
    'scenarios': ['nominal', 'parametric'],
    'controllers': ['bs', 'abs'],
    'seeds': [1],
    'duration': 2.0,
    'draws': 2,
    'vary': {
        'plant.net_buoyancy_scale': {'uniform': [0.5, 2.5]},
        'plant.damping_linear_scale[5]': {'normal': [1.0, 0.2]},
        'thrusters.time_constant': {'values': [0.05, 0.1]},
    },
}


def _table(out: Path) -> dict:
    t = pq.read_table(out / 'results.parquet').to_pylist()
    return {r['case_id']: r for r in t}


def test_local_cluster_rows_are_paired_and_equal_uwv_batch(tmp_path, capsys):
    rows = run_sweep(SPEC, tmp_path / 's', workers=2, progress=False)
    assert len(rows) == 2 * 2 * 1 * 2 and all(r['status'] == 'ok' for r in rows)
    table = _table(tmp_path / 's')
    assert set(table) == {c['case_id'] for c in cases(load_spec(SPEC))}
    # paired: every scenario and controller of a (seed, draw) saw the same drawn values
    for draw in (0, 1):
        same = [r for r in table.values() if r['draw'] == draw]
        for key in SPEC['vary']:
            assert len({r[key] for r in same}) == 1
    assert table['nominal|bs|1|0']['plant.net_buoyancy_scale'] != table['nominal|bs|1|1']['plant.net_buoyancy_scale']
    # a row equals uwv-batch for its case (its overrides as a params file)
    from uwv_sim.batch import main as batch

    r = table['parametric|abs|1|1']
    values = {k: r[k] for k in SPEC['vary']}
    params = tmp_path / 'case.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': overrides_for(load_spec(SPEC), 'parametric',
                                                                               values)}}))
    capsys.readouterr()
    assert batch(['parametric', 'abs', '--seed', '1', '--duration', '2', '--params', str(params), '--json']) == 0
    ref = json.loads(capsys.readouterr().out)
    for k in ('rmse_z_m', 'rmse_psi_deg', 'rmse_z_true_m'):
        assert r[k] == pytest.approx(ref[k], rel=1e-9, abs=1e-12)
    summary = (tmp_path / 's' / 'summary.md').read_text()
    assert '| parametric | ABS / BS | rmse_z_m |' in summary
    row = next(ln for ln in summary.splitlines() if ln.startswith('| parametric | abs | '))
    assert row.endswith(' | n/a | n/a |'), row  # 2 s runs have no INT (Eq. 82's window opens at 3 s)
    figs = sorted(p.name for p in (tmp_path / 's' / 'figures').glob('*.png'))
    assert figs == ['box_nominal.png', 'box_parametric.png', 'vs_plant.damping_linear_scale_5_.png',
                    'vs_plant.net_buoyancy_scale.png', 'vs_thrusters.time_constant.png']


def _mapped_semaphores(pids) -> set[Path]:
    """The multiprocessing semaphores (``/dev/shm/sem.mp-*``) that these processes hold open:
    an open named semaphore is mapped into its process (``/proc/<pid>/maps``)."""
    out = set()
    for pid in pids:
        try:
            maps = Path(f'/proc/{pid}/maps').read_text()
        except OSError:
            continue
        out.update(Path(ln.split(None, 5)[5]) for ln in maps.splitlines()
                   if len(ln.split(None, 5)) == 6 and ln.split(None, 5)[5].startswith('/dev/shm/sem.mp-'))
    return out


def test_resume_after_a_kill_loses_and_duplicates_nothing(tmp_path):
    spec = dict(SPEC, seeds=[1, 2, 3], duration=3.0)
    spec_file = tmp_path / 'spec.yaml'
    spec_file.write_text(yaml.safe_dump(spec))
    out = tmp_path / 's'
    env = dict(os.environ)
    sems: set[Path] = set()
    proc = subprocess.Popen([sys.executable, '-m', 'uwv_sim.sweep', str(spec_file), '--out', str(out), '--workers',
                             '1', '--no-progress'], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    journal = out / 'results.jsonl'
    try:
        end = time.monotonic() + 120
        while time.monotonic() < end:
            if journal.exists() and len(journal.read_text().splitlines()) >= 3:
                break
            time.sleep(0.1)
        # the multiprocessing semaphores of the processes about to be killed (their resource
        # tracker dies with them): removed after the kill, so the suite leaves none behind.
        # Only theirs: tests beside this one have semaphores of their own in /dev/shm
        sems = _mapped_semaphores([proc.pid, *_family(proc.pid)])
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep, its cluster and its workers
    finally:
        proc.wait(timeout=30)
        for sem in sems:
            sem.unlink(missing_ok=True)
    before = [json.loads(x) for x in journal.read_text().splitlines() if x.strip()]
    n_total = len(cases(load_spec(spec)))
    assert 3 <= len(before) < n_total
    rows = run_sweep(spec, out, workers=2, progress=False)
    ids = [r['case_id'] for r in rows]
    assert len(ids) == len(set(ids)) == n_total
    table = _table(out)
    assert len(table) == n_total
    for r in before:  # the finished cases were kept as they were, not run again
        assert table[r['case_id']]['wall_s'] == r['wall_s']


@pytest.mark.parametrize('bad, match', [
    ({'scenarios': []}, r'^scenarios:'),
    ({'controllers': ['bs', 'xyz']}, r'^controller: unknown'),
    ({'seeds': {'from': 3, 'to': 1}}, r'^seeds:'),
    ({'draws': 0}, r'^draws:'),
    ({'vary': {'plant.net_buoyancy_scale': {'gauss': [0, 1]}}}, r'^vary\.plant\.net_buoyancy_scale: unknown'),
    ({'vary': {'plant.net_buoyancy_scale': {'uniform': [2.0, 1.0]}}}, r'^vary\.plant\.net_buoyancy_scale\.uniform'),
    ({'vary': {'plant.damping_linaer_scale[5]': {'normal': [1.0, 0.1]}}}, r'^vary\.plant\.damping_linaer_scale'),
    ({'vary': {'thrusters.time_constant': {'values': []}}}, r'^vary\.thrusters\.time_constant\.values'),
    ({'durration': 3.0}, r'^durration: unknown key'),
    ({'case_timeout': 0}, r'^case_timeout: expected a number of seconds > 0'),
    ({'case_timeout': '60'}, r'^case_timeout: expected a number of seconds > 0'),
    ({'vary': {'plant.net_bouyancy_scale': {'uniform': [0.5, 1.5]}}}, r'^vary: plant\.net_bouyancy_scale'),
])
def test_a_bad_spec_names_the_key_before_anything_runs(tmp_path, bad, match):
    with pytest.raises(ConfigError, match=match):
        run_sweep(dict(SPEC, **bad), tmp_path / 's', workers=1, progress=False)
    assert not (tmp_path / 's' / 'results.jsonl').exists()


def test_a_scenario_file_ros_would_refuse_is_refused_before_anything_runs(tmp_path):
    """A user's scenario file with an integer among the doubles of a list: refused at the
    spec's check, naming the file and the parameter, as the nodes and the scripts would."""
    bad = tmp_path / 'mine.yaml'
    bad.write_text((Path(__file__).resolve().parents[2] / 'params' / 'nominal.yaml').read_text()
                   + '    vehicle:\n      r_g: [0, 0.0, 0.0]\n')
    with pytest.raises(ConfigError, match=rf'^{bad}: vehicle\.r_g: ROS 2 cannot read this params file'):
        run_sweep(dict(SPEC, scenarios=[str(bad)]), tmp_path / 's', workers=1, progress=False)
    assert not (tmp_path / 's' / 'results.jsonl').exists()


def test_another_spec_into_the_same_dir_is_an_error(tmp_path):
    run_sweep(dict(SPEC, controllers=['bs'], scenarios=['nominal'], draws=1), tmp_path / 's', workers=1,
              progress=False)
    with pytest.raises(ConfigError, match='another spec'):
        run_sweep(dict(SPEC, controllers=['abs'], scenarios=['nominal'], draws=1), tmp_path / 's', workers=1,
                  progress=False)


def test_an_external_scheduler_gives_the_local_table(tmp_path):
    bindir = Path(sys.executable).parent
    port = 20000 + os.getpid() % 20000
    address = f'tcp://127.0.0.1:{port}'
    procs = [subprocess.Popen([str(bindir / 'dask'), 'scheduler', '--host', '127.0.0.1', '--port', str(port),
                               '--no-dashboard'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:  # (the worker starts beside the scheduler, and connects once the scheduler listens)
        procs.append(subprocess.Popen([str(bindir / 'dask'), 'worker', address, '--nthreads', '1',
                                       '--no-dashboard'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, timeout=60) as c:
            c.wait_for_workers(1, timeout=60)
        spec = dict(SPEC, scenarios=['nominal'], draws=2)
        remote = run_sweep(spec, tmp_path / 'remote', scheduler=address, progress=False)
        # the same cases through the worker's own call, in this process (a local cluster gives
        # these rows too: test_local_cluster_rows_are_paired_and_equal_uwv_batch)
        from uwv_sim.sweep import run_one

        local = [run_one(c, spec) for c in cases(load_spec(spec))]
        a = {r['case_id']: r for r in remote}
        b = {r['case_id']: r for r in local}
        assert set(a) == set(b) and len(a) == 4
        for k in a:
            for m in ('rmse_z_m', 'rmse_psi_deg', 'int_z', 'int_psi'):
                assert np.isclose(a[k][m], b[k][m], rtol=0, atol=0) or (np.isnan(a[k][m]) and np.isnan(b[k][m]))
    finally:
        for p in procs:  # the scheduler first: a worker that has run cases took 8 s to close after it
            p.terminate()
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


@pytest.mark.parametrize('address, text', [
    ('tcp://127.0.0.1:PORT', 'Timed out trying to connect to tcp://127.0.0.1:PORT after 2 s (is a Dask scheduler '
                             'running there, and reachable from here?'),
    ('bogus://127.0.0.1:1', "unknown address scheme 'bogus'"),
])
def test_a_scheduler_that_is_not_there_is_one_line(tmp_path, address, text):
    """``--scheduler`` at a port no one listens on: Dask waits its connect timeout, then raised
    an OSError that the command took for a full disk (`cannot write DIR (None)`). Now one line
    naming the option, exit 2."""
    import socket

    with socket.socket() as s:  # a port free a moment ago: nothing listens there
        s.bind(('127.0.0.1', 0))
        port = s.getsockname()[1]
    address, text = address.replace('PORT', str(port)), text.replace('PORT', str(port))
    (tmp_path / 'spec.yaml').write_text(yaml.safe_dump(dict(SPEC, scenarios=['nominal'], draws=1)))
    env = dict(os.environ, DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT='2s')
    out = subprocess.run([sys.executable, '-m', 'uwv_sim.sweep', str(tmp_path / 'spec.yaml'), '--out',
                          str(tmp_path / 's'), '--scheduler', address, '--no-progress'], env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'uwv-sweep: --scheduler {address}: '), out.stderr
    assert text in lines[0]


def test_the_paper_mc_spec_is_valid():
    spec = load_spec(yaml.safe_load((Path(__file__).resolve().parents[2] / 'params/sweeps/paper_mc.yaml').read_text()))
    assert len(cases(spec)) == 12 * 100
    ov = overrides_for(spec, 'parametric', {v.key: 0.9 for v in spec.vary})
    assert ov['realism']['thrust_gain'] == [0.9] * 6
    assert ov['realism']['damping_linear_scale'][2] == 0.9 and ov['realism']['damping_linear_scale'][0] == 1.5


def test_a_sweep_compares_observers_paired(tmp_path, monkeypatch):
    """``observers``: each case runs with each observer (the example plugin on PYTHONPATH,
    which the Dask workers inherit); the rows say which, the plugin's row equals the in-process
    run of its case, and the summary pairs each observer with the AGSTA-ESO."""
    from uwv_sim import load_case, run_case

    examples = str(Path(__file__).resolve().parents[2] / 'examples')
    monkeypatch.setenv('PYTHONPATH', examples + os.pathsep + os.environ.get('PYTHONPATH', ''))
    monkeypatch.syspath_prepend(examples)
    spec = {'scenarios': ['parametric'], 'controllers': ['abs'], 'observers': ['agsta_eso', 'linear_eso:LinearEso'],
            'seeds': [1], 'duration': 3.0, 'draws': 2, 'vary': {'plant.net_buoyancy_scale': {'uniform': [1.0, 2.5]}}}
    rows = run_sweep(spec, tmp_path / 's', workers=2, progress=False)
    assert len(rows) == 4 and all(r['status'] == 'ok' for r in rows), [r['status'] for r in rows]
    table = _table(tmp_path / 's')
    assert set(table) == {'parametric|abs|1|0', 'parametric|abs|1|1', 'parametric|abs@linear_eso:LinearEso|1|0',
                          'parametric|abs@linear_eso:LinearEso|1|1'}
    r = table['parametric|abs@linear_eso:LinearEso|1|1']
    assert r['observer'] == 'linear_eso:LinearEso'
    assert r['plant.net_buoyancy_scale'] == table['parametric|abs|1|1']['plant.net_buoyancy_scale']  # paired
    ref = run_case(load_case('parametric', 'abs', duration=3.0, seed=1, observer='linear_eso:LinearEso',
                             overrides={'plant': {'net_buoyancy_scale': r['plant.net_buoyancy_scale']}})).metrics()
    for k in ('rmse_z_m', 'rmse_psi_deg', 'rmse_z_true_m'):
        assert r[k] == pytest.approx(ref[k], rel=1e-9, abs=1e-12)
    summary = (tmp_path / 's' / 'summary.md').read_text()
    assert '| parametric | ABS + linear_eso:LinearEso | 2 |' in summary
    assert '| parametric | ABS: linear_eso:LinearEso / agsta_eso | rmse_z_m |' in summary
    assert '(none: the spec has no adaptive law with its partner' in summary  # ABS without BS


@pytest.mark.parametrize('observers, text', [(['kalman'], 'observer: unknown observer'),
                                             (['agsta_eso', 'agsta_eso'], 'observers: expected each observer once'),
                                             ('agsta_eso', 'observers: expected a non-empty list')])
def test_a_bad_observers_list_is_an_error_naming_it(observers, text):
    with pytest.raises(ConfigError, match=text):
        load_spec(dict(SPEC, observers=observers))


def test_a_line_cut_at_the_end_of_the_journal_costs_only_its_own_case(tmp_path):
    """A kill or a full disk can leave the journal's last line cut; the next run ends that line
    before it appends, so its own first result is not glued to it (and lost again)."""
    spec = dict(SPEC, controllers=['bs'], scenarios=['nominal'], draws=3)
    out = tmp_path / 's'
    first = run_sweep(spec, out, workers=1, progress=False)
    journal = out / 'results.jsonl'
    lines = journal.read_text().splitlines()
    assert len(lines) == 3
    journal.write_text(lines[0] + '\n' + lines[1][: len(lines[1]) // 2])  # case 2 cut, case 3 never written
    again = run_sweep(spec, out, workers=1, progress=False)
    parsed = []
    for line in journal.read_text().splitlines():
        try:
            parsed.append(json.loads(line)['case_id'])
        except ValueError:
            parsed.append(None)
    assert parsed.count(None) == 1  # the cut line, alone on its line
    assert sorted(c for c in parsed if c) == sorted(r['case_id'] for r in first)  # each case once, whole
    assert {r['case_id']: r['rmse_z_m'] for r in again} == {r['case_id']: r['rmse_z_m'] for r in first}


def test_a_full_disk_is_one_line_naming_what_is_kept(tmp_path, capsys):
    from uwv_sim.sweep import main

    disk = tmp_path / 'disk'
    disk.mkdir()
    mount = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=64k', 'tmpfs', str(disk)], capture_output=True,
                           text=True)
    if mount.returncode != 0:
        pytest.skip(f'cannot mount a tmpfs here (root is needed): {mount.stderr.strip()}')
    try:
        spec = tmp_path / 'spec.yaml'
        spec.write_text(yaml.safe_dump(dict(SPEC, controllers=['bs', 'abs'], scenarios=['nominal'], draws=20)))
        assert main([str(spec), '--out', str(disk / 'sw'), '--workers', '1', '--no-progress']) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert err[-1].startswith('uwv-sweep: cannot write ') and '(No space left on device)' in err[-1]
        assert err[-1].endswith(f'{disk / "sw" / "results.jsonl"}, and the same command goes on from them')
    finally:
        subprocess.run(['umount', '-l', str(disk)], capture_output=True)


DEEP_HANG = '''
from my_pid import PidController


class DeepHang(PidController):
    """The example PID with a bug: its step never returns once the vehicle is deeper than 0.25 m."""

    def step(self, eta, *args):
        while eta[2] > 0.25:
            pass
        return super().step(eta, *args)
'''


def _deep_hang_plugin(tmp_path: Path) -> Path:
    """A folder for PYTHONPATH with the example PID (as my_pid) and DEEP_HANG (deep_hang)."""
    import shutil

    plugins = tmp_path / 'plugins'
    plugins.mkdir()
    shutil.copy(Path(__file__).resolve().parents[2] / 'examples' / 'pid_controller.py', plugins / 'my_pid.py')
    (plugins / 'deep_hang.py').write_text(DEEP_HANG)
    return plugins


def test_a_case_that_never_ends_is_a_timeout_row_and_the_sweep_finishes(tmp_path, monkeypatch):
    """A plugin law that hangs in one draw (the vehicle starting at 0.5 m): without a limit the
    sweep waits for that case for ever. With ``case_timeout`` each case runs in a child of its
    worker, killed at the limit: the case is a row ``timeout: ...``, the other draw is whole and
    equals its run in this process to the bit, and the sweep ends."""
    from uwv_sim import load_case, run_case

    plugins = _deep_hang_plugin(tmp_path)
    monkeypatch.setenv('PYTHONPATH', str(plugins) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    monkeypatch.syspath_prepend(str(plugins))
    spec = {'scenarios': ['nominal'], 'controllers': ['deep_hang:DeepHang'], 'seeds': [1], 'duration': 2.0,
            'draws': 2, 'case_timeout': 3, 'vary': {'scenario.initial_eta[2]': {'values': [0.0, 0.5]}}}
    t0 = time.monotonic()
    rows = run_sweep(spec, tmp_path / 's', workers=2, progress=False)
    assert time.monotonic() - t0 < 40.0
    by_draw = {r['scenario.initial_eta[2]']: r for r in rows}
    assert by_draw[0.5]['status'] == 'timeout: no result after 3 s (its process was killed)'
    assert np.isnan(by_draw[0.5]['rmse_z_m']) and by_draw[0.5]['wall_s'] >= 3.0
    ok = by_draw[0.0]
    assert ok['status'] == 'ok', ok
    ref = run_case(load_case('nominal', 'deep_hang:DeepHang', duration=2.0, seed=1,
                             overrides={'scenario': {'initial_eta': [0.0] * 6}})).metrics()
    for k in ('rmse_z_m', 'rmse_psi_deg', 'int_z', 'rmse_z_true_m'):  # (a 2 s run has no INT: NaN in both)
        assert ok[k] == ref[k] or (np.isnan(ok[k]) and np.isnan(ref[k])), k


def _family(pid: int) -> dict[int, int]:
    """Every descendant of ``pid`` -> its depth below it (1: a child), from /proc."""
    out: dict[int, int] = {}
    todo = [(pid, 0)]
    while todo:
        parent, depth = todo.pop()
        for task in Path(f'/proc/{parent}/task').glob('*'):
            try:
                kids = [int(k) for k in (task / 'children').read_text().split()]
            except OSError:
                continue
            for k in kids:
                if k not in out:
                    out[k] = depth + 1
                    todo.append((k, depth + 1))
    return out


def _left_running(pids, within: float = 10.0) -> list[int]:
    """Those of ``pids`` still running after up to ``within`` seconds."""
    end = time.monotonic() + within
    while time.monotonic() < end and any(Path(f'/proc/{p}').exists() for p in pids):
        time.sleep(0.2)
    return [p for p in pids if Path(f'/proc/{p}').exists()]


def _kill(*pids: int) -> None:
    for p in pids:
        try:
            os.kill(p, signal.SIGKILL)
        except ProcessLookupError:
            pass


def test_a_case_that_never_ends_dies_with_its_sweep(tmp_path):
    """The sweep stopped (SIGTERM) while a case hangs in its child (the sweep -> its worker ->
    the case's child): the child goes with its worker (the kernel's parent-death signal),
    instead of spinning on at 100 % of a core as an orphan, as it did."""
    plugins = _deep_hang_plugin(tmp_path)
    spec = {'scenarios': ['nominal'], 'controllers': ['deep_hang:DeepHang'], 'seeds': [1], 'duration': 2.0,
            'case_timeout': 300, 'vary': {'scenario.initial_eta[2]': {'values': [0.5]}}}
    (tmp_path / 'spec.yaml').write_text(yaml.safe_dump(spec))
    env = dict(os.environ, PYTHONPATH=str(plugins) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    proc = subprocess.Popen([sys.executable, '-m', 'uwv_sim.sweep', str(tmp_path / 'spec.yaml'), '--out',
                             str(tmp_path / 's'), '--workers', '1', '--no-progress'], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    family: dict[int, int] = {}
    try:
        end = time.monotonic() + 90
        while time.monotonic() < end and proc.poll() is None and max(family.values(), default=0) < 2:
            time.sleep(0.2)
            family = _family(proc.pid)
        cases = [p for p, depth in family.items() if depth >= 2]
        assert cases, f'no case child appeared: {family}'
        time.sleep(1.0)  # well inside the case's dead loop
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
        left = _left_running(family)
        assert not left, f'left running: {left} of {family}'
    finally:
        _kill(proc.pid, *family)


def test_ctrl_c_ends_a_sweep_held_by_a_case_that_never_ends(tmp_path):
    """No case_timeout, one draw of two hangs: Ctrl-C (SIGINT) ends the sweep within seconds
    (Dask's nanny kills the busy worker), exit 130 with one line saying what is kept, no
    traceback, nothing left running; the draw that finished is in the journal, whole."""
    plugins = _deep_hang_plugin(tmp_path)
    spec = {'scenarios': ['nominal'], 'controllers': ['deep_hang:DeepHang'], 'seeds': [1], 'duration': 2.0,
            'draws': 2, 'vary': {'scenario.initial_eta[2]': {'values': [0.0, 0.5]}}}
    (tmp_path / 'spec.yaml').write_text(yaml.safe_dump(spec))
    env = dict(os.environ, PYTHONPATH=str(plugins) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    out = tmp_path / 's'
    proc = subprocess.Popen([sys.executable, '-m', 'uwv_sim.sweep', str(tmp_path / 'spec.yaml'), '--out', str(out),
                             '--workers', '2', '--no-progress'], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    family: dict[int, int] = {}
    try:
        end = time.monotonic() + 90
        while time.monotonic() < end and proc.poll() is None:
            journal = out / 'results.jsonl'
            if journal.exists() and journal.read_text().count('\n') >= 1:
                break  # the draw that ends has ended; the other hangs
            time.sleep(0.2)
        family = _family(proc.pid)
        time.sleep(1.0)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        try:
            err = proc.communicate(timeout=60)[1]
        except subprocess.TimeoutExpired:  # (once, in a loaded side-by-side part: say where it was)
            alive_then = {}
            for p in [proc.pid, *family]:
                try:
                    stat = Path(f'/proc/{p}/stat').read_text().rsplit(')', 1)[1].split()[0]
                    cmd = Path(f'/proc/{p}/cmdline').read_bytes().replace(b'\0', b' ').decode()[:120]
                    alive_then[p] = f'{stat} {cmd}'
                except OSError:
                    pass
            proc.kill()
            err = proc.communicate(timeout=10)[1]
            pytest.fail(f'the sweep did not end within 60 s of SIGINT; its processes then {alive_then}; '
                        f'its stderr: {err[-3000:]}')
        assert time.monotonic() - t0 < 20.0
        assert proc.returncode == 130, err
        assert 'Traceback' not in err, err
        kept = f'uwv-sweep: interrupted; 1 finished case is kept in {out}/results.jsonl'
        assert err.strip().splitlines()[-1] == kept + ', and the same command goes on from them', err
        [row] = [json.loads(line) for line in (out / 'results.jsonl').read_text().splitlines()]
        assert row['scenario.initial_eta[2]'] == 0.0 and row['status'] == 'ok'
        assert not _left_running(family)
    finally:
        _kill(proc.pid, *family)
