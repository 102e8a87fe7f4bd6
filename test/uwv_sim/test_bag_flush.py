"""A SIGKILL of the process that writes a bag loses at most DiskFlush's period of it.

rosbags' MCAP writer holds a chunk (up to 1 MiB) and the file's buffer in memory; the
recorder's DiskFlush closes the chunk and flushes the file every DISK_PERIOD. Here a real
child process writes a bag, is killed with SIGKILL, and uwv-analyze's MCAP reader reads
what is on disk."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from uwv_analysis.mcapio import iter_messages, summary_counts
from uwv_sim.nodes.bag_pipe import DISK_PERIOD, DiskFlush

CHILD = r'''
import sys, time
from pathlib import Path
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from uwv_sim.nodes.bag_pipe import DiskFlush

path, flush, n = Path(sys.argv[1]), sys.argv[2] == '1', int(sys.argv[3])
store = get_typestore(Stores.ROS2_JAZZY)
Float64 = store.types['std_msgs/msg/Float64']
writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
writer.open()
conn = writer.add_connection('/x', 'std_msgs/msg/Float64', typestore=store, serialization_format='cdr')
to_disk = DiskFlush(writer)
for i in range(n):
    writer.write(conn, i * 10_000_000, store.serialize_cdr(Float64(data=float(i)), 'std_msgs/msg/Float64'))
if flush:
    assert to_disk.now()  # a chunk with messages was written
    assert not to_disk.now()  # nothing new: no empty chunk
print('written', flush=True)
time.sleep(60)
'''


def _write_and_kill(tmp_path: Path, flush: bool, n: int) -> Path:
    bag = tmp_path / f'bag{int(flush)}'
    p = subprocess.Popen([sys.executable, '-c', CHILD, str(bag), '1' if flush else '0', str(n)],
                         stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline() == 'written\n'
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=10)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert not (bag / 'metadata.yaml').exists()
    return bag / f'{bag.name}.mcap'


def test_a_killed_writer_leaves_every_message_written_before_the_last_flush(tmp_path):
    file = _write_and_kill(tmp_path, True, 500)
    messages, complete = iter_messages(file)
    got = list(messages)
    assert complete  # cut at a chunk's end, not inside a record
    assert summary_counts(file) is None  # no summary: the writer never closed the file
    assert [(topic, ns) for topic, ns, _raw in got] == [('/x', i * 10_000_000) for i in range(500)]


def test_without_the_flush_a_killed_writer_leaves_no_mcap_at_all(tmp_path):
    """What DiskFlush is for: 500 small messages are far below rosbags' 1 MiB chunk."""
    file = _write_and_kill(tmp_path, False, 500)
    assert file.stat().st_size == 0
    with pytest.raises(ValueError, match='bad magic'):
        iter_messages(file)


def test_the_flush_waits_its_period():
    class Storage:  # only the period is tested here; the disk side is tested above
        def __init__(self):
            self.closed = 0
            self.chunk = type('C', (), {'msgs': {1: [(0, 0)]}})()
            self.bio = type('B', (), {'flush': lambda _self: None})()

        def close_chunk(self):
            self.closed += 1

    writer = type('W', (), {})()
    writer.storage = Storage()
    to_disk = DiskFlush(writer)
    t0 = to_disk.next - DISK_PERIOD
    assert not to_disk(t0 + 0.5 * DISK_PERIOD) and writer.storage.closed == 0
    assert to_disk(t0 + DISK_PERIOD) and writer.storage.closed == 1
    assert not to_disk(t0 + 1.5 * DISK_PERIOD) and writer.storage.closed == 1
    writer.storage = None  # closed: nothing to flush
    assert not to_disk(t0 + 3 * DISK_PERIOD)
