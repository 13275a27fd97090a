"""The Launcher under faults that do not go away, with real child processes and real DDS: a component that
exits at once on every start (a crash loop from the bring-up on), a bring-up thread that must not harm the
next process, an exit 0 nobody asked for, a frozen (SIGSTOPped) component, a bring-up that fails as a whole."""

from __future__ import annotations

import itertools
import logging
import os
import signal
import sys
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.srv import GetState
from rclpy.node import Node
from std_msgs.msg import String

from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import Backoff, BaseComponentConfig
from ros_sugar.testing import Recorder, call_service, wait_for
from ros_sugar_monitor import Launcher
from ros_sugar_monitor.health import RestartPolicy
from ros_sugar_monitor.processes import ProcessSupervisor, proc_table
from ros_sugar_monitor.testing import group_alive
from ros_sugar_msgs.msg import RecoveryEpisode

_HERE = Path(__file__).resolve().parent
FAST = Backoff(initial=0.2, factor=2.0, max_delay=1.0)
LOGGER = "ros_sugar_monitor.launcher"


def _state(node: Node, name: str, timeout: float = 10.0) -> str:
    answer = call_service(node, GetState, f"/{name}/get_state", GetState.Request(), timeout, retry=True)
    return str(answer.current_state.label)


def _messages(caplog: pytest.LogCaptureFixture, text: str) -> list[logging.LogRecord]:
    return [r for r in caplog.records if text in r.getMessage()]


def _processes_of(node_name: str) -> list[int]:
    """Pids of the live processes whose command line renames a node to `node_name`."""
    pids = []
    for pid, _ppid, _group, state in proc_table():
        try:
            argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if f"__node:={node_name}".encode() in argv and state not in ("Z", "X"):
            pids.append(pid)
    return pids


def _instance_id(pid: int) -> str:
    environ = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
    return next(v.split(b"=", 1)[1].decode() for v in environ if v.startswith(b"SUGAR_INSTANCE_ID="))


@pytest.fixture
def faulty(monkeypatch: pytest.MonkeyPatch, tmp_path: Path, importable_here: None) -> Path:
    """The faulty components importable here and in the component processes; a marker file path for them."""
    monkeypatch.setenv("SUGAR_TEST_MARKER", str(tmp_path / "starts"))
    monkeypatch.syspath_prepend(str(_HERE))
    return tmp_path / "starts"


def test_a_crash_loop_from_the_bring_up_backs_off_gives_up_runs_the_hook_and_spares_the_rest(
        faulty: Path, probe: Node, caplog: pytest.LogCaptureFixture) -> None:
    """A component whose every process exits in on_configure: start() returns without waiting out the activation
    timeout; the crashes are respawned with waits that grow (0.3, 0.6, 1.2 s), given up after max_retries=3 (4
    processes), on_giveup runs once with its name, one closed sugar/recoveries record says gave_up with 3 failed
    respawns; the other component came up ACTIVE and stays so, in the same process."""
    import faulty_components

    caplog.set_level(logging.INFO, logger=LOGGER)
    given_up: list[str] = []
    records = Recorder(probe, RecoveryEpisode, "/sugar/recoveries")
    launcher = Launcher(activation_timeout=30.0)
    launcher.add_pkg(components=[faulty_components.ExitsInConfigure("crasher"), BaseComponent("steady")],
                     multiprocessing=True)
    launcher.on_process_fail(max_retries=3, backoff=Backoff(initial=0.3, factor=2.0, max_delay=5.0),
                             stable_after=60.0, on_giveup=given_up.append)
    try:
        began = time.monotonic()
        launcher.start()
        took = time.monotonic() - began
        assert took < 15.0, f"start() took {took:.1f} s: it waited for a process that is gone"
        steady = launcher.process("steady")
        assert steady is not None and _state(probe, "steady") == "active"
        wait_for(lambda: launcher.respawn_state("crasher").gave_up, 60.0, what="the crash loop given up")
        wait_for(lambda: given_up, 10.0, what="on_giveup run")
        assert given_up == ["crasher"]
        exits = _messages(caplog, "'crasher' exited with 3: respawn")
        respawned = _messages(caplog, "respawned 'crasher'")
        assert len(exits) == 3 and len(respawned) == 3 and launcher.respawn_state("crasher").respawns == 3
        assert len(_messages(caplog, "'crasher' exited with 3, crash 4 in a row: giving up")) == 1
        waits = [r.created - e.created for e, r in zip(exits, respawned)]
        assert waits[0] >= 0.3 - 0.05 and all(b > a * 1.5 for a, b in itertools.pairwise(waits)), waits
        wait_for(lambda: len(_messages(caplog, "exited with 3 during its bring-up")) == 4, 5.0,
                 what="each exit seen by its bring-up, as it happened")
        gave_up = wait_for(lambda: [m for m in records.snapshot() if m.component == "crasher" and m.closed], 10.0,
                           what="the closed recovery record")
        assert len(gave_up) == 1 and gave_up[0].source == "launcher" and gave_up[0].state == "gave_up"
        assert [a.outcome for a in gave_up[0].attempts] == ["failed"] * 3
        assert launcher.process("steady") is steady and steady.poll() is None
        assert _state(probe, "steady") == "active"
    finally:
        launcher.stop()


