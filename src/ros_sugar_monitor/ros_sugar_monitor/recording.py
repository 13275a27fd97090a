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

What survives what the run does not:

- **Time-bounded chunks.** Messages go into a chunk (zstd); a chunk is written to the file (one
  ``write``, to the kernel: a killed process loses nothing written, a power cut may) when it is
  `chunk_seconds` old (`CHUNK_SECONDS`, 1 s, by default) or 1 MiB, whichever comes first. So a
  message is in the file at most ``chunk_seconds`` after the writer took it, and a file cut
  off (kill -9) holds every chunk before the last second, each complete and readable.
- **Segments, never truncation.** The recording ``run.mcap`` is a base name: a Recorder writes the
  first of ``run.mcap``, ``run.1.mcap``, ``run.2.mcap``, ... that does not exist (created
  exclusively, `open_segment`), so a respawned Monitor writes a new file beside the old one, and
  a file is never overwritten. ``sugar replay recipe.py run.mcap`` reads them all, merged in log
  time (`segment_paths`); naming one ``run.N.mcap`` reads that one alone.
- **A full disk, or any write error**, stops the recording, not the run: the file is cut back to
  its last complete chunk and closed, one line is logged, every record after is dropped and
  counted, and the Monitor's ``/diagnostics`` shows the recorder as ERROR with that count
  (`Recorder.diagnostic_status`); `close()` then has nothing to write and never raises.
- **A path that cannot be written** (missing or read-only directory, a path under a file) is
  refused by `record_path`, in one line naming the path and why, before anything starts.
"""

from __future__ import annotations

import errno
import logging
import math
import os
import queue
import re
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO, Any

from ros_sugar.errors import InvalidConfig
from ros_sugar.io.msg_types import type_name

__all__ = ["CHUNK_SECONDS", "QUEUE_SIZE", "McapSink", "Recorder", "check_chunk_seconds", "message_definition",
           "open_segment", "record_path", "segment_paths"]

QUEUE_SIZE = 100_000
CHUNK_SECONDS = 1.0  # a chunk is written at most this long after its first message
MAX_CHUNK_SECONDS = 3600.0
MAX_SEGMENTS = 10_000
_SEPARATOR = "=" * 80

_log = logging.getLogger(__name__)


def record_path(value: Any, where: str) -> Path:
    """`value` as the path of a recording to write (InvalidConfig, in one line naming the path and why, if it
    cannot be): a str or path in an existing directory this process can create files in. The check
    creates and removes a hidden probe file there: it leaves nothing."""
    where = f"{where}: " if where else ""
    if not isinstance(value, (str, os.PathLike)) or not str(value):
        raise InvalidConfig(f"{where}record must be the path of an .mcap file to write, got {value!r:.80}")
    path = Path(value).expanduser().absolute()
    if path.is_dir():
        raise InvalidConfig(f"{where}record {str(value)!r} is a directory, not a file to write")
    if not path.parent.is_dir():
        above = next((p for p in path.parents if p.exists()), None)
        if above is not None and not above.is_dir():
            raise InvalidConfig(f"{where}record {str(value)!r} cannot be written: {str(above)!r} is a file, "
                                "not a directory")
        raise InvalidConfig(f"{where}record {str(value)!r}: directory {str(path.parent)!r} does not exist")
    probe = path.parent / f".{path.name}.sugar-check-{os.getpid()}-{threading.get_ident()}"
    try:
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
    except OSError as exc:
        raise InvalidConfig(f"{where}record {str(value)!r} cannot be written: directory {str(path.parent)!r}: "
                            f"{exc.strerror}") from exc
    os.unlink(probe)
    return path


def check_chunk_seconds(value: Any, where: str) -> float:
    """`value` as seconds a chunk stays open: a finite number > 0 and <= MAX_CHUNK_SECONDS (InvalidConfig if not)."""
    where = f"{where}: " if where else ""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not 0 < value <= MAX_CHUNK_SECONDS:
        raise InvalidConfig(f"{where}record_chunk_seconds must be seconds > 0 and <= {MAX_CHUNK_SECONDS:g}, "
                            f"got {value!r:.60}")
    return float(value)


def _segment(base: Path, n: int) -> Path:
    return base if n == 0 else base.with_name(f"{base.stem}.{n}{base.suffix}")


def open_segment(base: Path) -> tuple[Path, int]:
    """The first of `base`, ``base.1``, ``base.2``, ... (before the suffix) that does not exist, created
    exclusively (a file is never truncated), with its open descriptor."""
    for n in range(MAX_SEGMENTS):
        path = _segment(base, n)
        try:
            return path, os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            continue
        except OSError as exc:  # the directory went read-only, or away, since the check
            raise InvalidConfig(f"record {str(path)!r} cannot be written: {exc.strerror}") from exc
    raise InvalidConfig(f"record {str(base)!r}: {MAX_SEGMENTS} segments exist already; choose another path")


def segment_paths(path: str | os.PathLike[str]) -> list[Path]:
    """The files of the recording `path`, in the order they were written: `path` itself (if it exists),
    then ``stem.1.suffix``, ``stem.2.suffix``, ... by number. A path that names a segment
    (``run.2.mcap``, existing) is that file alone. Empty when none exists."""
    path = Path(path)
    match = re.fullmatch(r"(.+)\.(\d+)" + re.escape(path.suffix), path.name) if path.suffix else None
    if match is not None and path.is_file() and (path.parent / (match.group(1) + path.suffix)).exists():
        return [path]
    pattern = re.compile(re.escape(path.stem) + r"\.(\d+)" + re.escape(path.suffix))
    numbered: list[tuple[int, Path]] = []
    if path.parent.is_dir():
        for entry in path.parent.iterdir():
            m = pattern.fullmatch(entry.name)
            if m is not None and entry.is_file():
                numbered.append((int(m.group(1)), entry))
    return ([path] if path.is_file() else []) + [p for _, p in sorted(numbered)]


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


class _Output:
    """The file an `McapSink` writes, unbuffered: each write reaches the kernel whole (or raises), and
    `pos` is what did. The mcap Writer only writes when it closes a chunk (or the header, the summary)."""

    def __init__(self, fd: int) -> None:
        self.fd: int | None = fd
        self.pos = 0

    def write(self, data: bytes) -> int:
        assert self.fd is not None
        view, done = memoryview(data), 0
        while done < len(view):
            n = os.write(self.fd, view[done:])
            if n <= 0:  # pragma: no cover - os.write raises rather than return 0 on a regular file
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            done += n
        self.pos += done
        return done

    def tell(self) -> int:
        return self.pos

    def flush(self) -> None:
        pass

    def cut(self, size: int) -> None:
        """The file back to `size` bytes (what follows was a record written in part)."""
        assert self.fd is not None
        os.ftruncate(self.fd, size)
        os.lseek(self.fd, size, os.SEEK_SET)
        self.pos = size

    def close(self) -> None:
        if self.fd is not None:
            fd, self.fd = self.fd, None
            os.close(fd)


class McapSink:
    """An MCAP file of ROS 2 messages: ``sink.channel(topic, msg_class)`` once per topic, then `write`.

    `output` is a path (created, or truncated), an open file descriptor (from `open_segment`), or a
    binary stream. With a path or a descriptor, `good` is the size of the file up to the end of
    its last complete chunk: after an OSError, `abandon()` cuts the file back to it and closes it,
    so that what is on disk stays readable (`sugar replay` reads a file without a summary).
    """

    def __init__(self, output: str | os.PathLike[str] | int | IO[bytes], *, chunk_size: int = 1 << 20) -> None:
        from mcap.writer import CompressionType, Writer

        self._out: _Output | None = None
        if isinstance(output, (str, os.PathLike)):
            output = os.open(output, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        if isinstance(output, int):
            self._out = _Output(output)
        stream: Any = self._out if self._out is not None else output
        self._writer = Writer(stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="sugar")  # the magic and the header on disk at once
        self.good = self._pos()
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._seq: dict[int, int] = {}

    def _pos(self) -> int:
        return self._out.pos if self._out is not None else 0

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

    def write(self, channel: int, data: bytes, log_time: int, publish_time: int | None = None) -> bool:
        """Add a message to the open chunk; True when that closed the chunk (it reached its size) and wrote it."""
        seq = self._seq.get(channel, 0)
        self._seq[channel] = seq + 1
        before = self._pos()
        self._writer.add_message(channel, log_time, data, log_time if publish_time is None else publish_time,
                                 sequence=seq)
        self.good = self._pos()
        return self.good != before

    def end_chunk(self) -> None:
        """Close the open chunk now and write it (nothing if it holds no message)."""
        self._writer._Writer__finalize_chunk()  # type: ignore[attr-defined]  # mcap 1.x has no public flush
        self.good = self._pos()

    def finish(self) -> None:
        """The open chunk, the summary (index) and the footer; the file closed."""
        self.end_chunk()
        self._writer.finish()  # type: ignore[no-untyped-call]
        if self._out is not None:
            self._out.close()

    def abandon(self) -> None:
        """After an OSError: the file cut back to its last complete chunk (`good`), and closed; never raises."""
        if self._out is None:
            return
        try:
            self._out.cut(self.good)
        except OSError:
            pass
        try:
            self._out.close()
        except OSError:
            pass

def _stamp_ns(msg: Any) -> int | None:
    stamp = getattr(getattr(msg, "header", None), "stamp", None)
    if stamp is None or not (stamp.sec or stamp.nanosec):
        return None
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class Recorder:
    """``Recorder(path, {topic: msg_class})``: `message(topic, msg, now)` from any thread; `close()` finishes the file.

    `path` is the recording's base name: the file written is the first of its segments that does
    not exist (`open_segment`). `now` is a ``time.monotonic()`` instant; it is written as wall-clock
    nanoseconds (see the module doc). A message's ``header.stamp``, when set, is its publish time.
    Counts: `written` (in complete chunks in the file), `buffered` (in the open chunk), `dropped`
    (never to be in the file: the queue was full, or the file could not be written), `failed`
    (could not be serialized). `error` is why writing stopped (None while it goes on).
    """

    def __init__(self, path: str | os.PathLike[str], topics: Mapping[str, type], *,
                 chunk_seconds: float = CHUNK_SECONDS, log: Callable[[str], Any] | None = None) -> None:
        self.chunk_seconds = check_chunk_seconds(chunk_seconds, "Recorder")
        self.base = Path(path)
        self._log = log or _log.error
        self.path, fd = open_segment(self.base)
        self.segment = self.path.name
        try:
            self._sink = McapSink(fd)
            self._channels = {topic: self._sink.channel(topic, cls) for topic, cls in topics.items()}
        except BaseException:
            os.close(fd)
            raise
        self._offset_ns = time.time_ns() - time.monotonic_ns()
        self._queue: queue.Queue[tuple[int, Any, float] | None] = queue.Queue(QUEUE_SIZE)
        self.written = 0
        self.buffered = 0
        self._dropped_here = 0  # counted by the callers' thread (queue full, or after an error)
        self._dropped_writer = 0  # by the writer thread (the chunk an error lost, what was queued after it)
        self.failed = 0  # messages that could not be serialized (logged once), the loop goes on
        self.error: str | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._write_loop, name="sugar-recorder", daemon=True)
        self._thread.start()

    @property
    def dropped(self) -> int:
        return self._dropped_here + self._dropped_writer

    def message(self, topic: str, msg: Any, now: float) -> None:
        """Queue `msg` of `topic` (one of the recorded topics), received at monotonic time `now`."""
        if self._closed:
            return
        if self.error is not None:
            self._dropped_here += 1
            return
        try:
            self._queue.put_nowait((self._channels[topic], msg, now))
        except queue.Full:
            self._dropped_here += 1

    def _stop(self, exc: OSError) -> None:
        """Writing failed: the file cut back to its last complete chunk and closed, once; one log line."""
        self.error = exc.strerror or str(exc)
        self._dropped_writer += self.buffered
        self.buffered = 0
        self._sink.abandon()
        self._log(f"recorder: cannot write {str(self.path)!r}: {self.error}; recording stopped with "
                  f"{self.written} message(s) in the file (up to its last complete chunk), the run goes on "
                  "(records dropped from now on are counted in /diagnostics)")

    def _end_chunk(self) -> None:
        try:
            self._sink.end_chunk()
        except OSError as exc:
            self._stop(exc)
            return
        self.written += self.buffered
        self.buffered = 0

    def _write_loop(self) -> None:
        from rclpy.serialization import serialize_message

        due: float | None = None  # when the open chunk must be written: chunk_seconds after its first message
        while True:
            try:
                item = self._queue.get(timeout=None if due is None else max(0.0, due - time.monotonic()))
            except queue.Empty:
                item = ()  # type: ignore[assignment]  # the open chunk is due
            if item is None:
                break
            if item and self.error is not None:
                self._dropped_writer += 1
                continue
            if item:
                channel, msg, now = item
                log_time = self._offset_ns + round(now * 1e9)
                try:
                    data = serialize_message(msg)
                except Exception:  # a message not of its topic's type: counted, the loop goes on
                    if not self.failed:
                        _log.exception("recorder: a message could not be written to %s", self.path)
                    self.failed += 1
                    continue
                try:
                    wrote = self._sink.write(channel, data, log_time, _stamp_ns(msg))
                except OSError as exc:
                    self.buffered += 1
                    self._stop(exc)
                    due = None
                    continue
                self.buffered += 1
                if wrote:  # the chunk reached its size
                    self.written += self.buffered
                    self.buffered = 0
                    due = None
                elif due is None:
                    due = time.monotonic() + self.chunk_seconds
            if due is not None and time.monotonic() >= due and self.error is None:
                self._end_chunk()
                due = None
        self._finish()

    def _finish(self) -> None:
        if self.error is None:
            self._end_chunk()
        if self.error is not None:
            return  # abandoned: the file is closed, cut at its last complete chunk
        try:
            self._sink.finish()
        except OSError as exc:  # no room for the summary: the file ends at its last chunk (replay reads it)
            self._stop(exc)

    def close(self, timeout: float = 10.0) -> None:
        """Write what is queued, then the file's summary (index) and footer; idempotent, never raises for the file."""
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
        if self._thread.is_alive():
            _log.error("recorder: the writer did not finish %s in %g s: the file ends at its last complete chunk",
                       self.path, timeout)

    def diagnostic_status(self, monitor_name: str) -> Any:
        """The recorder's ``DiagnosticStatus`` for the Monitor's ``/diagnostics``: ERROR once writing stopped,
        WARN with records dropped or unwritable, else OK; the counts as values."""
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

        dropped = self.dropped
        if self.error is not None:
            level = DiagnosticStatus.ERROR
            message = (f"recording stopped: {self.error}: {dropped} record(s) dropped, {self.written} in "
                       f"{self.segment}")
        else:
            level = DiagnosticStatus.WARN if dropped or self.failed else DiagnosticStatus.OK
            message = f"recording to {self.segment}: {self.written} record(s) written, {dropped} dropped"
        values = {"path": str(self.path), "written": self.written, "buffered": self.buffered, "dropped": dropped,
                  "unwritable": self.failed, "error": self.error or "", "chunk_seconds": self.chunk_seconds}
        return DiagnosticStatus(level=level, name=f"sugar/{monitor_name}/recorder", hardware_id=monitor_name,
                                message=message, values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])

