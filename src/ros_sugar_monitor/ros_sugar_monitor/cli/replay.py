"""``sugar replay``: a recipe's events run over a recorded MCAP file, on a simulated clock.

The recording's messages on the topics the recipe's events read are fed, in log-time order, to
the same `EventDispatcher` the Monitor runs, with each message's log time as ``now`` (seconds
since the recording's first such message). Wakes (``hold_for`` completing, ``keep_event_delay``
ending, data going stale) run at their own times between messages, as live; after the last
message the clock runs on to the end of the recording. So what fires, and when, is what the
Monitor would have fired had it received the messages at those instants.

A recording is a base name and its segments (`ros_sugar_monitor.recording.segment_paths`):
``run.mcap``, then ``run.1.mcap``, ``run.2.mcap``, ... (a respawned Monitor writes the next one),
merged in log-time order; ``run.2.mcap`` named is that file alone. Each segment is in
`Replay.segments`: whether it was complete (had its summary) and, for one cut short (the writer
killed, the disk full), how many messages and seconds were recovered from its complete chunks.

Reading streams: an indexed file (what rosbag2 and `Recorder` write) is read chunk by chunk in
log-time order (memory: the chunks that overlap in time); a file without an index (a recording
cut short) is read in file order through a reorder window of `REORDER_WINDOW` messages, and a
message later than that is an error. The plot's series keep at most `MAX_POINTS` points each
(halved evenly when full) and `Replay.timeline` at most `MAX_TIMELINE` firings (every firing goes to
the ``on_firing`` callback, which ``sugar replay`` streams into the timeline JSON file), so memory
stays bounded whatever the file's size.

Actions are described, not run: with ``execute=True`` the recipe's plain functions (and
coroutines) run, in order, with the firing's data; built-ins and component methods never do.
"""

from __future__ import annotations

import heapq
import io
import json
import math
import os
import struct
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import attrs

from ros_sugar.core.action import Action, ActionContext, ActionKind
from ros_sugar.core.dispatch import EventDispatcher, Firing
from ros_sugar.core.event import Event
from ros_sugar.errors import SugarError
from ros_sugar.io.fields import Kind, field_label
from ros_sugar.io.msg_json import to_json_value
from ros_sugar.io.topic import Topic

from .._routing import route
from .findings import action_text
from .mcap_chunks import iter_chunk_messages

__all__ = ["MAX_POINTS", "MAX_TIMELINE", "REORDER_WINDOW", "RecordingError", "Replay", "Segment", "TimelineEntry",
           "TimelineFile", "UnexpectedMessageType", "replay"]

REORDER_WINDOW = 100_000  # messages, for a recording without an index
MAX_POINTS = 4096  # points kept per plotted field
MAX_TIMELINE = 10_000  # firings kept in `Replay.timeline` (all of them go to `on_firing`)
_NS = 1_000_000_000


class RecordingError(SugarError, ValueError):
    """A recording that cannot be replayed (not MCAP, not ROS 2 CDR, out of order beyond the window)."""


class UnexpectedMessageType(RecordingError):
    """The recording carries a topic the recipe reads with another message type than the recipe's."""


@attrs.frozen
class TimelineEntry:
    """One firing: `t` seconds after the recording's first message (`log_time` ns), its values and actions."""

    t: float
    log_time: int
    event: str
    topic: str | None
    values: dict[str, Any]
    actions: list[str]
    results: list[str] | None = None  # with execute: each action's outcome

    def to_dict(self) -> dict[str, Any]:
        data = attrs.asdict(self)
        if self.results is None:
            del data["results"]
        return data


class _Series:
    """At most `limit` (t, value) points, evenly thinned: when full, every other point goes and the stride doubles."""

    def __init__(self, limit: int = MAX_POINTS) -> None:
        self.limit, self.stride, self.seen = limit, 1, 0
        self.points: list[tuple[float, float]] = []

    def add(self, t: float, value: float) -> None:
        if self.seen % self.stride == 0:
            self.points.append((t, value))
            if len(self.points) >= self.limit:
                self.points = self.points[::2]
                self.stride *= 2
        self.seen += 1


