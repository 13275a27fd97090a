"""A real BaseComponent in a real executor: loop, health on the status topic, fallbacks, execute_method."""

from __future__ import annotations

import json
import threading
from typing import Any

import pytest
from _components import FAST, Caller, levels, running
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import Float32 as RosFloat32

from ros_sugar.core import Action, Backoff, BaseComponentConfig, ComponentFallbacks, Fallback, StatusLevel
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.errors import InvalidAction, InvalidConfig
from ros_sugar.io import Topic
from ros_sugar.io.supported_types import Float32
from ros_sugar.testing import Recorder, Spinning, wait_for
from ros_sugar.utils import component_action
from ros_sugar_msgs.msg import ComponentStatus


class Planner(BaseComponent):
    """Fails its algorithm on the first step; reset never helps, reload does."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.steps = 0
        self.calls: list[str] = []

    def _execution_step(self) -> None:
        self.steps += 1
        if self.steps == 1:
            self.health_status.set_fail_algorithm(algorithm_names=["planner"])

    @component_action
    def reset_algorithm(self) -> bool:
        self.calls.append("reset")
        return False

    @component_action
    def explode(self) -> bool:
        """Always raises."""
        self.calls.append("explode")
        raise RuntimeError("boom")

    @component_action
    def reload(self) -> bool:
        """Reload the planner."""
        self.calls.append("reload")
        return True

    @component_action(active=True)
    def drive(self, *, speed: float) -> bool:
        self.calls.append(f"drive {speed}")
        return True

    @component_action
    def weird_result(self) -> bool:
        return object()  # type: ignore[return-value]

    def not_an_action(self) -> bool:
        return True


class Crashy(BaseComponent):
    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.steps = 0

    def _execution_step(self) -> None:
        self.steps += 1
        raise ValueError("sensor value out of range")


def test_failure_runs_fallbacks_in_order_then_status_is_healthy(ros_context: Context) -> None:
    """Algorithm failure -> reset x2 (fail), explode (raises, counted as a failure), reload (True) -> HEALTHY."""
    planner = Planner("planner", config=FAST)
    planner.fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback(
        [Action(planner.reset_algorithm), Action(planner.explode), Action(planner.reload)], max_retries=2))
    with running(ros_context, planner) as status:
        wait_for(lambda: status.snapshot(), 10.0, what="first heartbeat")
        assert planner.start()
        wait_for(lambda: "reload" in planner.calls, 10.0, what="reload to run")
        wait_for(lambda: levels(status)[-1] == ComponentStatus.STATUS_HEALTHY and
                 ComponentStatus.STATUS_FAILURE_ALGORITHM_LEVEL in levels(status), 10.0,
                 what="HEALTHY after the algorithm failure on /planner/status")
    assert planner.calls == ["reset", "reset", "explode", "explode", "reload"]
    failure = next(m for m in status.snapshot() if m.status == ComponentStatus.STATUS_FAILURE_ALGORITHM_LEVEL)
    assert list(failure.src_algorithms) == ["planner"]
    assert planner.health_status.level is StatusLevel.HEALTHY


def test_fallbacks_from_json_bind_to_the_component(ros_context: Context) -> None:
    """Fallbacks read back from JSON (as in another process) reference and run the component's methods."""
    planner = Planner("planner_json", config=FAST)
    described = ComponentFallbacks(on_algorithm_fail=Fallback(Action.component_method("planner_json", "reload")))
    planner.fallbacks = ComponentFallbacks.from_dict(json.loads(json.dumps(described.to_dict())))
    planner.init_node(context=ros_context)
    with Spinning(ros_context, planner):
        assert planner.start()
        wait_for(lambda: planner.calls == ["reload"] and planner.health_status.is_healthy, 10.0,
                 what="the JSON fallback to run")
    planner.destroy_node()


def test_execution_step_exception_is_a_component_failure_and_the_loop_goes_on(ros_context: Context) -> None:
    """A raising _execution_step is reported as FAILURE_COMPONENT_LEVEL naming the error; steps continue."""
    crashy = Crashy("crashy", config=FAST)
    with running(ros_context, crashy) as status:
        assert crashy.start()
        wait_for(lambda: any(m.status == ComponentStatus.STATUS_FAILURE_COMPONENT_LEVEL
                             for m in status.snapshot()), 10.0, what="component-level failure")
        steps = crashy.steps
        wait_for(lambda: crashy.steps >= steps + 3, 10.0, what="the loop to keep running")
        assert crashy.lifecycle_state == "active"
    failure = next(m for m in status.snapshot() if m.status == ComponentStatus.STATUS_FAILURE_COMPONENT_LEVEL)
    assert "sensor value out of range" in failure.msg and list(failure.src_components) == ["crashy"]
    # the default fallback (broadcast_status forever) reports, it does not pretend to recover
    assert crashy.health_status.level is StatusLevel.FAILURE_COMPONENT_LEVEL


def test_heartbeat_is_published_while_inactive(ros_context: Context) -> None:
    """The status heartbeat runs in every lifecycle state, not only ACTIVE."""
    planner = Planner("idle", config=FAST)
    with running(ros_context, planner) as status:
        assert planner._transition("configure") and planner.lifecycle_state == "inactive"
        wait_for(lambda: len(status.snapshot()) >= 5, 10.0, what="five heartbeats while inactive")
        assert planner.steps == 0
    assert set(levels(status)) == {ComponentStatus.STATUS_HEALTHY}


@pytest.fixture
def planner_service(ros_context: Context) -> Any:
    planner = Planner("svc", config=FAST)
    planner.init_node(context=ros_context)
    probe = Node("caller", context=ros_context)
    with Spinning(ros_context, planner, probe):
        yield planner, Caller(probe, "svc")
    planner.destroy_node()
    probe.destroy_node()


def test_execute_method_calls_a_component_action(planner_service: Any) -> None:
    """An allowed @component_action runs with kwargs from JSON; its result comes back as JSON."""
    planner, call = planner_service
    response = call("reload")
    assert (response.success, response.error_msg, json.loads(response.response_json)) == (True, "", True)
    assert planner.calls == ["reload"]


@pytest.mark.parametrize(("name", "kwargs_json", "fragment"), [
    ("not_an_action", "", "'not_an_action' is not a @component_action of component 'svc'"),
    ("_execution_step", "", "is not a @component_action"),
    ("destroy_node", "", "is not a @component_action"),
    ("explode", "", "'svc.explode' raised RuntimeError: boom"),
    ("weird_result", "", "not JSON-serializable"),
    ("reset_algorithm", "", "'reset_algorithm' returned False"),
    ("reload", "{not json", "kwargs_json: malformed JSON"),
    ("reload", "[1]", "must be a JSON object"),
    ("reload", '{"x": 1}', "'svc.reload' raised TypeError"),
    ("drive", '{"speed": 1.0}', "needs component 'svc' active; it is unconfigured"),
])
def test_execute_method_refusals_and_errors(planner_service: Any, name: str, kwargs_json: str,
                                            fragment: str) -> None:
    """Anything but a well-called @component_action gets success=False and a clear error."""
    _planner, call = planner_service
    response = call(name, kwargs_json)
    assert response.success is False
    assert fragment in response.error_msg, response.error_msg


def test_a_huge_method_name_is_not_echoed_whole(planner_service: Any) -> None:
    """A 120 kB method name: refused, the error a few hundred characters, not the name again."""
    planner, call = planner_service
    response = call("x" * 120_000, "")
    assert response.success is False and "is not a @component_action of component 'svc'" in response.error_msg
    assert len(response.error_msg) < 1000, len(response.error_msg)
    assert planner.calls == []


def test_active_only_action_runs_once_active(planner_service: Any) -> None:
    """@component_action(active=True) runs when the component is ACTIVE."""
    planner, call = planner_service
    assert planner.start()
    assert call("drive", '{"speed": 0.5}').success
    assert "drive 0.5" in planner.calls


def test_actions_description_lists_every_component_action() -> None:
    """The component lists its actions (built-ins included) with descriptions, as JSON."""
    described = {d["function"]["name"]: d for d in json.loads(Planner.actions_description())}
    assert {"reload", "explode", "drive", "start", "stop", "restart", "broadcast_status", "set_param"} <= set(described)
    assert "not_an_action" not in described
    assert described["reload"]["function"]["description"] == "Reload the planner."
    assert described["drive"]["function"]["parameters"]["required"] == ["speed"]


def test_fallbacks_are_read_only_once_the_node_started(ros_context: Context) -> None:
    """Assigning fallbacks after init_node is refused; bad constructor input is named."""
    planner = Planner("ro", config=FAST)
    planner.init_node(context=ros_context)
    try:
        with pytest.raises(InvalidConfig, match="read-only once the node started"):
            planner.fallbacks = ComponentFallbacks()
    finally:
        planner.destroy_node()
    for bad in ("bad name", "nav\n", "", "9lives", "a" * 256):
        with pytest.raises(InvalidConfig, match="not a valid ROS node name"):
            Planner(bad)
    with pytest.raises(InvalidConfig, match="config must be a BaseComponentConfig"):
        Planner("x", config={"loop_rate": 3})


def test_active_only_action_called_directly_outside_active_returns_false(ros_context: Context) -> None:
    """Calling an active=True action on an inactive component refuses it: False, and the body does not run."""
    planner = Planner("direct", config=FAST)
    planner.init_node(context=ros_context)
    try:
        assert planner.drive(speed=1.0) is False
        assert planner.calls == []
    finally:
        planner.destroy_node()


def test_hanging_fallback_action_times_out_and_the_chain_moves_on(ros_context: Context) -> None:
    """A fallback action that never returns is counted failed after action_timeout; the next one recovers."""
    release = threading.Event()

    class Hanging(Planner):
        @component_action
        def hang(self) -> bool:
            self.calls.append("hang")
            release.wait(30.0)
            return True  # too late: the attempt already timed out

    config = BaseComponentConfig(loop_rate=50, status_rate=20, heartbeat_timeout=0.5, action_timeout=0.3,
                                 fallback_backoff=Backoff(initial=0.01, max_delay=0.05))
    comp = Hanging("hanging", config=config)
    comp.fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback([Action(comp.hang), Action(comp.reload)],
                                                                   max_retries=1))
    comp.init_node(context=ros_context)
    try:
        with Spinning(ros_context, comp):
            assert comp.start()
            wait_for(lambda: comp.calls == ["hang", "reload"] and comp.health_status.is_healthy, 10.0,
                     what="reload after the hanging action timed out")
    finally:
        release.set()
        comp.destroy_node()


def test_binding_a_reference_needs_a_component_action() -> None:
    """A method reference from JSON binds only to a @component_action of that component."""
    planner = Planner("binder", config=FAST)
    bound = Action.component_method("binder", "reload").bind(planner)
    assert bound.method == planner.reload and bound.label == "binder.reload"
    for name in ("not_an_action", "destroy_node", "__class__", "_execution_step", "missing"):
        with pytest.raises(InvalidAction, match=f"no @component_action '{name}'"):
            Action.component_method("binder", name).bind(planner)
    with pytest.raises(InvalidAction, match="cannot be bound to component 'binder'"):
        Action.component_method("other", "reload").bind(planner)


def test_status_is_published_at_once_on_change(ros_context: Context) -> None:
    """With no heartbeat due for minutes, a health change still reaches <name>/status at once."""
    quiet = BaseComponentConfig(status_rate=0.01, heartbeat_timeout=300.0)
    planner = Planner("quiet", config=quiet)
    with running(ros_context, planner) as status:
        wait_for(lambda: planner._status_pub.get_subscription_count() > 0, 10.0, what="status subscriber")
        planner.health_status.set_fail_system(topic_names=["/scan"], component_names=["lidar"])
        wait_for(lambda: status.snapshot(), 10.0, what="the change on /quiet/status")
        planner.health_status.set_healthy()
        # (the default fallback may broadcast the failure again meanwhile)
        wait_for(lambda: status.snapshot()[-1].status == ComponentStatus.STATUS_HEALTHY, 10.0,
                 what="the recovery on /quiet/status")
    failure, healthy = status.snapshot()[0], status.snapshot()[-1]
    assert failure.status == ComponentStatus.STATUS_FAILURE_SYSTEM_LEVEL
    assert (list(failure.src_topics), list(failure.src_components)) == (["/scan"], ["lidar"])
    assert healthy.status == ComponentStatus.STATUS_HEALTHY and list(healthy.src_topics) == []


class Echo(BaseComponent):
    """Republishes its input's latest value, doubled, on its output while ACTIVE."""

    def _execution_step(self) -> None:
        msg = self.topics.get("/echo_in")
        if msg is not None:
            self.publishers_dict["/echo_out"].publish(RosFloat32(data=msg.data * 2))


def test_inputs_are_cached_and_outputs_published_while_configured(ros_context: Context) -> None:
    """inputs fill component.topics, outputs get publishers on configure; cleanup removes both."""
    echo = Echo("echo", config=FAST, inputs=[Topic(name="/echo_in", msg_type=Float32)],
                outputs=[Topic(name="/echo_out", msg_type=Float32)])
    echo.init_node(context=ros_context)
    probe = Node("probe", context=ros_context)
    out = Recorder(probe, RosFloat32, "/echo_out")
    pub = probe.create_publisher(RosFloat32, "/echo_in", 10)
    with Spinning(ros_context, echo, probe):
        assert echo.start()
        wait_for(lambda: pub.get_subscription_count() > 0, 10.0, what="echo subscribed to its input")
        pub.publish(RosFloat32(data=1.5))
        wait_for(lambda: any(m.data == 3.0 for m in out.snapshot()), 10.0, what="the doubled value")
        assert echo.stop() and echo._transition("cleanup")
        assert echo.publishers_dict == {}
        wait_for(lambda: pub.get_subscription_count() == 0, 10.0, what="the input subscription to go")
    echo.destroy_node()
    probe.destroy_node()
    with pytest.raises(InvalidConfig, match="inputs must be Topics"):
        Echo("bad", inputs=["/echo_in"])  # type: ignore[list-item]
