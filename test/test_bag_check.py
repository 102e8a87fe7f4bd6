"""The supervisor's bag check (uwv_bringup.launch.completeness) on bag folders made here: an
unclosed bag, a short one, one with a foreign publisher's messages."""

from __future__ import annotations

from uwv_bringup.launch import completeness

META = """rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  topics_with_message_count:
  - topic_metadata: {{name: /uwv/odom, type: nav_msgs/msg/Odometry}}
    message_count: {odom}
  - topic_metadata: {{name: /clock, type: rosgraph_msgs/msg/Clock}}
    message_count: {clock}
"""


def test_an_unclosed_bag_is_named_as_such(tmp_path):
    (tmp_path / 'bag').mkdir()
    (tmp_path / 'bag' / 'bag_0.mcap').write_bytes(b'\x89MCAP0\r\n')  # what a killed recorder leaves
    assert completeness(tmp_path / 'bag', {'uwv_estimator': {'/uwv/odom': 10}}, None, True) == [
        'the bag has no metadata.yaml (the recorder did not close it)']


def test_short_and_foreign_counts_are_named_per_topic_and_publisher(tmp_path):
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'metadata.yaml').write_text(META.format(odom=7, clock=12))
    published = {'uwv_estimator': {'/uwv/odom': 10}, 'uwv_sim': {'/clock': 10}}
    assert completeness(bag, published, {'steps': 10}, True) == [
        '/uwv/odom: 7 of 10 messages in the bag (published by uwv_estimator)',
        '/clock: 12 messages in the bag, 10 published by uwv_sim: 2 from a foreign publisher']
    (bag / 'metadata.yaml').write_text(META.format(odom=10, clock=10))
    assert completeness(bag, published, {'steps': 10}, True) == []
    # lockstep: a node that published fewer than one per step is named against the steps
    assert completeness(bag, published, {'steps': 11}, True) == [
        '/uwv/odom: uwv_estimator published 10 messages in 11 steps (expected 11)',
        '/clock: uwv_sim published 10 messages in 11 steps (expected 11)']
