"""`BaseComponent`: an rclpy lifecycle node that runs a loop, reports its health and recovers.

Construct it anywhere (no rclpy needed yet); `init_node(context=...)` creates the node. From
then on it publishes ``ros_sugar_msgs/ComponentStatus`` on ``<name>/status`` at
``config.status_rate`` (a heartbeat, in every lifecycle state) and at once on every change of
level, serves ``<name>/execute_method`` for its ``@component_action`` methods, and drives its
`FallbackChain` while ACTIVE. Lifecycle transitions work through the standard
``lifecycle_msgs`` services, so any ROS tool can drive it.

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
import math
import threading
import time
import traceback
from collections.abc import Callable
from typing import Any

import attrs
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from ros_sugar_msgs.msg import ComponentStatus, RecoveryEpisode
from ros_sugar_msgs.srv import ExecuteMethod

from .. import _json as J
from .._shown import shown
from ..errors import InvalidAction, InvalidConfig, InvalidState, SerializationError
from ..io.msg_json import to_json_value
from ..io.names import node_name_error
from ..io.topic import Topic
from ..limits import MAX_DEPTH, nesting_depth
from ..utils.component_action import component_action, describe_action, find_component_action
from .action import Action, ActionContext
from .action_runner import ActionRunner, Job, RunnerFull, Status
from .config import BaseComponentConfig
from .error_throttle import ErrorThrottle
from .fallbacks import ComponentFallbacks, Fallback, FallbackChain, bind_fallbacks
from .monitor_silence import watch_monitor
from .recovery_record import RECOVERIES_DEPTH, RECOVERIES_TOPIC, EpisodeRecord
from .spin_thread import is_spun
from .status import HealthStatus, StatusLevel, StatusSnapshot, new_instance_id
from .step_loop import StepLoop
from .topic_cache import TopicCache

RECOVERIES_QOS = QoSProfile(depth=RECOVERIES_DEPTH, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                            reliability=ReliabilityPolicy.RELIABLE)  # sugar/recoveries: late readers get the last
_log = logging.getLogger(__name__)
_SETTERS = {"on_any_fail": "on_fail", "on_system_fail": "on_system_fail", "on_component_fail": "on_component_fail",
            "on_algorithm_fail": "on_algorithm_fail", "on_giveup": "on_giveup"}  # fallbacks slot -> its setter
DESTROY_WAIT = 1.0  # seconds destroy_node waits for a transition in progress (a hung one is left behind)
MAX_KWARGS_JSON = 65536  # bytes of an execute_method request's kwargs_json
LIFECYCLE_VERBS = ("start", "stop", "restart", "shutdown")
_JOB_OUTCOMES = {Status.RAISED: "raised", Status.TIMEOUT: "timed_out"}  # a fallback attempt's, in its record
_TRANSITION_CALLBACKS = ("configure", "cleanup", "shutdown", "activate", "deactivate", "error")


class _Refused(Exception):
    """An execute_method request refused before anything ran (the text is the answer)."""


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

    # --- fallbacks ---------------------------------------------------------------------------
    def _with_default(self, fallbacks: ComponentFallbacks | None) -> ComponentFallbacks:
        if fallbacks is not None and not isinstance(fallbacks, ComponentFallbacks):
            raise InvalidConfig(f"component '{self.component_name}': fallbacks must be ComponentFallbacks, "
                                f"got {type(fallbacks).__name__}")
        fallbacks = fallbacks or ComponentFallbacks()
        if fallbacks.on_any_fail is None:  # Sugarcoat's default: keep broadcasting the failure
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

    def _set_fallback(self, slot: str, action: Action | list[Action] | None, max_retries: int | None,
                      fallback: Action | list[Action] | None = None) -> None:
        if fallback is not None:  # the spelling of Sugarcoat's downstream docs
            if action is not None:
                raise InvalidAction(f"component '{self.component_name}': {slot}: give action= or fallback=, not both")
            _log.warning("component '%s': %s(fallback=...) is Sugarcoat's spelling; Sugar's is %s(action=...) "
                         "(accepted)", self.component_name, _SETTERS[slot], _SETTERS[slot])
            action = fallback
        if action is None:
            raise InvalidAction(f"component '{self.component_name}': {_SETTERS[slot]}() needs an action")
        try:
            fallback_ = Fallback(action, max_retries=max_retries)
        except InvalidAction as exc:
            raise InvalidAction(f"component '{self.component_name}': {slot}: {exc}") from exc
        self.fallbacks = attrs.evolve(self._fallbacks, **{slot: fallback_})

    def on_fail(self, action: Action | list[Action] | None = None, max_retries: int | None = None, *,
                fallback: Action | list[Action] | None = None) -> None:
        """Sugarcoat's setter of ``fallbacks.on_any_fail`` (the fallback of any failure level without its own).
        ``fallback=`` is accepted for ``action=`` (the spelling of Sugarcoat's downstream docs), with a warning."""
        self._set_fallback("on_any_fail", action, max_retries, fallback)

    def on_system_fail(self, action: Action | list[Action] | None = None, max_retries: int | None = None, *,
                       fallback: Action | list[Action] | None = None) -> None:
        """Set ``fallbacks.on_system_fail`` (``fallback=``: as for `on_fail`)."""
        self._set_fallback("on_system_fail", action, max_retries, fallback)

    def on_component_fail(self, action: Action | list[Action] | None = None, max_retries: int | None = None, *,
                          fallback: Action | list[Action] | None = None) -> None:
        """Set ``fallbacks.on_component_fail`` (``fallback=``: as for `on_fail`)."""
        self._set_fallback("on_component_fail", action, max_retries, fallback)

    def on_algorithm_fail(self, action: Action | list[Action] | None = None, max_retries: int | None = None, *,
                          fallback: Action | list[Action] | None = None) -> None:
        """Set ``fallbacks.on_algorithm_fail`` (``fallback=``: as for `on_fail`)."""
        self._set_fallback("on_algorithm_fail", action, max_retries, fallback)

    def on_giveup(self, action: Action | list[Action] | None = None, max_retries: int | None = 1, *,
                  fallback: Action | list[Action] | None = None) -> None:
        """Set ``fallbacks.on_giveup``: what runs once every fallback of a failure is exhausted."""
        self._set_fallback("on_giveup", action, max_retries, fallback)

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
        self._loop = StepLoop(self._step_once, self.config.loop_rate, name)
        self._transition_started: tuple[str, float] | None = None  # the transition callback in progress
        self._hung_reports: dict[str, StatusSnapshot] = {}  # "step"/"transition" -> the failure reported
        self._reentrant = ReentrantCallbackGroup()
        self._wrap_transition_callbacks()
        self._serve_change_state_off_the_executor()
        self._fallbacks = bind_fallbacks(self._fallbacks, self)
        self.instance_id = new_instance_id()
        self._status_pub = self.create_publisher(ComponentStatus, f"{name}/status", 10)
        self._recovery_pub = self.create_publisher(RecoveryEpisode, RECOVERIES_TOPIC, RECOVERIES_QOS)
        self._heartbeat = self.create_timer(1.0 / self.config.status_rate, self._heartbeat_tick)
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
        self._fallback_timer = self.create_timer(1.0 / self.config.fallback_rate, self._fallback_tick)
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

    # --- fallback chain --------------------------------------------------------------------------
    def _fallback_tick(self) -> None:
        with self._chain_lock:
            state = self.lifecycle_state
            active = state == "active"
            if not active and (self._chain.record is None or self._chain.record.closed):
                return  # a stopped component stays stopped: no recovery runs
            health = self.health_status.snapshot
            level, detail = health.level, health.msg
            if not active and level is StatusLevel.HEALTHY:  # left inactive by its own fallback action
                level, detail = StatusLevel.FAILURE_COMPONENT_LEVEL, f"{state}, not active"
            action = self._chain.due(level, time.monotonic(), detail=detail, can_act=active)
            if action is None:
                return
            self._attempt += 1
            attempt = self._attempt
        self.get_logger().info(f"component '{self.component_name}': {self.health_status.level.name}, "
                               f"running fallback '{action.label}'")
        try:
            job = self._fallback_runner.submit(lambda: self._run_fallback(action, attempt),
                                               label=f"fallback {action.label}", timeout=self.config.action_timeout)
        except RunnerFull as exc:
            self.get_logger().error(f"component '{self.component_name}': {exc}")
            self._fallback_done(attempt, False)
            return
        job.add_done_callback(lambda done: self._fallback_done(attempt, done.status is Status.SUCCEEDED
                                                               and done.value is True, done))

    def _run_fallback(self, action: Action, attempt: int) -> Any:
        with self._chain_lock:
            if attempt != self._attempt:
                return False  # cancelled between the tick and this thread (an outside stop): not run
        self._in_fallback.attempt = attempt
        try:
            return action.execute(self.action_context)
        finally:
            self._in_fallback.attempt = None

    def _fallback_attempt(self) -> int | None:
        """The fallback attempt this thread is running, if it runs one."""
        return getattr(self._in_fallback, "attempt", None)

    def _fallback_done(self, attempt: int, recovered: bool, job: Job | None = None) -> None:
        if job is not None and job.status is Status.RAISED:
            self.get_logger().error(f"component '{self.component_name}': fallback {job.describe()}")
        with self._chain_lock:
            if attempt != self._attempt:
                return  # cancelled meanwhile (the component was stopped): the answer is moot
            if job is not None and job.status is Status.TIMEOUT:
                self._attempt += 1  # over: what its thread does if it ever returns (a restart...) is refused
            if recovered:
                self.health_status.set_healthy()
            if recovered:
                outcome, detail = "", ""
            elif job is None:
                outcome, detail = "failed", "the fallback runner was busy"
            elif job.status is Status.SUCCEEDED:
                outcome, detail = "failed", f"returned {shown(job.value)}"
            else:
                outcome, detail = _JOB_OUTCOMES.get(job.status, "failed"), job.describe()
            self._chain.done(recovered, time.monotonic(), outcome=outcome, detail=detail)

    def _cancel_recovery(self) -> None:
        """Forget the recovery in progress, unless this transition is one of its own actions."""
        if self._fallback_attempt() == self._attempt:
            return
        with self._chain_lock:
            self._attempt += 1
            self._chain.rearm(time.monotonic())

    # --- lifecycle -------------------------------------------------------------------------------
    @property
    def lifecycle_state(self) -> str:
        """``unconfigured``, ``inactive``, ``active`` or ``finalized`` (or a transition's label)."""
        return str(self._state_machine.current_state[1])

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

    def _wrap_transition_callbacks(self) -> None:
        """rclpy turns an exception in a transition callback into ERROR silently: log it and keep the reason.
        A transition asked, by any way (``trigger_*`` too), from the thread of a fallback attempt that is over
        fails at once: the late thread of a timed-out attempt cannot stop or restart the component under the
        attempt that replaced it, nor cancel that one's episode."""
        for transition in _TRANSITION_CALLBACKS:
            state_id = next(k for k, cb in self._callbacks.items() if cb.__name__ == f"on_{transition}")
            self._callbacks[state_id] = self._reported(transition, self._callbacks[state_id])

    def _reported(self, transition: str, callback: Callable[[LifecycleState], TransitionCallbackReturn]
                  ) -> Callable[[LifecycleState], TransitionCallbackReturn]:
        def run(state: LifecycleState) -> TransitionCallbackReturn:
            attempt = self._fallback_attempt()
            if attempt is not None and attempt != self._attempt:  # a late thread of an attempt that is over
                self.last_transition_error = (f"{transition} asked by a fallback attempt that is over (it timed "
                                              "out, or the component was stopped since)")
                self.get_logger().warning(f"component '{self.component_name}': {self.last_transition_error}: "
                                          "refused")
                return TransitionCallbackReturn.FAILURE
            if transition != "configure" and transition != "activate":
                self._enable_outputs(False, state)  # silent from the start of a deactivate (cleanup, shutdown)
            self._transition_started = (transition, time.monotonic())
            try:
                result = callback(state)
            except Exception as exc:
                self.last_transition_error = f"on_{transition} raised {type(exc).__name__}: {shown(exc, str)}"
                result = TransitionCallbackReturn.ERROR
            else:
                if result != TransitionCallbackReturn.SUCCESS:
                    self.last_transition_error = f"on_{transition} returned {getattr(result, 'name', result)}"
            finally:
                self._transition_started = None
                self._hang_over("transition")
            if (result == TransitionCallbackReturn.SUCCESS and transition == "activate") \
                    or (result != TransitionCallbackReturn.SUCCESS and state.label == "active"):
                self._enable_outputs(True, state)  # ACTIVE (again: a deactivate that failed), whatever on_* call
            if result != TransitionCallbackReturn.SUCCESS:
                self.get_logger().error(f"component '{self.component_name}': transition '{transition}' from "
                                        f"{state.label}: {self.last_transition_error}")
            return result

        return run

    def _enable_outputs(self, enabled: bool, state: LifecycleState) -> None:
        for pub in self.publishers_dict.values():
            (pub.on_activate if enabled else pub.on_deactivate)(state)

    def _serve_change_state_off_the_executor(self) -> None:
        """rclpy runs ChangeState on the executor thread and raises on a transition invalid in the
        current state (leaving the caller without an answer). Run each request on the lifecycle
        runner, serialized with local transitions, and answer success=False on any error."""
        service = self._service_change_state
        handler = service.callback
        service.callback_group = self._reentrant
        self._reentrant.add_entity(service)

        def transition(request: Any, response: Any) -> Any:
            with self._transition_lock:
                return handler(request, response)

        async def serve(request: Any, response: Any) -> Any:
            label = request.transition.label or str(request.transition.id)
            try:
                job = self._lifecycle_runner.submit(lambda: transition(request, response),
                                                    label=f"transition {label}", timeout=math.inf)
            except RunnerFull as exc:
                self.get_logger().error(f"component '{self.component_name}': {exc}")
                response.success = False
                return response
            await self._awaited(job)
            if job.status is not Status.SUCCEEDED:
                self.get_logger().error(f"component '{self.component_name}': {job.describe()} refused in state "
                                        f"{self.lifecycle_state}")
                response.success = False
            return response

        service.callback = serve  # type: ignore[assignment]  # rclpy awaits coroutine callbacks

    async def _awaited(self, job: Job) -> None:
        """Wait for `job` in a coroutine callback, leaving the executor free meanwhile."""
        future = Future()
        executor = self.executor

        def told(_job: Job) -> None:
            future.set_result(None)
            if executor is not None:
                executor.wake()

        job.add_done_callback(told)
        await future

    def _transition(self, name: str) -> bool:
        try:
            result = getattr(self, f"trigger_{name}")()
        except Exception as exc:
            self.last_transition_error = f"{name} is not possible from {self.lifecycle_state} ({exc})"
            self.get_logger().error(f"component '{self.component_name}': {self.last_transition_error}")
            return False
        return bool(result == TransitionCallbackReturn.SUCCESS)

    def drive_lifecycle(self, verb: str) -> bool:
        """Take the lifecycle to where `verb` (start, stop, restart, shutdown) says; True once there.

        What the built-in lifecycle actions call, whatever methods a subclass defines under
        those names. Serialized with every other transition: a second caller waits for the
        first and then sees the state it left.
        """
        if verb not in LIFECYCLE_VERBS:
            raise InvalidAction(f"component '{self.component_name}': unknown lifecycle verb {verb!r}; "
                             f"expected one of {', '.join(LIFECYCLE_VERBS)}")
        with self._transition_lock:
            if not self._alive:
                self.last_transition_error = "the node is destroyed"
                return False
            attempt = self._fallback_attempt()
            if attempt is not None and attempt != self._attempt:
                self.last_transition_error = ("the fallback attempt asking is over (it timed out, or the "
                                              "component was stopped since)")
                self.get_logger().warning(f"component '{self.component_name}': {verb} refused: "
                                          f"{self.last_transition_error}")
                return False
            self.last_transition_error = ""
            if verb != "shutdown" and self.lifecycle_state == "finalized":
                self.last_transition_error = (f"{verb} is not possible: component '{self.component_name}' is "
                                              "finalized (shut down); only a new process can start it again "
                                              "(respawn)")
                self.get_logger().error(self.last_transition_error)
                return False
            if verb == "start":
                ok = self._start()
            elif verb == "stop":
                ok = self._stop()
            elif verb == "restart":
                ok = self._stop() and self._transition("cleanup") and self._start()
            else:
                ok = self.lifecycle_state == "finalized" or self._transition("shutdown")
                ok = ok and self.lifecycle_state == "finalized"
        return ok

    def _start(self) -> bool:
        if self.lifecycle_state == "unconfigured" and not self._transition("configure"):
            return False
        if self.lifecycle_state == "inactive" and not self._transition("activate"):
            return False
        return self.lifecycle_state == "active"

    def _stop(self) -> bool:
        if self.lifecycle_state == "active" and not self._transition("deactivate"):
            return False
        return self.lifecycle_state == "inactive"

    def trigger_configure(self) -> Any:
        with self._transition_lock:
            return super().trigger_configure()

    def trigger_cleanup(self) -> Any:
        with self._transition_lock:
            return super().trigger_cleanup()

    def trigger_activate(self) -> Any:
        with self._transition_lock:
            return super().trigger_activate()

    def trigger_deactivate(self) -> Any:
        with self._transition_lock:
            return super().trigger_deactivate()

    def trigger_shutdown(self) -> Any:
        with self._transition_lock:
            return super().trigger_shutdown()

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

    def _requested_call(self, request: Any) -> Callable[[], Any]:
        """The call an ExecuteMethod request asks for; `_Refused` with the reason if it may not run."""
        name = request.name
        action = find_component_action(type(self), name)
        if action is None:  # the name is the caller's: shown short (a 120 kB name is not echoed whole)
            raise _Refused(f"{shown(name)} is not a @component_action of component '{self.component_name}'; "
                           f"its actions are: {', '.join(self.action_names())}")
        if action._action_active and self.lifecycle_state != "active":
            raise _Refused(f"'{name}' needs component '{self.component_name}' active; it is {self.lifecycle_state}")
        text = request.kwargs_json
        if len(text.encode()) > MAX_KWARGS_JSON:
            raise _Refused(f"'{name}': kwargs_json is {len(text.encode())} bytes; the limit is {MAX_KWARGS_JSON}")
        try:
            kwargs = J.loads(text, f"'{name}': kwargs_json") if text.strip() else {}
        except SerializationError as exc:
            raise _Refused(str(exc)) from exc
        if not isinstance(kwargs, dict):
            raise _Refused(f"'{name}': kwargs_json must be a JSON object, got {text[:60]}")
        if nesting_depth(kwargs) > MAX_DEPTH:
            raise _Refused(f"'{name}': kwargs_json is nested deeper than {MAX_DEPTH} levels")
        method = getattr(self, name)
        return lambda: method(**kwargs)

    async def _on_execute_method(self, request: Any, response: Any) -> Any:
        response.success, response.error_msg, response.response_json = False, "", ""
        try:
            call = self._requested_call(request)
            job = self._call_runner.submit(call, label=f"{self.component_name}.{request.name}",
                                           timeout=self.config.action_timeout)
        except (_Refused, RunnerFull) as exc:
            response.error_msg = str(exc)
            return response
        except Exception as exc:  # whatever else goes wrong, the caller gets an answer and the node lives
            response.error_msg = f"'{request.name[:60]}' could not be handled: {type(exc).__name__}: {exc}"
            self.get_logger().error(f"component '{self.component_name}': execute_method {response.error_msg}")
            return response
        await self._awaited(job)
        if job.status is Status.RAISED:
            self.get_logger().error(f"component '{self.component_name}': action {job.describe()}")
        if job.status not in (Status.SUCCEEDED, Status.FAILED):
            response.error_msg = job.describe()
            return response
        try:
            response.response_json = _result_json(job.value)
        except Exception as exc:  # RecursionError too: the answer goes out, the executor lives
            response.error_msg = f"'{request.name}' returned a result that is not JSON-serializable: {exc}"
            return response
        response.success = job.succeeded
        if not job.succeeded:
            response.error_msg = f"'{request.name}' returned False"
        return response


def _result_json(value: Any) -> str:
    """An execute_method result as JSON; ValueError if it is nested deeper than MAX_DEPTH (a cyclic value is
    infinitely deep), has NaN or infinities, or is not JSON-friendly."""
    if nesting_depth(value) > MAX_DEPTH:
        raise ValueError(f"it is nested deeper than {MAX_DEPTH} levels")
    return json.dumps(to_json_value(value), allow_nan=False)
