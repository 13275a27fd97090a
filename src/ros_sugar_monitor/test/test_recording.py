"""A recording survives what the run does not: time-bounded chunks on disk, a kill -9'd Monitor's file replayed
beside its respawn's, a full disk (a tmpfs the test mounts), an unwritable record path refused before start."""

from __future__ import annotations

import base64
import json
import math
import os
import shutil
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import Float32, String

from ros_sugar.core import Action, Event
from ros_sugar.io import Topic
from ros_sugar.testing import Recorder as TopicRecorder
from ros_sugar.testing import Spinning, wait_for
from ros_sugar_monitor import Launcher
from ros_sugar_monitor.cli.recipe_file import load_recipe
from ros_sugar_monitor.cli.replay import replay
from ros_sugar_monitor.processes import ManagedProcess, resolve_executable
from ros_sugar_monitor.recipe_params import InvalidRecipe
from ros_sugar_monitor.recording import Recorder

WAIT = 30.0


def noted() -> bool:
    return True


class _Feed:
    """Publishes `make(i)` on `topic` every `period` s from a timer of `node` (a real stream over time)."""

    def __init__(self, node: Node, msg_type: Any, topic: str, make: Any, period: float) -> None:
        self.sent = 0
        self.make = make
        self.pub = node.create_publisher(msg_type, topic, 100)
        self._timer = node.create_timer(period, self._tick)

    def _tick(self) -> None:
        self.pub.publish(self.make(self.sent))
        self.sent += 1

    def stop(self) -> None:
        self._timer.cancel()


def _values(path: Path, event: Event) -> list[float]:
    """The /level values the replay of `path` (a base name: its segments too) fed to `event`."""
    return [float(v) for e in replay([(event, [Action(noted)])], path).timeline for v in e.values.values()]


def _sugar(*args: str) -> subprocess.CompletedProcess[str]:
    sugar = str(resolve_executable("ros_sugar_monitor", "sugar"))
    return subprocess.run([sugar, *args], capture_output=True, text=True, timeout=120)


# --- time-bounded chunks --------------------------------------------------------------------------------------
def test_a_message_is_on_disk_within_the_chunk_time(tmp_path: Path) -> None:
    """A Recorder (the default chunk time, 1 s), one small message at a time, the file never closed: each message
    is readable from the file (a copy replays it) within 1 s plus the writer's wake-up, where a 1 MiB chunk
    would take hours to fill."""
    level = Topic(name="/rec/level", msg_type=Float32, data_timeout=None)
    event = Event(level.msg.data >= 0.0, name="seen")
    path = tmp_path / "run.mcap"
    recorder = Recorder(path, {level.name: Float32})
    lags = []
    try:
        for i in range(5):
            sent = time.monotonic()
            recorder.message(level.name, Float32(data=float(i)), sent)

            def on_disk(value: float = float(i)) -> bool:
                shutil.copyfile(path, tmp_path / "copy.mcap")
                return value in _values(tmp_path / "copy.mcap", event)

            wait_for(on_disk, 3.0, what=f"message {i} on disk", poll=0.02)
            lags.append(time.monotonic() - sent)
    finally:
        recorder.close()
    assert max(lags) < 1.5, lags
    assert recorder.written == 5 and recorder.dropped == 0
    assert _values(path, event) == [0.0, 1.0, 2.0, 3.0, 4.0]  # closed: complete, with its summary


def test_a_second_recorder_writes_the_next_segment_and_replay_reads_both_in_order(tmp_path: Path) -> None:
    """A Recorder on a base name that exists writes run.1.mcap, never over run.mcap; replay of run.mcap reads both,
    merged in log time; run.1.mcap named alone is that segment."""
    level = Topic(name="/rec/level", msg_type=Float32, data_timeout=None)
    event = Event(level.msg.data >= 0.0, name="seen")
    base = tmp_path / "run.mcap"
    for first in (0, 10):
        recorder = Recorder(base, {level.name: Float32})
        for i in range(3):
            recorder.message(level.name, Float32(data=float(first + i)), time.monotonic())
        recorder.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.1.mcap", "run.mcap"]
    assert _values(base, event) == [0.0, 1.0, 2.0, 10.0, 11.0, 12.0]
    assert _values(tmp_path / "run.1.mcap", event) == [10.0, 11.0, 12.0]


