"""The issue-8 recipe (`e2e_recipe`) end to end, in both modes, through `Launcher.start()`/`stop()`: every
effect observed from outside (topics the components publish, get_state, execute_method answers, the
EventTrace of /sugar/events, the file `alarm` writes)."""

from __future__ import annotations

import json
import logging
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import e2e_recipe
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from e2e_probe import WAIT, GraphProbe
from geometry_msgs.msg import Twist
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import Float32, Int32

from ros_sugar.core.config import Backoff, BaseComponentConfig
from ros_sugar.testing import Recorder, Spinning, wait_for
from ros_sugar_monitor import Launcher
from ros_sugar_monitor.health import RestartPolicy
from ros_sugar_monitor.processes import ProcessSupervisor
from ros_sugar_monitor.run_threaded import ThreadedRun
from ros_sugar_monitor.testing import child_pids, group_alive, interrupt_and_expect_a_clean_exit

_HERE = Path(__file__).resolve().parent
FAST = Backoff(initial=0.2, factor=2.0, max_delay=1.0)


@pytest.fixture
def recipe_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, importable_here: None) -> Path:
    """This directory on the children's PYTHONPATH (e2e_recipe), and the file `alarm` writes."""
    alarms = tmp_path / "alarms.jsonl"
    monkeypatch.setenv(e2e_recipe.ALARMS_ENV, str(alarms))
    return alarms


class Probe(GraphProbe):
    """The outside observer, with publishers of the recipe's topics."""

    def __init__(self, node: Node) -> None:
        super().__init__(node)
        self.cmd_vel = Recorder(node, Twist, e2e_recipe.cmd_topic.name)
        self.battery = self.publisher(Float32, e2e_recipe.battery_topic.name)
        self.obstacle = self.publisher(Float32, e2e_recipe.obstacle_topic.name)
        self.trigger = self.publisher(Int32, e2e_recipe.trigger_topic.name)
        self.ping = self.publisher(Float32, e2e_recipe.ping_topic.name)


@pytest.fixture
def probe(ros_context: Context) -> Iterator[Probe]:
    node = Node("e2e_probe", context=ros_context)
    probe = Probe(node)
    with Spinning(ros_context, node):
        yield probe
    node.destroy_node()


def _recorded(probe: Probe, launcher: Launcher, tag: str) -> list[list[Any]]:
    """The navigator's record() calls with `tag`, from the instance (threaded) or its process (execute_method)."""
    if launcher.multiprocessing:
        values = probe.call("navigator", "recorded")
    else:
        navigator = next(c for c in launcher.components if c.component_name == "navigator")
        assert isinstance(navigator, e2e_recipe.Navigator)
        values = list(navigator.values)
    return [v for v in values if v[0] == tag]


def _publish_and_wait(publish: Callable[[], None], done: Callable[[], Any], what: str) -> Any:
    publish()
    return wait_for(done, WAIT, what=what)


