"""`Recorder`: the Monitor's messages and its ``/sugar/events`` traces, written to an MCAP file.

The file is what ``ros2 bag record -s mcap`` writes in Jazzy (profile ``ros2``, one ``ros2msg``
schema per type holding the ``.msg`` text and its dependencies, CDR messages), so Foxglove and
rosbag2 open it and ``sugar replay`` reads it back. What is recorded is what the Monitor's
dispatcher saw: each message of a topic some event reads, with the moment it was handed to the
dispatcher as its log time, and each `EventTrace` the Monitor published. Log times are on the
wall clock (nanoseconds since the epoch) at the Monitor's monotonic instants, so that the
differences between them are exactly the ones the dispatcher worked with.

The node's thread only puts ``(topic, message, time)`` on a bounded queue; a writer thread of its
own serializes (``rclpy.serialization``) and writes, so that compression never holds a callback
up. If the writer falls behind by `QUEUE_SIZE` messages, further ones are dropped and counted
(`dropped`), never blocking the Monitor.
"""

from __future__ import annotations

import logging
import os
import queue
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from typing import IO, Any

from ros_sugar.errors import InvalidConfig
from ros_sugar.io.msg_types import type_name

__all__ = ["QUEUE_SIZE", "McapSink", "Recorder", "message_definition", "record_path"]

QUEUE_SIZE = 100_000
_SEPARATOR = "=" * 80

_log = logging.getLogger(__name__)


def record_path(value: Any, where: str) -> Path:
    """`value` as the path of a recording to write: a str or path whose directory exists (InvalidConfig if not)."""
    if not isinstance(value, (str, os.PathLike)) or not str(value):
        raise InvalidConfig(f"{where}: record must be the path of an .mcap file to write, got {value!r:.80}")
    path = Path(value).expanduser().absolute()
    if not path.parent.is_dir():
        raise InvalidConfig(f"{where}: record {str(value)!r}: directory {str(path.parent)!r} does not exist")
    if path.is_dir():
        raise InvalidConfig(f"{where}: record {str(value)!r} is a directory, not a file to write")
    return path


def _msg_file(type_text: str) -> Path:
    from ament_index_python.packages import get_package_share_directory

    pkg, _, name = type_text.split("/")
    return Path(get_package_share_directory(pkg)) / "msg" / f"{name}.msg"


def _dependencies(msg_class: type) -> list[type]:
    """Every message class `msg_class`'s fields use, recursively, each once, in first-use order."""
    import importlib

    from rosidl_parser import definition as idl

    seen: dict[str, type] = {}
    pending = [msg_class]
    while pending:
        cls = pending.pop(0)
        for slot in cls.SLOT_TYPES:  # type: ignore[attr-defined]
            t = slot.value_type if isinstance(slot, idl.AbstractNestedType) else slot
            if isinstance(t, idl.NamespacedType):
                nested = getattr(importlib.import_module(".".join(t.namespaces)), t.name)
                key = type_name(nested)
                if key not in seen and nested is not msg_class:
                    seen[key] = nested
                    pending.append(nested)
    return list(seen.values())


def message_definition(msg_class: type) -> str:
    """rosbag2's ``ros2msg`` schema text: the type's ``.msg`` file, then each dependency's under ``MSG: pkg/Type``."""
    parts = [_msg_file(type_name(msg_class)).read_text(encoding="utf-8").rstrip("\n")]
    for dep in _dependencies(msg_class):
        pkg, _, name = type_name(dep).split("/")
        parts += [_SEPARATOR, f"MSG: {pkg}/{name}", _msg_file(type_name(dep)).read_text(encoding="utf-8").rstrip("\n")]
    return "\n".join(parts) + "\n"


class McapSink:
    """An MCAP file of ROS 2 messages: ``sink.channel(topic, msg_class)`` once per topic, then `write`."""

    def __init__(self, output: str | os.PathLike[str] | IO[bytes], *, chunk_size: int = 1 << 20) -> None:
        from mcap.writer import CompressionType, Writer

        self._file: IO[bytes] | None = None
        if isinstance(output, (str, os.PathLike)):
            self._file = open(output, "wb")
            output = self._file
        self._writer = Writer(output, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="sugar")
        if self._file is not None:
            self._file.flush()  # the magic and the header on disk at once: a killed writer leaves a file that says so
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._seq: dict[int, int] = {}

    def channel(self, topic: str, msg_class: type) -> int:
        """The channel id of `topic` (registered, with its type's schema, on first use)."""
        known = self._channels.get(topic)
        if known is not None:
            return known
        name = type_name(msg_class)
        schema = self._schemas.get(name)
        if schema is None:
            schema = self._schemas[name] = self._writer.register_schema(
                name, "ros2msg", message_definition(msg_class).encode())
        cid = self._channels[topic] = self._writer.register_channel(topic, "cdr", schema)
        return cid

    def write(self, channel: int, data: bytes, log_time: int, publish_time: int | None = None) -> None:
        seq = self._seq.get(channel, 0)
        self._seq[channel] = seq + 1
        self._writer.add_message(channel, log_time, data, log_time if publish_time is None else publish_time,
                                 sequence=seq)

    def finish(self) -> None:
        self._writer.finish()  # type: ignore[no-untyped-call]
        if self._file is not None:
            self._file.close()
            self._file = None


def _stamp_ns(msg: Any) -> int | None:
    stamp = getattr(getattr(msg, "header", None), "stamp", None)
    if stamp is None or not (stamp.sec or stamp.nanosec):
        return None
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class Recorder:
    """``Recorder(path, {topic: msg_class})``: `message(topic, msg, now)` from any thread; `close()` finishes the file.

    `now` is a ``time.monotonic()`` instant; it is written as wall-clock nanoseconds (see the module doc).
    A message's ``header.stamp``, when set, is its publish time.
    """

    def __init__(self, path: str | os.PathLike[str], topics: Mapping[str, type]) -> None:
        self.path = Path(path)
        self._sink = McapSink(self.path)
        self._channels = {topic: self._sink.channel(topic, cls) for topic, cls in topics.items()}
        self._offset_ns = time.time_ns() - time.monotonic_ns()
        self._queue: queue.Queue[tuple[int, Any, float] | None] = queue.Queue(QUEUE_SIZE)
        self.written = 0
        self.dropped = 0
        self.failed = 0  # messages the writer could not write (logged once each kind), the loop goes on
        self._closed = False
        self._thread = threading.Thread(target=self._write_loop, name="sugar-recorder", daemon=True)
        self._thread.start()

    def message(self, topic: str, msg: Any, now: float) -> None:
        """Queue `msg` of `topic` (one of the recorded topics), received at monotonic time `now`."""
        if self._closed:
            return
        try:
            self._queue.put_nowait((self._channels[topic], msg, now))
        except queue.Full:
            self.dropped += 1

    def _write_loop(self) -> None:
        from rclpy.serialization import serialize_message

        while True:
            item = self._queue.get()
            if item is None:
                return
            channel, msg, now = item
            log_time = self._offset_ns + round(now * 1e9)
            try:
                self._sink.write(channel, serialize_message(msg), log_time, _stamp_ns(msg))
            except Exception:  # a writer that died would leave close() waiting on a full queue
                if not self.failed:
                    _log.exception("recorder: a message could not be written to %s", self.path)
                self.failed += 1
                continue
            self.written += 1

    def close(self, timeout: float = 10.0) -> None:
        """Write what is queued, then the file's summary (index) and footer; idempotent."""
        if self._closed:
            return
        self._closed = True
        deadline = time.monotonic() + timeout
        try:
            self._queue.put(None, timeout=timeout)
        except queue.Full:
            _log.error("recorder: the writer did not drain its queue in %g s: %s finished without the rest", timeout,
                       self.path)
        self._thread.join(max(0.0, deadline - time.monotonic()))
        self._sink.finish()
