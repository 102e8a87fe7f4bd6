"""A minimal, fast MCAP reader for uwv bags (channels and messages only).

MCAP (https://mcap.dev/spec): 8 magic bytes, then records ``opcode u8, length u64, body``.
Messages may sit in Chunk records (compressed with zstd or lz4, or not at all). This reader
walks the records of one file in memory and yields ``(topic, log_time, data)``; it ignores
the summary section, so it reads a file whose writer was killed (no footer, last chunk cut)
up to the last complete record, and reports that the file ended early. The ``mcap``
package's stream reader does the same, about ten times slower in pure Python.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator

__all__ = ['MAGIC', 'McapTruncated', 'iter_messages']

MAGIC = b'\x89MCAP0\r\n'
_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_FOOTER, _OP_DATA_END = 0x03, 0x04, 0x05, 0x06, 0x02, 0x0F
_REC = struct.Struct('<BQ')
_MSG = struct.Struct('<HIQQ')


class McapTruncated(Exception):
    """The file ends inside a record (its writer did not finish)."""


def _decompress(kind: str, data: bytes, size: int) -> bytes:
    if kind == '':
        return data
    if kind == 'zstd':
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if kind == 'lz4':
        import lz4.frame

        return lz4.frame.decompress(data)
    raise ValueError(f'unsupported MCAP chunk compression {kind!r}')


def _records(buf: bytes, pos: int, end: int, channels: dict[int, str], out: list) -> int:
    """Walk records in buf[pos:end]; append messages to out; return where it stopped."""
    unpack_rec = _REC.unpack_from
    unpack_msg = _MSG.unpack_from
    while pos + 9 <= end:
        op, length = unpack_rec(buf, pos)
        body = pos + 9
        stop = body + length
        if stop > end:
            raise McapTruncated(pos)
        if op == _OP_MESSAGE:
            cid, _seq, log_time, _pub = unpack_msg(buf, body)
            out.append((cid, log_time, buf[body + 22:stop]))
        elif op == _OP_CHANNEL:
            cid, _schema = struct.unpack_from('<HH', buf, body)
            (n,) = struct.unpack_from('<I', buf, body + 4)
            channels[cid] = buf[body + 8:body + 8 + n].decode()
        elif op == _OP_CHUNK:
            p = body + 8 + 8  # message start and end times
            usize, _crc = struct.unpack_from('<QI', buf, p)
            p += 12
            (n,) = struct.unpack_from('<I', buf, p)
            comp = buf[p + 4:p + 4 + n].decode()
            p += 4 + n
            (rlen,) = struct.unpack_from('<Q', buf, p)
            p += 8
            data = _decompress(comp, buf[p:p + rlen], usize)
            _records(data, 0, len(data), channels, out)
        elif op in (_OP_FOOTER, _OP_DATA_END):
            return end
        pos = stop
    return pos


def iter_messages(path) -> tuple[Iterator[tuple[str, int, bytes]], bool]:
    """((topic, log_time ns, CDR bytes) for every message, complete?) of an MCAP file."""
    with open(path, 'rb') as fh:
        buf = fh.read()
    if not buf.startswith(MAGIC):
        raise ValueError('not an MCAP file (bad magic)')
    channels: dict[int, str] = {}
    out: list = []
    complete = True
    try:
        _records(buf, len(MAGIC), len(buf), channels, out)
    except (McapTruncated, struct.error):
        complete = False
    # a chunk cut in the middle raises inside; what came before is kept
    return ((channels.get(cid, ''), t, data) for cid, t, data in out), complete


def summary_counts(path) -> dict[str, int] | None:
    """Messages per topic from the file's own summary section (the MCAP Statistics record),
    read with the ``mcap`` library; None when the file has no usable summary (a file whose
    writer was killed has none). ``read_bag`` compares it with what the stream held."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    try:
        with open(path, 'rb') as fh:
            summary = make_reader(fh).get_summary()
    except (McapError, OSError, ValueError, EOFError):
        return None
    if summary is None or summary.statistics is None:
        return None
    counts: dict[str, int] = {}
    for cid, n in summary.statistics.channel_message_counts.items():
        ch = summary.channels.get(cid)
        if ch is not None:
            counts[ch.topic] = counts.get(ch.topic, 0) + int(n)
    return counts
