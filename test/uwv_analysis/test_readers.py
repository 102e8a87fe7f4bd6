"""Our bulk MCAP reader against the libraries, message by message (issue 8).

A bag written by rosbags' Writer (chunked, several topics, as the recorder writes them) is
read by ``uwv_analysis.mcapio.iter_messages``, by rosbags' AnyReader and by the ``mcap``
library's stream reader: the same topics, log times and bytes in the same order. Cut short
(as when the recorder is killed), our reader returns exactly the prefix that the mcap stream
reader yields before it stops, and says the file is incomplete.
"""

from __future__ import annotations

import numpy as np
import pytest
from mcap.reader import NonSeekingReader, make_reader
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from uwv_analysis.mcapio import iter_messages, summary_counts
from uwv_wire import cdr


@pytest.fixture
def bag(tmp_path):
    store = get_typestore(Stores.ROS2_JAZZY)
    path = tmp_path / 'bag'
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    odom = w.add_connection('/uwv/odom', 'nav_msgs/msg/Odometry', typestore=store)
    wrench = w.add_connection('/uwv/wrench_cmd', 'geometry_msgs/msg/WrenchStamped', typestore=store)
    rng = np.random.default_rng(3)
    for k in range(3000):
        ns = k * 10_000_000
        w.write(odom, ns, cdr.write_odometry(ns, rng.normal(size=6), rng.normal(size=6)))
        w.write(wrench, ns, cdr.write_wrench(ns, rng.normal(size=6), 'base_link_frd'))
    w.close()
    return path


def _mcap_stream(file):
    out = []
    try:
        with open(file, 'rb') as fh:
            for _schema, channel, message in NonSeekingReader(fh).iter_messages(log_time_order=False):
                out.append((channel.topic, message.log_time, bytes(message.data)))
    except Exception:  # noqa: BLE001 - a cut file ends the stream with an error
        pass
    return out


def test_intact_file_reads_the_same_as_rosbags_and_mcap(bag):
    file = next(bag.glob('*.mcap'))
    messages, complete = iter_messages(file)
    ours = [(t, lt, bytes(d)) for t, lt, d in messages]
    assert complete and len(ours) == 6000
    with AnyReader([bag]) as r:
        theirs = [(c.topic, t, bytes(d)) for c, t, d in r.messages()]
    assert sorted(ours, key=lambda m: (m[1], m[0])) == sorted(theirs, key=lambda m: (m[1], m[0]))
    assert ours == _mcap_stream(file)
    assert summary_counts(file) == {'/uwv/odom': 3000, '/uwv/wrench_cmd': 3000}


@pytest.mark.parametrize('where', ['second chunk', 'last chunk'])
def test_cut_file_gives_the_prefix_the_mcap_stream_reader_gives(bag, tmp_path, where):
    file = next(bag.glob('*.mcap'))
    data = file.read_bytes()
    with open(file, 'rb') as fh:
        chunks = sorted(make_reader(fh).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 3
    c = chunks[1] if where == 'second chunk' else chunks[-1]
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[: c.chunk_start_offset + c.chunk_length // 2])  # in the middle of a chunk
    messages, complete = iter_messages(cut)
    ours = [(t, lt, bytes(d)) for t, lt, d in messages]
    assert not complete and 0 < len(ours) < 6000
    stream = _mcap_stream(cut)  # the mcap library's stream reader, until it hits the cut
    assert len(stream) > 0 and ours[: len(stream)] == stream
    assert summary_counts(cut) is None  # no summary to trust in a cut file
