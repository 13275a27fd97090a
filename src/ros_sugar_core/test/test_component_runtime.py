"""A running component under hostile conditions: hung steps and actions, raising callbacks, stop
during recovery, concurrent callers, hostile requests. Real nodes, real executor, real DDS."""

from __future__ import annotations

import json
import threading
from typing import Any

import attrs
import pytest
from _components import FAST, Caller, heartbeats_pass, levels, running
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.context import Context
from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from rclpy.node import Node

from ros_sugar import actions
from ros_sugar.core import Action, Backoff, BaseComponentConfig, ComponentFallbacks, Fallback, StatusLevel
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import RecoveryPolicy
from ros_sugar.io import Topic
from ros_sugar.testing import Recorder, Spinning, call_service, wait_for
from ros_sugar.utils import component_action
from ros_sugar_msgs.msg import ComponentStatus
from ros_sugar_msgs.srv import ExecuteMethod


class Unprintable(Exception):
    def __str__(self) -> str:
        raise RuntimeError("no text")


class Worker(BaseComponent):
    """Records its calls; `gate` holds whatever is told to wait on it."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.calls: list[str] = []
        self.gate = threading.Event()

    @component_action
    def count(self, n: int = 0) -> bool:
        self.calls.append(f"count {n}")
        return True

    @component_action
    def _secret(self) -> bool:
        self.calls.append("secret")
        return True

    @component_action
    def hang(self) -> bool:
        self.calls.append("hang")
        self.gate.wait(30.0)
        return True

    @component_action
    def slow_fix(self) -> bool:
        """Returns True, but only once released."""
        self.calls.append("slow_fix")
        self.gate.wait(30.0)
        return True

    @component_action
    def reload(self) -> bool:
        self.calls.append("reload")
        return True

    @component_action
    def unanswerable(self, kind: str) -> bool:
        """Returns (or raises with) a value that is hard to put in an answer."""
        self.calls.append(kind)
        deep: list[Any] = []
        for _ in range(5000):
            deep = [deep]
        cyclic: list[Any] = []
        cyclic.append(cyclic)
        if kind == "raise deep":
            raise ValueError(deep)
        if kind == "raise unprintable":
            raise Unprintable
        return {"deep": deep, "cyclic": cyclic, "nan": float("nan")}[kind]  # type: ignore[return-value]

    @component_action
    def answer(self, kind: str) -> bool:
        values = {"none": None, "true": True, "dict": {"a": [1, 2]}, "int": 42, "str": "hello"}
        return values[kind]  # type: ignore[return-value]


@pytest.fixture
def worker(ros_context: Context) -> Any:
    comp = Worker("worker", config=FAST)
    with running(ros_context, comp) as status:
        probe = Node("caller", context=ros_context)
        with Spinning(ros_context, probe):
            yield comp, Caller(probe, "worker"), status, probe
        comp.gate.set()
        probe.destroy_node()


def _recorded_episodes(comp: BaseComponent) -> list[tuple[str, bool]]:
    """(state, closed) of each recovery record `comp` publishes once its node is made, in order."""
    states: list[tuple[str, bool]] = []
    publish = comp._publish_record

    def record(episode: Any) -> None:
        states.append((episode.state, episode.closed))
        publish(episode)

    comp._publish_record = record  # type: ignore[method-assign,assignment]
    return states


def _recorded_verbs(comp: BaseComponent) -> list[str]:
    """The lifecycle verbs `comp` is driven through from now on, in order."""
    verbs: list[str] = []
    original = comp.drive_lifecycle

    def recording(verb: str) -> bool:
        verbs.append(verb)
        return original(verb)

    comp.drive_lifecycle = recording  # type: ignore[method-assign]
    return verbs


# --- 1: hostile execute_method requests ---------------------------------------------------------
@pytest.mark.parametrize(("kwargs_json", "fragment"), [
    ("[" * 100000 + "]" * 100000, "the limit is 65536"),
    ("[" * 30000 + "]" * 30000, "nested too deeply"),
    ('{"n": ' + "1" * 5000 + "}", "malformed JSON"),
    ('{"n": 1', "malformed JSON"),
    ('{"n": 1, "n": 2}', "duplicate key"),
    ('{"n": NaN}', "NaN"),
    ('{"n": ' + "[" * 40 + "]" * 40 + "}", "nested deeper than 32 levels"),
    ("[1]", "must be a JSON object"),
])
def test_a_hostile_request_is_answered_and_changes_nothing(worker: Any, kwargs_json: str, fragment: str) -> None:
    """Oversized, too deep or malformed kwargs_json: success=False with the reason; the method did not run,
    the node answers the next request and its state is unchanged."""
    comp, call, _status, _probe = worker
    assert comp.start()
    response = call("count", kwargs_json)
    assert response.success is False and fragment in response.error_msg, response.error_msg
    assert comp.calls == [] and comp.lifecycle_state == "active"
    assert call("count", '{"n": 7}').success and comp.calls == ["count 7"]


def test_a_private_name_is_refused_even_when_decorated(worker: Any) -> None:
    """execute_method never runs a name starting with '_': refused, not called, node alive."""
    comp, call, _status, _probe = worker
    response = call("_secret")
    assert response.success is False and "is not a @component_action" in response.error_msg
    assert comp.calls == []
    assert call("count").success


@pytest.mark.parametrize(("kind", "fragment"), [
    ("deep", "not JSON-serializable: it is nested deeper than 32 levels"),
    ("cyclic", "not JSON-serializable: it is nested deeper than 32 levels"),
    ("nan", "not JSON-serializable: Out of range float"),
    ("raise deep", "raised ValueError: <ValueError that cannot be shown: RecursionError>"),
    ("raise unprintable", "raised Unprintable: <Unprintable that cannot be shown: RuntimeError>"),
])
def test_a_result_that_cannot_be_answered_is_refused_and_the_node_lives(worker: Any, kind: str,
                                                                         fragment: str) -> None:
    """A method returning (or raising with) a value nested 5000 deep, cyclic or NaN: success=False with the
    reason; the executor lives (a RecursionError there used to end the spin, and the process)."""
    comp, call, _status, _probe = worker
    response = call("unanswerable", json.dumps({"kind": kind}))
    assert (response.success, response.response_json) == (False, ""), response
    assert fragment in response.error_msg, response.error_msg
    assert comp.calls == [kind]
    assert call("count", '{"n": 1}').success and comp.calls == [kind, "count 1"]


@pytest.mark.parametrize(("kind", "value"), [("none", None), ("true", True), ("dict", {"a": [1, 2]}),
                                             ("int", 42), ("str", "hello")])
def test_execute_method_returns_the_value_so_none_and_true_differ(worker: Any, kind: str, value: Any) -> None:
    """Anything but False is success; the value itself comes back in response_json."""
    _comp, call, _status, _probe = worker
    response = call("answer", json.dumps({"kind": kind}))
    assert (response.success, json.loads(response.response_json), response.error_msg) == (True, value, "")


def test_a_long_execute_method_call_times_out_and_the_node_keeps_answering(ros_context: Context) -> None:
    """A method that hangs gets success=False 'timed out' after action_timeout; other requests and the
    lifecycle services are answered meanwhile (the executor is never held)."""
    comp = Worker("slowcall", config=BaseComponentConfig(status_rate=20, heartbeat_timeout=0.5, action_timeout=0.5))
    with running(ros_context, comp):
        probe = Node("caller", context=ros_context)
        call = Caller(probe, "slowcall")
        with Spinning(ros_context, probe):
            client = probe.create_client(ExecuteMethod, "/slowcall/execute_method")
            assert client.wait_for_service(timeout_sec=10.0)
            pending = client.call_async(ExecuteMethod.Request(name="hang", kwargs_json=""))
            wait_for(lambda: "hang" in comp.calls, 10.0, what="the hanging call to start")
            assert call("count", '{"n": 1}').success  # answered while 'hang' runs
            assert call_service(probe, GetState, "/slowcall/get_state", GetState.Request()).current_state.label == \
                "unconfigured"
            response = wait_for(lambda: pending.result() if pending.done() else None, 10.0, what="the time-out")
            assert response.success is False and "timed out after 0.5s" in response.error_msg
            assert comp.hung_actions == 1
            comp.gate.set()
            wait_for(lambda: comp.hung_actions == 0, 10.0, what="the hung call to return")
        probe.destroy_node()


# --- 2: a stopped component stays stopped ----------------------------------------------------------
class Failing(Worker):
    """Reports a component-level failure on every step."""

    def _execution_step(self) -> None:
        self.health_status.set_fail_component(msg="motor driver lost")


def test_a_component_stopped_during_a_failure_is_not_restarted_by_its_fallbacks(ros_context: Context) -> None:
    """Fallback restart, then an operator's stop(): it stays INACTIVE; no fallback runs while stopped."""
    comp = Failing("stopped", config=FAST)
    comp.fallbacks = ComponentFallbacks(on_component_fail=Fallback(Action(comp.restart)))
    with running(ros_context, comp) as status:
        restarts = _recorded_verbs(comp)
        assert comp.start()
        wait_for(lambda: "restart" in restarts, 10.0, what="the fallback restart to run")
        wait_for(lambda: comp.lifecycle_state == "active", 10.0, what="the restart to finish")
        assert comp.stop() and comp.lifecycle_state == "inactive"
        count = restarts.count("restart")
        heartbeats_pass(status, 10)  # 0.5 s: many fallback ticks and back-offs
        assert comp.lifecycle_state == "inactive"
        assert restarts.count("restart") == count