def test_a_file_killed_before_its_first_chunk_replays_as_empty_not_a_traceback(tmp_path: Path) -> None:
    """A recording holding only its header (34 bytes: killed within its first chunk time) or nothing (killed
    before the header): replayed as a segment cut short with 0 messages recovered, no exception."""
    from ros_sugar_monitor.recording import McapSink

    level = Topic(name="/rec/level", msg_type=Float32, data_timeout=None)
    event = Event(level.msg.data >= 0.0, name="seen")
    McapSink(tmp_path / "header.mcap")  # never finished
    (tmp_path / "empty.mcap").write_bytes(b"")
    for name in ("header.mcap", "empty.mcap"):
        result = replay([(event, [Action(noted)])], tmp_path / name)
        (segment,) = result.segments
        assert (segment.complete, segment.messages, result.messages) == (False, 0, 0)
        assert "cut short" in segment.note() and "recovered 0 message(s) over 0.000 s" in segment.note()


# --- kill -9 of the Monitor ---------------------------------------------------------------------------------------
_KILL_RECIPE = """\
from ros_sugar import actions
from ros_sugar.core import Event
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.io import Topic
from ros_sugar_monitor import Launcher

level = Topic(name="/rec_kill/level", msg_type="std_msgs/msg/Float32", data_timeout=None)
launcher = Launcher(activation_timeout=20.0, record={path!r})
launcher.add_pkg(components=[BaseComponent("rec_nav")], multiprocessing=True,
                 events_actions={{Event(level.msg.data >= 0.0, name="seen"): actions.log(msg="seen")}})
"""


def test_a_monitor_killed_mid_run_leaves_its_recording_and_the_respawn_writes_beside_it(
        tmp_path: Path, ros_context: Context, source: Node) -> None:
    """Multi-process recipe recording at 10 Hz; kill -9 of the Monitor mid-run; the Launcher respawns it; after
    stop, `sugar replay recipe.py run.mcap` reads run.mcap (cut short: recovered, said so, no traceback) and
    run.1.mcap (complete): every value on disk before the kill is replayed, and the ones after the respawn."""
    base = tmp_path / "run.mcap"
    recipe = tmp_path / "kill_recipe.py"
    recipe.write_text(_KILL_RECIPE.format(path=str(base)))
    launcher = load_recipe(str(recipe)).launcher
    (event, _), = launcher.events_actions
    feed: _Feed | None = None
    try:
        launcher.start()
        old = launcher.process("monitor")
        assert old is not None
        with Spinning(ros_context, source):
            feed = _Feed(source, Float32, "/rec_kill/level", lambda i: Float32(data=float(i)), 0.1)
            copy = tmp_path / "copy.mcap"

            def before_kill() -> list[float]:  # what a reader of the live file sees (bounded by the chunk time)
                shutil.copyfile(base, copy)
                got = _values(copy, event)
                return got if len(got) >= 20 else []

            on_disk = wait_for(before_kill, WAIT, what="20 values on disk before the kill", poll=0.1)
            size_at_kill = base.stat().st_size
            os.kill(old.pid, signal.SIGKILL)
            wait_for(lambda: (p := launcher.process("monitor")) is not None and p is not old, WAIT,
                     what="the respawned monitor")
            assert old.returncode == -signal.SIGKILL
            second = tmp_path / "run.1.mcap"
            wait_for(second.exists, WAIT, what="the respawned monitor's segment")

            def after_respawn() -> list[float]:
                shutil.copyfile(second, copy)
                got = _values(copy, event)
                return got if len(got) >= 10 else []

            on_disk_after = wait_for(after_respawn, WAIT, what="10 values in the new segment", poll=0.1)
            feed.stop()
    finally:
        if feed is not None:
            feed.stop()
        launcher.stop()
    assert base.stat().st_size >= size_at_kill  # never truncated
    out = _sugar("replay", str(recipe), str(base), "--no-plot", "--quiet")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Traceback" not in out.stdout + out.stderr
    assert "segment run.mcap: cut short" in out.stdout and "recovered" in out.stdout, out.stdout
    assert "segment run.1.mcap: complete" in out.stdout, out.stdout
    timeline = json.loads((tmp_path / "run.timeline.json").read_text())
    replayed = [v for e in timeline["timeline"] for v in e["values"].values()]
    assert set(on_disk) <= set(replayed)  # the data from before the crash is there
    assert set(on_disk_after) <= set(replayed), out.stdout  # and what the respawned Monitor recorded
    assert min(on_disk_after) > max(on_disk)
    first, second_seg = timeline["summary"]["segments"]
    assert not first["complete"] and first["messages"] >= 20 and second_seg["complete"]


