"""`BaseComponent`: an rclpy lifecycle node that runs a loop, reports its health and recovers.

Construct it anywhere (no rclpy needed yet); `init_node(context=...)` creates the node. From
then on it publishes ``ros_sugar_msgs/ComponentStatus`` on ``<name>/status`` at
``config.status_rate`` (a heartbeat, in every lifecycle state) and at once on every change of
level, serves ``<name>/execute_method`` for its ``@component_action`` methods, and drives its
`FallbackChain` while ACTIVE. Lifecycle transitions work through the standard
``lifecycle_msgs`` services, so any ROS tool can drive it.

Clocks (docs/time.md): the steps and the ages of `topics` follow the node's ROS clock (``/clock``
with ``use_sim_time``); the heartbeat, the hang watchdog and the fallbacks follow the steady clock.

Threads (one design for "keep up with the inputs" and "survive a hung step"):

- The executor thread runs only short callbacks: input subscriptions (into `topics`), the
  heartbeat, the fallback tick and the services. Spin the component on a single-threaded
  executor (rclpy's ``MultiThreadedExecutor`` loses most of a 1 kHz topic); nothing here
  needs more executor threads.
- `_execution_step` runs at ``config.loop_rate`` while ACTIVE on a thread of its own
  (`StepLoop`). A step that raises is a component-level failure (logged once per distinct
  error per interval); a step running longer than ``config.step_timeout`` is reported as
  "step hung for N s" on the status topic while the heartbeat and services go on.
- Fallback actions, ``execute_method`` calls and lifecycle transitions requested over ROS run
  on three `ActionRunner` pools of their own, so that callers on the ROS graph cannot starve
  the recovery. Fallbacks and calls have a deadline (``config.action_timeout``); a transition
  cannot be abandoned half-way, so it has none: a transition callback running longer than
  ``config.step_timeout`` is reported on the status topic, as a hung step is. The services
  answer when the work is done, without holding the executor (their callbacks are coroutines
  that await the job).
- Transitions are serialized: a caller of `start()` while another thread is mid-transition
  waits for it and gets the true outcome.

Fallbacks run only while ACTIVE: a component that was deactivated (by an operator, an event
or a lifecycle tool) stays so, and a deactivate, cleanup or shutdown that does not come from
a fallback action of its own cancels the recovery in progress. A fallback action past its
deadline is over too: if its thread ever returns, its answer is discarded and a lifecycle
transition it asks for, by any way (``self.restart()``, rclpy's ``trigger_deactivate()``), fails,
as one of a cancelled recovery does; so the next attempt, which runs on a fresh worker beside the
stuck thread (a Python thread cannot be killed), is the only one that can act on the lifecycle.
"""

from __future__ import annotations

import json
import logging
import threading
import time
import traceback
from collections.abc import Callable
from typing import Any

from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ros_sugar_msgs.msg import ComponentStatus, RecoveryEpisode
from ros_sugar_msgs.srv import ExecuteMethod

from .._shown import shown
from ..errors import InvalidConfig, InvalidState
from ..io.names import node_name_error
from ..io.topic import Topic
from ..utils.component_action import component_action, describe_action, find_component_action
from .action import ActionContext
from .action_runner import ActionRunner
from .component_calls import execute_method
from .component_fallbacks import FallbackDriver
from .config import BaseComponentConfig
from .error_throttle import ErrorThrottle
from .fallbacks import ComponentFallbacks, FallbackChain, bind_fallbacks
from .monitor_silence import watch_monitor
from .recovery_record import RECOVERIES_DEPTH, RECOVERIES_TOPIC, EpisodeRecord
from .ros_clock import RecipeClock, steady_clock
from .spin_thread import is_spun
from .status import HealthStatus, StatusSnapshot, new_instance_id
from .step_loop import StepLoop
from .topic_cache import TopicCache

RECOVERIES_QOS = QoSProfile(depth=RECOVERIES_DEPTH, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                            reliability=ReliabilityPolicy.RELIABLE)  # sugar/recoveries: late readers get the last
_log = logging.getLogger(__name__)
DESTROY_WAIT = 1.0  # seconds destroy_node waits for a transition in progress (a hung one is left behind)


class BaseComponent(FallbackDriver):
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
        problem = node_name_error(component_name)
        if problem is not None:
            raise InvalidConfig(f"component name {component_name!r} is not a valid ROS node name: {problem}")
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

    @property
    def status_topic(self) -> Topic:
        """``<name>/status`` (``ComponentStatus``, the heartbeat), for events on this component's health:
        ``Event(component.status_topic.msg.status == ComponentStatus.STATUS_FAILURE_ALGORITHM_LEVEL)``.
        Its data goes stale after ``config.heartbeat_timeout``, so a silent component's last status is unknown."""
        return Topic(name=f"{self.component_name}/status", msg_type=ComponentStatus,
                     data_timeout=self.config.heartbeat_timeout)

    # --- node set-up ---------------------------------------------------------------------------
    def init_node(self, *, context: Any = None, **node_kwargs: Any) -> None:
        """Create the ROS node (in `context`); the component is then UNCONFIGURED."""
        if self._node_started:
            raise InvalidState(f"component '{self.component_name}' already has a node")
        LifecycleNode.__init__(self, self.component_name, context=context, **node_kwargs)
        self._node_started = True
        if self.get_name() != self.component_name:  # renamed by a `-r __node:=...` remap
            self.component_name = self.health_status.component_name = self.get_name()
        name = self.component_name
        logger = self.get_logger()
        self._alive = True  # until destroy_node: nothing is published after it
        self._publish_lock = threading.Lock()
        self._transition_lock = threading.RLock()
        self.last_transition_error = ""  # why the last transition failed ("" when it succeeded)
        self._errors = ErrorThrottle()
        self._fallback_runner = ActionRunner(f"{name}-fallbacks", workers=1, queue_size=1, logger=logger)
        self._call_runner = ActionRunner(f"{name}-calls", workers=2, logger=logger)
        self._lifecycle_runner = ActionRunner(f"{name}-lifecycle", workers=1, queue_size=8, logger=logger)
        # docs/time.md: steps and input ages on the ROS clock (/clock in simulation), heartbeat and fallbacks steady
        self._recipe_clock = RecipeClock(self)
        self.topics.clock = self._recipe_clock.now
        self._loop = StepLoop(self._step_once, self.config.loop_rate, name, clock=self._recipe_clock.now)
        self._recipe_clock.on_change(self._loop.poke)
        self._transition_started: tuple[str, float] | None = None  # the transition callback in progress
        self._hung_reports: dict[str, StatusSnapshot] = {}  # "step"/"transition" -> the failure reported
        self._reentrant = ReentrantCallbackGroup()
        self._wrap_transition_callbacks()
        self._serve_change_state_off_the_executor()
        self._fallbacks = bind_fallbacks(self._fallbacks, self)
        self.instance_id = new_instance_id()
        self._status_pub = self.create_publisher(ComponentStatus, f"{name}/status", 10)
        self._recovery_pub = self.create_publisher(RecoveryEpisode, RECOVERIES_TOPIC, RECOVERIES_QOS)
        self._heartbeat = self.create_timer(1.0 / self.config.status_rate, self._heartbeat_tick,
                                            clock=steady_clock())
        self.health_status.subscribe(self._publish_status)
        self.create_service(ExecuteMethod, f"{name}/execute_method", self._on_execute_method,
                            callback_group=self._reentrant)
        self._chain_lock = threading.Lock()
        self._chain = FallbackChain(self._fallbacks, self.config.fallback_backoff, self.config.recovery,
                                    component=name, on_record=self._publish_record)
        self._attempt = 0  # id of the fallback attempt out: a cancelled or timed-out attempt's late
        # answer is ignored, and the lifecycle requests of its thread are refused
        self._in_fallback = threading.local()  # set on the thread running a fallback attempt
        self.action_context = ActionContext(node=self, topics=self.topics, timeout=self.config.action_timeout)
        for action in self._fallbacks.actions():
            action.prepare(self.action_context)
        self._fallback_timer = self.create_timer(1.0 / self.config.fallback_rate, self._fallback_tick,
                                                 clock=steady_clock())
        self.monitor_silence = watch_monitor(self)  # the reverse heartbeat (core.monitor_silence), if configured
        logger.info(f"component '{name}' ready")

    def destroy_node(self) -> None:
        if is_spun(self):  # never destroyed under a live spin (`spin_thread`): left, and said so
            self.get_logger().warning(f"component '{self.component_name}': not destroyed: its spin thread is still "
                                      "running (a callback did not return)")
            return
        if self._node_started:
            # a transition in progress finishes first; one that hangs is waited for DESTROY_WAIT at most, so
            # that a signal ends the process in time whatever action_timeout is (the loop is closed, so a
            # transition that outlives the node does not start steps on it)
            locked = self._transition_lock.acquire(timeout=min(self.config.action_timeout, DESTROY_WAIT))
            try:
                with self._publish_lock:
                    self._alive = False
                self._loop.close()
                self._recipe_clock.close()
                for runner in self._runners():
                    runner.shutdown()
            finally:
                if locked:
                    self._transition_lock.release()
        super().destroy_node()

    def _runners(self) -> tuple[ActionRunner, ...]:
        return self._fallback_runner, self._call_runner, self._lifecycle_runner

    @property
    def hung_actions(self) -> int:
        """Fallback actions and execute_method calls still running past their deadline."""
        return sum(runner.hung for runner in self._runners())

    def _transition_over(self) -> None:
        self._hang_over("transition")

    async def _on_execute_method(self, request: Any, response: Any) -> Any:
        return await execute_method(self, request, response)

    # --- the loop (on its own thread) ------------------------------------------------------------
    def _execution_step(self) -> None:
        """One step of the component's work, at ``config.loop_rate`` while ACTIVE. Override it."""

    def _step_once(self) -> None:
        try:
            self._execution_step()
        except BaseException as exc:  # SystemExit too: the step thread is ours, and must go on
            where = traceback.extract_tb(exc.__traceback__)[-1]
            text = f"execution step raised {type(exc).__name__}: {shown(exc, str)}"  # bounded, never raising
            line = self._errors.admit((type(exc), where.filename, where.lineno), text, time.monotonic())
            if line is not None:
                self.get_logger().error(f"component '{self.component_name}': {line}")
            self.health_status.set_fail_component(msg=text)
        finally:
            self._hang_over("step")

    # --- health ----------------------------------------------------------------------------------
    def _heartbeat_tick(self) -> None:
        now = time.monotonic()
        self._watch("step", "step", self._loop.overrun(now))
        transition = self._transition_started
        if transition is not None:
            self._watch("transition", f"transition '{transition[0]}'", now - transition[1])
        self.broadcast_status()

    def _watch(self, kind: str, what: str, overrun: float) -> None:
        """Report `what` as a component-level failure once it has run longer than step_timeout."""
        if overrun > self.config.step_timeout and kind not in self._hung_reports:
            text = f"{what} hung for {overrun:.1f} s (step_timeout {self.config.step_timeout:g} s)"
            self.get_logger().error(f"component '{self.component_name}': {text}")
            self.health_status.set_fail_component(msg=text)
            self._hung_reports[kind] = self.health_status.snapshot

    def _hang_over(self, kind: str) -> None:
        """The hung step or transition came back: the failure it caused is over, unless replaced since."""
        reported = self._hung_reports.pop(kind, None)
        if reported is not None and self.health_status.snapshot == reported:
            self.health_status.set_healthy()

    def _status_msg(self, state: StatusSnapshot) -> ComponentStatus:
        msg = ComponentStatus(status=int(state.level), msg=state.msg, src_topics=list(state.topics),
                              src_components=list(state.components), src_algorithms=list(state.algorithms),
                              instance_id=self.instance_id, lifecycle_state=self.lifecycle_state)
        msg.header.stamp = self.get_clock().now().to_msg()
        return msg

    def _publish_status(self, state: StatusSnapshot) -> None:
        with self._publish_lock:
            if self._alive and self.context.ok():
                self._status_pub.publish(self._status_msg(state))

    def _publish_record(self, record: EpisodeRecord) -> None:
        """A change of the recovery episode: logged, and sent on sugar/recoveries."""
        record.instance_id = self.instance_id
        if record.closed or record.state in ("verifying", "giving_up"):
            self.get_logger().info(f"component '{self.component_name}': recovery episode {record.episode} "
                                   f"{record.state}" + (f": {record.detail}" if record.detail else ""))
        with self._publish_lock:
            if self._alive and self.context.ok():
                self._recovery_pub.publish(record.to_msg(self.get_clock().now().to_msg()))

    # --- lifecycle -------------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        for topic in self.inputs:
            self._input_subscriptions.append(self.create_subscription(
                topic.msg_type, topic.name, self._cache_input(topic.name), topic.qos_profile.to_profile()))
        for topic in self.outputs:  # lifecycle publishers: silent unless ACTIVE, as a ROS lifecycle node's are
            self.publishers_dict[topic.name] = self.create_lifecycle_publisher(topic.msg_type, topic.name,
                                                                               topic.qos_profile.to_profile())
        return TransitionCallbackReturn.SUCCESS

    def _cache_input(self, name: str) -> Callable[[Any], None]:
        def store(msg: Any) -> None:
            self.topics.put(name, msg)

        return store

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._loop.start()
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._loop.stop()
        self._cancel_recovery()
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release_io()
        self._cancel_recovery()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A transition callback raised or returned ERROR: the node goes back to UNCONFIGURED, left as a
        cleanup leaves it (no step runs, no recovery, inputs and outputs released), so a start() begins afresh."""
        self._loop.stop()
        self._release_io()
        self._cancel_recovery()
        return TransitionCallbackReturn.SUCCESS

    def _release_io(self) -> None:
        for sub in self._input_subscriptions:
            self.destroy_subscription(sub)
        self._input_subscriptions.clear()
        for pub in self.publishers_dict.values():
            self.destroy_lifecycle_publisher(pub)
        self.publishers_dict.clear()

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._loop.stop()
        self._cancel_recovery()
        return TransitionCallbackReturn.SUCCESS

    # --- built-in component actions -----------------------------------------------------------
    @component_action
    def start(self) -> bool:
        """Bring the component to ACTIVE (configuring it first if needed)."""
        return self.drive_lifecycle("start")

    @component_action
    def stop(self) -> bool:
        """Bring the component to INACTIVE."""
        return self.drive_lifecycle("stop")

    @component_action
    def restart(self) -> bool:
        """Deactivate, clean up, configure and activate the component again."""
        return self.drive_lifecycle("restart")

    @component_action
    def shutdown(self) -> bool:
        """Finalize the component (the lifecycle shutdown transition); it cannot be started again."""
        return self.drive_lifecycle("shutdown")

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