def test_stop_cancels_the_recovery_in_progress_and_its_late_success_is_ignored(ros_context: Context) -> None:
    """A fallback that succeeds only after the operator stopped the component does not mark it healthy,
    and the chain starts over (from its first action) when the component is started again."""
    comp = Worker("cancelled", config=FAST)
    comp.fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback([Action(comp.slow_fix), Action(comp.reload)],
                                                                   max_retries=1))
    with running(ros_context, comp) as status:
        assert comp.start()
        comp.health_status.set_fail_algorithm(algorithm_names=["planner"])
        wait_for(lambda: comp.calls == ["slow_fix"], 10.0, what="the slow fallback to start")
        assert comp.stop()
        comp.gate.set()  # it now returns True, after the stop
        heartbeats_pass(status, 5)
        assert comp.health_status.level is StatusLevel.FAILURE_ALGORITHM_LEVEL
        assert comp.calls == ["slow_fix"]  # nothing ran while stopped
        comp.gate.clear()
        assert comp.start()
        wait_for(lambda: comp.calls == ["slow_fix", "slow_fix"], 10.0, what="the chain to start over")
        comp.gate.set()
        wait_for(lambda: comp.health_status.is_healthy, 10.0, what="recovery once active again")


def test_a_fallback_restart_of_itself_is_not_cancelled_by_its_own_deactivate(ros_context: Context) -> None:
    """Action(comp.restart) as a fallback: its own deactivate does not cancel it; one restart recovers it."""
    class Flaky(Worker):
        def _execution_step(self) -> None:
            if not self.calls:
                self.calls.append("failed")
                self.health_status.set_fail_component(msg="driver hiccup")

    comp = Flaky("selfrestart", config=FAST)
    comp.fallbacks = ComponentFallbacks(on_component_fail=Fallback(Action(comp.restart)))
    with running(ros_context, comp) as status:
        verbs = _recorded_verbs(comp)
        assert comp.start()
        wait_for(lambda: comp.health_status.is_healthy and "restart" in verbs, 10.0,
                 what="the restart to recover the component")
        heartbeats_pass(status, 5)
        assert verbs == ["start", "restart"] and comp.lifecycle_state == "active"
        assert comp.health_status.is_healthy
        assert ComponentStatus.STATUS_FAILURE_COMPONENT_LEVEL in levels(status)