# --- a full disk ------------------------------------------------------------------------------------------------
@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 320 KiB tmpfs the test mounts (and unmounts); skipped if mounting is not permitted here."""
    where = tmp_path / "small"
    where.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=320k", "tmpfs", str(where)], capture_output=True,
                          text=True)
    if done.returncode != 0:
        pytest.skip(f"mounting a tmpfs is not permitted here: {done.stderr.strip() or done.returncode}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


def _recorder_status(array: Any) -> Any:
    return next((s for s in array.status if s.name == "sugar/monitor/recorder"), None)


def test_a_full_disk_stops_the_recording_not_the_run(small_disk: Path, ros_context: Context, source: Node,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    """Multi-process recipe recording 6 KB incompressible messages at 20 Hz onto a 320 KiB tmpfs: the disk fills;
    the Monitor logs one line, /diagnostics shows the recorder ERROR with the records dropped (growing), the
    Monitor still fires events; stop: the Monitor exits 0, no traceback; the file replays up to its last chunk."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from ros_sugar import actions
    from ros_sugar.core.base_component import BaseComponent
    from ros_sugar_msgs.msg import EventTrace

    blob = Topic(name="/rec_full/blob", msg_type="std_msgs/msg/String", data_timeout=None)
    level = Topic(name="/rec_full/level", msg_type="std_msgs/msg/Float32", data_timeout=None)
    path = small_disk / "run.mcap"
    launcher = Launcher(activation_timeout=20.0, record=path)
    launcher.add_pkg(components=[BaseComponent("rec_full_nav")], multiprocessing=True, events_actions={
        Event(blob.msg.data == "never", name="blob_never"): actions.log(msg="never"),
        Event(level.msg.data > 0.0, name="level_up"): actions.log(msg="up")})
    diagnostics = TopicRecorder(source, DiagnosticArray, "/diagnostics")
    traces = TopicRecorder(source, EventTrace, "/sugar/events")
    feed: _Feed | None = None
    monitor: ManagedProcess | None = None
    try:
        launcher.start()
        monitor = launcher.process("monitor")
        assert monitor is not None
        with Spinning(ros_context, source):
            feed = _Feed(source, String, blob.name, lambda i: String(data=base64.b64encode(os.urandom(4500)).decode()),
                         0.05)

            def stopped() -> Any:
                s = next((s for a in reversed(diagnostics.snapshot()) if (s := _recorder_status(a)) is not None), None)
                return s if s is not None and s.level == DiagnosticStatus.ERROR else None

            status = wait_for(stopped, WAIT, what="the recorder ERROR in /diagnostics")
            values = {kv.key: kv.value for kv in status.values}
            assert "No space left on device" in status.message and values["error"] == "No space left on device"
            dropped = int(values["dropped"])
            assert dropped >= 1 and f"{dropped} record(s) dropped" in status.message
            wait_for(lambda: (s := stopped()) is not None and int({kv.key: kv.value for kv in s.values}["dropped"])
                     > dropped + 10, WAIT, what="the dropped count growing")
            level_pub = source.create_publisher(Float32, level.name, 10)

            def fired() -> bool:
                level_pub.publish(Float32(data=1.0))
                return any(t.event_name == "level_up" for t in traces.snapshot())

            wait_for(fired, WAIT, what="the Monitor firing on, its recording stopped", poll=0.2)
            feed.stop()
    finally:
        if feed is not None:
            feed.stop()
        launcher.stop()
    output = "\n".join(line for line in capsys.readouterr().out.splitlines() if line.startswith("[monitor] "))
    assert monitor.returncode == 0, output[-3000:]
    assert output.count("recorder: cannot write") == 1, output[-3000:]
    assert "Traceback" not in output, output[-3000:]
    result = replay(launcher.events_actions, path)
    (segment,) = result.segments
    assert not segment.complete and segment.messages >= 10, segment


