"""`sugar replay`: MCAP files the tests write, replayed through the dispatcher on a simulated clock."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import pytest
from std_msgs.msg import Float32, String

from ros_sugar.core import Action, Event
from ros_sugar.io import Topic
from ros_sugar_monitor.cli.replay import RecordingError, TimelineEntry, UnexpectedMessageType, replay
from ros_sugar_monitor.processes import resolve_executable
from ros_sugar_monitor.recording import McapSink, message_definition

LEVEL = Topic(name="/level", msg_type="std_msgs/msg/Float32", data_timeout=1.0)
OTHER = Topic(name="/other", msg_type="std_msgs/msg/Float32", data_timeout=None)
T0 = 1_700_000_000 * 10**9


def _write(path: Path, messages: list[tuple[str, Any, float]], *, finish: bool = True, chunk_size: int = 1 << 20
           ) -> None:
    """(topic, msg, seconds after T0) in the order given (which may be out of log-time order)."""
    from rclpy.serialization import serialize_message

    sink = McapSink(path, chunk_size=chunk_size)
    for topic, msg, t in messages:
        sink.write(sink.channel(topic, type(msg)), serialize_message(msg), T0 + round(t * 1e9))
    if finish:
        sink.finish()


def _firings(entries: list[TimelineEntry]) -> list[tuple[float, str, float | None]]:
    return [(e.t, e.event, next(iter(e.values.values()), None)) for e in entries]


def note() -> bool:
    return True


def test_events_fire_on_the_simulated_clock(tmp_path: Path) -> None:
    """on_change, hold_for (completed by a wake at its own time), staleness breaking an edge, keep_event_delay."""
    edge = Event(LEVEL.msg.data < 5.0, on_change=True, name="edge")
    held = Event(LEVEL.msg.data < 5.0, hold_for=0.5, on_change=True, name="held")
    throttled = Event(OTHER.msg.data > 0.0, keep_event_delay=1.0, name="throttled")
    path = tmp_path / "run.mcap"
    _write(path, [("/level", Float32(data=9.0), 0.0), ("/level", Float32(data=4.0), 0.2),
                  ("/level", Float32(data=3.0), 0.4),  # still TRUE: no new edge
                  ("/level", Float32(data=2.0), 2.0),  # 1.6 s gap: stale in between, so a new edge
                  ("/other", Float32(data=1.0), 2.1), ("/other", Float32(data=1.0), 2.5),
                  ("/other", Float32(data=1.0), 3.2), ("/level", Float32(data=2.0), 3.0)])
    result = replay([(edge, [Action(note)]), (held, [Action(note)]), (throttled, [Action(note)])], path)
    assert _firings(result.timeline) == [
        (0.2, "edge", 4.0), (0.7, "held", 3.0), (2.0, "edge", 2.0), (2.1, "throttled", 1.0),
        (2.5, "held", 2.0), (3.1, "throttled", 1.0)]  # 3.1: the delay ended with /other still TRUE
    assert result.timeline[1].topic is None and result.timeline[0].topic == "/level"  # a wake, a message
    assert result.messages == 8 and result.missing_topics == []
    assert result.timeline[0].actions == ["test_cli_replay:note (function, runs in the Monitor)"]


def test_out_of_order_messages_are_replayed_in_log_time_order(tmp_path: Path) -> None:
    """Messages written out of log-time order, within and across chunks, come out sorted."""
    event = Event(OTHER.msg.data > 0.0, name="any")
    order = [5, 1, 4, 2, 3, 0, 9, 6, 8, 7]
    for chunk_size in (1 << 20, 64):  # one chunk; many overlapping chunks
        path = tmp_path / f"shuffled-{chunk_size}.mcap"
        _write(path, [("/other", Float32(data=float(i + 1)), i * 0.1) for i in order], chunk_size=chunk_size)
        result = replay([(event, [Action(note)])], path)
        assert [v for _, _, v in _firings(result.timeline)] == [float(i + 1) for i in range(10)]


def test_a_recording_without_an_index_is_read_in_file_order_within_a_window(tmp_path: Path) -> None:
    """A file cut short (no summary, as after a crash): what it holds is replayed, reordered."""
    event = Event(OTHER.msg.data > 0.0, name="any")
    path = tmp_path / "cut.mcap"
    _write(path, [("/other", Float32(data=float(i)), i * 0.1) for i in (2, 1, *range(3, 40))], chunk_size=64)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 3])  # summary, footer and a chunk or two gone
    result = replay([(event, [Action(note)])], path)
    values = [float(e.values["/other.data"]) for e in result.timeline]
    assert values[:3] == [1.0, 2.0, 3.0] and values == sorted(values) and 3 < len(values) < 39


def test_missing_topics_are_reported_and_their_events_never_fire(tmp_path: Path) -> None:
    """An event on a topic the recording lacks: named in missing_topics, never fires; the others do."""
    absent = Topic(name="/absent", msg_type="std_msgs/msg/Float32")
    path = tmp_path / "partial.mcap"
    _write(path, [("/other", Float32(data=1.0), 0.0), ("/unrelated", String(data="x"), 0.5)])
    both = Event((OTHER.msg.data > 0.0) | (absent.msg.data > 0.0), name="either")
    only = Event(absent.msg.data > 0.0, name="only_absent")
    result = replay([(both, [Action(note)]), (only, [Action(note)])], path)
    assert result.missing_topics == ["/absent"]
    assert [e.event for e in result.timeline] == ["either"]
    assert result.end_ns == T0 + 500_000_000  # the clock ran to the recording's end (an unrelated topic)


def test_a_message_type_the_recipe_does_not_expect_is_a_clear_error(tmp_path: Path) -> None:
    """/level recorded as std_msgs/String while the recipe reads Float32: an error naming both, nothing fired."""
    path = tmp_path / "wrong.mcap"
    _write(path, [("/level", String(data="9.0"), 0.0)])
    fired: list[TimelineEntry] = []
    with pytest.raises(UnexpectedMessageType, match=r"topic '/level' carries std_msgs/msg/String, but the recipe "
                                                    r"reads it as std_msgs/msg/Float32 \(event\(s\) 'low'\)"):
        replay([(Event(LEVEL.msg.data < 5.0, name="low"), [Action(note)])], path, on_firing=fired.append)
    assert fired == []


def test_not_an_mcap_file(tmp_path: Path) -> None:
    """A file that is not MCAP, or no file at all: RecordingError naming it."""
    path = tmp_path / "notes.mcap"
    path.write_text("hello")
    event = Event(LEVEL.msg.data < 5.0, name="low")
    with pytest.raises(RecordingError, match="is not an MCAP file"):
        replay([(event, [Action(note)])], path)
    with pytest.raises(RecordingError, match="No such file"):
        replay([(event, [Action(note)])], tmp_path / "none.mcap")


def test_a_file_written_by_another_encoder_replays(tmp_path: Path) -> None:
    """An MCAP written by mcap_ros2's own CDR encoder (as Foxglove and rosbag2 tools do) decodes with rclpy."""
    from mcap_ros2.writer import Writer

    path = tmp_path / "other_encoder.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        schema = writer.register_msgdef("std_msgs/msg/Float32", message_definition(Float32))
        for i, value in enumerate([7.0, 4.5, 3.0]):
            writer.write_message("/level", schema, {"data": value}, log_time=T0 + i * 100_000_000)
        writer.finish()
    result = replay([(Event(LEVEL.msg.data < 5.0, name="low"), [Action(note)])], path)
    assert _firings(result.timeline) == [(0.1, "low", 4.5), (0.2, "low", 3.0)]


