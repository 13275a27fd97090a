"""Races and starvation found by attacking a running component: flapping health, a stop racing the
fallback tick, restarts of a hung step, callers on the ROS graph hogging workers, destroy mid-transition."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest
from _components import FAST, Caller, heartbeats_pass, running
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.context import Context
from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from rclpy.node import Node

from ros_sugar.core import Action, BaseComponentConfig, ComponentFallbacks, Fallback, StatusLevel
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.testing import Spinning, call_service, wait_for
from ros_sugar.utils import component_action
from ros_sugar_msgs.srv import ExecuteMethod

_FOREVER = threading.Event()  # set only to release the threads a test left hanging


@pytest.fixture(autouse=True)
def _release_hung_threads() -> Iterator[None]:
    """After each test, its hung steps and actions return, so that no thread outlives it for long."""
    yield
    _FOREVER.set()
    _FOREVER.clear()


class Flapping(BaseComponent):
    """Health flaps every step; its fallback takes a while. Counts how many fallbacks run at once."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.flip = False
        self.running_now = self.most_at_once = self.recoveries = 0
        self.lock = threading.Lock()

    def _execution_step(self) -> None:
        self.flip = not self.flip
        if self.flip:
            self.health_status.set_fail_component(msg="encoder glitch")
        else:
            self.health_status.set_healthy()

    @component_action
    def slow_recover(self) -> bool:
        with self.lock:
            self.running_now += 1
            self.most_at_once = max(self.most_at_once, self.running_now)
        time.sleep(0.2)  # the work of the fallback
        with self.lock:
            self.running_now -= 1
            self.recoveries += 1
        return True


def test_flapping_health_never_runs_two_fallbacks_at_once(ros_context: Context) -> None:
    """A HEALTHY report while a fallback runs does not let the next failure start a second one."""
    comp = Flapping("flapping", config=FAST)
    comp.fallbacks = ComponentFallbacks(on_component_fail=Fallback(Action(comp.slow_recover)))
    with running(ros_context, comp):
        assert comp.start()
        wait_for(lambda: comp.recoveries >= 4, 10.0, what="four fallback runs")
        assert comp.stop()
    assert comp.most_at_once == 1


class Broken(BaseComponent):
    def _execution_step(self) -> None:
        self.health_status.set_fail_component(msg="motor driver lost")


def test_a_stop_racing_the_fallback_tick_is_not_undone(ros_context: Context) -> None:
    """A stop() landing after the tick decided to run a fallback restart, but before the restart began:
    the restart is refused (its recovery was cancelled) and the component stays INACTIVE."""
    comp = Broken("racy", config=FAST)
    comp.fallbacks = ComponentFallbacks(on_component_fail=Fallback(Action(comp.restart)))
    in_due, go_on = threading.Event(), threading.Event()
    with running(ros_context, comp) as status:
        real_due = comp._chain.due

        def gated_due(level: Any, now: float, **kwargs: Any) -> Any:
            action = real_due(level, now, **kwargs)
            if action is not None and not in_due.is_set():
                in_due.set()
                go_on.wait(5.0)  # the tick has decided; the operator acts now
            return action

        comp._chain.due = gated_due  # type: ignore[method-assign]
        assert comp.start()
        assert in_due.wait(5.0)
        stopper = threading.Thread(target=comp.stop)
        stopper.start()
        # stop() waits for the chain lock the tick holds; let it in as soon as it asks
        go_on.set()
        stopper.join(5.0)
        heartbeats_pass(status, 10)
        assert comp.lifecycle_state == "inactive"


class AlwaysHangs(BaseComponent):
    def _execution_step(self) -> None:
        _FOREVER.wait()


def test_restarting_a_hung_step_leaks_no_thread_and_keeps_the_report(ros_context: Context) -> None:
    """20 restarts of a component whose step hangs: still one step thread, still reported hung."""
    config = BaseComponentConfig(loop_rate=50, status_rate=20, heartbeat_timeout=0.5, step_timeout=0.2)
    comp = AlwaysHangs("hangs", config=config)
    with running(ros_context, comp):
        assert comp.start()
        wait_for(lambda: "step hung" in comp.health_status.snapshot.msg, 10.0, what="the hung step reported")
        for _ in range(20):
            assert comp.restart()
        assert [t.name for t in threading.enumerate()].count("hangs-step") == 1
        assert "step hung" in comp.health_status.snapshot.msg


class Exits(BaseComponent):
    steps = 0

    def _execution_step(self) -> None:
        self.steps += 1
        if self.steps == 3:
            raise SystemExit("sys.exit() called from library code inside the step")


def test_a_step_raising_systemexit_is_a_failure_and_the_loop_goes_on(ros_context: Context) -> None:
    """SystemExit in a step is a component-level failure, not a silently dead loop."""
    comp = Exits("exits", config=FAST)
    with running(ros_context, comp):
        assert comp.start()
        wait_for(lambda: comp.steps >= 6, 10.0, what="steps after the SystemExit")
        assert comp.health_status.level is StatusLevel.FAILURE_COMPONENT_LEVEL
        assert "SystemExit" in comp.health_status.snapshot.msg


class Victim(BaseComponent):
    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.fixes = 0

    @component_action
    def wait_forever(self) -> bool:
        _FOREVER.wait()
        return True

    @component_action
    def fix(self) -> bool:
        self.fixes += 1
        return True


