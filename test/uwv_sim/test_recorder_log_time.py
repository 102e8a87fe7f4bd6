"""The recorder's log time of an unstamped message: the step it was published in."""

from __future__ import annotations

from uwv_ros import graph
from uwv_sim.nodes.recorder_node import LogTime

MS = 1_000_000


def test_the_gains_take_the_stamp_of_the_estimate_not_a_late_clock():
    """The observer's estimate for t_k (and its gains) reach the recorder before the
    simulator's /clock t_k: the gains are logged at t_k, not at t_{k-1}."""
    lt = LogTime(graph.TOPICS)
    lt.stamped('/clock', 10 * MS)
    lt.stamped('/uwv/disturbance_estimate', 10 * MS)
    assert lt.unstamped('/uwv/observer/gains') == 10 * MS
    lt.stamped('/uwv/disturbance_estimate', 20 * MS)  # before /clock 20 ms
    assert lt.unstamped('/uwv/observer/gains') == 20 * MS
    lt.stamped('/clock', 20 * MS)
    assert lt.unstamped('/uwv/observer/gains') == 20 * MS


def test_only_the_publishers_own_stamps_and_the_clock_count_and_time_never_goes_back():
    lt = LogTime(graph.TOPICS)
    assert lt.unstamped('/uwv/observer/gains') == 0  # nothing heard yet
    lt.stamped('/uwv/thrusters/cmd', 50 * MS)  # the allocator's, not the observer's
    assert lt.unstamped('/uwv/observer/gains') == 0
    lt.stamped('/clock', 30 * MS)
    assert lt.unstamped('/uwv/observer/gains') == 30 * MS
    lt.stamped('/uwv/disturbance_estimate', 40 * MS)
    lt.stamped('/uwv/disturbance_estimate', 20 * MS)  # an older one, late (realtime)
    assert lt.unstamped('/uwv/observer/gains') == 40 * MS
    # the simulator's status: its newest stamp (the last step's ground truth), or the clock
    lt.stamped('/uwv/ground_truth/odom', 60 * MS)
    assert lt.unstamped('/uwv/sim/status') == 60 * MS
