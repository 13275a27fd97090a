"""`WebState` (pure: plain dicts in, the page's state out, bounded) and ``sugar web --replay`` (a recording
replayed through a recipe: its firings on the timeline, as a real process until SIGINT)."""

from __future__ import annotations

import json
import signal
import subprocess
import urllib.request
from pathlib import Path
from typing import Any

from std_msgs.msg import Float32

from ros_sugar.testing import wait_for
from ros_sugar_monitor.processes import resolve_executable
from ros_sugar_monitor.recording import McapSink
from ros_sugar_monitor.web import state as web_state
from ros_sugar_monitor.web.run import replay_state
from ros_sugar_monitor.web.state import WebState

T0 = 1_700_000_000 * 10**9
RECIPE = """\
from ros_sugar.core import Action, Event
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.io import Topic
from ros_sugar_monitor import Launcher

level = Topic(name="/level", msg_type="std_msgs/msg/Float32")


def alarm() -> bool:
    return True


launcher = Launcher()
launcher.add_pkg(components=[BaseComponent("nav")], multiprocessing=True,
                 events_actions={Event(level.msg.data < 5.0, on_change=True, name="low"): Action(alarm)})
"""


def _row(name: str, lifecycle: str = "active", level: str = "HEALTHY", age: float = 0.1) -> dict[str, Any]:
    return {"name": name, "lifecycle": lifecycle, "level": level, "verdict": "ALIVE", "heartbeat_age": age,
            "restarts": "0", "recovery": "-", "message": "", "stale": False}


def _record(component: str, state: str, closed: bool, source: str = "fallbacks", t: float = 5.0) -> dict[str, Any]:
    return {"component": component, "source": source, "episode": 1, "state": state, "closed": closed,
            "attempts": [{"action": "respawn" if source == "launcher" else f"{component}.restart",
                          "outcome": "ok", "started_s": 0.0}],
            "trigger": "step raised", "detail": "", "t": t, "text": f"{component} {state}"}


def test_components_changes_become_timeline_items_and_only_changes_bump_the_version() -> None:
    s = WebState()
    s.set_components([_row("a", "inactive")], 1.0)
    version = s.version
    s.set_components([_row("a", "inactive")], 2.0)
    assert s.version == version  # nothing changed: no push
    s.set_components([_row("a", "active")], 3.0)
    s.set_components([_row("a", "active", age=0.3)], 4.0)  # an age is not a timeline item
    assert [i["text"] for i in s.timeline_since(0)] == ["a: inactive HEALTHY", "a: inactive HEALTHY -> active HEALTHY"]
    assert s.view()["components"][0]["heartbeat_age"] == 0.3
    s.set_components([], 5.0)
    assert s.view()["components"] == []


def test_traces_count_and_tell_the_last_firing_failures_apart() -> None:
    s = WebState()
    for i, ok in enumerate([True, False]):
        s.on_trace({"event": "low", "action": "stop", "success": ok, "outcome": "ok" if ok else "timeout",
                    "values": {"/b.data": i}, "latency_s": 0.01, "t": 10.0 + i, "text": f"t{i}"})
    (event,) = s.view()["events"]
    assert event["traces"] == 2 and event["last_trace"]["outcome"] == "timeout" and event["last_trace"]["t"] == 11.0
    assert [i["kind"] for i in s.timeline_since(0)] == ["firing", "failure"]
    assert [i["text"] for i in s.timeline_since(1)] == ["t1"]


def test_recoveries_are_items_and_each_components_current_episode() -> None:
    s = WebState()
    s.set_components([_row("w")], 1.0)
    s.on_recovery(_record("w", "recovering", False))
    assert s.view()["components"][0]["episode"]["state"] == "recovering"
    s.on_recovery(_record("w", "recovered", True))
    s.on_recovery(_record("cam", "gave_up", True, source="launcher"))  # a component heard of only here
    view = s.view()
    assert [(c["name"], c["episode"]["state"]) for c in view["components"]] == [("w", "recovered"),
                                                                               ("cam", "gave_up")]
    assert [i["kind"] for i in s.timeline_since(0)][-3:] == ["recovery", "recovery", "respawn"]


def test_event_states_feed_events_and_bounded_value_series() -> None:
    s = WebState()
    leaf = {"leaf": "/b.data < 10.0", "topic": "/b", "value": 42.0, "truth": False}
    snapshot = {"monitor": "monitor", "events": [{"name": "low", "condition": "/b.data < 10.0", "tree": leaf,
                                                  "holds": [{"kind": "false", "text": "..."}], "truth": False,
                                                  "fired": 0}]}
    for i in range(web_state.MAX_POINTS + 50):
        leaf["value"] = float(i % 7)
        s.on_event_states(snapshot, float(i))
    view = s.view()
    assert view["monitor"] == "monitor" and view["events"][0]["holds"][0]["kind"] == "false"
    assert len(view["series"]["/b.data < 10.0"]) == web_state.MAX_POINTS
    s.on_event_states(snapshot, 10_000.0)  # the same value again: no new point
    assert len(s.view()["series"]["/b.data < 10.0"]) == web_state.MAX_POINTS
    many = {"events": [{"name": f"e{i}", "tree": {"leaf": f"/t{i}.data > 0", "value": 1.0, "truth": True}}
                       for i in range(web_state.MAX_SERIES + 10)]}
    s.on_event_states(many, 1.0)
    assert len(s.view()["series"]) == web_state.MAX_SERIES


def test_the_timeline_is_bounded_and_the_listener_hears_each_change() -> None:
    s = WebState()
    heard: list[int] = []
    s.listener = lambda: heard.append(s.version)
    for i in range(web_state.MAX_TIMELINE + 10):
        s.on_trace({"event": "e", "action": "a", "success": True, "outcome": "ok", "values": {}, "latency_s": 0.0,
                    "t": float(i), "text": str(i)})
    assert len(s.timeline_since(0, limit=10**9)) == web_state.MAX_TIMELINE
    assert len(s.timeline_since(0)) == web_state.INITIAL_ITEMS
    assert len(heard) == web_state.MAX_TIMELINE + 10


def _recording(tmp_path: Path) -> tuple[Path, Path]:
    from rclpy.serialization import serialize_message

    recipe = tmp_path / "recipe.py"
    recipe.write_text(RECIPE)
    path = tmp_path / "run.mcap"
    sink = McapSink(path)
    for i, v in enumerate([9.0, 4.0, 3.0, 8.0, 2.0]):
        sink.write(sink.channel("/level", Float32), serialize_message(Float32(data=v)), T0 + i * 100_000_000)
    sink.finish()
    return recipe, path


def test_a_replay_gives_the_recordings_firings_on_its_own_times(tmp_path: Path) -> None:
    recipe, path = _recording(tmp_path)
    state = replay_state(str(recipe), path)
    view = state.view()
    assert view["mode"] == "replay" and view["replay"]["firings"] == 2 and view["replay"]["messages"] == 5
    items = state.timeline_since(0)
    assert [(round(i["t"] - T0 / 1e9, 3), i["event"], i["values"]) for i in items] == [
        (0.1, "low", {"/level.data": 4.0}), (0.4, "low", {"/level.data": 2.0})]
    (event,) = view["events"]
    assert event["condition"] == "/level.data < 5.0" and event["traces"] == 2
    assert [v for _, v in view["series"]["/level.data"]] == [9.0, 4.0, 3.0, 8.0, 2.0]


def test_sugar_web_replay_serves_until_sigint(tmp_path: Path) -> None:
    recipe, path = _recording(tmp_path)
    sugar = str(resolve_executable("ros_sugar_monitor", "sugar"))
    proc = subprocess.Popen([sugar, "web", "--port", "0", "--replay", str(path), str(recipe)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        out = proc.stdout
        assert out is not None
        line = wait_for(lambda: (lambda x: x if "http://" in x or not x else None)(out.readline()), 30.0,
                        what="the URL line")
        assert line and " at http://127.0.0.1:" in line and "read-only" in line, line
        url = line.split(" at ")[1].split()[0]
        with urllib.request.urlopen(url + "api/state", timeout=10) as r:
            data = json.loads(r.read())
        assert data["mode"] == "replay" and len(data["timeline"]) == 2
        proc.send_signal(signal.SIGINT)
        assert proc.wait(10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()


def test_sugar_web_refuses_a_bad_port_and_actions_on_a_replay(tmp_path: Path) -> None:
    sugar = str(resolve_executable("ros_sugar_monitor", "sugar"))
    out = subprocess.run([sugar, "web", "--port", "70000"], capture_output=True, text=True, timeout=30)
    assert out.returncode == 1 and "--port: 70000 is not a TCP port" in out.stderr, out.stderr
    out = subprocess.run([sugar, "web", "--allow-actions", "--replay", "a.mcap", "r.py"], capture_output=True,
                         text=True, timeout=30)
    assert out.returncode == 1 and "a replay has nothing to act on" in out.stderr, out.stderr
