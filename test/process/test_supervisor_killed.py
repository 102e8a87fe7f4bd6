"""The supervisor itself killed (SIGKILL, the OOM killer): its nodes do not run on without it.

Each node has the kernel's parent-death signal (``uwv_bringup.launch.die_with_parent``): when
the process that started it dies, it gets SIGTERM and stops as on Ctrl-C, so the recorder
closes the bag. Without it all seven nodes of a realtime run went on running (measured).
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from test.process.conftest import ROOT, alive

pytestmark = [pytest.mark.process, pytest.mark.ros]


def _pids(logs: Path) -> dict[str, int]:
    f = logs / 'pids'
    return {n: int(p) for n, p in (ln.split() for ln in f.read_text().splitlines())} if f.exists() else {}


def _gone_within(pids: dict[str, int], seconds: float) -> list[str]:
    """The names of the processes still alive after ``seconds`` (waiting for all to go)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        left = [n for n, p in pids.items() if alive(p) and not _zombie(p)]
        if not left:
            return []
        time.sleep(0.1)
    return [n for n, p in pids.items() if alive(p) and not _zombie(p)]


def _zombie(pid: int) -> bool:
    try:
        return 'State:\tZ' in Path(f'/proc/{pid}/status').read_text()
    except OSError:
        return False


