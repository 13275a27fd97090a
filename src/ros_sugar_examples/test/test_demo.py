"""The flagship demo runs end to end as `make demo` runs it, and exits 0 by itself."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
from pathlib import Path

from ros_sugar.testing import wait_for
from ros_sugar_monitor.processes import ProcessSupervisor


def test_demo_exits_zero(processes: ProcessSupervisor) -> None:
    """The demo executable finishes on its own with exit code 0 and reports the monitor's exit."""
    proc = processes.run_ros("ros_sugar_examples", "demo")
    code = proc.wait(timeout=120)
    out = proc.output()
    assert code == 0, out
    assert "monitor exited with 0" in out, out
    assert "HEALTHY -> ALGORITHM FAILURE -> HEALTHY (after 3 resets and a restart)" in out, out
    assert "event 'low_battery' fired" in out and "navigator is inactive" in out, out
    assert "[monitor] [INFO]" in out and "monitor 'monitor' ready" in out, out  # its log, prefixed


def test_sigterm_to_the_demo_stops_its_monitor(processes: ProcessSupervisor) -> None:
    """SIGTERM to the demo mid-run unwinds its clean-up: the monitor process it started is gone too."""
    proc = processes.run_ros("ros_sugar_examples", "demo")
    found = wait_for(lambda: re.search(r"monitor process is up \(pid (\d+)\)", proc.output()), 60.0,
                     what="the demo to start its monitor")
    monitor = int(found.group(1))
    assert Path(f"/proc/{monitor}").exists()
    assert proc.stop(signal.SIGTERM, timeout=20.0) == 128 + signal.SIGTERM, proc.output()
    assert not Path(f"/proc/{monitor}").exists(), proc.output()


def test_demo_imports_no_test_helpers() -> None:
    """Importing the demo loads nothing from ros_sugar.testing (it runs on product code only)."""
    code = "import sys, ros_sugar_examples.demo; print(sorted(m for m in sys.modules if 'testing' in m))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr
