"""The examples run as `make demo` runs them: real processes, real Launcher; they end by themselves, say
what happened, write their files, and leave nothing behind."""

from __future__ import annotations

import json
import math
import re
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from ros_sugar.testing import wait_for
from ros_sugar_monitor.processes import ManagedProcess, ProcessSupervisor
from ros_sugar_monitor.testing import group_alive

CHILDREN = ("monitor", "battery", "odometry", "navigator", "lidar_driver", "camera")
ROBOT = [  # in this order (each at least a second after the one before)
    "event 'mission' fired: /demo/go.x = 10.00",
    "event 'zone_entered' fired: /odom.pose.pose.position.x = 3.",
    "event 'low_battery' fired: /battery_level.data = 14.75",
    "action navigator.slow_down: done",
    "event 'battery_critical' fired: /battery_level.data = 9.75",
    "action navigator.stop: done",
    "launcher stopped",
]
LIDAR = [  # in this order (each at least 0.2 s after the one before, or from the same source)
    "lidar_driver status: ALGORITHM FAILURE (scan_filter)",
    "lidar driver: reset #2 of the scan filter cleared the fault",
    "lidar_driver status: COMPONENT FAILURE (step hung",
    "monitor: component 'lidar_driver': lifecycle restart 1 (",
    "monitor: component 'lidar_driver': lifecycle restart 'restart lidar_driver' succeeded",
]
CAMERA = [  # a fault a restart does not fix, in this order: every restart judged by what follows it
    "camera driver: the sensor link is lost",
    "camera recovery 1 starts: execution step raised CameraLinkLost",
    *[f"camera recovery 1: attempt {i} camera.restart unverified (FAILURE_COMPONENT_LEVEL" for i in (1, 2, 3)],
    "camera recovery 1: escalation: camera.restart x3 spent -> camera.shutdown",
    "camera recovery 1: attempt 4 camera.shutdown unverified",
    "camera recovery 1: escalation: finalized, not active: no fallback action can run -> give-up",
    "camera recovery 1: giving up",
    "camera recovery 1: attempt 5 log succeeded",
    "camera recovery 1: gave up",
]
CRASH_MULTIPROCESS = [
    "launcher: component 'lidar_driver' exited with 3: respawn 1 of 3",
    "launcher: respawned 'lidar_driver'",
    "launcher: component 'lidar_driver' active (pid",
]
CRASH_THREADED = [
    "lidar_driver status: COMPONENT FAILURE (execution step raised DeviceLost",
    "monitor: component 'lidar_driver': lifecycle restart 1 (failing ",  # a new episode: failing time in the window
    "monitor: component 'lidar_driver': lifecycle restart 'restart lidar_driver' succeeded",
]


def _in_order(text: str, lines: list[str]) -> None:
    at = 0
    for line in lines:
        found = text.find(line, at)
        assert found >= 0, f"{line!r} missing from the timeline (or out of order):\n{text}"
        at = found + len(line)


def _pids(out: str) -> dict[str, int]:
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"started process '(\w+)' \(pid (\d+)\)", out)}


def _run(processes: ProcessSupervisor, exe: str, output: Path) -> tuple[int, str]:
    proc = processes.run_ros("ros_sugar_examples", exe, "--output", str(output))
    code = proc.wait(timeout=90)
    assert code is not None, proc.output()
    return code, proc.output()


def _files(output: Path, name: str) -> dict[str, Any]:
    """The demo's JSON document (checked for what every run has) after checking that its PNG is one."""
    png = (output / f"{name}.png").read_bytes()
    assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 20_000
    document: dict[str, Any] = json.loads((output / f"{name}.json").read_text())
    assert document["ok"] is True and all(c["ok"] for c in document["checks"]), document["checks"]
    battery = [v for _, v in document["series"]["/battery_level"]]
    assert battery[0] == 20.0 and min(battery) <= 9.75 and battery == sorted(battery, reverse=True)
    assert any(x >= 3.0 for _, x in document["series"]["/odom"])
    actions = [e for e in document["timeline"] if e["kind"] == "action"]
    assert len(actions) == 5 and all(a["success"] and a["latency_ms"] > 0 for a in actions), actions
    _camera_escalation(document)
    return document


