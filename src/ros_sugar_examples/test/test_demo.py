"""The flagship demo runs end to end as `make demo` runs it, exits 0 by itself, and leaves nothing behind."""

from __future__ import annotations

import re
import signal
import subprocess
import sys

import pytest

from ros_sugar.testing import wait_for
from ros_sugar_monitor.processes import ProcessSupervisor, group_members

CHILDREN = ("monitor", "lidar_driver", "battery", "navigator")
TIMELINE = [  # in this order
    "lidar_driver status: HEALTHY",
    "lidar_driver status: ALGORITHM FAILURE (scan_filter)",
    "lidar_driver: lidar driver: reset #1 of the scan filter did not help",
    "lidar_driver: lidar driver: reset #3 of the scan filter did not help",
    "running fallback 'lidar_driver.restart'",
    "lidar_driver status: HEALTHY",
    "event 'low_battery' fired: /battery_level.data = 9.5",
    "action log: done",
    "action stop: done",
    "navigator lifecycle state: inactive",
    "launcher stopped",
]


def _pids(out: str) -> dict[str, int]:
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"started process '(\w+)' \(pid (\d+)\)", out)}


def _alive(pid: int) -> bool:
    """Something of the process group `pid` (each child is a group of its own) is still there, zombies aside."""
    return any(state not in ("Z", "X") for _, _, state in group_members(pid))


def test_demo_exits_zero(processes: ProcessSupervisor) -> None:
    """The demo finishes on its own with exit code 0 and prints the timeline the recipe implies, in order."""
    proc = processes.run_ros("ros_sugar_examples", "demo")
    code = proc.wait(timeout=60)
    out = proc.output()
    assert code == 0, out
    timeline = out[out.index("demo: timeline"):]
    at = 0
    for line in TIMELINE:
        found = timeline.find(line, at)
        assert found >= 0, f"{line!r} missing from the timeline (or out of order):\n{out}"
        at = found + len(line)
    assert timeline.count("event 'low_battery' fired") == 1, out
    assert timeline.count("reset #") == 3, out
    assert "demo: the robot behaved as the recipe says" in out, out
    assert "[monitor] [INFO]" in out and "monitor 'monitor' ready" in out, out  # its log, prefixed
    pids = _pids(out)
    assert sorted(pids) == sorted(CHILDREN), out
    assert not [name for name, pid in pids.items() if _alive(pid)], out


@pytest.mark.parametrize(("sig", "when"), [
    (signal.SIGTERM, "demo: up in"),  # while it watches the running system
    (signal.SIGINT, "demo: up in"),  # Ctrl-C
    (signal.SIGINT, "started process 'navigator'"),  # Ctrl-C during the bring-up
], ids=["sigterm_running", "sigint_running", "sigint_bringup"])
def test_a_signal_to_the_demo_stops_every_process(processes: ProcessSupervisor, sig: signal.Signals,
                                                   when: str) -> None:
    """SIGTERM or Ctrl-C to the demo mid-run shuts the Launcher down: every process it started is gone."""
    proc = processes.run_ros("ros_sugar_examples", "demo")
    wait_for(lambda: when in proc.output() or proc.poll() is not None, 60.0, what=f"{when!r} in the demo's output")
    pids = _pids(proc.output())
    assert sorted(pids) == sorted(CHILDREN), proc.output()
    assert proc.stop(sig, timeout=30.0) == 128 + sig, proc.output()
    out = proc.output()
    assert f"demo: {sig.name}: shutting the system down" in out and "launcher: stopped" in out, out
    assert not [name for name, pid in pids.items() if _alive(pid)], out


def test_demo_imports_no_test_helpers() -> None:
    """Importing the demo loads nothing from ros_sugar.testing (it runs on product code only)."""
    code = "import sys, ros_sugar_examples.demo; print(sorted(m for m in sys.modules if 'testing' in m))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr
