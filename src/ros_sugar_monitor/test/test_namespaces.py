"""Namespaced recipes end to end (issue 16): `Launcher(namespace=...)` acts on its own components in both modes,
recipes in two namespaces share a domain without touching each other, and two recipes with the same names in
one namespace are warned about and ignore each other's statuses and requests. Real processes, real DDS; every
effect observed from outside, by probe nodes in the recipes' namespaces."""

from __future__ import annotations

import io
import logging
import os
import re
import signal
from collections.abc import Iterator
from pathlib import Path

import ns_recipe
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from e2e_probe import WAIT, GraphProbe
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import Int32

from ros_sugar import actions
from ros_sugar.core import ActionContext
from ros_sugar.testing import Recorder, Spinning, wait_for
from ros_sugar_monitor import Launcher, Monitor
from ros_sugar_monitor.cli import _parser
from ros_sugar_monitor.cli.live import EventsView, StatusView
from ros_sugar_monitor.recipe_params import InvalidRecipe
from ros_sugar_monitor.run_threaded import ThreadedRun
from ros_sugar_msgs.msg import EventTrace, RecoveryEpisode

_HERE = Path(__file__).resolve().parent


@pytest.fixture
def notes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, importable_here: None) -> Path:
    """This directory on the children's PYTHONPATH (ns_recipe), and the file `note` writes."""
    path = tmp_path / "notes.jsonl"
    monkeypatch.setenv(ns_recipe.NOTES_ENV, str(path))
    return path


class NsProbe(GraphProbe):
    """A probe node in namespace `ns`: its relative names (trigger, sugar/events, worker/...) are the recipe's."""

    def __init__(self, context: Context, ns: str) -> None:
        super().__init__(Node("ns_probe", namespace=f"/{ns}", context=context), events_topic="sugar/events")
        self.trigger = self.publisher(Int32, "trigger")
        self.recoveries = Recorder(self.node, RecoveryEpisode, "sugar/recoveries", depth=1000)

    def fire(self, value: int, event: str, count: int = 1) -> EventTrace:
        self.trigger.publish(Int32(data=value))
        trace = self.wait_fired(event, count)[-1]
        assert trace.success, f"{event}: {trace.outcome}"
        return trace


@pytest.fixture
def probes(ros_context: Context) -> Iterator[tuple[NsProbe, NsProbe]]:
    a, b = NsProbe(ros_context, "robot1"), NsProbe(ros_context, "robot2")
    with Spinning(ros_context, a.node, b.node):
        yield a, b
    a.node.destroy_node()
    b.node.destroy_node()


def _diagnostic(diagnostics: Recorder, name: str) -> dict[str, str]:
    for array in reversed(diagnostics.snapshot()):
        for status in array.status:
            if status.name == name:
                return {kv.key: kv.value for kv in status.values} | {"message": status.message}
    return {}


def _alive(diagnostics: Recorder, name: str) -> bool:
    return _diagnostic(diagnostics, name).get("message", "").startswith("ALIVE")


def _new_pid(probe: NsProbe, launcher: Launcher, old: int) -> int:
    """Multi-process: wait for a worker process other than `old`, ACTIVE and answering; its pid."""
    wait_for(lambda: (p := launcher.process("worker")) is not None and p.pid != old, WAIT, what="a new worker process")
    wait_for(lambda: probe.state("worker") == "active", WAIT, what="the new worker ACTIVE")
    pid = probe.call("worker", "pid")
    assert pid != old
    return int(pid)


