"""`Monitor`: the node that evaluates every event and runs what fired; it also watches the components.

Built in two steps, like `BaseComponent`: ``Monitor(...)`` needs no rclpy (it validates the
recipe, its `MonitorOptions`, and decides where each action runs: `_routing`),
``monitor.init_node(context=...)`` makes the rclpy node. Spin it on a single-threaded executor (or
the Events executor, as the ``monitor`` executable does: `_spin.spin_node`): its callbacks are short
and hand over to the engines.

- **Events.** One subscription per topic some event reads, with the topic's QoS; each message goes to
  the `EventDispatcher` with its time on the recipe clock (`RecipeClock`: the ROS clock, docs/time.md),
  which evaluates the events of that topic only. A one-shot wake timer follows `EventDispatcher.wake_at`
  (``hold_for``, ``keep_event_delay``, staleness). Twice a second at most, when it changed, the state of
  every event (why it is not firing) goes out on ``sugar/event_states`` (`event_states`).
- **Actions.** A firing's actions run in order, each with a deadline (``action_timeout``) and an
  `ActionContext` whose ``topics`` is the firing's snapshot: on a worker of the `ActionRunner` (its queue
  bounded: `ACTION_QUEUE`, drops counted), or inline on the executor thread when it has been seen to be
  short (`_inline.InlinePolicy`, ``inline_budget``). An action aimed at an unreachable component of
  another host fails at once (`partition`). Every outcome is published as one ``EventTrace`` on
  ``sugar/events`` (durable) and logged at most once a second per event (`FiringLog`).
- **Health, its own heartbeat, /diagnostics**: `MonitorHealth` (`_monitor_health`).

Every name it uses is relative (it resolves in the recipe's namespace) but ``/diagnostics``; a status or
request of another recipe (its id: `ros_sugar.core.recipe_id`) is ignored with one ERROR line
(docs/design.md). Parameters (`from_parameters`, docs/parameters.md): ``events``, ``actions``,
``allowed_functions``, ``components`` and every `MonitorOptions` field, read once and declared read-only.
"""

from __future__ import annotations

import functools
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import rclpy.logging
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from ros_sugar import actions as builtins
from ros_sugar.actions import RESPAWN_TOPIC
from ros_sugar.core import Action, ActionContext, Event, EventDispatcher, Firing
from ros_sugar.core.action import allowlist
from ros_sugar.core.action_runner import ActionRunner, Job, RunnerFull, Status
from ros_sugar.core.base_component import RECOVERIES_QOS
from ros_sugar.core.recipe_id import env_recipe_id
from ros_sugar.core.recovery_record import RECOVERIES_TOPIC
from ros_sugar.core.ros_clock import RecipeClock, steady_clock
from ros_sugar.core.spin_thread import is_spun
from ros_sugar.core.status import new_instance_id
from ros_sugar.errors import InvalidAction, InvalidConfig, InvalidState

from ._backpressure import DropTally, FiringLog
from ._inline import INLINE_BUILTINS, InlinePolicy
from ._log import HotLogger
from ._monitor_health import MonitorHealth, diagnostics_label
from ._monitor_params import PARAMETERS, monitor_arguments
from ._parameter_reader import misspelled_parameters, parameter_reader
from ._routing import Route, route
from ._trace_values import json_text, values_json
from ._wake_timer import WakeTimer
from .event_polling import EventPolling
from .event_states import EventStates
from .health import HealthWatch, RestartPolicy
from .health_episodes import HealthEpisodes
from .monitor_options import SEVERITIES, MonitorOptions
from .monitor_topics import (
    ACTION_QUEUE,
    DIAGNOSTICS_PERIOD,
    DIAGNOSTICS_TOPIC,
    EVENTS_QOS,
    EVENTS_TOPIC,
    HEARTBEAT_RATE,
    STARTED_QOS,
    STARTED_TOPIC,
)
from .partition import UNREACHABLE, Partitions
from .recording import Recorder
from .recovery_tally import RecoveryTally