def _camera_escalation(document: dict[str, Any]) -> None:
    """The camera's one episode in the JSON: restart x3 then shutdown, each unverified, then the give-up action;
    a give-up mark on the plot; and no restart after the give-up (no chain that restarts for ever)."""
    [episode] = [e for e in document["recoveries"] if e["component"] == "camera"]
    assert episode["source"] == "fallbacks" and episode["closed"] and episode["state"] == "gave_up", episode
    attempts = [(a["action"], a["outcome"]) for a in episode["attempts"]]
    assert attempts == [("camera.restart", "unverified")] * 3 + [("camera.shutdown", "unverified"),
                                                                 ("log", "succeeded")], attempts
    times = [a["t"] for a in episode["attempts"]]
    assert times == sorted(times) and episode["t"] <= times[0] and times[-1] <= episode["t_closed"], episode
    assert [m["label"] for m in document["marks"] if m["kind"] == "giveup"] == ["camera: own fallbacks gave up"]
    restarts = [e for e in document["timeline"] if e.get("component") == "camera"
                and e.get("action") == "camera.restart" and e.get("outcome") != "verifying"]  # its verdict once
    assert len(restarts) == 3, restarts
    lidar = next(e for e in document["recoveries"] if e["component"] == "lidar_driver")
    assert [(a["action"], a["outcome"]) for a in lidar["attempts"]] == [
        ("lidar_driver.reset_algorithm", "failed"), ("lidar_driver.reset_algorithm", "verified")], lidar
    assert lidar["state"] == "recovered", lidar


def test_flagship_behaves_as_the_recipe_says(processes: ProcessSupervisor, tmp_path: Path) -> None:
    """`demo` (make demo): exit 0 by itself; every event once, in order, with its latency; the lidar's failure
    reset by its fallbacks, its hung step restarted by the Monitor, its crash respawned and re-activated; the
    camera's lost link escalated (restart x3, shutdown, give-up) in one episode; the summary all ok; the JSON
    timeline and the PNG written where it says; no process left."""
    code, out = _run(processes, "demo", tmp_path)
    assert code == 0, out
    timeline = out[out.index("demo: timeline"):out.index("demo: summary")]
    _in_order(timeline, ROBOT)
    _in_order(timeline, LIDAR)
    _in_order(timeline, CRASH_MULTIPROCESS)
    _in_order(timeline, CAMERA)
    for event in ("mission", "zone_entered", "low_battery", "battery_critical"):
        assert timeline.count(f"event '{event}' fired") == 1, out
    summary = out[out.index("demo: summary"):]
    assert "FAIL " not in summary and summary.count("\n  ok ") == 13, out
    assert f"demo: timeline written to {tmp_path / 'flagship.json'}, plot to {tmp_path / 'flagship.png'}" in out
    assert "demo: the robot behaved as the recipe says" in out, out
    first = next(line for line in out.splitlines() if line.startswith("demo: "))  # the demo's first line
    assert first.startswith("demo: watch it in a browser: ") and "scripts/env.sh sugar web" in first, out
    document = _files(tmp_path, "flagship")
    assert {m["kind"] for m in document["marks"]} == {"firing", "failure", "recovery", "restart", "respawn", "giveup"}
    pids = _pids(out)
    respawned = {int(p) for p in re.findall(r"respawned 'lidar_driver' \(pid (\d+)\)", out)}
    assert sorted(pids) == sorted(CHILDREN) and len(respawned) == 1, out
    assert not [pid for pid in [*pids.values(), *respawned] if group_alive(pid)], out


def test_threaded_mode_runs_the_same_recipe_and_says_what_differs(processes: ProcessSupervisor,
                                                                   tmp_path: Path) -> None:
    """`demo_threaded`: the same recipe in one process; it says the crash cannot be a respawn there; the
    crash is a DeviceLost the Monitor's lifecycle restart recovers; the camera escalates as in `demo`; exit 0;
    its JSON and PNG."""
    code, out = _run(processes, "demo_threaded", tmp_path)
    assert code == 0, out
    assert "threaded mode: a crashed thread cannot be respawned" in out, out
    assert "started process" not in out, out  # no child process at all
    timeline = out[out.index("demo: timeline"):out.index("demo: summary")]
    _in_order(timeline, ROBOT)
    _in_order(timeline, LIDAR)
    _in_order(timeline, CRASH_THREADED)
    _in_order(timeline, CAMERA)
    assert "respawn" not in timeline, out
    summary = out[out.index("demo: summary"):]
    assert "FAIL " not in summary and summary.count("\n  ok ") == 12, out
    document = _files(tmp_path, "threaded")
    assert document["mode"] == "threaded"
    assert {m["kind"] for m in document["marks"]} == {"firing", "failure", "recovery", "restart", "giveup"}


