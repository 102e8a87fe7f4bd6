"""The recorder split in two for composed mode: the node reads the topics inside the loop's
process, a process of its own writes the bag.

A Fast DDS reader in another process costs every publish of the graph about 30 µs on this
machine (shared memory, and waking that process), against about 5 µs for a reader in the
same process (``benchmarks/bench_pipeline.py`` measures both ways: ``UWV_RECORDER_PIPE=0``
keeps the recorder a process of its own). So with ``--composed`` the recorder node runs in the
composed process, where every delivery stays inside the process, and hands what it receives,
as received, through a pipe to the process of this module's :func:`main`, which writes
the rosbag2/MCAP folder with rosbags on the other core. Measured, 60 s lockstep composed:
see docs/performance.md.

:class:`PipeBagWriter` is the part of ``rosbags.rosbag2.Writer``'s interface the recorder
uses, over the pipe. The frames are ``<1s H q I`` (kind, connection id, log time [ns],
length) and the payload: ``D`` custom data and ``C`` a connection (JSON), ``O`` open, ``M`` a
message (its CDR bytes), ``X`` close. The writer acknowledges ``X`` on a second pipe once the
bag is closed; if its pipe ends without ``X`` (the loop's process died), it closes the bag
with what it has, so the bag stays readable, and exits 1.
"""

from __future__ import annotations

import json
import os
import select
import signal
import struct
import sys
import time
from pathlib import Path

from uwv_ros.heartbeat import Heartbeat

HEADER = struct.Struct('<1sHqI')
FLUSH_AT = 1 << 16  # [bytes] hand the buffer to the pipe once it holds this much
PIPE_SIZE = 1 << 20  # [bytes] the pipe's capacity (Linux F_SETPIPE_SZ; the default is 64 KiB)
ACK_TIMEOUT = 30.0  # [s] how long close() waits for the writer to close the bag
TERM_GRACE = 3.0  # [s] after SIGTERM, the writer reads on this long for the rest, then closes
ENV = 'UWV_RECORDER_PIPE'  # "<write fd>,<ack read fd>" in the recorder's process
DISK_PERIOD = 1.0  # [s] wall clock: the longest a message waits in the writing process for the disk


class DiskFlush:
    """What a SIGKILL of the process that writes the bag can lose: at most DISK_PERIOD.

    rosbags' MCAP writer (pinned, 0.11.9) keeps the messages of a chunk in memory until the
    chunk holds 1 MiB, and the file's own buffer (the magic, the header) until then too. A
    slow run killed before its first MiB left an empty file, "not an MCAP file". So every
    DISK_PERIOD a chunk with messages in it is closed and the file flushed to the kernel: a
    killed writer leaves a bag cut at a chunk's end, which uwv-analyze reads (it says the bag
    is incomplete). Measured on the default run (60 s lockstep, about 2 MB of bag per wall
    second): 21 chunks where rosbags alone makes 20, 21.3 MB either way."""

    def __init__(self, writer) -> None:
        self.writer = writer
        self.next = time.monotonic() + DISK_PERIOD

    def __call__(self, now: float | None = None) -> bool:
        """Flush if DISK_PERIOD has passed since the last one; True if a chunk was written."""
        now = time.monotonic() if now is None else now
        if now < self.next:
            return False
        self.next = now + DISK_PERIOD
        return self.now()

    def now(self) -> bool:
        storage = getattr(self.writer, 'storage', None)  # rosbags.rosbag2.storage_mcap.McapWriter
        if storage is None:
            return False
        wrote = bool(storage.chunk.msgs)
        if wrote:
            storage.close_chunk()
        storage.bio.flush()
        return wrote


def grow_pipe(fd: int) -> None:
    """Give the pipe PIPE_SIZE bytes of buffer where the kernel allows it."""
    try:
        import fcntl

        fcntl.fcntl(fd, 1031, PIPE_SIZE)  # F_SETPIPE_SZ
    except (OSError, ImportError):
        pass