__all__ = ["EVENTS_QOS", "EVENTS_TOPIC", "HEARTBEAT_RATE", "RECOVERIES_TOPIC", "RESPAWN_TOPIC", "STARTED_QOS",
           "STARTED_TOPIC", "Monitor"]

_NS = 1_000_000_000


def _actions_of(event: Any, value: Any) -> list[Action]:
    if not isinstance(event, Event):
        raise InvalidAction(f"events_actions keys must be Events, got {event!r:.60} ({type(event).__name__})")
    items = value if isinstance(value, (list, tuple)) else [value]
    for item in items:
        if not isinstance(item, Action):
            raise InvalidAction(f"event '{event.name}': expected an Action or a list of Actions, "
                                f"got {item!r:.60} ({type(item).__name__})")
    return list(items)


def _one_line(text: str) -> str:
    return " ".join(text.split())


class Monitor(MonitorHealth):
    """``Monitor("monitor", events_actions={event: action | [actions]}, components={name: heartbeat_timeout})``.

    ``component_instances`` (threaded mode): components in this process, by name; their
    methods are called directly. ``allowed_functions`` is the allowlist the parameters were
    loaded with (kept as the read-only parameter). ``action_timeout``: seconds each action has.
    ``record``: the path of an MCAP file to write the messages of the events' topics and the
    ``/sugar/events`` traces to (`ros_sugar_monitor.recording`), for ``sugar replay`` and Foxglove;
    ``record_chunk_seconds``: a chunk of it is written at most that long after its first message.
    ``inline_budget``: seconds; an action seen to return within it runs on the executor thread, not handed
    to a worker (`ros_sugar_monitor._inline`); 0: every action on a worker.
    """

    def __init__(
        self,
        node_name: str = "monitor",
        *,
        events_actions: Mapping[Event, Action | Sequence[Action]] | None = None,
        components: Mapping[str, float] | None = None,
        allowed_functions: Sequence[str] = (),
        health_policy: RestartPolicy | None = None,
        component_instances: Mapping[str, Any] | None = None,
        action_timeout: float | None = None,
        record: str | None = None,
        recipe_id: str | None = None,
        record_chunk_seconds: float | None = None,
        inline_budget: float | None = None,
        options: MonitorOptions | None = None,
    ) -> None:
        if not isinstance(node_name, str) or not node_name:
            raise InvalidConfig(f"monitor name must be a non-empty string, got {node_name!r}")
        given: dict[str, Any] = {k: v for k, v in (("health_policy", health_policy), ("action_timeout", action_timeout),
                                   ("record", record), ("record_chunk_seconds", record_chunk_seconds),
                                   ("inline_budget", inline_budget)) if v is not None}
        if options is None:
            options = MonitorOptions.checked(f"monitor '{node_name}'", InvalidConfig, **given)
        elif not isinstance(options, MonitorOptions) or given:
            raise InvalidConfig(f"monitor '{node_name}': options must be a MonitorOptions, given instead of "
                                "health_policy, action_timeout, record, record_chunk_seconds and inline_budget; got "
                                f"{options!r:.80}" + (f" beside {', '.join(sorted(given))}" if given else ""))
        self.options = options
        self.monitor_name = node_name
        events_actions = dict(events_actions or {})
        instances = dict(component_instances or {})
        self.allowed_functions = tuple(sorted(allowlist(list(allowed_functions))))
        recipe = {event: _actions_of(event, value) for event, value in events_actions.items()}
        self._dispatcher = EventDispatcher(  # refuses an event twice, a topic of two types
            (e for e in recipe if not e.is_generic),
            also_read=[t for e, acts in recipe.items() if not e.is_generic for a in acts for t in a.topics.values()])
        self._polling = EventPolling(e for e in recipe if e.is_generic)  # generic: polled
        self._topics = _merged_topics(self._dispatcher.topics, self._polling.poller.topics)
        self._routes: dict[str, tuple[Route, ...]] = {
            event.id: tuple(route(event, action, instances) for action in acts) for event, acts in recipe.items()}
        self._components = dict(components or {})
        self._policy = options.health_policy or RestartPolicy()
        HealthWatch(self._components, started_at=0.0, policy=self._policy)  # validates now
        self._instances = instances
        self.action_timeout = options.action_timeout
        self.record = None if options.record is None else Path(options.record)
        self.record_chunk_seconds = options.record_chunk_seconds
        self._inline = InlinePolicy(options.inline_budget)
        for event_id, routes in self._routes.items():
            for i, r in enumerate(routes):
                if r.remote is not None:  # a request sent: returns at once
                    self._inline.always((event_id, i))
                elif r.action.builtin is not None and r.action.name not in INLINE_BUILTINS:  # waits for an answer
                    self._inline.never((event_id, i))
        self._recorder: Recorder | None = None
        self._node_started = False
        self._parameter_values: dict[str, str] = {}
        self.sugar_recipe_id = env_recipe_id() if recipe_id is None else recipe_id  # "" : no recipe known

    # --- read-only views -----------------------------------------------------------------------------
    @property
    def events(self) -> tuple[Event, ...]:
        return self._dispatcher.events + self._polling.events

    def routes(self, event: Event) -> tuple[Route, ...]:
        """Where each action of `event` runs (a description: nothing runs)."""
        return self._routes[event.id]

    # --- from the parameters ---------------------------------------------------------------------------
    @classmethod
    def from_parameters(cls, context: Any = None, **node_kwargs: Any) -> Monitor:
        """The Monitor its ROS parameters describe (docs/parameters.md), with its node made in `context`."""
        reader = parameter_reader(context, "monitor")
        try:
            for line in misspelled_parameters(reader.get_parameters_by_prefix(""), PARAMETERS):
                reader.get_logger().warning(line)
            values = {name: reader.get_parameter(name).value for name in PARAMETERS if reader.has_parameter(name)}
            name = reader.get_name()
        finally:
            reader.destroy_node()
        monitor = cls(name, **monitor_arguments(values))
        monitor._parameter_values = {k: v for k, v in values.items() if isinstance(v, str)}
        monitor.init_node(context=context, **node_kwargs)
        return monitor

    # --- node set-up --------------------------------------------------------------------------------------
    def init_node(self, *, context: Any = None, **node_kwargs: Any) -> None:
        """Create the node: publishers, subscriptions, timers; actions prepared before any message is read."""
        if self._node_started:
            raise InvalidState(f"monitor '{self.monitor_name}' already has a node")
        from diagnostic_msgs.msg import DiagnosticArray

        from ros_sugar_msgs.msg import ComponentStatus, EventTrace, RecoveryEpisode

        Node.__init__(self, self.monitor_name, context=context, **node_kwargs)
        self._node_started = True
        self.monitor_name = self.get_name()
        logger = self.get_logger()
        if self.options.log_level is not None:  # its own logger only: the components in its process keep theirs
            rclpy.logging.set_logger_level(logger.name, SEVERITIES[self.options.log_level])
        self._hot_log = HotLogger(logger)  # the lines of each firing: rclpy's logger costs 0.2 ms a line
        self._alive = True
        self._publish_lock = threading.Lock()
        self._counts_lock = threading.Lock()
        self.actions_run = 0
        self.action_failures = 0
        self._dropped_told = 0  # dropped actions already reflected in /diagnostics' level
        self._evaluation_s = 0.0  # seconds spent in the dispatcher on messages, for /diagnostics
        self._runner = ActionRunner(f"{self.monitor_name}-actions", workers=4, queue_size=ACTION_QUEUE, logger=logger)
        self._drops = DropTally(DIAGNOSTICS_PERIOD)
        self._firing_log = FiringLog(DIAGNOSTICS_PERIOD)  # actions not queued: counted, told once per second per event
        self._restart_runner = ActionRunner(f"{self.monitor_name}-restarts", workers=1,
                                            queue_size=max(8, len(self._components)), logger=logger)
        self.action_context = ActionContext(node=self, topics=self._dispatcher.cache, timeout=self.action_timeout)
        # the whole restart (its get_state probes and four transitions) within 90% of the restart's deadline:
        # a dead component's missing service is a clean ServiceTimeout before it, not a hung restart
        self._restart_context = ActionContext(node=self, timeout=self._policy.lifecycle_deadline * 0.9,
                                              resources=self.action_context.resources)
        for name in self._parameter_values:
            self.declare_parameter(name, self._parameter_values[name], ParameterDescriptor(read_only=True))
        for routes in self._routes.values():
            for r in routes:
                r.action.prepare(self.action_context)
                if r.service is not None:
                    from ros_sugar_msgs.srv import ExecuteMethod

                    self.action_context.client(ExecuteMethod, r.service)
        self._trace_pub = self.create_publisher(EventTrace, EVENTS_TOPIC, EVENTS_QOS)
        self._events_topic = self._trace_pub.topic_name  # resolved, in the namespace
        namespace = self.get_namespace().strip("/")
        self._label = functools.partial(diagnostics_label, namespace)  # as diagnostics give it: <namespace>/<name>
        if self._components and self._policy.respawn:
            builtins.request_publisher(self.action_context, RESPAWN_TOPIC)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self._health_lock = threading.Lock()
        self._health = HealthWatch(self._components, started_at=time.monotonic(), policy=self._policy,
                                   remote=dict(self.options.hosts))
        self._partitions = Partitions(dict(self.options.hosts))  # docs/multihost.md
        self._episodes = HealthEpisodes()
        self._tally = RecoveryTally()
        self._ignored: set[tuple[str, str]] = set()  # (component, instance) logged once
        self._strangers: set[tuple[str, str]] = set()  # (component, instance of another recipe) logged once
        self._levels: dict[str, int] = {}  # the last failure level each component reported
        self.instance_id = new_instance_id()
        # a health callback later than this after the previous one: the Monitor was not running
        self._freeze_after = 1.0 / HEARTBEAT_RATE + min(self._components.values(), default=float("inf"))
        self._last_ran = time.monotonic()
        self.frozen_for: list[float] = []  # the stale periods noticed, seconds
        self._status_pub = self.create_publisher(ComponentStatus, f"{self.monitor_name}/status", 10)
        self._recoveries_pub = self.create_publisher(RecoveryEpisode, RECOVERIES_TOPIC, RECOVERIES_QOS)
        # docs/time.md: events on the ROS clock (/clock in simulation), a /clock that stops or jumps back reported;
        # health, heartbeat and /diagnostics on the steady clock
        self._recipe_clock = RecipeClock(self, report=True)
        self._dispatcher.set_clock(self._recipe_clock.now)
        self._event_wake = WakeTimer(self, self._on_event_wake, self._recipe_clock.now)
        self._recipe_clock.on_jump_back(self._event_wake.rearm)
        self._health_wake = WakeTimer(self, self._check_health, clock=steady_clock())
        for topic in self._topics.values():
            self.create_subscription(topic.msg_type, topic.name, self._on_message_of(topic.name),
                                     topic.qos_profile.to_profile())
        if self.record is not None:
            self._recorder = Recorder(self.record, {**{t.name: t.msg_type for t in self._topics.values()},
                                                    self._events_topic: EventTrace,
                                                    self._recoveries_pub.topic_name: RecoveryEpisode},
                                      chunk_seconds=self.record_chunk_seconds, log=logger.error)
            logger.info(f"monitor '{self.monitor_name}' records to {str(self._recorder.path)!r}")
        for name in self._components:
            self.create_subscription(ComponentStatus, f"{name}/status", self._on_status_of(name), 10)
        from std_msgs.msg import String

        self.create_subscription(RecoveryEpisode, RECOVERIES_TOPIC, self._on_recovery, 100)
        # the last: the Launcher waits on it
        self.create_subscription(String, STARTED_TOPIC, self._on_started, STARTED_QOS)
        self.create_timer(DIAGNOSTICS_PERIOD, self._on_diagnostics_tick, clock=steady_clock())
        self.create_timer(1.0 / HEARTBEAT_RATE, self._on_heartbeat_tick, clock=steady_clock())
        self._polling.attach(self, on_firing=self._fired, timeout=self.action_timeout,
                             make_wake=lambda tick: WakeTimer(self, tick, self._recipe_clock.now),
                             resources=self.action_context.resources, clock=self._recipe_clock.now)
        self._polling.start()
        self._event_states = EventStates(self, self._dispatcher, self._polling.events, self._publish_lock,  # sugar web
                                         clock=self._recipe_clock.now)
        self._check_health()
        logger.info(f"monitor '{self.monitor_name}' ready: {len(self.events)} event(s) on "
                    f"{len(self._topics)} topic(s), {len(self._components)} component(s) watched")

    def destroy_node(self) -> None:
        if not self._node_started:
            return
        if is_spun(self):  # never destroyed under a live spin (`spin_thread`): left, and said so
            self.get_logger().warning("monitor: not destroyed: its spin thread is still running (a callback did not "
                                      "return)")
            return
        with self._publish_lock:
            self._alive = False
        self._runner.shutdown()
        self._restart_runner.shutdown()
        self._polling.shutdown()
        self._recipe_clock.close()
        if self._recorder is not None:
            self._recorder.close()
        super().destroy_node()

    # --- events: callbacks hand over to the dispatcher -------------------------------------------------
    def _on_message_of(self, topic_name: str) -> Callable[[Any], None]:
        def on_message(msg: Any) -> None:
            now = self._recipe_clock.now()
            self._polling.on_message(topic_name, msg, now)
            if self._recorder is not None:
                self._recorder.message(topic_name, msg, time.monotonic())
            began = time.perf_counter()
            firings = self._dispatcher.on_message(topic_name, msg, now)
            self._evaluation_s += time.perf_counter() - began  # the executor thread only: no lock
            for firing in firings:
                self._fired(firing)
            self._event_wake.at(self._dispatcher.wake_at())

        return on_message

    def _on_event_wake(self) -> None:
        for firing in self._dispatcher.on_tick(self._recipe_clock.now()):
            self._fired(firing)
        self._event_wake.at(self._dispatcher.wake_at())

    def _fired(self, firing: Firing) -> None:
        event = firing.event
        unlogged = self._firing_log.due(event.name, firing.now)  # at most one line a second per event
        if unlogged is not None:
            values = ", ".join(f"{k}={json_text(v)}" for k, v in firing.values.items())
            self._hot_log.info(f"event '{event.name}' fired" + (f": {values}" if values else "")
                               + (f" ({unlogged} more firing(s) since its last line)" if unlogged else ""))
        routes = self._routes[event.id]
        if routes:
            context = ActionContext(node=self, topics=firing.data, timeout=self.action_timeout,
                                    resources=self.action_context.resources)
            self._run_from(firing, routes, 0, context, self._trigger_stamp(firing))

    def _run_from(self, firing: Firing, routes: tuple[Route, ...], i: int, context: ActionContext,
                  stamp: Any) -> None:
        """Run action `i` of the firing, then (when it is done) the next: in order, each with its own deadline."""
        r = routes[i]
        refused = self._partitions.refuse(r.action.component, f"event '{firing.event.name}' -> {r.label}")
        inline = self._inline.inline((firing.event.id, i))
        try:
            if refused is not None:  # its component is unreachable: fails at once, nothing sent or queued
                raise RunnerFull(refused)
            run = self._runner.run_inline if inline else self._runner.submit
            job = run(lambda: r.run(context), label=r.label, timeout=self.action_timeout)
        except RunnerFull as exc:
            self._outcome(firing, r, stamp, None, str(exc))
        else:
            job.add_done_callback(lambda done: self._action_done(firing, routes, i, context, stamp, done, inline))
            return
        if i + 1 < len(routes):
            self._run_from(firing, routes, i + 1, context, stamp)

    def _action_done(self, firing: Firing, routes: tuple[Route, ...], i: int, context: ActionContext,
                     stamp: Any, job: Job, inline: bool = False) -> None:
        if job.status is Status.CANCELLED:
            return  # shutting down
        waited = (job.ran_for or 0.0) - (job.cpu_for or 0.0)
        if self._inline.ran((firing.event.id, i), None if job.status is Status.TIMEOUT else job.ran_for, inline,
                            waited):
            self._hot_log.warning(f"event '{firing.event.name}': action '{routes[i].label}' took "
                                  f"{(job.ran_for or 0.0) * 1e3:.1f} ms on the executor thread (budget "
                                  f"{self._inline.budget * 1e3:g} ms): back to a worker thread until it is seen fast "
                                  "again (said once)")
        self._outcome(firing, routes[i], stamp, job, _one_line(job.describe()))
        if i + 1 < len(routes):
            self._run_from(firing, routes, i + 1, context, stamp)

    def _outcome(self, firing: Firing, r: Route, stamp: Any, job: Job | None, outcome: str) -> None:
        from ros_sugar_msgs.msg import EventTrace

        event = firing.event
        success = job is not None and job.status is Status.SUCCEEDED
        latency = self._recipe_clock.now() - firing.now
        with self._counts_lock:
            self.actions_run += 1
            self.action_failures += 0 if success else 1
            told = (None if job is not None or outcome.startswith(UNREACHABLE)
                    else self._drops.dropped(event.name, outcome, time.monotonic()))
        if job is None and told is None and outcome.startswith(UNREACHABLE):
            self._hot_log.error(f"event '{event.name}': action {outcome}")
        elif job is None:
            if told is not None:  # a drop: one line per interval per event, not one per drop
                self._hot_log.error(told)
        elif success:  # traced on /sugar/events; a line only at DEBUG
            self._hot_log.debug(f"event '{event.name}': action {outcome} ({latency * 1e3:.1f} ms after the trigger)")
        else:
            self._hot_log.error(f"event '{event.name}': action {outcome}")
        trace = EventTrace(event_name=event.name, event_id=event.id, values_json=values_json(firing.values),
                           action_name=r.label, success=success, outcome=outcome, latency_s=latency)
        trace.trigger_stamp = stamp
        with self._publish_lock:
            if self._alive and self.context.ok():
                trace.header.stamp = self.get_clock().now().to_msg()
                self._trace_pub.publish(trace)
                if self._recorder is not None:
                    self._recorder.message(self._events_topic, trace, time.monotonic())

    def _trigger_stamp(self, firing: Firing) -> Any:
        """The triggering message's header stamp, else when it was received (on the node's clock)."""
        msg = firing.data.get(firing.topic) if firing.topic is not None else None
        header = getattr(msg, "header", None)
        stamp = getattr(header, "stamp", None)
        if stamp is not None and (stamp.sec or stamp.nanosec):
            return stamp
        from builtin_interfaces.msg import Time

        ago = max(0.0, self._recipe_clock.now() - firing.now)
        ns = self.get_clock().now().nanoseconds - int(ago * _NS)  # plain ints: a Duration and a Time cost 2x
        return Time(sec=ns // _NS, nanosec=ns % _NS)


def _merged_topics(*groups: Mapping[str, Any]) -> dict[str, Any]:
    """Every topic some event or check reads, once; one name read as two types is refused."""
    merged: dict[str, Any] = {}
    for group in groups:
        for name, topic in group.items():
            known = merged.setdefault(name, topic)
            if known.msg_type is not topic.msg_type:
                raise InvalidConfig(f"topic '{name}' is read as {known.type_name} by an event and as "
                                    f"{topic.type_name} by the check of another")
    return merged