def test_a_bring_up_thread_acts_only_on_the_process_it_was_started_for(
        faulty: Path, probe: Node, caplog: pytest.LogCaptureFixture) -> None:
    """kill -9; the respawn dies in on_configure; the next one comes up ACTIVE and is still the same live
    process once the dead one's activation_timeout is long over (its bring-up thread killed nothing)."""
    import faulty_components

    caplog.set_level(logging.INFO, logger=LOGGER)
    launcher = Launcher(activation_timeout=6.0)
    launcher.add_pkg(components=[faulty_components.DiesInSecondConfigure("driver")], multiprocessing=True)
    launcher.on_process_fail(max_retries=3, backoff=FAST, stable_after=600.0)
    try:
        launcher.start()
        first = launcher.process("driver")
        assert first is not None and _state(probe, "driver") == "active"
        first.send_signal(signal.SIGKILL)
        wait_for(lambda: len(faulty.read_text().splitlines()) >= 2, 20.0, what="the second process configuring")
        second_died = time.monotonic()
        wait_for(lambda: len(faulty.read_text().splitlines()) >= 3, 20.0, what="a third process")
        third = launcher.process("driver")
        assert third is not None and third.pid == int(faulty.read_text().splitlines()[2])
        wait_for(lambda: _state(probe, "driver") == "active", 20.0, what="the third process ACTIVE")
        # the dead process's bring-up would have ended by its activation_timeout: look past it, bounded
        assert third.wait(max(0.0, second_died + 6.0 + 2.0 - time.monotonic())) is None
        assert launcher.process("driver") is third and _state(probe, "driver") == "active"
        assert not _messages(caplog, "did not come up after a respawn: killed")
        assert len(_messages(caplog, "exited with 4 during its bring-up")) == 1
    finally:
        launcher.stop()


def test_an_exit_0_nobody_asked_for_is_a_crash_and_respawned(probe: Node, caplog: pytest.LogCaptureFixture) -> None:
    """An outside SIGTERM (the component exits 0): respawned, ACTIVE again in a new process, not left dead."""
    caplog.set_level(logging.INFO, logger=LOGGER)
    launcher = Launcher(activation_timeout=20.0)
    launcher.add_pkg(components=[BaseComponent("worker")], multiprocessing=True)
    launcher.on_process_fail(max_retries=2, backoff=FAST)
    try:
        launcher.start()
        first = launcher.process("worker")
        assert first is not None
        os.kill(first.pid, signal.SIGTERM)
        wait_for(lambda: (p := launcher.process("worker")) is not None and p is not first, 15.0, what="the respawn")
        assert first.poll() == 0
        assert _messages(caplog, "'worker' exited with 0: respawn 1 of 2")
        wait_for(lambda: _state(probe, "worker") == "active", 20.0, what="worker ACTIVE again")
        assert not group_alive(first.pid)
    finally:
        launcher.stop()