class PipeBagWriter:
    """``rosbags.rosbag2.Writer``'s calls, sent to ``uwv-bag-writer`` through a pipe."""

    def __init__(self, fd: int, ack_fd: int) -> None:
        self.fd = fd
        self.ack_fd = ack_fd
        self.buf = bytearray()
        self.ids = 0
        self.closed = False

    @classmethod
    def from_env(cls) -> PipeBagWriter | None:
        given = os.environ.get(ENV, '')
        if not given or given == '0':
            return None
        fd, ack = (int(x) for x in given.split(','))
        return cls(fd, ack)

    def _frame(self, kind: bytes, conn: int = 0, ns: int = 0, payload: bytes = b'') -> None:
        self.buf += HEADER.pack(kind, conn, ns, len(payload))
        self.buf += payload

    def set_custom_data(self, key: str, value: str) -> None:
        self._frame(b'D', payload=json.dumps({key: value}).encode())

    def open(self) -> None:
        self._frame(b'O')
        self.flush()

    def add_connection(self, topic: str, msgtype: str, **_kwargs) -> int:
        self.ids += 1
        self._frame(b'C', self.ids, payload=json.dumps({'topic': topic, 'type': msgtype}).encode())
        return self.ids

    def write(self, conn: int, ns: int, raw: bytes) -> None:
        buf = self.buf
        buf += HEADER.pack(b'M', conn, ns, len(raw))
        buf += raw
        if len(buf) >= FLUSH_AT:
            self.flush()

    def flush(self) -> None:
        """Hand what is buffered to the pipe (blocks while the writer is a pipe's worth behind)."""
        view = memoryview(self.buf)
        try:
            while view:
                n = os.write(self.fd, view)
                view = view[n:]
        except BrokenPipeError:
            raise RuntimeError('the bag writer (process uwv_recorder) is gone; see its log') from None
        finally:
            view.release()
        self.buf.clear()

    def close(self) -> None:
        """Send the rest and ``X``; return once the writer has closed the bag."""
        if self.closed:
            return
        self.closed = True
        self._frame(b'X')
        self.flush()
        os.close(self.fd)
        end = time.monotonic() + ACK_TIMEOUT
        got = b''
        while not got.endswith(b'\n'):
            left = end - time.monotonic()
            if left <= 0 or not select.select([self.ack_fd], [], [], left)[0]:
                raise RuntimeError(f'the bag writer did not close the bag within {ACK_TIMEOUT:g} s')
            chunk = os.read(self.ack_fd, 256)
            if not chunk:
                raise RuntimeError('the bag writer ended before closing the bag (see uwv_recorder.log)')
            got += chunk
        os.close(self.ack_fd)


def write_bag(fd: int, ack_fd: int, path: Path) -> int:
    """Read frames from ``fd`` and write them to the bag ``path``; return the exit code."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from uwv_wire import msgdefs

    term: list[float] = []
    signal.signal(signal.SIGTERM, lambda *_: term.append(time.monotonic()))
    signal.signal(signal.SIGINT, lambda *_: term.append(time.monotonic()))
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    conns: dict[int, object] = {}
    opened = ended = False
    count = 0
    buf = bytearray()
    size = HEADER.size
    beat = Heartbeat.from_env()  # the supervisor sees this loop run (uwv_ros.heartbeat)
    to_disk = DiskFlush(writer)
    while not ended:
        now = time.monotonic()
        if term and now - term[0] > TERM_GRACE:
            break
        if beat is not None:
            beat.pulse()  # a beat once heartbeat.PERIOD has passed
        if opened:
            to_disk(now)
        ready = select.select([fd], [], [], 0.2)[0]
        if not ready:
            continue
        try:
            chunk = os.read(fd, PIPE_SIZE)
        except InterruptedError:
            continue
        if not chunk:
            break  # every writing end has closed
        buf += chunk
        pos = 0
        while len(buf) - pos >= size:
            kind, conn, ns, n = HEADER.unpack_from(buf, pos)
            if len(buf) - pos - size < n:
                break
            body = bytes(buf[pos + size:pos + size + n])
            pos += size + n
            if kind == b'M':
                writer.write(conns[conn], ns, body)
                count += 1
            elif kind == b'C':
                spec = json.loads(body)
                conns[conn] = writer.add_connection(spec['topic'], spec['type'], serialization_format='cdr',
                                                    **msgdefs.connection_args(spec['type']))
            elif kind == b'D':
                for key, value in json.loads(body).items():
                    writer.set_custom_data(key, value)
            elif kind == b'O':
                writer.open()
                opened = True
            elif kind == b'X':
                ended = True
                break
            else:
                raise ValueError(f'uwv_recorder: unknown frame {kind!r} in the bag pipe')
        del buf[:pos]
    if opened:
        writer.close()
    print(f'uwv_recorder: the bag writer wrote {count} messages to {path}', flush=True)
    if ended:
        os.write(ack_fd, f'closed {count}\n'.encode())
        return 0
    why = 'was stopped by a signal' if term else PIPE_CLOSED
    print(f'uwv_recorder: the bag writer {why}; the bag is closed with what it had', flush=True)
    return 1


# the writer's words when the loop's process went first (the supervisor then names that one)
PIPE_CLOSED = 'saw its pipe close before the end of the run'


def main(argv: list[str] | None = None) -> None:
    """``python -m uwv_sim.nodes.bag_pipe FD ACK_FD BAG``: the writing half of the composed
    recorder (``argv`` as ``sys.argv``, the program first)."""
    args = (sys.argv if argv is None else argv)[1:]
    if len(args) != 3:
        raise SystemExit('usage: python -m uwv_sim.nodes.bag_pipe FD ACK_FD BAG (run_scenario --composed starts it)')
    fd, ack_fd, path = int(args[0]), int(args[1]), Path(args[2])
    sys.exit(write_bag(fd, ack_fd, path))


if __name__ == '__main__':
    main()