@attrs.define
class Segment:
    """One file of a recording: `complete` (its summary read) or cut short (`cut`: why reading stopped);
    `messages` in it (on every topic; for a file cut short, those recovered) from `start_ns` to `end_ns`."""

    path: str
    complete: bool = False
    messages: int = 0
    start_ns: int | None = None
    end_ns: int | None = None
    cut: str = ""

    @property
    def span(self) -> float:
        return (self.end_ns - self.start_ns) / _NS if self.start_ns is not None and self.end_ns is not None else 0.0

    def note(self) -> str:
        """One line: what was read of it."""
        name = Path(self.path).name
        if self.complete:
            return f"{name}: complete, {self.messages} message(s) over {self.span:.3f} s"
        return (f"{name}: cut short, {self.cut or 'no summary'} (its writer was killed, or could not write): "
                f"recovered {self.messages} message(s) over {self.span:.3f} s")

    def to_dict(self) -> dict[str, Any]:
        return {**attrs.asdict(self), "seconds": self.span}


@attrs.define
class Replay:
    """What a replay found: the timeline, the plotted series, counts and speed."""

    recording: str
    events: list[str]
    timeline: list[TimelineEntry] = attrs.field(factory=list)
    dropped_firings: int = 0
    series: dict[str, _Series] = attrs.field(factory=dict)
    messages: int = 0  # messages fed to the dispatcher
    messages_in_file: int = 0  # on every topic, read or not
    missing_topics: list[str] = attrs.field(factory=list)
    polled: list[str] = attrs.field(factory=list)  # events polled from a function: not replayed
    start_ns: int | None = None
    end_ns: int | None = None
    seconds: float = 0.0  # wall time the replay took
    segments: list[Segment] = attrs.field(factory=list)  # the files read, in order

    @property
    def rate(self) -> float:
        """Messages fed per second of replay."""
        return self.messages / self.seconds if self.seconds > 0 else math.inf

    def to_dict(self) -> dict[str, Any]:
        return {"recording": self.recording, "events": self.events, "start_ns": self.start_ns, "end_ns": self.end_ns,
                "messages": self.messages, "missing_topics": self.missing_topics, "not_replayed": self.polled,
                "firings": len(self.timeline) + self.dropped_firings, "seconds": self.seconds,
                "segments": [s.to_dict() for s in self.segments], "timeline": [e.to_dict() for e in self.timeline]}


# --- reading -------------------------------------------------------------------------------------------
def _open_reader(path: Path) -> tuple[Any, Any]:
    """The open stream and SeekingReader of `path`; (stream, None) for an empty file."""
    from mcap.exceptions import McapError
    from mcap.reader import SeekingReader

    try:
        stream = open(path, "rb")
    except OSError as exc:
        raise RecordingError(f"recording {str(path)!r}: {exc.strerror}") from exc
    if os.fstat(stream.fileno()).st_size == 0:
        return stream, None
    try:
        reader = SeekingReader(stream)
    except (McapError, ValueError, EOFError, struct.error) as exc:
        stream.close()
        raise RecordingError(f"recording {str(path)!r} is not an MCAP file ({exc})") from exc
    return stream, reader


def _summary(reader: Any, path: Path) -> Any:
    from mcap.exceptions import McapError

    try:
        summary = reader.get_summary()
    except (McapError, ValueError, EOFError, OSError, struct.error):
        return None  # no summary (a recording cut short): read linearly
    return summary if summary is not None and summary.chunk_indexes else None


