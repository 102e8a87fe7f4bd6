"""The first log call of a node does not stall its loop: ``uwv_ros.node.warm_log_callers``
(called by ``serve`` before the loop) does the expensive part of rclpy's caller lookup first.

Two fresh processes with the observer node's modules loaded each time their first rclpy
warning: one cold, one after the warm-up. Measured here: 51-52 ms cold (the first
``inspect.getframeinfo`` maps every loaded module to its file), 4 ms warm. The test asks for a
ratio of at least 4 between the two (the best cold of two against the worst warm of two),
measured in one run, in CPU time: the work the call does, not the moments the process waited
for a core (in a suite of 2026-12-17 the worst warm call took 25.8 ms of wall time against a
cold one's 93 ms, a ratio of 3.6)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytest.importorskip('rclpy')

CHILD = r'''
import json, sys, time
import uwv_observer.nodes.observer_node  # the modules of a real node
from rclpy.impl.rcutils_logger import RcutilsLogger
from uwv_ros.node import warm_log_callers
if sys.argv[1] == 'warm':
    warm_log_callers()
log = RcutilsLogger('uwv_test_log_callers')
t, c = time.perf_counter(), time.process_time()
log.warning('first', throttle_duration_sec=1.0)
first, cpu = time.perf_counter() - t, time.process_time() - c
print(json.dumps({'first_s': first, 'cpu_s': cpu, 'modules': len(sys.modules)}))
'''


def _first_warning(mode: str) -> dict:
    out = subprocess.run([sys.executable, '-c', CHILD, mode], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.alone  # a few ms of CPU: beside another test, a warm first warning took 16 ms (wall) once in CI
def test_the_first_warning_after_the_warm_up_is_cheap():
    cold = min(_first_warning('cold')['cpu_s'] for _ in range(2))
    warm = max(_first_warning('warm')['cpu_s'] for _ in range(2))
    assert cold >= 4 * warm, (cold, warm)
