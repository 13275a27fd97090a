"""Who watches the watcher: the Launcher (multi-process) watches the Monitor's heartbeat on monitor/status and
its exits, with a stand-in Monitor process (stand_in_monitor.py) in place of the `monitor` executable."""

from __future__ import annotations

import logging
import os
import signal
import stat
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

import ros_sugar_monitor.run_processes as launcher_module
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import Backoff
from ros_sugar.testing import wait_for
from ros_sugar_monitor import Launcher
from ros_sugar_monitor.processes import ManagedProcess, resolve_executable
from ros_sugar_monitor.testing import group_alive

_HERE = Path(__file__).resolve().parent
LOGGER = "ros_sugar_monitor.launcher"
CONSTANT = Backoff(initial=0.2, factor=1.0, max_delay=0.2)


@pytest.fixture
def stand_in(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Iterator[None]:
    """The Launcher starts stand_in_monitor.py where it would start the `monitor` executable."""
    script = tmp_path / "monitor"
    script.write_text(f"#!/bin/sh\nexec {sys.executable} {_HERE / 'stand_in_monitor.py'} \"$@\"\n")
    script.chmod(script.stat().st_mode | stat.S_IXUSR)
    real = resolve_executable

    def resolve(package: str, executable: str) -> Path:
        return script if executable == "monitor" else real(package, executable)

    monkeypatch.setattr(launcher_module, "resolve_executable", resolve)
    yield


def _new_monitor(launcher: Launcher, old: ManagedProcess) -> ManagedProcess:
    new: ManagedProcess = wait_for(lambda: (p := launcher.process("monitor")) is not None and p is not old and p,
                                   20.0, what="a new monitor process")
    return new


@pytest.mark.parametrize("monitor", ["stand_in", "the real monitor"])
def test_a_frozen_monitor_is_killed_and_replaced(monitor: str, request: pytest.FixtureRequest,
                                                 caplog: pytest.LogCaptureFixture) -> None:
    """SIGSTOP the Monitor (the stand-in, then the real `monitor` executable): once silent for
    monitor_heartbeat_timeout it is killed (SIGKILL) and reaped, a new one starts; SIGCONT to the old pid finds
    nothing; the component is untouched."""
    if monitor == "stand_in":
        request.getfixturevalue("stand_in")
    caplog.set_level(logging.INFO, logger=LOGGER)
    launcher = Launcher(activation_timeout=20.0, monitor_heartbeat_timeout=1.0)
    launcher.add_pkg(components=[BaseComponent("kept")], multiprocessing=True)
    launcher.on_process_fail(max_retries=3, backoff=CONSTANT)
    try:
        launcher.start()
        wait_for(lambda: [r for r in caplog.records if "the monitor's heartbeat is in" in r.getMessage()], 20.0,
                 what="the monitor watched")
        old, kept = launcher.process("monitor"), launcher.process("kept")
        assert old is not None and kept is not None
        os.kill(old.pid, signal.SIGSTOP)
        new = _new_monitor(launcher, old)
        assert old.poll() == -signal.SIGKILL and not group_alive(old.pid)
        with pytest.raises(ProcessLookupError):
            os.kill(old.pid, signal.SIGCONT)
        assert [r for r in caplog.records if "sent no heartbeat for" in r.getMessage()
                and "(stopped): killed (SIGKILL)" in r.getMessage()]
        wait_for(lambda: len([r for r in caplog.records if "the monitor's heartbeat is in" in r.getMessage()]) == 2,
                 20.0, what="the new monitor watched")
        assert new.poll() is None and launcher.process("kept") is kept and kept.poll() is None
    finally:
        launcher.stop()


def test_a_monitor_that_keeps_crashing_is_respawned_without_a_budget(stand_in: None, monkeypatch: pytest.MonkeyPatch,
                                                                     caplog: pytest.LogCaptureFixture) -> None:
    """on_monitor_fail="respawn" (the default): a Monitor that exits 0.3 s after each start is respawned past the
    processes' budget (max_retries=1), never given up; the recipe is not shut down."""
    caplog.set_level(logging.INFO, logger=LOGGER)
    monkeypatch.setenv("STAND_IN_EXIT_AFTER", "0.3")
    launcher = Launcher(activation_timeout=20.0)
    launcher.add_pkg(components=[BaseComponent("kept")], multiprocessing=True)
    launcher.on_process_fail(max_retries=1, backoff=CONSTANT, stable_after=60.0)
    try:
        launcher.start()
        wait_for(lambda: launcher.respawn_state("monitor").respawns >= 4, 60.0, what="4 respawns of the monitor")
        state = launcher.respawn_state("monitor")
        assert not state.gave_up and state.crashes >= 4 and not launcher.wait(0.0)
        assert [r for r in caplog.records if "'monitor' exited with 1: respawn 4 of unlimited" in r.getMessage()]
    finally:
        launcher.stop()


def test_a_monitor_that_keeps_crashing_shuts_the_recipe_down_when_so_chosen(
        stand_in: None, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture) -> None:
    """on_monitor_fail="shutdown": respawned within max_retries=1, then the whole recipe is shut down (wait()
    returns, the reason names the monitor), in one line saying why."""
    caplog.set_level(logging.INFO, logger=LOGGER)
    monkeypatch.setenv("STAND_IN_EXIT_AFTER", "0.3")
    launcher = Launcher(activation_timeout=20.0, on_monitor_fail="shutdown")
    launcher.add_pkg(components=[BaseComponent("kept")], multiprocessing=True)
    launcher.on_process_fail(max_retries=1, backoff=CONSTANT, stable_after=60.0)
    try:
        launcher.start()
        assert launcher.wait(30.0), "the recipe was left running without a monitor"
        assert launcher.shutdown_reason is not None and "monitor crashed 2 times in a row" in launcher.shutdown_reason
        assert len([r for r in caplog.records if "shutting the recipe down (on_monitor_fail='shutdown')"
                    in r.getMessage()]) == 1
        assert launcher.respawn_state("monitor").respawns == 1
    finally:
        launcher.stop()