def test_the_command_writes_json_and_png_and_executes_only_functions(tmp_path: Path) -> None:
    """`sugar replay recipe.py run.mcap --execute`: the timeline printed and in JSON, a PNG, the function run."""
    calls = tmp_path / "calls.txt"
    recipe = tmp_path / "replayed.py"
    recipe.write_text(f"""\
from ros_sugar import actions
from ros_sugar.core import Action, Event
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.io import Topic
from ros_sugar_monitor import Launcher

level = Topic(name="/level", msg_type="std_msgs/msg/Float32")
nav = BaseComponent("nav")


def alarm(value: float) -> bool:
    with open({str(calls)!r}, "a") as f:
        f.write(f"{{value}}\\n")
    return True


launcher = Launcher()
launcher.add_pkg(components=[nav], multiprocessing=True,
                 events_actions={{Event(level.msg.data < 5.0, on_change=True, name="low"):
                                 [Action(alarm), actions.stop(component=nav)]}})
""")
    path = tmp_path / "run.mcap"
    _write(path, [("/level", Float32(data=v), i * 0.1) for i, v in enumerate([9.0, 4.0, 3.0, 8.0, 2.0])])
    sugar = str(resolve_executable("ros_sugar_monitor", "sugar"))
    out = subprocess.run([sugar, "replay", str(recipe), str(path), "--execute"], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "0.100 s  low  /level.data=4.0  (on /level)" in out.stdout
    assert "-> stop nav (lifecycle)" in out.stdout and "= stop: not run (builtin)" in out.stdout
    assert "2 firing(s) over 0.400 s of recording; 5 message(s) replayed" in out.stdout
    timeline = json.loads((tmp_path / "run.timeline.json").read_text())
    assert [(e["t"], e["values"]) for e in timeline["timeline"]] == [(0.1, {"/level.data": 4.0}),
                                                                    (0.4, {"/level.data": 2.0})]
    assert timeline["summary"]["firings"] == 2 and timeline["summary"]["messages"] == 5
    assert (tmp_path / "run.timeline.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert calls.read_text().split() == ["4.0", "2.0"]


def test_a_record_path_that_cannot_be_written_is_refused(tmp_path: Path) -> None:
    """Launcher(record=) and the Monitor's record parameter: a missing directory, a directory, a non-string are
    refused naming it, and nothing is written; a good path reaches the Monitor's parameters."""
    from ros_sugar.core.base_component import BaseComponent
    from ros_sugar.errors import InvalidConfig, SerializationError
    from ros_sugar_monitor import Launcher, Monitor
    from ros_sugar_monitor._monitor_params import monitor_arguments
    from ros_sugar_monitor.recipe_params import InvalidRecipe

    with pytest.raises(InvalidRecipe, match=r"Launcher: record .*: directory '.*missing' does not exist"):
        Launcher(record=tmp_path / "missing" / "run.mcap")
    with pytest.raises(InvalidConfig, match=r"monitor 'm': record .* is a directory"):
        Monitor("m", record=str(tmp_path))
    with pytest.raises(SerializationError, match=r"record must be the path of an \.mcap file to write, got 5"):
        monitor_arguments({"record": "5"})
    assert list(tmp_path.iterdir()) == []
    launcher = Launcher(record=tmp_path / "run.mcap")
    launcher.add_pkg(components=[BaseComponent("nav")], multiprocessing=True)
    recipe = launcher.check()
    assert recipe is not None and json.loads(recipe.monitor.params["record"]) == str(tmp_path / "run.mcap")
    assert monitor_arguments(recipe.monitor.params)["options"].record == str(tmp_path / "run.mcap")
    assert list(tmp_path.iterdir()) == []  # checking writes nothing


def test_a_polled_event_is_not_replayed(tmp_path: Path) -> None:
    """An event polled from a function has no condition on recorded data: named as not replayed, the others are."""
    path = tmp_path / "run.mcap"
    _write(path, [("/other", Float32(data=1.0), 0.0)])
    result = replay([(Event(note, check_rate=1.0, name="polled"), [Action(note)]),
                     (Event(OTHER.msg.data > 0.0, name="any"), [Action(note)])], path)
    assert result.polled == ["polled"] and [e.event for e in result.timeline] == ["any"]


def test_a_message_the_recorder_cannot_write_is_counted_and_the_rest_is_recorded(tmp_path: Path) -> None:
    """One message that cannot be serialized (not of its topic's type) does not stop the writer: it is
    counted, the messages after it are written, and close() finishes a file that replays."""
    from ros_sugar.testing import wait_for
    from ros_sugar_monitor.recording import Recorder

    level = Topic(name="/rec/level", msg_type=Float32)
    path = tmp_path / "run.mcap"
    recorder = Recorder(path, {level.name: Float32})
    recorder.message(level.name, object(), 1.0)  # not a message
    for i in range(3):
        recorder.message(level.name, Float32(data=float(i)), 2.0 + i)
    wait_for(lambda: recorder.written == 3, 10.0, what="the three messages after the bad one written")
    recorder.close()
    assert recorder.failed == 1
    result = replay([(Event(level.msg.data > 1.5, name="high"), [Action(print)])], path)
    assert [e.event for e in result.timeline if isinstance(e, TimelineEntry)] == ["high"]