def _script(name: str, *args: str, env: dict[str, str]) -> subprocess.Popen:
    """One of the user's scripts, its output on pipes (a terminal the tests can take away)."""
    return subprocess.Popen(['bash', str(ROOT / 'scripts' / name), *args], env=env, stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _wait_for_pids(find, at_least: int, timeout: float = 90.0) -> dict[str, int]:
    """``find()`` (name -> PID of the nodes started so far) once it has ``at_least`` of them."""
    end, pids = time.monotonic() + timeout, {}
    while len(pids) < at_least and time.monotonic() < end:
        pids = find()
        time.sleep(0.1)
    assert len(pids) >= at_least, pids
    return pids


def _paper_pids(out: Path) -> dict[str, int]:
    """Every node of every run_paper case so far (composed: two processes a case)."""
    return {f'{d.name}:{n}': p for d in out.glob('*.logs') for n, p in _pids(d).items()}


def _kill_left(pids: dict[str, int]) -> None:
    for pid in pids.values():
        if alive(pid):
            os.kill(pid, signal.SIGKILL)


@pytest.mark.parametrize('mode', [(), ('--composed',), ('--realtime',)])
def test_the_nodes_stop_when_run_scenario_is_killed(start_run, mode):
    run = start_run('nominal', 'abs', '--duration', '600', *mode)
    run.wait_running()
    time.sleep(0.5)
    pids = run.pids()
    assert len(pids) == (2 if mode == ('--composed',) else 7)
    # each forked node named for top and ps (uwv_ros.heartbeat.name_process)
    comm = {n: Path(f'/proc/{p}/comm').read_text().strip() for n, p in pids.items()}
    assert comm == {n: n.replace('_', '-') for n in pids}, comm
    run.proc.kill()  # the supervisor (run_scenario.sh execs it)
    run.proc.wait(timeout=10)
    try:
        left = _gone_within(pids, 15.0)
        assert not left, f'still running without their supervisor: {left}'
        # they stopped as on Ctrl-C: the recorder closed the bag
        assert (run.bag / 'metadata.yaml').is_file()
    finally:
        _kill_left(pids)


def test_the_nodes_stop_when_run_vehicle_is_killed(ros_env, tmp_path):
    bag = tmp_path / 'bag'
    proc = _script('run_vehicle.sh', 'abs', '--bag', str(bag), env=ros_env)
    pids: dict[str, int] = {}
    try:
        pids = _wait_for_pids(lambda: _pids(Path(f'{bag}.logs')), 6)  # five nodes of the loop and the recorder
        time.sleep(2.0)  # the nodes up, waiting for the drivers
        proc.kill()
        proc.wait(timeout=10)
        left = _gone_within(pids, 15.0)
        assert not left, f'still running without their supervisor: {left}'
    finally:
        if proc.poll() is None:
            proc.kill()
        _kill_left(pids)


def test_the_cases_stop_when_run_paper_is_killed(ros_env, tmp_path):
    """run_paper.sh forks a supervisor per case; killed, its cases stop their nodes."""
    out = tmp_path / 'paper'
    proc = _script('run_paper.sh', '--duration', '600', '--jobs', '2', '--out', str(out), env=ros_env)
    pids: dict[str, int] = {}
    try:
        pids = _wait_for_pids(lambda: _paper_pids(out), 4)  # two cases under way
        time.sleep(1.0)
        proc.kill()
        proc.wait(timeout=10)
        left = _gone_within(pids, 20.0)
        assert not left, f'still running without run_paper: {left}'
    finally:
        if proc.poll() is None:
            proc.kill()
        _kill_left(pids)
    # the case supervisors themselves (children of run_paper) go too, once they have stopped
    # their nodes and checked their bags
    end = time.monotonic() + 30
    while time.monotonic() < end:
        mine = subprocess.run(['pgrep', '-f', f'uwv_bringup.paper.*{out}'], capture_output=True, text=True).stdout
        sups = {f'case {p}': int(p) for p in mine.split()}
        if not _gone_within(sups, 0.0):
            break
        time.sleep(0.2)
    assert not _gone_within(sups, 0.0), sups


def _hang_up(proc: subprocess.Popen) -> None:
    """What a dropped ssh session does to a script in its terminal: the terminal is gone (every
    write to it fails: here the pipes' read ends are closed) and the script gets SIGHUP."""
    proc.stdout.close()
    proc.stderr.close()
    proc.send_signal(signal.SIGHUP)


def test_a_hang_up_with_the_terminal_gone_stops_run_scenario_cleanly(ros_env, tmp_path):
    bag = tmp_path / 'bag'
    proc = _script('run_scenario.sh', 'nominal', 'abs', '--realtime', '--duration', '600', '--bag', str(bag),
                   env=ros_env)
    logs = Path(f'{bag}.logs')
    pids: dict[str, int] = {}
    try:
        sim_log, end = logs / 'uwv_sim.log', time.monotonic() + 60
        while not (sim_log.exists() and 'all nodes ready' in sim_log.read_text()) and time.monotonic() < end:
            time.sleep(0.1)
        pids = _wait_for_pids(lambda: _pids(logs), 7)
        time.sleep(1.0)
        _hang_up(proc)
        assert proc.wait(timeout=30) == 130  # as Ctrl-C, not killed by the signal or by a write
        assert not _gone_within(pids, 5.0)
        assert (bag / 'metadata.yaml').is_file()
        # what it said went to its log, the terminal being gone
        said = (logs / 'supervisor.log').read_text()
        assert 'interrupted (SIGHUP), stopping every node' in said and f'stopped; bag {bag}' in said, said
        assert 'Traceback' not in said
    finally:
        if proc.poll() is None:
            proc.kill()
        _kill_left(pids)


def test_a_hang_up_with_the_terminal_gone_stops_run_vehicle_in_order(ros_env, tmp_path):
    bag = tmp_path / 'bag'
    proc = _script('run_vehicle.sh', 'abs', '--bag', str(bag), env=ros_env)
    logs = Path(f'{bag}.logs')
    pids: dict[str, int] = {}
    try:
        pids = _wait_for_pids(lambda: _pids(logs), 6)
        time.sleep(2.0)
        _hang_up(proc)
        assert proc.wait(timeout=30) == 130
        assert not _gone_within(pids, 5.0)
        said = (logs / 'supervisor.log').read_text()
        assert 'interrupted (SIGHUP) before the loop was connected, stopping every node' in said, said
        assert 'Traceback' not in said
    finally:
        if proc.poll() is None:
            proc.kill()
        _kill_left(pids)


def test_a_hang_up_with_the_terminal_gone_stops_run_paper_and_its_cases(ros_env, tmp_path):
    out = tmp_path / 'paper'
    proc = _script('run_paper.sh', '--duration', '600', '--jobs', '2', '--out', str(out), env=ros_env)
    pids: dict[str, int] = {}
    try:
        pids = _wait_for_pids(lambda: _paper_pids(out), 4)  # two cases under way
        time.sleep(1.0)
        _hang_up(proc)
        assert proc.wait(timeout=60) == 130  # run_paper's code for an interrupted run
        assert not _gone_within(pids, 5.0)
        for logs in out.glob('*.logs'):  # each running case stopped as on Ctrl-C, its bag closed
            said = (logs / 'supervisor.log').read_text()
            assert 'interrupted (SIGINT), stopping every node' in said, said
            assert (out / logs.name.removesuffix('.logs') / 'metadata.yaml').is_file()
    finally:
        if proc.poll() is None:
            proc.kill()
        _kill_left(pids)