def test_tool_listing_lists_every_action_and_calls_one(processes: ProcessSupervisor, tmp_path: Path) -> None:
    """`tool_listing`: one JSON document of every component's @component_action descriptions; navigate_to,
    called from it through execute_method, drives the robot there; exit 0; no process left."""
    code, out = _run(processes, "tool_listing", tmp_path)
    assert code == 0, out
    document = json.loads((tmp_path / "tools.json").read_text())
    assert list(document) == ["battery", "odometry", "navigator", "lidar_driver", "camera"]
    navigator = {t["function"]["name"]: t["function"] for t in document["navigator"]}
    assert {"navigate_to", "slow_down", "stop", "start", "restart"} <= set(navigator)
    assert navigator["navigate_to"]["parameters"]["required"] == ["x", "y"]
    assert navigator["stop"]["description"].startswith("Stop the robot now")
    assert "reset_algorithm" in {t["function"]["name"] for t in document["lidar_driver"]}
    assert "navigator/execute_method answered success=True, response_json=true" in out, out
    arrived = re.search(r"tool_listing: the robot arrived at \(([-\d.]+), ([-\d.]+)\)", out)
    assert arrived is not None, out
    assert math.hypot(float(arrived.group(1)) - 2.0, float(arrived.group(2)) - 1.0) < 0.1, out
    assert not [pid for pid in _pids(out).values() if group_alive(pid)], out


def _interrupted(processes: ProcessSupervisor, exe: str, tmp_path: Path, when: str) -> ManagedProcess:
    proc = processes.run_ros("ros_sugar_examples", exe, "--output", str(tmp_path))
    wait_for(lambda: when in proc.output() or proc.poll() is not None, 60.0, what=f"{when!r} in the demo's output")
    return proc


@pytest.mark.parametrize("exe", ["demo", "demo_threaded"])
def test_sigint_mid_run_stops_every_process(processes: ProcessSupervisor, tmp_path: Path, exe: str) -> None:
    """Ctrl-C while the lidar's step hangs: the Launcher shuts everything down, exit 130, no process left
    (threaded: the one process exits)."""
    proc = _interrupted(processes, exe, tmp_path, "lidar driver: a read from the device blocks")
    pids = _pids(proc.output())
    assert sorted(pids) == (sorted(CHILDREN) if exe == "demo" else []), proc.output()
    assert proc.stop(signal.SIGINT, timeout=30.0) == 128 + signal.SIGINT, proc.output()
    out = proc.output()
    assert "demo: SIGINT: shutting the system down" in out and "launcher: stopped" in out, out
    assert "Traceback" not in out, out
    assert not [name for name, pid in pids.items() if group_alive(pid)], out
    assert not group_alive(proc.pid), out


@pytest.mark.parametrize("exe", ["demo", "tool_listing"])
def test_an_output_path_that_is_a_file_is_refused_before_anything_starts(processes: ProcessSupervisor,
                                                                          tmp_path: Path, exe: str) -> None:
    """--output naming a file: exit 2 with a line naming it and what was expected; no process started."""
    taken = tmp_path / "taken"
    taken.write_text("")
    proc = processes.run_ros("ros_sugar_examples", exe, "--output", str(taken / "sub"))
    assert proc.wait(timeout=30) == 2, proc.output()
    out = proc.output()
    assert f"{str(taken)!r} is a file; expected a directory" in out, out
    assert "started process" not in out and "bringing up" not in out, out
    assert taken.read_text() == ""


def test_demo_imports_no_test_helpers() -> None:
    """Importing the examples loads nothing from ros_sugar.testing (they run on product code only)."""
    code = ("import sys, ros_sugar_examples.demo, ros_sugar_examples.demo_threaded, ros_sugar_examples.tool_listing; "
            "print(sorted(m for m in sys.modules if 'testing' in m))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr
