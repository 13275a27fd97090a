"""The flagship demo runs end to end as `make demo` runs it, and exits 0 by itself."""

from __future__ import annotations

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