def test_a_fallback_restart_of_itself_by_name_is_its_own_lifecycle(ros_context: Context) -> None:
    """actions.restart(component="<its own name>") as a fallback: the component drives its own lifecycle (not
    its own change_state service, which the chain would take for an operator's and cancel the episode): one
    restart, the episode verified, not cancelled."""
    from ros_sugar import actions

    class Flaky(Worker):
        def _execution_step(self) -> None:
            if not self.calls:
                self.calls.append("failed")
                self.health_status.set_fail_component(msg="driver hiccup")

    comp = Flaky("selfbyname", config=attrs.evolve(FAST, recovery=RecoveryPolicy(verify_for=0.3)))
    comp.fallbacks = ComponentFallbacks(on_component_fail=Fallback(actions.restart(component="selfbyname")))
    states = _recorded_episodes(comp)
    with running(ros_context, comp):
        verbs = _recorded_verbs(comp)
        assert comp.start()
        wait_for(lambda: any(closed for _, closed in states), 10.0, what="the episode closed")
        assert [s for s, closed in states if closed] == ["recovered"], states
        assert verbs == ["start", "restart"] and comp.lifecycle_state == "active"


def test_a_cleanup_by_a_lifecycle_tool_cancels_a_fallback_that_stopped_the_component(ros_context: Context) -> None:
    """A fallback stops its component itself (its own deactivate does not cancel it), then works on; a cleanup
    over change_state meanwhile cancels it: its late True does not mark the component healthy."""
    class Parking(Worker):
        @component_action
        def park(self) -> bool:
            self.calls.append(f"stop {self.stop()}")
            self.gate.wait(30.0)  # stowing the arm
            self.calls.append("parked")
            return True

    comp = Parking("parking", config=FAST)
    comp.fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback(Action(comp.park)))
    with running(ros_context, comp) as status:
        probe = Node("operator", context=ros_context)
        with Spinning(ros_context, probe):
            assert comp.start()
            comp.health_status.set_fail_algorithm(algorithm_names=["planner"])
            wait_for(lambda: comp.calls == ["stop True"], 10.0, what="the fallback to stop its component")
            request = ChangeState.Request()
            request.transition.label = "cleanup"
            assert call_service(probe, ChangeState, "/parking/change_state", request).success
            comp.gate.set()
            wait_for(lambda: comp.calls == ["stop True", "parked"], 10.0, what="the fallback to return True")
            heartbeats_pass(status, 5)
            assert comp.health_status.level is StatusLevel.FAILURE_ALGORITHM_LEVEL
            assert comp.lifecycle_state == "unconfigured"
        probe.destroy_node()