@pytest.mark.parametrize("multiprocessing", [True, False], ids=["multiprocess", "threaded"])
def test_the_recipe_runs_every_event_pattern(multiprocessing: bool, recipe_env: Path, probe: Probe) -> None:
    """Publisher -> Monitor -> navigator method in its process (or on the instance); the triggering value
    reaches `alarm`; on_change once per edge; stale data does not fire; AND/OR over two topics; handle_once
    once; an action that raises or hangs stops nothing; the lifecycle stop makes the navigator INACTIVE while
    its own `stop` (the robot command) ran."""
    launcher, _ = e2e_recipe.build(multiprocessing=multiprocessing, activation_timeout=WAIT)
    try:
        launcher.start()
        probe.wait_subscribed()
        assert probe.state("navigator") == "active" and probe.state("battery") == "active"
        nav = launcher.process("navigator")
        monitor = launcher.process("monitor")
        nav_pid = nav.pid if nav is not None else os.getpid()
        monitor_pid = monitor.pid if monitor is not None else os.getpid()
        if multiprocessing:
            assert probe.call("navigator", "pid") == nav_pid != os.getpid()

        # a raising and a hanging action first: everything after still runs
        probe.trigger.publish(Int32(data=2))
        probe.trigger.publish(Int32(data=1))
        boom = probe.wait_fired("raising", 2)
        assert [(t.action_name, t.success) for t in boom] == [("e2e_recipe:boom", False),
                                                               ("navigator.record", True)], boom
        assert "raised RuntimeError: boom" in boom[0].outcome

        # on_change: an edge at 15 and one at 10; 12 and 30 fire nothing
        for value, firings in ((50.0, 0), (15.0, 1), (12.0, 1), (30.0, 1), (10.0, 2)):
            probe.battery.publish(Float32(data=value))
            if firings:
                probe.wait_fired("low_battery", 2 * firings)
        wait_for(lambda: len(e2e_recipe.alarms(str(recipe_env))) >= 2, WAIT, what="two alarms")
        wait_for(lambda: len(probe.cmd_vel.snapshot()) >= 2, WAIT, what="two robot stops on /e2e/cmd_vel")
        assert [a["level"] for a in e2e_recipe.alarms(str(recipe_env))] == [15.0, 10.0]
        assert {a["pid"] for a in e2e_recipe.alarms(str(recipe_env))} == {monitor_pid}
        values = [json.loads(t.values_json) for t in probe.fired("low_battery", "e2e_recipe:alarm")]
        assert values == [{"/e2e/battery.data": 15.0}, {"/e2e/battery.data": 10.0}], values
        assert all(t.success for t in probe.fired("low_battery")), probe.fired("low_battery")

        # AND across two topics (battery 10 < 20 and obstacle < 1)
        probe.obstacle.publish(Float32(data=0.5))
        probe.wait_fired("both", 1)
        assert [v[1] for v in _recorded(probe, launcher, "both")] == [0.5]
        # stale data is unknown: once the obstacle's 0.5 is older than its data_timeout, battery 11 does not
        # make `both` true (the same message's low_battery edge from 30 is the sentinel that it was evaluated)
        probe.battery.publish(Float32(data=30.0))
        published = time.monotonic()
        wait_for(lambda: time.monotonic() - published > (e2e_recipe.obstacle_topic.data_timeout or 0.0) + 0.2, WAIT,
                 what="the obstacle data to go stale")
        probe.battery.publish(Float32(data=11.0))
        probe.wait_fired("low_battery", 6)
        assert len(probe.fired("both")) == 1
        probe.obstacle.publish(Float32(data=0.25))  # fresh again: fires now
        probe.wait_fired("both", 2)
        assert [v[1] for v in _recorded(probe, launcher, "both")] == [0.5, 0.25]

        # OR: either side alone
        probe.battery.publish(Float32(data=99.0))
        probe.wait_fired("either", 1)
        probe.battery.publish(Float32(data=50.0))
        probe.obstacle.publish(Float32(data=10.0))
        probe.wait_fired("either", 2)

        # handle_once: three matching messages, one firing
        for _ in range(3):
            probe.trigger.publish(Int32(data=7))
        probe.trigger.publish(Int32(data=1))  # a sentinel after them on the same topic
        probe.wait_fired("raising", 4)
        assert len(probe.fired("once")) == 1
        assert [v[0] for v in _recorded(probe, launcher, "once")] == ["once"]

        # the lifecycle stop: INACTIVE, while the robot command (navigator.stop) also ran
        stops_before = len(probe.cmd_vel.snapshot())
        probe.battery.publish(Float32(data=0.5))  # low_battery edge (from 50) and empty edge
        trace = probe.wait_fired("empty", 1)[0]
        assert trace.success and trace.action_name == "stop", trace
        assert probe.state("navigator") == "inactive"
        assert probe.state("battery") == "active"
        wait_for(lambda: len(probe.cmd_vel.snapshot()) > stops_before, WAIT, what="the robot stop")
        if multiprocessing:
            assert probe.call("navigator", "stops") == 4
        assert [a["level"] for a in e2e_recipe.alarms(str(recipe_env))] == [15.0, 10.0, 11.0, 0.5]
        assert len(probe.fired("hanging")) == 0  # still hanging, and it blocked nothing
    finally:
        launcher.stop()

def _ping_values(probe: Probe) -> list[float]:
    return [json.loads(t.values_json)["/e2e/ping.data"] for t in probe.fired("ping") if t.success]


def _reach(probe: Probe, start: float, what: str, unconfirmed: set[float] | None = None) -> float:
    """Publish pings start, start+1, ... (one a second at most) until one is traced; return the next value.

    The pings before that one are added to `unconfirmed`: a new Monitor may run one while the probe has not
    matched its trace publisher yet (discovery is pairwise), so its trace can be missed, not its action."""
    value = start
    deadline = time.monotonic() + WAIT
    while True:
        probe.ping.publish(Float32(data=value))
        value += 1.0
        try:
            wait_for(lambda v=value - 1.0: v in _ping_values(probe), 1.0, what=what)  # type: ignore[misc]
            return value
        except TimeoutError:
            if unconfirmed is not None:
                unconfirmed.add(value - 1.0)
            if time.monotonic() >= deadline:
                raise