def test_remote_calls_that_hang_do_not_disable_the_fallbacks(ros_context: Context) -> None:
    """Ten hanging execute_method calls (the calls' pool refuses more) leave the recovery untouched."""
    config = BaseComponentConfig(loop_rate=50, status_rate=20, heartbeat_timeout=0.5, action_timeout=0.2)
    comp = Victim("victim", config=config)
    comp.fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback(Action(comp.fix)))
    with running(ros_context, comp):
        probe = Node("attacker", context=ros_context)
        call = Caller(probe, "victim")
        with Spinning(ros_context, probe):
            assert comp.start()
            answers = [call("wait_forever") for _ in range(10)]
            assert not any(a.success for a in answers)
            assert "hung" in answers[-1].error_msg  # refused once the calls' pool is full of hung threads
            comp.health_status.set_fail_algorithm(algorithm_names=["planner"])
            wait_for(lambda: comp.fixes >= 1 and comp.health_status.is_healthy, 10.0, what="the fallback to recover")
        probe.destroy_node()


def test_a_flood_of_slow_remote_calls_does_not_spend_the_fallbacks_retries(ros_context: Context) -> None:
    """Forty slow calls fill the calls' queue; the fallback still runs on its own pool and recovers."""
    config = BaseComponentConfig(loop_rate=50, status_rate=20, heartbeat_timeout=0.5, action_timeout=3.0)
    comp = Victim("flooded", config=config)
    comp.fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback(Action(comp.fix), max_retries=2))
    with running(ros_context, comp):
        probe = Node("flooder", context=ros_context)
        with Spinning(ros_context, probe):
            client = probe.create_client(ExecuteMethod, "/flooded/execute_method")
            assert client.wait_for_service(timeout_sec=10.0)
            assert comp.start()
            for _ in range(40):
                client.call_async(ExecuteMethod.Request(name="wait_forever"))
            wait_for(lambda: comp._call_runner.queued >= 5, 10.0, what="slow calls to queue up")
            comp.health_status.set_fail_algorithm(algorithm_names=["planner"])
            wait_for(lambda: comp.fixes == 1 and comp.health_status.is_healthy, 10.0, what="the fallback to recover")
        probe.destroy_node()


class SlowActivate(BaseComponent):
    entered = threading.Event()
    release = threading.Event()

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.entered.set()
        self.release.wait(10.0)
        return super().on_activate(state)


def test_destroy_during_a_transition_waits_for_it_and_leaves_no_step_running(ros_context: Context) -> None:
    """destroy_node() while start() is inside on_activate: the transition finishes first, then the node
    goes, and no step loop runs on the destroyed node; a start() afterwards is refused."""
    comp = SlowActivate("dying", config=FAST)
    comp.init_node(context=ros_context)
    result: list[bool] = []
    starter = threading.Thread(target=lambda: result.append(comp.start()))
    starter.start()
    assert comp.entered.wait(5.0)
    destroyer = threading.Thread(target=comp.destroy_node)
    destroyer.start()
    comp.release.set()
    starter.join(10.0)
    destroyer.join(10.0)
    assert result == [True] and not comp._loop.running
    assert comp.start() is False and comp.last_transition_error == "the node is destroyed"


@pytest.mark.parametrize("name", ["__init__", "destroy_node", "drive_lifecycle", "_execution_step", "init_node",
                                  "_transition", "__class__", "trigger_shutdown", "", "a" * 10000])
def test_odd_method_names_are_refused_and_nothing_runs(ros_context: Context, name: str) -> None:
    """Names of non-actions, private names and absurd names: refused, nothing ran, the node answers."""
    comp = Victim("odd", config=FAST)
    with running(ros_context, comp):
        probe = Node("odd_caller", context=ros_context)
        call = Caller(probe, "odd")
        with Spinning(ros_context, probe):
            assert comp.start()
            response = call(name, '{"self": 1, "__class__": 2}')
            assert response.success is False and comp.fixes == 0
            assert comp.lifecycle_state == "active"
            assert call("fix").success and comp.fixes == 1
        probe.destroy_node()


@pytest.mark.parametrize(("tid", "label", "outcomes"), [
    (255, "", {(False, "unconfigured")}),
    (0, "nonsense", {(False, "unconfigured")}),
    (0, "", {(False, "unconfigured")}),
    (3, "configure", {(True, "inactive")}),
    (0, "x" * 100000, {(False, "unconfigured")}),
])
def test_bogus_change_state_requests_are_answered(ros_context: Context, tid: int, label: str,
                                                  outcomes: set[tuple[bool, str]]) -> None:
    """Unknown ids and labels get success=False (and leave the state); a valid label wins over a bad id."""
    comp = Victim("bogus", config=FAST)
    with running(ros_context, comp):
        probe = Node("bogus_caller", context=ros_context)
        with Spinning(ros_context, probe):
            request = ChangeState.Request()
            request.transition.id, request.transition.label = tid, label
            answer = call_service(probe, ChangeState, "/bogus/change_state", request)
            state = call_service(probe, GetState, "/bogus/get_state", GetState.Request()).current_state.label
            assert (answer.success, state) in outcomes
        probe.destroy_node()
