"""`BaseComponent`: an rclpy lifecycle node that runs a loop, reports its health and recovers.

Construct it anywhere (no rclpy needed yet); `init_node(context=...)` creates the node. From
then on it publishes ``ros_sugar_msgs/ComponentStatus`` on ``<name>/status`` at
``config.status_rate`` (a heartbeat, in every lifecycle state) and at once on every change,
serves ``<name>/execute_method`` for its ``@component_action`` methods, and drives its
`FallbackChain`: while unhealthy, fallback actions run on the component's own bounded worker
pool, spaced by the back-off, never on the executor thread. While ACTIVE, `_execution_step`
runs at ``config.loop_rate``; an exception in it is logged and reported as a component-level
failure, and the node keeps running. Lifecycle transitions work through the standard
``lifecycle_msgs`` services, so any ROS tool can drive it.

Spin it on a `MultiThreadedExecutor` so that a long action call does not stall its loop.
"""

from __future__ import annotations

import json
import re
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import attrs
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter

from ros_sugar_msgs.msg import ComponentStatus
from ros_sugar_msgs.srv import ExecuteMethod

from ..errors import InvalidConfig
from ..io.msg_json import to_json_value
from ..io.topic import Topic
from ..utils.component_action import component_action, describe_action, find_component_action
from .action import Action, ActionContext
from .config import BaseComponentConfig
from .fallbacks import ComponentFallbacks, Fallback, FallbackChain, bind_fallbacks
from .status import HealthStatus, StatusSnapshot
from .topic_cache import TopicCache

_NODE_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_FALLBACK_TICK = 0.02  # seconds between checks of the fallback chain (cheap: a lock and a compare)