def _linear(stream: Any, topics: list[str], path: Path, channels: dict[int, tuple[Any, Any]], segment: Segment
            ) -> Iterator[tuple[int, int, int, bytes]]:
    """File order through a reorder window of REORDER_WINDOW messages (a recording without an index);
    each channel met is put into `channels` (id -> (channel, schema)) before its first message comes out;
    every message read, on any topic, counted in `segment`, and why reading stopped (a file cut short)."""
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader

    stream.seek(0)
    heap: list[tuple[int, int, int, bytes]] = []
    wanted = set(topics)
    last = -1
    count = 0
    try:
        for schema, channel, message in NonSeekingReader(stream).iter_messages(log_time_order=False):
            segment.messages += 1
            t = message.log_time
            segment.start_ns = t if segment.start_ns is None else min(segment.start_ns, t)
            segment.end_ns = t if segment.end_ns is None else max(segment.end_ns, t)
            if channel.topic not in wanted:
                continue
            channels.setdefault(channel.id, (channel, schema))
            heapq.heappush(heap, (t, count, channel.id, message.data))
            count += 1
            if len(heap) > REORDER_WINDOW:
                out = heapq.heappop(heap)
                if out[0] < last:
                    raise RecordingError(f"recording {str(path)!r} has no index and a message on "
                                         f"'{channels[out[2]][0].topic}' is out of log-time order by more than "
                                         f"{REORDER_WINDOW} messages")
                last = out[0]
                yield out
        segment.cut = "no summary"
    except (McapError, EOFError, ValueError, struct.error):  # a file cut short: what was read is replayed
        segment.cut = "no summary nor footer"
    while heap:
        yield heapq.heappop(heap)


def _registering(items: Iterator[tuple[int, int, int, bytes]], seen: dict[int, tuple[Any, Any]],
                 channels: dict[tuple[int, int], tuple[Any, Any]], seg: int) -> Iterator[tuple[int, int, int, bytes]]:
    """`items` of a linear read, each channel `_linear` met copied into `channels` under `seg` first."""
    for item in items:
        if (seg, item[2]) not in channels:
            channels[seg, item[2]] = seen[item[2]]
        yield item


def _tagged(items: Iterator[tuple[int, int, int, bytes]], seg: int) -> Iterator[tuple[int, int, int, int, bytes]]:
    """`items` of segment `seg` as (log_time, seg, order, channel_id, data): merged, segments keep their order."""
    for t, order, cid, data in items:
        yield t, seg, order, cid, data


def _check_channel(channel: Any, schema: Any, topic: Topic, readers: dict[str, list[str]], path: Path) -> None:
    type_name = getattr(schema, "name", None) if schema is not None else None
    if type_name != topic.type_name:
        raise UnexpectedMessageType(
            f"recording {path.name!r}: topic '{topic.name}' carries {type_name or 'messages without a schema'}, "
            f"but the recipe reads it as {topic.type_name} (event(s) "
            f"{', '.join(repr(e) for e in readers[topic.name])})")
    if channel.message_encoding != "cdr":
        raise RecordingError(f"recording {path.name!r}: topic '{topic.name}' is encoded as "
                             f"{channel.message_encoding!r}, not ROS 2 'cdr'")


# --- the replay ------------------------------------------------------------------------------------------
def _plottable(value: Any) -> float | None:
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, (int, float)):
        f = float(value)
        return f if math.isfinite(f) else None
    try:
        import numpy

        if isinstance(value, (numpy.integer, numpy.floating, numpy.bool_)):
            return float(value)
    except ImportError:  # pragma: no cover
        pass
    return None


def _run_actions(firing: Firing, actions: list[Action]) -> list[str]:
    results: list[str] = []
    context = ActionContext(topics=firing.data)
    for action in actions:
        if action.kind is not ActionKind.FUNCTION:
            results.append(f"{action.label}: not run ({action.kind})")
            continue
        try:
            value = route(firing.event, action, {}).run(context)
            results.append(f"{action.label}: returned {value!r:.80}")
        except Exception as exc:  # the outermost boundary of a user's function: report, go on
            results.append(f"{action.label}: raised {type(exc).__name__}: {exc}")
    return results


def replay(pairs: list[tuple[Event, list[Action]]], recording: str | Path, *, execute: bool = False,
           on_firing: Callable[[TimelineEntry], None] | None = None) -> Replay:
    """Replay `recording` through the events of `pairs` (a Launcher's ``events_actions``); see the module doc."""
    path = Path(recording)
    polled = [e.name for e, _ in pairs if e.is_generic]
    pairs = [(e, acts) for e, acts in pairs if not e.is_generic]  # a polled event runs a function: not replayed
    dispatcher = EventDispatcher([e for e, _ in pairs])
    actions = {e.id: acts for e, acts in pairs}
    texts = {e.id: [action_text(a) for a in acts] for e, acts in pairs}
    topics = dispatcher.topics
    readers: dict[str, list[str]] = {}
    for event, _ in pairs:
        for name in event.topics:
            readers.setdefault(name, []).append(event.name)
    leaves = {}
    for event, _ in pairs:
        for leaf in event.condition.leaves():
            if leaf.path and leaf.field.kind in (Kind.INT, Kind.FLOAT, Kind.BOOL) and leaf.topic is not None:
                leaves[field_label(leaf.topic.name, leaf.path)] = leaf
    result = Replay(str(path), [e.name for e, _ in pairs], series={label: _Series() for label in leaves},
                    polled=polled)
    by_topic: dict[str, list[tuple[str, Any]]] = {}
    for label, leaf in leaves.items():
        by_topic.setdefault(leaf.topic.name, []).append((label, leaf.path))  # type: ignore[union-attr]

    from rclpy.impl.implementation_singleton import rclpy_implementation
    from rclpy.type_support import check_for_type_support

    deserialize_message = rclpy_implementation.rclpy_deserialize  # type support checked once per topic (below)

    from ros_sugar.io.fields import safe_reader

    readers_of = {name: [(result.series[label], safe_reader(p)) for label, p in items]
                  for name, items in by_topic.items()}
    from ..recording import segment_paths

    if path.is_dir():
        raise RecordingError(f"recording {str(path)!r} is a directory: name the recording's file (run.mcap), "
                             "whose segments (run.1.mcap, ...) are read with it")
    files = segment_paths(path)
    if not files:
        raise RecordingError(f"recording {str(path)!r}: No such file (nor any segment {path.stem}.N{path.suffix})")
    began = time.perf_counter()
    streams: list[Any] = []
    try:
        channels: dict[tuple[int, int], tuple[Any, Any]] = {}  # (segment, id) -> (channel, schema)
        sources: list[Iterable[tuple[int, int, int, int, bytes]]] = []
        present: set[str] = set()
        stats_end = 0
        for seg, file in enumerate(files):
            segment = Segment(str(file))
            result.segments.append(segment)
            stream, reader = _open_reader(file)
            streams.append(stream)
            if reader is None:
                segment.cut = "the file is empty"
                continue
            summary = _summary(reader, file)
            if summary is not None:
                segment.complete = True
                present |= {c.topic for c in summary.channels.values()}
                ids = []
                for channel in summary.channels.values():
                    if channel.topic in topics:
                        channels[seg, channel.id] = (channel, summary.schemas.get(channel.schema_id))
                        _check_channel(*channels[seg, channel.id], topics[channel.topic], readers, file)  # before any
                        ids.append(channel.id)  # replay
                stats = summary.statistics
                if stats is not None and stats.message_count:
                    segment.messages = stats.message_count
                    segment.start_ns, segment.end_ns = stats.message_start_time, stats.message_end_time
                    stats_end = max(stats_end, stats.message_end_time)
                found: Iterator[tuple[int, int, int, bytes]] = iter_chunk_messages(stream, summary, ids)
            else:
                seen: dict[int, tuple[Any, Any]] = {}
                found = _linear(stream, list(topics), file, seen, segment)
                found = _registering(found, seen, channels, seg)
            sources.append(_tagged(found, seg))
        items: Iterable[tuple[int, int, int, int, bytes]] = sources[0] if len(sources) == 1 else heapq.merge(*sources)
        t0: int | None = None
        last_ns = 0
        seen_topics: set[str] = set()
        classes = {name: t.msg_type for name, t in topics.items()}

        def record(firings: list[Firing], at_ns: Callable[[float], int]) -> None:
            for firing in firings:
                entry = TimelineEntry(round(firing.now, 9), at_ns(firing.now), firing.event.name, firing.topic,
                                      {k: to_json_value(v) for k, v in firing.values.items()}, texts[firing.event.id],
                                      _run_actions(firing, actions[firing.event.id]) if execute else None)
                if len(result.timeline) < MAX_TIMELINE:
                    result.timeline.append(entry)
                else:
                    result.dropped_firings += 1
                if on_firing is not None:
                    on_firing(entry)

        def at_ns(now: float) -> int:
            assert t0 is not None
            return t0 + round(now * _NS)

        on_message = dispatcher.on_message
        names: dict[tuple[int, int], tuple[str, type]] = {}
        for log_time, seg, _, channel_id, data in items:
            known = names.get((seg, channel_id))
            if known is None:
                channel, schema = channels[seg, channel_id]
                _check_channel(channel, schema, topics[channel.topic], readers, files[seg])
                check_for_type_support(classes[channel.topic])  # type: ignore[no-untyped-call]
                known = names[seg, channel_id] = (channel.topic, classes[channel.topic])
                seen_topics.add(channel.topic)
            name, cls = known
            if t0 is None:
                t0 = log_time
            now = (log_time - t0) / _NS
            last_ns = max(last_ns, log_time)
            msg = deserialize_message(data, cls)
            fired = on_message(name, msg, now)
            if fired:
                record(fired, at_ns)
            plotted = readers_of.get(name)
            if plotted:
                for series, read in plotted:
                    if series.seen % series.stride:  # thinned out: not read at all
                        series.seen += 1
                        continue
                    value = _plottable(read(msg))
                    if value is not None:
                        series.add(now, value)
        result.messages = dispatcher.messages
        result.missing_topics = sorted(set(topics) - present - seen_topics)
        ends = [s.end_ns for s in result.segments if s.end_ns is not None]
        end_ns = max([stats_end, *ends]) if ends else stats_end
        if t0 is not None:
            record(dispatcher.on_tick((max(end_ns, last_ns) - t0) / _NS), at_ns)
            result.start_ns, result.end_ns = t0, max(end_ns, last_ns)
        result.messages_in_file = sum(s.messages for s in result.segments)
    finally:
        for stream in streams:
            stream.close()
    result.seconds = time.perf_counter() - began
    return result