def _pings(probe: Probe, values: list[float]) -> None:
    for value in values:
        probe.ping.publish(Float32(data=value))
        wait_for(lambda v=value: v in _ping_values(probe), WAIT, what=f"ping {value}")  # type: ignore[misc]


def _assert_once_each(probe: Probe, recorded: list[list[Any]], unconfirmed: set[float]) -> None:
    """No ping fired twice nor ran twice; each that ran was traced (or is one `_reach` could not confirm)."""
    traced = _ping_values(probe)
    assert len(traced) == len(set(traced)), f"a ping fired twice: {sorted(traced)}"
    values = [v[1] for v in recorded if v[0] == "ping"]
    assert len(values) == len(set(values)), f"a ping ran twice in the navigator: {sorted(values)}"
    assert set(values) <= set(traced) | unconfirmed, f"ran, never traced: {sorted(set(values) - set(traced))}"


RESPAWNS = 10  # kill -9s in a row, alternately of the navigator and of the Monitor


def test_ten_kill_9s_in_a_row_respawn_and_each_action_still_fires_once_per_firing(recipe_env: Path,
                                                                                   probe: Probe) -> None:
    """Multi-process: kill -9 of the navigator, then of the Monitor, ten times in all, within one stable
    period (so "in a row"): each is respawned (the navigator ACTIVE again), pings reach the new process, and
    every ping fires once and runs once; then the recipe's own event still runs each action once."""
    launcher, _ = e2e_recipe.build(multiprocessing=True, activation_timeout=WAIT)
    launcher.on_process_fail(max_retries=RESPAWNS, backoff=FAST, stable_after=600.0)
    try:
        launcher.start()
        probe.wait_subscribed()
        _pings(probe, [1.0, 2.0, 3.0])
        unconfirmed: set[float] = set()
        for i in range(RESPAWNS):
            name = ("navigator", "monitor")[i % 2]
            old = launcher.process(name)
            assert old is not None
            old.send_signal(signal.SIGKILL)
            wait_for(lambda n=name, o=old.pid: (p := launcher.process(n)) is not None and p.pid != o,  # type: ignore[misc]
                     WAIT, what=f"respawn {i + 1}: the {name} respawned")
            new = launcher.process(name)
            assert new is not None and not group_alive(old.pid)
            if name == "navigator":
                wait_for(lambda: probe.state("navigator") == "active", WAIT, what=f"respawn {i + 1}: ACTIVE")
                assert probe.call("navigator", "pid") == new.pid
            after = _reach(probe, 100.0 * (i + 1), f"respawn {i + 1}: a ping through the new {name}", unconfirmed)
            _pings(probe, [after + k for k in range(3)])
            recorded = probe.call("navigator", "recorded")
            assert all(v[1] >= 100.0 * (i + 1 - i % 2) for v in recorded if v[0] == "ping"), recorded
            _assert_once_each(probe, recorded, unconfirmed)
        assert launcher.respawn_state("navigator").crashes == RESPAWNS // 2
        assert launcher.respawn_state("monitor").crashes == RESPAWNS // 2
        probe.battery.publish(Float32(data=10.0))  # the recipe's own event after both respawns: once each
        wait_for(lambda: len(e2e_recipe.alarms(str(recipe_env))) >= 1, WAIT, what="the alarm")
        probe.wait_fired("low_battery", 2)
        probe.battery.publish(Float32(data=50.0))
        probe.battery.publish(Float32(data=9.0))
        probe.wait_fired("low_battery", 4)
        assert [a["level"] for a in e2e_recipe.alarms(str(recipe_env))] == [10.0, 9.0]
        assert probe.call("navigator", "stops") == 2
    finally:
        launcher.stop()


HUNG_CONFIG = BaseComponentConfig(step_timeout=0.3, heartbeat_timeout=1.0)
HUNG_POLICY = RestartPolicy(start_grace=10.0, failure_timeout=0.5, lifecycle_deadline=2.0, respawn_deadline=15.0,
                            max_retries=3, backoff=Backoff(initial=0.2, factor=1.0, max_delay=0.2),
                            stable_after=5.0)


def _diagnostic(diagnostics: Recorder, name: str) -> dict[str, str]:
    for array in reversed(diagnostics.snapshot()):
        for status in array.status:
            if status.name == name:
                return {kv.key: kv.value for kv in status.values} | {"message": status.message}
    return {}