class BaseComponent(LifecycleNode):
    """Subclass it, override `_execution_step`, and report health with `self.health_status`."""

    _is_sugar_component = True

    def __init__(
        self,
        component_name: str,
        *,
        config: BaseComponentConfig | None = None,
        fallbacks: ComponentFallbacks | None = None,
        inputs: list[Topic] | None = None,
        outputs: list[Topic] | None = None,
    ) -> None:
        if not isinstance(component_name, str) or not _NODE_NAME.match(component_name):
            raise InvalidConfig(f"component name {component_name!r} is not a valid ROS node name")
        self.component_name = component_name
        if config is not None and not isinstance(config, BaseComponentConfig):
            raise InvalidConfig(f"component '{component_name}': config must be a BaseComponentConfig, "
                                f"got {type(config).__name__}")
        self.config = config or BaseComponentConfig()
        for kind, topics in (("inputs", inputs), ("outputs", outputs)):
            for t in topics or []:
                if not isinstance(t, Topic):
                    raise InvalidConfig(f"component '{component_name}': {kind} must be Topics, got {t!r}")
        self.inputs = list(inputs or [])
        self.outputs = list(outputs or [])
        self.health_status = HealthStatus(component_name)
        self.topics = TopicCache()  # latest message of each input
        self.publishers_dict: dict[str, Any] = {}  # output topic name -> publisher, while configured
        self._input_subscriptions: list[Any] = []
        self._node_started = False
        self._fallbacks = self._with_default(fallbacks)

    # --- fallbacks ---------------------------------------------------------------------------
    def _with_default(self, fallbacks: ComponentFallbacks | None) -> ComponentFallbacks:
        if fallbacks is not None and not isinstance(fallbacks, ComponentFallbacks):
            raise InvalidConfig(f"component '{self.component_name}': fallbacks must be ComponentFallbacks, "
                                f"got {type(fallbacks).__name__}")
        fallbacks = fallbacks or ComponentFallbacks()
        if fallbacks.on_any_fail is None:  # the seed's default: keep broadcasting the failure
            fallbacks = attrs.evolve(fallbacks, on_any_fail=Fallback(Action(self.broadcast_status), max_retries=None))
        return fallbacks

    @property
    def fallbacks(self) -> ComponentFallbacks:
        return self._fallbacks

    @fallbacks.setter
    def fallbacks(self, value: ComponentFallbacks | None) -> None:
        if self._node_started:
            raise InvalidConfig(f"component '{self.component_name}': fallbacks are read-only once the node started")
        self._fallbacks = self._with_default(value)

    # --- node set-up ---------------------------------------------------------------------------
    def init_node(self, *, context: Any = None, **node_kwargs: Any) -> None:
        """Create the ROS node (in `context`); the component is then UNCONFIGURED."""
        if self._node_started:
            raise RuntimeError(f"component '{self.component_name}' already has a node")
        LifecycleNode.__init__(self, self.component_name, context=context, **node_kwargs)
        self._node_started = True
        self._alive = True  # until destroy_node: status changes after it are not published
        if self.get_name() != self.component_name:  # renamed by a `-r __node:=...` remap
            self.component_name = self.health_status.component_name = self.get_name()
        self._guard_change_state_service()
        self._fallbacks = bind_fallbacks(self._fallbacks, self)
        self._reentrant = ReentrantCallbackGroup()
        self._status_pub = self.create_publisher(ComponentStatus, f"{self.component_name}/status", 10)
        self._heartbeat = self.create_timer(1.0 / self.config.status_rate, self.broadcast_status)
        self.health_status.subscribe(self._publish_status)
        self.create_service(ExecuteMethod, f"{self.component_name}/execute_method", self._on_execute_method,
                            callback_group=self._reentrant)
        self._workers = ThreadPoolExecutor(max_workers=2, thread_name_prefix=f"{self.component_name}-actions")
        self._chain_lock = threading.Lock()
        self._chain = FallbackChain(self._fallbacks, self.config.fallback_backoff)
        self._attempt = 0  # id of the fallback attempt out, so a late answer after a time-out is ignored
        self._attempt_started = 0.0
        self.action_context = ActionContext(node=self, topics=self.topics, timeout=self.config.action_timeout)
        for action in self._fallbacks.actions():
            action.prepare(self.action_context)
        self._fallback_timer = self.create_timer(_FALLBACK_TICK, self._fallback_tick)
        self._loop_timer: Any = None
        self.get_logger().info(f"component '{self.component_name}' ready")

    def destroy_node(self) -> None:
        if self._node_started:
            self._alive = False
            self._workers.shutdown(wait=False, cancel_futures=True)
        super().destroy_node()

    # --- the loop --------------------------------------------------------------------------------
    def _execution_step(self) -> None:
        """One step of the component's work, at ``config.loop_rate`` while ACTIVE. Override it."""

    def _loop_tick(self) -> None:
        try:
            self._execution_step()
        except Exception as exc:
            self.get_logger().error(f"component '{self.component_name}': execution step raised "
                                    f"{type(exc).__name__}: {exc}")
            self.health_status.set_fail_component(msg=f"execution step raised {type(exc).__name__}: {exc}")

    # --- health ----------------------------------------------------------------------------------
    def _status_msg(self, state: StatusSnapshot) -> ComponentStatus:
        msg = ComponentStatus(status=int(state.level), msg=state.msg, src_topics=list(state.topics),
                              src_components=list(state.components), src_algorithms=list(state.algorithms))
        msg.header.stamp = self.get_clock().now().to_msg()
        return msg

    def _publish_status(self, state: StatusSnapshot) -> None:
        if self._alive and self.context.ok():
            self._status_pub.publish(self._status_msg(state))

    # --- fallback chain --------------------------------------------------------------------------
    def _fallback_tick(self) -> None:
        now = time.monotonic()
        with self._chain_lock:
            if self._chain.pending is not None:
                if now - self._attempt_started > self.config.action_timeout:
                    self.get_logger().error(f"component '{self.component_name}': fallback action "
                                            f"'{self._chain.pending.label}' timed out after "
                                            f"{self.config.action_timeout}s")
                    self._attempt += 1
                    self._chain.done(False, now)
                return
            action = self._chain.due(self.health_status.level, now)
            if action is None:
                return
            self._attempt += 1
            self._attempt_started = now
            attempt = self._attempt
        self.get_logger().info(f"component '{self.component_name}': {self.health_status.level.name}, "
                               f"running fallback '{action.label}'")
        self._workers.submit(self._run_fallback, action, attempt)

    def _run_fallback(self, action: Action, attempt: int) -> None:
        try:
            result = action.execute(self.action_context)
        except Exception as exc:
            self.get_logger().error(f"component '{self.component_name}': fallback action '{action.label}' "
                                    f"raised {type(exc).__name__}: {exc}")
            result = False
        with self._chain_lock:
            if attempt != self._attempt:
                return  # timed out meanwhile: already counted as a failure
            if result is True:
                self.health_status.set_healthy()
            self._chain.done(result is True, time.monotonic())

    # --- lifecycle -------------------------------------------------------------------------------
    @property
    def lifecycle_state(self) -> str:
        """``unconfigured``, ``inactive``, ``active`` or ``finalized`` (or a transition's label)."""
        return str(self._state_machine.current_state[1])

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        for topic in self.inputs:
            self._input_subscriptions.append(self.create_subscription(
                topic.msg_type, topic.name, self._cache_input(topic.name), topic.qos_profile.to_profile()))
        for topic in self.outputs:
            self.publishers_dict[topic.name] = self.create_publisher(topic.msg_type, topic.name,
                                                                     topic.qos_profile.to_profile())
        return TransitionCallbackReturn.SUCCESS

    def _cache_input(self, name: str) -> Callable[[Any], None]:
        def store(msg: Any) -> None:
            self.topics.put(name, msg)

        return store

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self._loop_timer is None:
            self._loop_timer = self.create_timer(1.0 / self.config.loop_rate, self._loop_tick)
        else:
            self._loop_timer.reset()
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self._loop_timer is not None:
            self._loop_timer.cancel()
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        for sub in self._input_subscriptions:
            self.destroy_subscription(sub)
        self._input_subscriptions.clear()
        for pub in self.publishers_dict.values():
            self.destroy_publisher(pub)
        self.publishers_dict.clear()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self._loop_timer is not None:
            self._loop_timer.cancel()
        return TransitionCallbackReturn.SUCCESS

    def _guard_change_state_service(self) -> None:
        """rclpy's ChangeState handler raises on a transition invalid in the current state, which
        leaves the caller without an answer and stops the executor; answer success=False instead."""
        service = self._service_change_state
        handler = service.callback

        def guarded(request: Any, response: Any) -> Any:
            try:
                return handler(request, response)
            except Exception as exc:
                self.get_logger().error(f"component '{self.component_name}': transition "
                                        f"{request.transition.label or request.transition.id} refused in state "
                                        f"{self.lifecycle_state}: {exc}")
                response.success = False
                return response

        service.callback = guarded

    def _transition(self, name: str) -> bool:
        try:
            result = getattr(self, f"trigger_{name}")()
        except Exception as exc:
            self.get_logger().error(f"component '{self.component_name}': {name} from {self.lifecycle_state} "
                                    f"failed: {exc}")
            return False
        return bool(result == TransitionCallbackReturn.SUCCESS)

    # --- built-in component actions -----------------------------------------------------------
    @component_action
    def start(self) -> bool:
        """Bring the component to ACTIVE (configuring it first if needed)."""
        if self.lifecycle_state == "unconfigured" and not self._transition("configure"):
            return False
        if self.lifecycle_state == "inactive" and not self._transition("activate"):
            return False
        return self.lifecycle_state == "active"

    @component_action
    def stop(self) -> bool:
        """Bring the component to INACTIVE."""
        if self.lifecycle_state == "active" and not self._transition("deactivate"):
            return False
        return self.lifecycle_state == "inactive"

    @component_action
    def restart(self) -> bool:
        """Deactivate, clean up, configure and activate the component again."""
        if not self.stop():
            return False
        if not self._transition("cleanup"):
            return False
        return self.start()

    @component_action
    def broadcast_status(self) -> None:
        """Publish the component's health now (it does not recover anything: returns None)."""
        self._publish_status(self.health_status.snapshot)

    @component_action
    def set_param(self, param_name: str, new_value: Any) -> bool:
        """Set one of the component's ROS parameters."""
        if not self.has_parameter(param_name):
            self.get_logger().error(f"component '{self.component_name}': no parameter '{param_name}'")
            return False
        result = self.set_parameters([Parameter(param_name, value=new_value)])[0]
        if not result.successful:
            self.get_logger().error(f"component '{self.component_name}': parameter '{param_name}' refused "
                                    f"{new_value!r}: {result.reason}")
        return bool(result.successful)

    # --- actions others may call -------------------------------------------------------------
    @classmethod
    def action_names(cls) -> list[str]:
        return sorted(name for name in dir(cls) if find_component_action(cls, name) is not None)

    @classmethod
    def actions_description(cls) -> str:
        """The component's actions as a JSON list of OpenAI-style tool descriptions (for LLM agents)."""
        return json.dumps([describe_action(getattr(cls, name)) for name in cls.action_names()])

    def _on_execute_method(self, request: Any, response: Any) -> Any:
        response.success, response.error_msg, response.response_json = False, "", ""
        name = request.name
        method = find_component_action(type(self), name)
        if method is None:
            response.error_msg = (f"'{name}' is not a @component_action of component '{self.component_name}'; "
                                  f"its actions are: {', '.join(self.action_names())}")
            return response
        try:
            kwargs = json.loads(request.kwargs_json) if request.kwargs_json.strip() else {}
        except ValueError as exc:
            response.error_msg = f"'{name}': kwargs_json is not valid JSON ({exc})"
            return response
        if not isinstance(kwargs, dict):
            response.error_msg = f"'{name}': kwargs_json must be a JSON object, got {request.kwargs_json[:60]}"
            return response
        if method._action_active and self.lifecycle_state != "active":
            response.error_msg = (f"'{name}' needs component '{self.component_name}' active; "
                                  f"it is {self.lifecycle_state}")
            return response
        try:
            result = getattr(self, name)(**kwargs)
        except Exception as exc:
            self.get_logger().error(f"component '{self.component_name}': action '{name}' raised "
                                    f"{type(exc).__name__}: {exc}")
            response.error_msg = f"'{name}' raised {type(exc).__name__}: {exc}"
            return response
        try:
            response.response_json = json.dumps(to_json_value(result))
        except (TypeError, ValueError) as exc:
            response.error_msg = f"'{name}' returned a result that is not JSON-serializable: {exc}"
            return response
        response.success = result is not False
        if result is False:
            response.error_msg = f"'{name}' returned False"
        return response
