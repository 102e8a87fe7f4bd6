"""The yardstick of issue 11 (benchmarks/ros_ring.py) completes: a ring of real processes over
DDS on this host, free-running and paced. Not a timing test: only that it runs to its end
and reports numbers that make sense (the ratios are the benchmark's, not the suite's)."""

from __future__ import annotations

import sys

import pytest

from test.process.conftest import ROOT

# (its `fastdds shm clean` removes only the segments of dead processes, as every run's
# supervisor does in the tests beside it)
pytestmark = [pytest.mark.process, pytest.mark.ros]


@pytest.fixture
def ros_ring(ros_env, monkeypatch):
    for key in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_DOMAIN_ID'):
        monkeypatch.setenv(key, ros_env[key])
    monkeypatch.syspath_prepend(str(ROOT / 'benchmarks'))
    import ros_ring

    yield ros_ring
    sys.modules.pop('ros_ring', None)


def test_the_five_process_ring_completes_its_cycles(ros_ring):
    """The 5-process ring with the critical path's types, all of whose hops must match before
    its one ping goes out (a ping sent earlier was lost, and the ring waited 120 s); and the
    same ring paced at 100 Hz, the realtime floor."""
    cps = ros_ring.ring(300, 'events', 'pipeline')
    assert 20.0 < cps < 100_000.0, cps  # 300-1500 cycles/s here
    out = ros_ring.ring(50, 'events', 'pipeline', paced=100.0)
    assert out['cycles'] >= 50, out
    assert 0.0 < out['p50_ms'] <= out['p99_ms'] <= out['max_ms'] < 1000.0, out



def test_a_ring_whose_first_ping_is_lost_sends_it_again_and_counts_only_its_own(ros_ring, monkeypatch):
    """The first ping lost on the way (in a fresh clone's suite, 2026-12-17, no ping came back
    in 120 s although every hop had its writer and reader in the graph): member 0 sends a new
    one each second until one is back, and takes back only the one it sent last."""
    monkeypatch.setenv('UWV_RING_DROP_FIRST', '2')
    out = ros_ring.ring_result(300, 'events', 'pipeline')
    assert out['cycles'] == 300 and out['first_pings'] >= 2, out
    assert 20.0 < out['cycles_per_s'] < 100_000.0, out
