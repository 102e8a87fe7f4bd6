"""The ways the supervisor starts the nodes give the same run (issue 11).

Forked after the shared warm-up (the default), started as fresh executables (UWV_START=exec),
or composed (the six nodes of the loop in one process, --composed): the lockstep bags hold
the same numbers to the last bit. A composed process that dies fails the run naming it.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from uwv_analysis.bagio import read_bag

pytestmark = [pytest.mark.process, pytest.mark.ros]

ARGS = ('parametric', 'anlpd', '--duration', '1.5', '--seed', '7')


def _same(a, b) -> None:
    assert np.array_equal(a.t, b.t)
    assert sorted(a.series) == sorted(b.series)
    for name in a.series:
        assert np.array_equal(a.series[name], b.series[name], equal_nan=True), name  # bit-identical


def test_fork_exec_and_composed_give_the_same_lockstep_bag(start_run):
    fork = start_run(*ARGS, bag='fork')
    assert fork.wait(timeout=120) == 0, fork.stderr
    execd = start_run(*ARGS, bag='exec', env_extra={'UWV_START': 'exec'})
    assert execd.wait(timeout=120) == 0, execd.stderr
    comp = start_run(*ARGS, '--composed', bag='composed')
    assert comp.wait(timeout=120) == 0, comp.stderr
    a, b, c = (read_bag(r.bag) for r in (fork, execd, comp))
    assert a.t.size == 150
    _same(a, b)
    _same(a, c)
    # composed: two processes, and the one log holds every node's publication counts
    assert sorted(comp.pids()) == ['uwv_composed', 'uwv_recorder']
    log = (comp.logs / 'uwv_composed.log').read_text()
    for node in ('uwv_sim', 'uwv_estimator', 'uwv_trajectory', 'uwv_observer', 'uwv_controller', 'uwv_allocator'):
        assert f'{node}: published ' in log
    assert len(fork.pids()) == 7


def test_composed_process_killed_mid_run_fails_the_run_naming_it(start_run):
    run = start_run('nominal', 'bs', '--duration', '60', '--composed')
    run.wait_running()
    time.sleep(1.0)
    t0 = time.monotonic()
    os.kill(run.pids()['uwv_composed'], signal.SIGKILL)
    rc = run.wait(timeout=60)
    assert rc == 1 and time.monotonic() - t0 < 15.0, run.stderr
    assert 'uwv_composed died (killed by signal 9)' in run.stderr
    assert read_bag(run.bag).t.size > 50  # the recorder closed what it had


def test_composed_bad_parameter_is_a_configuration_error_naming_it(start_run, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    observer:\n      anlpd:\n        Lambda: [1.0, 1.0]\n')
    run = start_run('nominal', 'anlpd', '--composed', '--params', str(bad))
    rc = run.wait(timeout=60)
    assert rc == 2, run.stderr
    assert run.stderr.strip().splitlines()[-1].startswith('uwv_observer: '), run.stderr
    assert 'Lambda' in run.stderr.strip().splitlines()[-1]


def _segments() -> set[str]:
    return {p.name for p in Path('/dev/shm').glob('fastrtps_*')} if Path('/dev/shm').is_dir() else set()


def test_a_run_leaves_no_shared_memory_segments_behind(start_run):
    """The nodes leave without rclpy's shutdown under the supervisor (UWV_FAST_EXIT); the
    supervisor then removes the Fast DDS segments of its gone processes."""
    before = _segments()
    run = start_run('nominal', 'bs', '--duration', '0.5')
    assert run.wait(timeout=120) == 0, run.stderr
    assert not (_segments() - before)
