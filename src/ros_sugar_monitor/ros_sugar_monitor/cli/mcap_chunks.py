"""The messages of an indexed MCAP file in log-time order, chunk by chunk: ``(log_time, channel_id, data)``.

The `mcap` package's own ordered iteration wraps every message in objects and a priority queue
(about 90k messages/s here); this reads each chunk the summary indexes (records parsed with
`struct` over the decompressed bytes, only the channels asked for kept), sorts it if needed and
merges it with the chunks it overlaps in time. Memory: the messages of the chunks that overlap.
The file layout is the MCAP specification's (https://mcap.dev/spec); the summary (schemas,
channels, chunk indexes) is read by the `mcap` package.
"""

from __future__ import annotations

import bisect
import heapq
import math
import struct
from collections.abc import Collection, Iterator
from typing import IO, Any

__all__ = ["iter_chunk_messages"]

_CHUNK, _MESSAGE = 0x06, 0x05
_U64 = struct.Struct("<Q")
_CHUNK_HEAD = struct.Struct("<QQQI")  # message_start_time, message_end_time, uncompressed_size, uncompressed_crc
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel_id, sequence, log_time, publish_time
_RECORD_HEAD = struct.Struct("<BQ")  # opcode, length

Item = tuple[int, int, int, bytes]  # (log_time, order, channel_id, data)


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame  # type: ignore[import-untyped]

        return bytes(lz4.frame.decompress(data))
    raise ValueError(f"chunk compression {compression!r} is not one MCAP defines (zstd, lz4, none)")


def _chunk_messages(stream: IO[bytes], index: Any, channels: Collection[int], order: int) -> list[Item]:
    stream.seek(index.chunk_start_offset)
    raw = stream.read(index.chunk_length)
    opcode, _length = _RECORD_HEAD.unpack_from(raw, 0)
    if opcode != _CHUNK:
        raise ValueError(f"no chunk at offset {index.chunk_start_offset} (opcode {opcode:#x})")
    off = _RECORD_HEAD.size
    _start, _end, size, _crc = _CHUNK_HEAD.unpack_from(raw, off)
    off += _CHUNK_HEAD.size
    (n,) = struct.unpack_from("<I", raw, off)
    compression = raw[off + 4: off + 4 + n].decode()
    off += 4 + n
    (records_len,) = _U64.unpack_from(raw, off)
    off += 8
    data = _decompress(compression, raw[off: off + records_len], size)
    out: list[Item] = []
    append = out.append
    unpack_record, unpack_message = _RECORD_HEAD.unpack_from, _MESSAGE_HEAD.unpack_from
    pos, end = 0, len(data)
    sorted_ = True
    last = -1
    view = memoryview(data)
    while pos < end:
        op, length = unpack_record(data, pos)
        body = pos + 9
        if op == _MESSAGE:
            channel, _seq, log_time, _pub = unpack_message(data, body)
            if channel in channels:
                append((log_time, order, channel, bytes(view[body + 22: body + length])))
                order += 1
                if log_time < last:
                    sorted_ = False
                last = log_time
        pos = body + length
    if not sorted_:
        out.sort()
    return out


def iter_chunk_messages(stream: IO[bytes], summary: Any, channels: Collection[int]) -> Iterator[Item]:
    """Every message of `channels` in log-time order (file order among equal times)."""
    wanted = set(channels)
    indexes = sorted(summary.chunk_indexes, key=lambda c: (c.message_start_time, c.chunk_start_offset))
    pending: list[Item] = []
    order = 0
    for k, index in enumerate(indexes):
        items = _chunk_messages(stream, index, wanted, order)
        order += len(items)
        if pending and items and items[0][0] < pending[-1][0]:
            pending = list(heapq.merge(pending, items))
        else:
            pending.extend(items)
        next_start = indexes[k + 1].message_start_time if k + 1 < len(indexes) else math.inf
        cut = len(pending) if next_start == math.inf else bisect.bisect_left(pending, (next_start,))
        if cut:
            yield from pending[:cut]
            del pending[:cut]
    yield from pending