# --- an unwritable record path ---------------------------------------------------------------------------------
def test_an_unwritable_record_path_is_refused_by_check_and_sugar_check(tmp_path: Path) -> None:
    """A record directory that turned read-only before start: Launcher.check() and start() refuse it in one line
    naming the path and why, nothing started; a record path under a file: `sugar check` says so, exit 1."""
    from ros_sugar.core.base_component import BaseComponent

    ro = tmp_path / "ro"
    ro.mkdir()
    if os.geteuid() == 0:  # root writes through a mode of 0o555: a read-only mount it is
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(ro)], capture_output=True,
                              text=True)
        if done.returncode != 0:
            pytest.skip(f"mounting a tmpfs is not permitted here: {done.stderr.strip() or done.returncode}")
    launcher: Launcher | None = None
    try:
        launcher = Launcher(record=ro / "run.mcap")  # writable now
        launcher.add_pkg(components=[BaseComponent("rec_ro_nav")], multiprocessing=True)
        assert launcher.check() is not None
        if os.geteuid() == 0:
            subprocess.run(["mount", "-o", "remount,ro", str(ro)], check=True)
        else:
            ro.chmod(0o555)
        why = "Read-only file system" if os.geteuid() == 0 else "Permission denied"
        expected = f"Launcher: record '{ro / 'run.mcap'}' cannot be written: directory '{ro}': {why}"
        with pytest.raises(InvalidRecipe) as refused:
            launcher.check()
        assert str(refused.value) == expected
        with pytest.raises(InvalidRecipe, match="cannot be written"):
            launcher.start()
        assert launcher.process("rec_ro_nav") is None and launcher.process("monitor") is None
        with pytest.raises(InvalidRecipe, match=r"Read-only file system|Permission denied"):
            Launcher(record=ro / "run.mcap")
        from ros_sugar.errors import InvalidConfig
        from ros_sugar_monitor.recording import open_segment

        with pytest.raises(InvalidConfig, match=f"record '{ro / 'run.mcap'}' cannot be written: {why}"):
            open_segment(ro / "run.mcap")  # a Monitor started after its directory went read-only: one line
    finally:
        if launcher is not None:
            launcher.stop()
        if os.geteuid() == 0:
            subprocess.run(["umount", "-l", str(ro)], check=False)
        else:
            ro.chmod(0o755)
    a_file = tmp_path / "notes.txt"
    a_file.write_text("x")
    recipe = tmp_path / "under_a_file.py"
    recipe.write_text(f"""\
from ros_sugar.core.base_component import BaseComponent
from ros_sugar_monitor import Launcher

launcher = Launcher(record={str(a_file / 'run.mcap')!r})
launcher.add_pkg(components=[BaseComponent("rec_f_nav")], multiprocessing=True)
""")
    out = _sugar("check", str(recipe))
    assert out.returncode == 1, out.stdout + out.stderr
    lines = [line for line in out.stdout.splitlines() if "cannot be written" in line]
    assert len(lines) == 1 and f"'{a_file}' is a file, not a directory" in lines[0], out.stdout
    assert "Traceback" not in out.stdout + out.stderr


@pytest.mark.parametrize("value", [0, -1.0, math.nan, math.inf, 7200.0, "1", True])
def test_a_chunk_time_that_is_not_seconds_is_refused_naming_it(tmp_path: Path, value: object) -> None:
    """record_chunk_seconds: a finite number of seconds in (0, 3600]; else refused by the Launcher, the Monitor and
    the Monitor's parameter, naming it; a good one reaches the Monitor's parameters and the Recorder."""
    from ros_sugar.core.base_component import BaseComponent
    from ros_sugar.errors import InvalidConfig, SerializationError
    from ros_sugar_monitor import Monitor
    from ros_sugar_monitor._monitor_params import monitor_arguments

    with pytest.raises(InvalidRecipe, match="Launcher: record_chunk_seconds must be seconds > 0"):
        Launcher(record=tmp_path / "run.mcap", record_chunk_seconds=value)
    with pytest.raises(InvalidConfig, match="monitor 'm': record_chunk_seconds"):
        Monitor("m", record=str(tmp_path / "run.mcap"), record_chunk_seconds=value)
    with pytest.raises(SerializationError, match="record_chunk_seconds"):
        monitor_arguments({"record_chunk_seconds": json.dumps(value)})
    launcher = Launcher(record=tmp_path / "run.mcap", record_chunk_seconds=0.25)
    launcher.add_pkg(components=[BaseComponent("rec_cs_nav")], multiprocessing=True)
    recipe = launcher.check()
    assert recipe is not None and monitor_arguments(recipe.monitor.params)["options"].record_chunk_seconds == 0.25
    assert monitor_arguments({})["options"].record_chunk_seconds == 1.0
    level = Topic(name="/rec/level", msg_type=Float32)
    recorder = Recorder(tmp_path / "run.mcap", {level.name: Float32}, chunk_seconds=0.25)
    recorder.close()
    assert recorder.chunk_seconds == 0.25