def test_a_frozen_component_is_killed_and_reaped_before_its_replacement_starts(
        probe: Node, caplog: pytest.LogCaptureFixture) -> None:
    """SIGSTOP: the Monitor finds it silent and asks for a respawn; the stopped process gets SIGKILL at once (no
    SIGTERM deadline), is reaped, the new process (its own SUGAR_INSTANCE_ID, announced on sugar/started) comes
    up ACTIVE; a SIGCONT to the old pid finds nothing; one process of that component runs."""
    caplog.set_level(logging.INFO, logger=LOGGER)
    started = Recorder(probe, String, "/sugar/started")
    diagnostics = Recorder(probe, DiagnosticArray, "/diagnostics")
    policy = RestartPolicy(start_grace=10.0, failure_timeout=1.0, lifecycle_deadline=1.0, respawn_deadline=20.0,
                           max_retries=3, backoff=Backoff(initial=0.2, factor=1.0, max_delay=0.2), stable_after=30.0)
    launcher = Launcher(activation_timeout=20.0, health_policy=policy)
    launcher.add_pkg(components=[BaseComponent("icy", config=BaseComponentConfig(heartbeat_timeout=1.0))],
                     multiprocessing=True)
    try:
        launcher.start()
        old = launcher.process("icy")
        assert old is not None and _state(probe, "icy") == "active"
        first_id = _instance_id(old.pid)
        assert first_id.startswith("icy-1-")
        # the Monitor has heard it (up is not heard: a component never heard has its start grace, 10 s here)
        wait_for(lambda: any(s.name == "sugar/icy" and s.message.startswith("ALIVE") for m in diagnostics.snapshot()
                             for s in m.status), 10.0, what="the Monitor to hear icy")
        frozen_at = time.monotonic()
        os.kill(old.pid, signal.SIGSTOP)
        new = wait_for(lambda: (p := launcher.process("icy")) is not old and p, 20.0, what="the replacement")
        replaced = time.monotonic() - frozen_at
        assert replaced < 1.0 + 1.0 + 0.2 + 5.0, f"replaced after {replaced:.1f} s"  # heartbeat + lifecycle + back-off
        assert _messages(caplog, "stopped: SIGKILL")
        assert old.poll() == -signal.SIGKILL and not group_alive(old.pid)
        with pytest.raises(ProcessLookupError):
            os.kill(old.pid, signal.SIGCONT)
        new_id = _instance_id(new.pid)
        assert new_id != first_id and new_id.startswith("icy-2-")
        wait_for(lambda: f"icy {new_id}" in [m.data for m in started.snapshot()], 10.0, what="the new announcement")
        wait_for(lambda: _state(probe, "icy") == "active", 20.0, what="the replacement ACTIVE")
        assert _processes_of("icy") == [new.pid]
    finally:
        launcher.stop()


def test_a_bring_up_that_fails_as_a_whole_says_why_in_one_line_and_exits_1(processes: ProcessSupervisor) -> None:
    """A recipe whose component refuses its activation (its process lives on): bringup() logs one line for that
    cause and the script exits 1, without a traceback, leaving no process."""
    proc = processes.start([sys.executable, str(_HERE / "launcher_recipe.py"), "--refuses-activation"],
                           name="recipe")
    assert proc.wait(60.0) == 1, proc.output()
    out = proc.output()
    lines = [line for line in out.splitlines() if "bring-up failed:" in line]
    assert len(lines) == 1 and "component 'refuser' did not become ACTIVE" in lines[0], out
    assert "Traceback" not in out, out
    assert not group_alive(proc.pid)
    assert not _processes_of("refuser") and not _processes_of("beacon")