# --- 3: hung fallback actions -------------------------------------------------------------------------
def test_hung_fallbacks_time_out_and_the_next_action_recovers(ros_context: Context) -> None:
    """[hang, hang, reload] with max_retries=1: both hangs time out, reload runs on a live worker and
    its True makes the component HEALTHY; the hung workers are counted, and their late answers ignored."""
    config = BaseComponentConfig(status_rate=20, heartbeat_timeout=0.5, action_timeout=0.3,
                                 fallback_backoff=Backoff(initial=0.01, max_delay=0.05))
    comp = Worker("hungfb", config=config)
    comp.fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback(
        [Action(comp.hang), Action(comp.hang), Action(comp.reload)], max_retries=1))
    with running(ros_context, comp) as status:
        assert comp.start()
        comp.health_status.set_fail_algorithm(algorithm_names=["planner"])
        wait_for(lambda: comp.health_status.is_healthy, 10.0, what="reload to recover the component")
        assert comp.calls == ["hang", "hang", "reload"]
        assert comp.hung_actions == 2
        comp.gate.set()
        wait_for(lambda: comp.hung_actions == 0, 10.0, what="the hung actions to return")
        heartbeats_pass(status, 3)
        assert comp.health_status.is_healthy and comp.calls == ["hang", "hang", "reload"]


class LateRestart(Failing):
    """Its fallback waits for a driver (past action_timeout), then asks for a restart."""

    @component_action
    def reconnect(self) -> bool:
        self.calls.append("reconnect")
        self.gate.wait(30.0)
        restarted = self.restart()
        self.calls.append(f"late restart {restarted}")
        return restarted

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.calls.append("deactivate")
        return super().on_deactivate(state)


def test_a_timed_out_fallback_coming_back_late_cannot_restart_the_component(ros_context: Context) -> None:
    """A fallback past action_timeout is over: once the chain has given up, its thread returns and asks for a
    restart; the restart is refused (naming why), the component is not deactivated, the late True discarded."""
    config = BaseComponentConfig(status_rate=20, heartbeat_timeout=0.5, action_timeout=0.3,
                                 fallback_backoff=Backoff(initial=0.01, max_delay=0.05))
    comp = LateRestart("laterestart", config=config)
    comp.fallbacks = ComponentFallbacks(on_component_fail=Fallback(Action(comp.reconnect), max_retries=1))
    with running(ros_context, comp):
        assert comp.start()
        wait_for(lambda: comp.hung_actions == 1 and comp._chain.gave_up, 10.0,
                 what="the fallback to time out and the chain to give up")
        comp.gate.set()
        wait_for(lambda: "late restart" in comp.calls[-1], 10.0, what="the late restart request")
        assert comp.calls == ["reconnect", "late restart False"]
        assert "the fallback attempt asking is over" in comp.last_transition_error
        assert comp.lifecycle_state == "active"
        assert comp.health_status.level is StatusLevel.FAILURE_COMPONENT_LEVEL
        wait_for(lambda: comp.hung_actions == 0, 10.0, what="the hung thread to end")