# --- outputs -------------------------------------------------------------------------------------------------
def entry_line(entry: TimelineEntry) -> str:
    values = ", ".join(f"{k}={json.dumps(v)}" for k, v in entry.values.items())
    line = f"  {entry.t:10.3f} s  {entry.event}" + (f"  {values}" if values else "") + (
        f"  (on {entry.topic})" if entry.topic else "  (wake)")
    line += "".join(f"\n               -> {a}" for a in entry.actions)
    if entry.results:
        line += "".join(f"\n               = {r}" for r in entry.results)
    return line


class TimelineFile:
    """The timeline JSON file, written as firings come (``{"timeline": [...], "summary": {...}}``)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file = open(self.path, "w", encoding="utf-8")
        self._file.write('{"timeline": [')
        self._first = True

    def add(self, entry: TimelineEntry) -> None:
        self._file.write(("\n " if self._first else ",\n ") + json.dumps(entry.to_dict()))
        self._first = False

    def close(self, result: Replay | None) -> None:
        summary = {k: v for k, v in result.to_dict().items() if k != "timeline"} if result is not None else None
        self._file.write(f"\n], \"summary\": {json.dumps(summary)}}}\n")
        self._file.close()


def write_png(result: Replay, path: str | Path) -> None:
    """The fields the conditions read over time, one panel each, with every firing marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [k for k, s in result.series.items() if s.points] or ["(no field read)"]
    fig, axes = plt.subplots(len(labels), 1, figsize=(10, 1.2 + 2.0 * len(labels)), sharex=True, squeeze=False)
    names = sorted({e.event for e in result.timeline})
    colours = {n: plt.get_cmap("tab10")(i % 10) for i, n in enumerate(names)}
    for ax, label in zip(axes[:, 0], labels):
        series = result.series.get(label)
        if series is not None and series.points:
            xs, ys = zip(*series.points)
            ax.plot(xs, ys, lw=1.0, color="0.25", drawstyle="steps-post")
        ax.set_ylabel(label, fontsize=8)
        for entry in result.timeline:
            ax.axvline(entry.t, color=colours[entry.event], lw=0.8, alpha=0.7)
    for n in names:
        axes[0, 0].plot([], [], color=colours[n], label=f"'{n}' fired")
    if names:
        axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("seconds since the recording's first message")
    fig.suptitle(f"sugar replay: {Path(result.recording).name}", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    Path(path).write_bytes(buf.getvalue())
