"""A full garbage collection during a node's loop does not stall it:
``uwv_ros.node.freeze_start_up`` (called by ``serve`` before the loop) moves what the start
made to the collector's permanent generation.

One fresh process with a real node's modules and the core's kernels loaded (the
start-up's objects) times a full collection before and after the freeze. Measured here:
64-94 ms before (25-27 ms in a faster hour), 0.2-1.1 ms after. The test asks for a ratio of at
least 10 (the best of three before against the worst of three after), measured in one run,
and that what the loop makes afterwards is still collected."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytest.importorskip('rclpy')

CHILD = r'''
import gc, json, time
import uwv_observer.nodes.observer_node  # the modules of a real node
from uwv_sim.warmup import warm_up
from uwv_ros.node import freeze_start_up
warm_up()  # the kernels, as each node loads its own

def full() -> float:
    t = time.perf_counter()
    gc.collect()
    return time.perf_counter() - t

before = [full() for _ in range(3)]
tracked = len(gc.get_objects())
freeze_start_up()
after = [full() for _ in range(3)]
class Cycle:
    pass
a, b = Cycle(), Cycle()
a.other, b.other = b, a  # garbage the loop makes: a cycle, found only by a collection
del a, b
found = gc.collect()
print(json.dumps({'before': before, 'after': after, 'tracked': tracked, 'frozen': gc.get_freeze_count(),
                  'found': found}))
'''


def test_a_full_collection_after_the_start_is_frozen_is_cheap_and_still_collects():
    out = subprocess.run([sys.executable, '-c', CHILD], capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r['frozen'] >= 0.9 * r['tracked'] > 50_000, r  # the start's objects, frozen
    assert min(r['before']) >= 10 * max(r['after']), r
    assert r['found'] >= 2, r  # the loop's own cycle is still collected