@pytest.mark.parametrize("multiprocessing", [True, False], ids=["multiprocess", "threaded"])
def test_a_namespaced_recipe_runs_every_action_kind_and_its_health_policy_beside_another(
        multiprocessing: bool, notes: Path, probes: tuple[NsProbe, NsProbe], ros_context: Context) -> None:
    """robot1 (the mode under test) and robot2 (threaded), the same recipe, the same names, one domain, at once.
    robot1: a component method, a plain function, stop/start/restart, respawn, the health policy's restart (and,
    multi-process, its respawn) of a hung worker, shutdown_all: each traced on /robot1/sugar/events and seen on
    the worker; /diagnostics names sugar/robot1/worker; `sugar status/events --namespace robot1` show robot1
    only. robot2 meanwhile: never called, restarted nor shut down, its worker ALIVE all along."""
    pa, pb = probes
    diagnostics = Recorder(pa.node, DiagnosticArray, "/diagnostics", depth=1000)
    root_traces = Recorder(pa.node, EventTrace, "/sugar/events")
    status_out, events_out = io.StringIO(), io.StringIO()
    status_view = StatusView(ros_context, out=status_out, interval=0.5, namespace="robot1")
    events_view = EventsView(ros_context, out=events_out, namespace="robot1")
    a, _ = ns_recipe.build("robot1", multiprocessing=multiprocessing, activation_timeout=WAIT)
    b, worker_b = ns_recipe.build("robot2", multiprocessing=False, activation_timeout=WAIT)
    try:
        with Spinning(ros_context, status_view, events_view):
            a.start()
            b.start()
            pa.wait_subscribed()
            pb.wait_subscribed()
            wait_for(lambda: _alive(diagnostics, "sugar/robot1/worker") and _alive(diagnostics, "sugar/robot2/worker"),
                     WAIT, what="both workers ALIVE in /diagnostics, by their namespaced names")
            assert _diagnostic(diagnostics, "sugar/robot1/monitor") and _diagnostic(diagnostics, "sugar/robot2/monitor")
            first = pa.call("worker", "pid")
            assert (first != os.getpid()) == multiprocessing

            pa.fire(1, "method")  # a component method: robot1's worker only
            assert pa.call("worker", "recorded") == ["method"]
            # the live views of robot1 see robot1 only
            wait_for(lambda: re.search(r"^worker +active +HEALTHY +ALIVE", status_out.getvalue(), re.M), WAIT,
                     what="robot1's worker in sugar status --namespace robot1")
            wait_for(lambda: "-> worker.record ok" in events_out.getvalue(), WAIT, what="a trace in sugar events")
            assert "robot2" not in status_out.getvalue()
            assert "/robot1/sugar/events" in events_out.getvalue().splitlines()[0]
            pa.fire(2, "function")  # a plain function, in robot1's Monitor
            assert [n["value"] for n in ns_recipe.notes(str(notes))] == [2]
            pa.fire(3, "stop")
            assert pa.state("worker") == "inactive"
            pa.fire(4, "start")
            assert pa.state("worker") == "active"
            pa.fire(5, "restart")
            assert pa.call("worker", "activated") == 3  # start, the start action, the restart
            pa.fire(6, "respawn")
            if multiprocessing:
                first = _new_pid(pa, a, first)
            else:
                wait_for(lambda: pa.call("worker", "activated") == 4, WAIT, what="a lifecycle restart (threaded)")

            # the health policy: a hung step, FAILED, restarted by robot1's Monitor (multi-process: respawned too)
            assert pa.call("worker", "hang_next_step") is True
            wait_for(lambda: any(r.source == "monitor" and r.component == "worker" and r.attempts
                                 and r.attempts[0].action == "lifecycle restart"
                                 and r.attempts[0].outcome != "failed" for r in pa.recoveries.snapshot()), WAIT,
                     what="the Monitor's lifecycle restart, through robot1's services")
            if multiprocessing:
                wait_for(lambda: any(r.source == "monitor" and any(t.action == "respawn" for t in r.attempts)
                                     for r in pa.recoveries.snapshot()), WAIT, what="the Monitor's respawn")
                first = _new_pid(pa, a, first)
            # (threaded, a lifecycle restart cannot unstick the hung step: FAILED still, but restarted and reached)
            wait_for(lambda: int(_diagnostic(diagnostics, "sugar/robot1/worker").get("restarts", "0")) >= 1
                     and (_alive(diagnostics, "sugar/robot1/worker") or not multiprocessing), WAIT,
                     what="robot1's worker restarted (multi-process: ALIVE again)")
            pa.fire(1, "method", 2)  # reached again after the recoveries
            assert "method" in pa.call("worker", "recorded")

            pa.trigger.publish(Int32(data=9))
            assert a.wait(WAIT) and a.shutdown_reason == "shutdown_all: 'robot1 is done'"
            # robot2 was left alone: never called, restarted, shut down; its worker ALIVE without a restart
            assert not b.wait(0.5) and b.shutdown_reason is None
            assert worker_b.tags == [] and worker_b.activations == 1
            assert _diagnostic(diagnostics, "sugar/robot2/worker").get("restarts") == "0"
            monitor_pid = p.pid if (p := a.process("monitor")) is not None else os.getpid()  # threaded: here
            assert pb.traces.snapshot() == [] and ns_recipe.notes(str(notes)) == [{"value": 2, "pid": monitor_pid}]
            assert root_traces.snapshot() == []  # nothing on the root namespace's /sugar/events
            pb.fire(9, "finish")
            assert b.wait(WAIT) and b.shutdown_reason == "shutdown_all: 'robot2 is done'"
    finally:
        a.stop()
        b.stop()
        status_view.destroy_node()
        events_view.destroy_node()


def test_two_recipes_with_the_same_names_in_one_namespace_ignore_each_other_and_say_so(
        notes: Path, probes: tuple[NsProbe, NsProbe], caplog: pytest.LogCaptureFixture,
        capfd: pytest.CaptureFixture[str]) -> None:
    """robot1 twice: `first` multi-process, `second` threaded, same names. Each Monitor ignores the other
    recipe's heartbeats and sugar/started announcements, each Launcher the other's requests, and each says so
    once, loudly (ERROR). `first`'s frozen worker (SIGSTOP) is judged silent and respawned although
    `second`'s worker heartbeats on the same topic, and the other way round (second's worker silenced);
    `second`'s shutdown_all ends `second` only."""
    caplog.set_level(logging.INFO, logger="ros_sugar_monitor.launcher")
    probe, _ = probes
    first, _ = ns_recipe.build("robot1", multiprocessing=True, activation_timeout=WAIT)
    second, worker_2 = ns_recipe.build("robot1", multiprocessing=False, activation_timeout=WAIT)
    stranger = "which is not of this recipe: another recipe with the same names runs in namespace '/robot1'"
    try:
        first.start()
        second.start()
        probe.wait_subscribed()
        monitor = first.process("monitor")
        assert monitor is not None
        worker = first.process("worker")
        assert worker is not None
        os.kill(worker.pid, signal.SIGSTOP)  # silent; second's worker heartbeats on /robot1/worker/status
        wait_for(lambda: (p := first.process("worker")) is not None and p.pid != worker.pid, WAIT,
                 what="first's frozen worker respawned")
        new = first.process("worker")
        assert new is not None and not first.wait(0.0)
        wait_for(lambda: f"component 'worker' active (pid {new.pid})" in caplog.text, WAIT,
                 what="first's new worker ACTIVE")
        wait_for(lambda: stranger in monitor.output(), WAIT, what="first's Monitor: second's worker is not its own")
        # second's worker falls silent (threaded: its heartbeat timer stopped) while first's heartbeats on the
        # same topic: second's Monitor counts its own instance only, and restarts it
        activations = worker_2.activations
        worker_2._heartbeat.cancel()
        wait_for(lambda: worker_2.activations > activations, WAIT, what="second's silent worker restarted")
        err: list[str] = []  # second's Monitor logs here (rclpy, this process's stderr)

        def said() -> bool:
            err.append(capfd.readouterr().err)
            return stranger in "".join(err)

        wait_for(said, WAIT, what="second's Monitor: first's worker is not its own")
        # requests of second's nodes (run here, not by the trigger: both Monitors read /robot1/trigger) are
        # tagged with second's recipe id: first's Launcher ignores them, and says so. A respawn by second's
        # Monitor: first's worker is not replaced
        assert isinstance(second.run, ThreadedRun) and isinstance(second.run.monitor_node, Monitor)
        assert actions.respawn(component="worker").execute(second.run.monitor_node.action_context) is True
        wait_for(lambda: f"a respawn request ('worker') of recipe {second.recipe_id}" in caplog.text, WAIT,
                 what="first's Launcher: second's respawn request ignored")
        assert first.process("worker") is new
        # a shutdown_all by second's worker (a component's node, threaded: known by its Context)
        assert actions.shutdown_all(reason="robot1 is done").execute(ActionContext(node=worker_2)) is True
        assert second.wait(WAIT) and second.shutdown_reason == "shutdown_all: 'robot1 is done'"
        assert not first.wait(1.0) and first.shutdown_reason is None  # absence: a bounded look once second's came
        wait_for(lambda: any("a shutdown request ('robot1 is done') of recipe" in r.getMessage()
                             and r.levelno == logging.ERROR for r in caplog.records), WAIT,
                 what="first's Launcher: second's request ignored, and said so")
        # first's Monitor asked its Launcher for the respawn: second's Launcher heard it too, and ignored it
        assert any("a respawn request ('worker') of recipe " + first.recipe_id in r.getMessage()
                   and r.levelno == logging.ERROR for r in caplog.records), "second's Launcher did not say"
        assert any("of monitor instance" in r.getMessage() and r.levelno == logging.ERROR
                   for r in caplog.records), "first's Launcher did not see second's Monitor"
        # (what an id cannot separate: first's lifecycle restart of its frozen worker, a service call to
        # /robot1/worker/change_state, reached second's worker too; the warning says so)
    finally:
        first.stop()
        second.stop()


def test_the_namespace_options_and_a_bad_namespace() -> None:
    """`sugar status` and `sugar events` take --namespace; a Launcher's namespace that ROS refuses is refused,
    naming the field, before anything starts."""
    assert _parser().parse_args(["status", "--namespace", "/robot1/"]).namespace == "robot1"
    assert _parser().parse_args(["events", "--namespace", "fleet/robot2"]).namespace == "fleet/robot2"
    assert _parser().parse_args(["events"]).namespace == ""
    with pytest.raises(SystemExit):
        _parser().parse_args(["status", "--namespace", "1robot"])
    for bad in ("1robot", "ro bot", "{node}", "a//b"):
        with pytest.raises(InvalidRecipe, match=r"Launcher: namespace .* is not a ROS namespace"):
            Launcher(namespace=bad)