class LateDeactivate(Worker):
    """Its first fallback action waits for a driver (past action_timeout), then deactivates the component
    through rclpy's own trigger_deactivate (not Sugar's stop); its second recovers it."""

    def _execution_step(self) -> None:
        if not self.calls:
            self.calls.append("failed")
            self.health_status.set_fail_component(msg="driver lost")

    @component_action
    def park(self) -> bool:
        self.calls.append("park")
        self.gate.wait(30.0)
        self.trigger_deactivate()
        self.calls.append("late deactivate")
        return True


def test_a_timed_out_fallback_cannot_deactivate_under_the_attempt_that_replaced_it(ros_context: Context) -> None:
    """[park, reload]: park hangs past action_timeout, reload recovers the component and its episode is being
    verified; then park's thread comes back and calls trigger_deactivate(): the transition fails (naming why),
    the component stays ACTIVE and the episode is not cancelled: it closes 'recovered'."""
    config = BaseComponentConfig(status_rate=20, heartbeat_timeout=0.5, action_timeout=0.3,
                                 fallback_backoff=Backoff(initial=0.01, max_delay=0.05),
                                 recovery=RecoveryPolicy(verify_for=1.5))
    comp = LateDeactivate("latedeactivate", config=config)
    comp.fallbacks = ComponentFallbacks(on_component_fail=Fallback([Action(comp.park), Action(comp.reload)],
                                                                   max_retries=1))
    states = _recorded_episodes(comp)
    with running(ros_context, comp):
        assert comp.start()
        wait_for(lambda: ("verifying", False) in states, 10.0, what="reload's success under verification")
        comp.gate.set()
        wait_for(lambda: "late deactivate" in comp.calls, 10.0, what="the late deactivate")
        assert "deactivate asked by a fallback attempt that is over" in comp.last_transition_error
        assert comp.lifecycle_state == "active"
        wait_for(lambda: any(closed for _, closed in states), 10.0, what="the episode closed")
        assert [s for s, closed in states if closed] == ["recovered"], states
        assert comp.calls == ["failed", "park", "reload", "late deactivate"]


# --- 4: a hung step -----------------------------------------------------------------------------------
class Stuck(Worker):
    """Its first step hangs until `gate` is set."""

    def _execution_step(self) -> None:
        if "step" not in self.calls:
            self.calls.append("step")
            self.gate.wait(30.0)


def test_a_hung_step_is_reported_and_the_node_keeps_answering(ros_context: Context) -> None:
    """While a step hangs: heartbeats go on, get_state and change_state answer, and the status says
    'step hung for N s' at component level; once the step returns, the component is HEALTHY again."""
    config = BaseComponentConfig(loop_rate=50, status_rate=20, heartbeat_timeout=0.5, step_timeout=0.3)
    comp = Stuck("stuck", config=config)
    with running(ros_context, comp) as status:
        probe = Node("manager", context=ros_context)
        with Spinning(ros_context, probe):
            assert comp.start()
            wait_for(lambda: any(m.status == ComponentStatus.STATUS_FAILURE_COMPONENT_LEVEL and
                                 "step hung for" in m.msg for m in status.snapshot()), 10.0,
                     what="'step hung' on /stuck/status")
            heartbeats_pass(status, 3)
            state = call_service(probe, GetState, "/stuck/get_state", GetState.Request())
            assert state.current_state.label == "active"
            request = ChangeState.Request()
            request.transition.label = "deactivate"
            assert call_service(probe, ChangeState, "/stuck/change_state", request).success
            assert comp.lifecycle_state == "inactive"
            comp.gate.set()
            wait_for(lambda: comp.health_status.is_healthy, 10.0, what="health back once the step returned")
        probe.destroy_node()


def test_deactivate_stops_the_steps(ros_context: Context) -> None:
    """No step runs while INACTIVE (the loop really stops on deactivate)."""
    class Counting(Worker):
        steps = 0

        def _execution_step(self) -> None:
            self.steps += 1

    comp = Counting("counting", config=FAST)
    with running(ros_context, comp) as status:
        assert comp.start()
        wait_for(lambda: comp.steps >= 3, 10.0, what="steps while active")
        assert comp.stop()
        steps = comp.steps
        heartbeats_pass(status, 5)
        assert comp.steps <= steps + 1


def test_shutdown_from_active_stops_the_steps_and_cancels_the_recovery(ros_context: Context) -> None:
    """A shutdown straight from ACTIVE (no deactivate on the way): no step runs after it, and the fallback
    running at the time does not mark the finalized component healthy when it returns True."""
    class Finalized(Worker):
        steps = 0

        def _execution_step(self) -> None:
            self.steps += 1

        @component_action
        def slow_fix(self) -> bool:
            self.calls.append("slow_fix")
            self.gate.wait(30.0)
            self.calls.append("fixed")
            return True

    comp = Finalized("finalized", config=FAST)
    comp.fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback(Action(comp.slow_fix)))
    with running(ros_context, comp) as status:
        assert comp.start()
        comp.health_status.set_fail_algorithm(algorithm_names=["planner"])
        wait_for(lambda: comp.calls == ["slow_fix"], 10.0, what="the slow fallback to start")
        assert comp.shutdown() and comp.lifecycle_state == "finalized"
        steps = comp.steps
        comp.gate.set()
        wait_for(lambda: comp.calls == ["slow_fix", "fixed"], 10.0, what="the fallback to return True")
        heartbeats_pass(status, 5)
        assert comp.health_status.level is StatusLevel.FAILURE_ALGORITHM_LEVEL
        assert comp.steps <= steps + 1


# --- 5: a transition callback that raises ---------------------------------------------------------
class Uncalibrated(Worker):
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        raise ValueError("calibration file missing")


def test_a_raising_transition_callback_gives_its_reason(ros_context: Context, capfd: Any) -> None:
    """start() returns False; the reason names the transition and the exception, in the log and in
    last_transition_error; the node stays alive in a valid state."""
    comp = Uncalibrated("uncalibrated", config=FAST)
    with running(ros_context, comp):
        assert comp.start() is False
        assert comp.last_transition_error == "on_configure raised ValueError: calibration file missing"
        assert comp.lifecycle_state == "unconfigured"
    err = capfd.readouterr().err
    assert "component 'uncalibrated': transition 'configure' from unconfigured: on_configure raised " \
           "ValueError: calibration file missing" in err


class Unreadable(Worker):
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        raise Unprintable


def test_a_transition_raising_an_unprintable_error_still_gives_a_reason(ros_context: Context) -> None:
    """An exception whose str() raises: start() is False with a reason naming it (it was '', the reason lost)."""
    comp = Unreadable("unreadable", config=FAST)
    with running(ros_context, comp):
        assert comp.start() is False and comp.lifecycle_state == "unconfigured"
        assert comp.last_transition_error == \
            "on_configure raised Unprintable: <Unprintable that cannot be shown: RuntimeError>"


class FailsLate(Worker):
    """Its activation raises after the base class started the loop; its inputs and outputs were made."""

    steps = 0

    def _execution_step(self) -> None:
        self.steps += 1

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        super().on_activate(state)
        if "fixed" not in self.calls:
            raise ValueError("motor did not answer")
        return TransitionCallbackReturn.SUCCESS


def test_a_failed_transition_leaves_the_component_unconfigured_with_no_step_running(ros_context: Context) -> None:
    """An on_activate raising after the loop started: UNCONFIGURED as after a cleanup (no step runs, inputs
    and outputs released), and a later start() configures it afresh (one subscription per input)."""
    io = {"inputs": [Topic(name="/scan", msg_type="std_msgs/msg/Float32")],
          "outputs": [Topic(name="/cmd", msg_type="std_msgs/msg/Float32")]}
    comp = FailsLate("failslate", config=FAST, **io)
    with running(ros_context, comp) as status:
        assert comp.start() is False and comp.lifecycle_state == "unconfigured"
        assert comp.last_transition_error == "on_activate raised ValueError: motor did not answer"
        steps = comp.steps
        heartbeats_pass(status, 5)
        assert comp.steps <= steps + 1 and not comp._loop.running
        assert comp._input_subscriptions == [] and comp.publishers_dict == {}
        comp.calls.append("fixed")
        assert comp.start() and comp.lifecycle_state == "active"
        assert len(comp._input_subscriptions) == 1 and list(comp.publishers_dict) == ["/cmd"]
        wait_for(lambda: comp.steps > steps + 1, 10.0, what="steps once active")


# --- 6: a step that raises at 50 Hz ------------------------------------------------------------------
class Noisy(Worker):
    steps = 0

    def _execution_step(self) -> None:
        self.steps += 1
        raise ValueError(f"reading {self.steps} out of range")


