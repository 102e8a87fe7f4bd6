"""The recorder's log time of an unstamped message: the step it was published in."""

from __future__ import annotations

from uwv_ros import graph
from uwv_sim.nodes.recorder_node import LogTime

MS = 1_000_000


def test_the_gains_take_the_stamp_of_the_estimate_whichever_way_the_clock_is_off():
    """The observer's estimate for t_k and its gains reach the recorder before the simulator's
    /clock t_k (early), or after /clock t_k+1 (the estimate woke the controller, and the loop
    went round before the observer published its gains): logged at t_k both times."""
    lt = LogTime(graph.TOPICS)
    lt.stamped('/clock', 10 * MS)
    lt.stamped('/uwv/disturbance_estimate', 10 * MS)
    assert lt.unstamped('/uwv/observer/gains') == 10 * MS
    lt.stamped('/uwv/disturbance_estimate', 20 * MS)  # before /clock 20 ms
    assert lt.unstamped('/uwv/observer/gains') == 20 * MS
    lt.stamped('/clock', 20 * MS)
    lt.stamped('/uwv/disturbance_estimate', 30 * MS)
    lt.stamped('/clock', 30 * MS)
    lt.stamped('/clock', 40 * MS)  # the loop went round before the gains of 30 ms came
    assert lt.unstamped('/uwv/observer/gains') == 30 * MS


def test_the_clock_until_the_publisher_has_stamped_and_never_back_in_time():
    lt = LogTime(graph.TOPICS)
    assert lt.unstamped('/uwv/observer/gains') == 0  # nothing heard yet
    lt.stamped('/uwv/thrusters/cmd', 50 * MS)  # the allocator's, not the observer's
    assert lt.unstamped('/uwv/observer/gains') == 0
    lt.stamped('/clock', 30 * MS)
    assert lt.unstamped('/uwv/observer/gains') == 30 * MS
    lt.stamped('/uwv/disturbance_estimate', 40 * MS)
    lt.stamped('/uwv/disturbance_estimate', 20 * MS)  # an older one, late (realtime)
    assert lt.unstamped('/uwv/observer/gains') == 40 * MS
    # the simulator's status: its newest stamp (the last step's ground truth)
    lt.stamped('/uwv/ground_truth/odom', 60 * MS)
    assert lt.unstamped('/uwv/sim/status') == 60 * MS