@pytest.mark.parametrize("multiprocessing", [True, False], ids=["multiprocess", "threaded"])
def test_process_level_actions_reach_the_launcher(multiprocessing: bool, recipe_env: Path, probe: Probe,
                                                  caplog: pytest.LogCaptureFixture) -> None:
    """`actions.respawn`: multi-process, a new navigator process, ACTIVE and reached, and a second request
    refused past on_process_fail(max_retries=1); threaded, a lifecycle restart of the same instance, and
    requests arriving while it runs are not queued. `actions.shutdown_all`: `launcher.wait()` returns with
    its reason."""
    caplog.set_level(logging.INFO, logger="ros_sugar_monitor.launcher")
    launcher, _ = e2e_recipe.build(multiprocessing=multiprocessing, activation_timeout=WAIT)
    launcher.on_process_fail(max_retries=1, stable_after=600.0)
    try:
        launcher.start()
        probe.wait_subscribed()
        first_pid = probe.call("navigator", "pid")
        assert probe.call("navigator", "activated") == 1
        probe.trigger.publish(Int32(data=5))
        assert probe.wait_fired("respawn_asked", 1)[0].success
        if multiprocessing:
            wait_for(lambda: (p := launcher.process("navigator")) is not None and p.pid != first_pid, WAIT,
                     what="the navigator respawned")
            wait_for(lambda: probe.state("navigator") == "active", WAIT, what="the new navigator ACTIVE")
            second_pid = probe.call("navigator", "pid")
            assert second_pid != first_pid and not group_alive(first_pid)
            probe.trigger.publish(Int32(data=5))  # one respawn in a row is all max_retries=1 allows
            wait_for(lambda: any("refused, 1 respawn(s) in a row" in r.getMessage() for r in caplog.records), WAIT,
                     what="the second respawn refused")
            assert launcher.process("navigator").pid == second_pid
        else:
            # the event's restart ends first: a flood while it runs would be refused whole
            run = launcher.run
            assert isinstance(run, ThreadedRun)
            wait_for(lambda: probe.call("navigator", "activated") == 2 and "navigator" not in run.restarting,
                     WAIT, what="the event's lifecycle restart done")
            assert probe.call("navigator", "slow_transitions") is True
            for _ in range(20):  # a flood, faster than a (0.3 s) restart: one restart runs, the rest are not queued
                run.respawn_requested("navigator")
            wait_for(lambda: probe.call("navigator", "activated") >= 3, WAIT, what="two lifecycle restarts")
            assert probe.call("navigator", "pid") == first_pid == os.getpid()
        assert probe.call("navigator", "activated") == (1 if multiprocessing else 3)
        _reach(probe, 1.0, "a ping through the navigator after the respawn")
        assert not launcher.wait(0.0) and launcher.shutdown_reason is None
        probe.trigger.publish(Int32(data=9))
        assert launcher.wait(WAIT), "shutdown_all did not reach the launcher"
        assert launcher.shutdown_reason == "shutdown_all: 'trigger 9'"
        assert probe.wait_fired("finish", 1)[0].success
    finally:
        launcher.stop()


@pytest.mark.parametrize("multiprocessing", [True, False], ids=["multiprocess", "threaded"])
def test_a_hung_step_is_detected_and_restarted(multiprocessing: bool, recipe_env: Path, probe: Probe) -> None:
    """The navigator's step blocks: the Monitor sees it FAILED (step over step_timeout) and restarts it: a
    lifecycle restart (which cannot unstick the step), then, multi-process, a respawn: events reach it again."""
    diagnostics = Recorder(probe.node, DiagnosticArray, "/diagnostics")
    launcher, _ = e2e_recipe.build(multiprocessing=multiprocessing, config=HUNG_CONFIG, activation_timeout=WAIT,
                                   health_policy=HUNG_POLICY)
    try:
        launcher.start()
        probe.wait_subscribed()
        wait_for(lambda: _diagnostic(diagnostics, "sugar/navigator").get("message", "").startswith("ALIVE"), WAIT,
                 what="the navigator ALIVE in /diagnostics")
        first = launcher.process("navigator")
        assert probe.call("navigator", "hang_next_step") is True
        wait_for(lambda: int(_diagnostic(diagnostics, "sugar/navigator").get("restarts", "0")) >= 1, WAIT,
                 what="a restart of the navigator in /diagnostics")
        if multiprocessing:
            assert first is not None
            wait_for(lambda: (p := launcher.process("navigator")) is not None and p.pid != first.pid, WAIT,
                     what="the hung navigator respawned")
            wait_for(lambda: probe.state("navigator") == "active", WAIT, what="the new navigator ACTIVE")
            _reach(probe, 1.0, "a ping through the respawned navigator")
            wait_for(lambda: _diagnostic(diagnostics, "sugar/navigator").get("message", "").startswith("ALIVE"),
                     WAIT, what="the respawned navigator ALIVE")
        else:
            assert probe.state("navigator") == "active"
            _reach(probe, 1.0, "a ping through the restarted navigator")
    finally:
        launcher.stop()


def test_sigint_to_a_bringup_process_exits_0_and_leaves_no_process(recipe_env: Path, probe: Probe,
                                                                   processes: ProcessSupervisor) -> None:
    """`python e2e_recipe.py` (its classes and `alarm` loaded by path): the recipe runs; SIGINT -> exit 0, no
    process left in any child's process group."""
    proc = processes.start([sys.executable, str(_HERE / "e2e_recipe.py")], name="recipe")
    wait_for(lambda: "component(s) up" in proc.output() or proc.poll() is not None, WAIT, what="the recipe up")
    assert proc.poll() is None, proc.output()
    probe.wait_subscribed()
    assert probe.state("navigator") == "active"
    probe.battery.publish(Float32(data=10.0))
    probe.wait_fired("low_battery", 2)
    assert all(t.success for t in probe.fired("low_battery")), probe.fired("low_battery")
    assert [a["level"] for a in e2e_recipe.alarms(str(recipe_env))] == [10.0]
    interrupt_and_expect_a_clean_exit(proc, children=3)



def test_kill_9_of_the_launcher_leaves_no_process(recipe_env: Path, probe: Probe,
                                                  processes: ProcessSupervisor) -> None:
    """kill -9 of a running recipe (`python e2e_recipe.py`): its three children notice their parent is gone
    and exit; nothing is left in any child's process group."""
    proc = processes.start([sys.executable, str(_HERE / "e2e_recipe.py")], name="recipe")
    wait_for(lambda: "component(s) up" in proc.output() or proc.poll() is not None, WAIT, what="the recipe up")
    assert proc.poll() is None, proc.output()
    kids = child_pids(proc.pid)
    assert len(kids) == 3, proc.output()
    proc.send_signal(signal.SIGKILL)
    wait_for(lambda: not any(group_alive(pid) for pid in kids), WAIT, what="every child gone")


_BESIDE_RECIPE = '''
from ros_sugar.core import Action, Event
from ros_sugar.core.base_component import BaseComponent
from ros_sugar_monitor import Launcher

from beside_actions import record  # a module next to this script, not installed anywhere


def recipe():
    worker = BaseComponent("beside_worker")
    launcher = Launcher()
    launcher.add_pkg(components=[worker], multiprocessing=True,
                     events_actions={Event(worker.status_topic, handle_once=True, name="up"): Action(record)})
    return launcher


if __name__ == "__main__":
    recipe().bringup()
'''
_BESIDE_ACTIONS = '''
import os


def record() -> bool:
    with open(os.environ["BESIDE_MARKER"], "a") as out:
        out.write(f"{os.getpid()}\\n")
    return True
'''


def test_a_module_beside_the_recipe_script_is_imported_by_its_processes(tmp_path: Path, processes: ProcessSupervisor,
                                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """`python recipe.py` (multi-process) whose action is a function of `beside_actions.py` next to it, with no
    PYTHONPATH for it: the Monitor process imports it as the launcher did (its sys.path passed on, as Python's
    multiprocessing does) and runs it; before, every firing failed with "No module named 'beside_actions'"."""
    (tmp_path / "recipe.py").write_text(_BESIDE_RECIPE)
    (tmp_path / "beside_actions.py").write_text(_BESIDE_ACTIONS)
    marker = tmp_path / "marker"
    monkeypatch.setenv("BESIDE_MARKER", str(marker))
    proc = processes.start([sys.executable, str(tmp_path / "recipe.py")], name="beside")
    wait_for(lambda: marker.exists() or proc.poll() is not None, WAIT, what="the action to run")
    assert proc.poll() is None, proc.output()
    (pid,) = marker.read_text().split()
    assert int(pid) not in (proc.pid, os.getpid())  # it ran in the Monitor's process
    assert "No module named" not in proc.output(), proc.output()
    interrupt_and_expect_a_clean_exit(proc, children=2)