def test_a_step_raising_at_50_hz_is_throttled_in_the_log_and_on_the_status_topic(ros_context: Context,
                                                                                   capfd: Any) -> None:
    """~100 raising steps: one error line (plus at most one per interval), and status messages are the
    heartbeats plus the one change of level, not one per new message text."""
    config = BaseComponentConfig(loop_rate=50, status_rate=5, heartbeat_timeout=0.5)
    comp = Noisy("noisy", config=config)  # the default fallback: broadcast the failure, backing off
    with running(ros_context, comp) as status:
        assert comp.start()
        wait_for(lambda: comp.steps >= 100, 10.0, what="100 raising steps")
        comp.stop()
    lines = [line for line in capfd.readouterr().err.splitlines() if "execution step raised" in line]
    assert 1 <= len(lines) <= 2, lines
    assert "reading 1 out of range" in lines[0]
    # 2 s: about 10 heartbeats at 5 Hz, the change to failure and ~5 backed-off broadcasts; not 100
    assert len(status.snapshot()) <= 25, len(status.snapshot())
    assert any("out of range" in m.msg for m in status.snapshot())


class Garbled(Worker):
    """Its steps raise an exception whose str() raises, then one with a 1 MB message, in turn."""

    steps = 0

    def _execution_step(self) -> None:
        self.steps += 1
        if self.steps % 2:
            raise Unprintable
        raise ValueError("x" * 1_000_000)


def test_a_step_raising_what_cannot_be_shown_is_a_bounded_failure_and_the_loop_goes_on(ros_context: Context) -> None:
    """An exception whose str() raises, or one of 1 MB: a component-level failure with a bounded text, and the
    loop goes on (the first ended the step thread: no step ran again, and the component stayed HEALTHY)."""
    comp = Garbled("garbled", config=FAST)
    with running(ros_context, comp) as status:
        assert comp.start()
        wait_for(lambda: comp.steps >= 10, 10.0, what="steps after the raising ones")
        assert comp.health_status.level is StatusLevel.FAILURE_COMPONENT_LEVEL
        heartbeats_pass(status, 3)
        texts = {m.msg for m in status.snapshot()}
    assert texts and max(map(len, texts)) < 1000
    assert all(t == "" or t.startswith("execution step raised ") for t in texts), texts


# --- 7: concurrent callers -------------------------------------------------------------------------------
def test_two_threads_starting_at_once_both_get_the_true_outcome(ros_context: Context) -> None:
    """Transitions are serialized: both callers see True, 50 times over."""
    comp = Worker("concurrent", config=FAST)
    with running(ros_context, comp):
        for trial in range(50):
            barrier = threading.Barrier(2)
            results: list[bool] = []

            def go(barrier: threading.Barrier = barrier, results: list[bool] = results) -> None:
                barrier.wait()
                results.append(comp.start())

            threads = [threading.Thread(target=go) for _ in range(2)]
            for t in threads:
                t.start()
            for t in threads:
                t.join(10.0)
            assert results == [True, True], f"trial {trial}: {results}"
            assert comp.stop() and comp._transition("cleanup")


# --- 8: shared fallbacks ---------------------------------------------------------------------------------
def test_components_sharing_fallbacks_each_broadcast_their_own_status() -> None:
    """The default on_any_fail is filled per component; the caller's ComponentFallbacks is not written."""
    shared = ComponentFallbacks(on_algorithm_fail=Fallback(actions.log(msg="reset")))
    first, second = Worker("first", fallbacks=shared), Worker("second", fallbacks=shared)
    assert shared.on_any_fail is None
    assert first.fallbacks.on_any_fail is not None and second.fallbacks.on_any_fail is not None
    assert first.fallbacks.on_any_fail.action[0].method.__self__ is first  # type: ignore[union-attr]
    assert second.fallbacks.on_any_fail.action[0].method.__self__ is second  # type: ignore[union-attr]


# --- 10: built-in lifecycle actions drive the lifecycle ----------------------------------------------
class Navigator(Worker):
    """The seed's Navigator: its own stop() stops the robot, not the node."""

    @component_action
    def stop(self) -> bool:
        self.calls.append("robot stopped")
        return True


def test_builtin_lifecycle_actions_drive_the_lifecycle_whatever_the_subclass_defines(ros_context: Context) -> None:
    """actions.stop deactivates a Navigator whose own stop() is a robot command; Action(nav.stop) runs
    the user's method; Action(nav.shutdown) finalizes the node."""
    nav = Navigator("navigator", config=FAST)
    with running(ros_context, nav):
        context = nav.action_context
        assert nav.start()
        assert Action(nav.stop).execute(context) is True
        assert nav.calls == ["robot stopped"] and nav.lifecycle_state == "active"
        assert actions.stop(component=nav).execute(context) is True
        assert nav.lifecycle_state == "inactive" and nav.calls == ["robot stopped"]
        assert actions.start(component=nav).execute(context) is True and nav.lifecycle_state == "active"
        assert actions.restart(component=nav).execute(context) is True and nav.lifecycle_state == "active"
        assert Action(nav.shutdown).execute(context) is True
        assert nav.lifecycle_state == "finalized"
        assert nav.start() is False and nav.lifecycle_state == "finalized"
        assert "start is not possible: component 'navigator' is finalized (shut down); only a new process" \
            in nav.last_transition_error  # a reason, not a silent False
        assert nav.drive_lifecycle("restart") is False and "restart is not possible" in nav.last_transition_error


# --- destroy -----------------------------------------------------------------------------------------
def test_destroy_ends_the_worker_threads_and_nothing_is_published_after_it(ros_context: Context) -> None:
    """After destroy_node: the action and lifecycle runners' threads end, and a health change does not
    try to publish (on the destroyed publisher, that raises)."""
    comp = Worker("destroyed", config=FAST)
    comp.init_node(context=ros_context)
    probe = Node("probe", context=ros_context)
    status = Recorder(probe, ComponentStatus, "/destroyed/status")
    with Spinning(ros_context, comp, probe) as spin:
        assert Caller(probe, "destroyed")("count").success  # the runner has worked
        wait_for(lambda: status.snapshot(), 10.0, what="a heartbeat")
        spin.executor.remove_node(comp)
        comp.destroy_node()
        comp.health_status.set_fail_system(topic_names=["/scan"])  # after destroy: no publish, no error
        wait_for(lambda: not [t for t in threading.enumerate() if t.name.startswith("destroyed-")], 10.0,
                 what="the component's threads to end")
    probe.destroy_node()


class Speaker(Worker):
    refuse_deactivate = False

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.refuse_deactivate:
            return TransitionCallbackReturn.FAILURE
        return super().on_deactivate(state)

    @component_action
    def say(self, text: str = "") -> bool:
        from std_msgs.msg import String

        self.publishers_dict["/speaker_out"].publish(String(data=text))
        return True


def test_outputs_are_lifecycle_publishers_silent_unless_active(ros_context: Context) -> None:
    """An output publishes only while ACTIVE (a deactivated navigator's method no longer drives the robot):
    said while INACTIVE, nothing arrives; ACTIVE, it arrives; deactivated again, nothing (Sugar's transition
    wrapper enables them, whatever a subclass's on_activate calls)."""
    from std_msgs.msg import String

    comp = Speaker("speaker", config=FAST, outputs=[Topic(name="/speaker_out", msg_type="std_msgs/msg/String")])
    listener = Node("listener", context=ros_context)
    heard = Recorder(listener, String, "/speaker_out")
    try:
        with running(ros_context, comp), Spinning(ros_context, listener):
            assert comp.drive_lifecycle("start") and comp.drive_lifecycle("stop")  # configured, INACTIVE
            wait_for(lambda: comp.publishers_dict["/speaker_out"].get_subscription_count() > 0, 10.0,
                     what="the listener matched")
            assert comp.say("while inactive")
            assert comp.start() and comp.say("active")
            wait_for(lambda: [m.data for m in heard.snapshot()] == ["active"], 10.0, what="the active message")
            assert comp.stop() and comp.say("after stop")
            assert comp.start() and comp.say("active again")
            wait_for(lambda: len(heard.snapshot()) == 2, 10.0, what="the second active message")
            assert [m.data for m in heard.snapshot()] == ["active", "active again"]
            comp.refuse_deactivate = True  # a deactivate that fails leaves it ACTIVE: and its outputs on
            assert not comp.stop() and comp.lifecycle_state == "active" and comp.say("still active")
            wait_for(lambda: len(heard.snapshot()) == 3, 10.0, what="the message after the failed deactivate")
    finally:
        listener.destroy_node()
