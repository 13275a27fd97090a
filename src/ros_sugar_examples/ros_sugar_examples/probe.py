"""The demo's observer: a node on a Context of its own that watches a running recipe from outside.

It reads what any ROS 2 tool could read: ``<component>/status`` (`ComponentStatus`), the Monitor's
``/sugar/events`` (`EventTrace`), the recovery episodes on ``/sugar/recoveries`` (`RecoveryEpisode`:
what each component's own fallbacks did), topic data, ``/rosout`` (the components' and the
Monitor's log lines), and a component's lifecycle state (``<name>/get_state``). Every change it sees goes on a
`timeline` of `Entry`s (seconds since the probe started, a kind, a line of text, fields);
`until(predicate, timeout, what)` waits on its messages (woken by each one, no polling) and says
what it was waiting for when the deadline passes.
"""

from __future__ import annotations

import json
import operator
import threading
import time
from collections.abc import Callable
from typing import Any

import attrs
import rclpy
from lifecycle_msgs.srv import GetState
from rcl_interfaces.msg import Log
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown

from ros_sugar.core.recovery_record import RECOVERIES_TOPIC
from ros_sugar.core.service_call import call_once
from ros_sugar.core.spin_thread import SpinThread
from ros_sugar_monitor.monitor_topics import EVENTS_TOPIC
from ros_sugar_msgs.msg import ComponentStatus, EventTrace, RecoveryEpisode
from ros_sugar_msgs.srv import ExecuteMethod

__all__ = ["LEVELS", "Entry", "Episode", "Firing", "Probe"]

LEVELS = {0: "HEALTHY", 1: "ALGORITHM FAILURE", 2: "COMPONENT FAILURE", 3: "SYSTEM FAILURE", 4: "FAILURE"}
_MATCH = 2.0  # seconds a service client gets to match its server before it is made anew
SILENCE = 1.0  # seconds without a status message that count as a gap in a component's heartbeat
# what rcl publishes /rosout with (reliable, transient local, depth 1000): lines logged before we matched arrive too
_ROSOUT_QOS = QoSProfile(depth=1000, reliability=QoSReliabilityPolicy.RELIABLE,
                         durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
# what a component publishes its recovery episodes with is reliable, volatile, depth 10: a reliable volatile
# reader matches it (and a deeper queue keeps every change of a fast episode)
_RECOVERIES_QOS = QoSProfile(depth=200, reliability=QoSReliabilityPolicy.RELIABLE,
                             durability=QoSDurabilityPolicy.VOLATILE)
_PENDING = ("running", "verifying")  # attempt outcomes that are not final yet
_SHOWN_STATES = ("giving_up", "gave_up", "recovered", "cancelled")  # the episode states put on the timeline


@attrs.frozen
class Entry:
    """One line of the timeline: `kind` is note, status, event, action, log or launcher."""

    t: float
    kind: str
    text: str
    fields: dict[str, Any] = attrs.field(factory=dict)


@attrs.define
class Episode:
    """One recovery episode as its last `RecoveryEpisode` record tells it; times in probe seconds.

    `attempts`: (action, outcome, probe time it started, detail), in order."""

    component: str
    source: str
    instance_id: str
    episode: int
    t0: float
    trigger: str = ""
    state: str = "recovering"
    closed: bool = False
    detail: str = ""
    t_closed: float | None = None
    escalations: list[str] = attrs.Factory(list)
    attempts: list[tuple[str, str, float, str]] = attrs.Factory(list)
    records: int = 0  # records of it received

    @property
    def key(self) -> tuple[str, str, str, int]:
        return self.component, self.source, self.instance_id, self.episode

    def to_dict(self) -> dict[str, Any]:
        return {"component": self.component, "source": self.source, "instance_id": self.instance_id,
                "episode": self.episode, "t": round(self.t0, 4), "trigger": self.trigger, "state": self.state,
                "closed": self.closed, "detail": self.detail,
                "t_closed": None if self.t_closed is None else round(self.t_closed, 4),
                "escalations": list(self.escalations), "records": self.records,
                "attempts": [{"action": a, "outcome": o, "t": round(t, 4), "detail": d}
                             for a, o, t, d in self.attempts]}


class Firing:
    """One firing of an event, as its EventTraces tell it (one trace per action)."""

    def __init__(self, event: str, stamp: tuple[int, int], values: dict[str, Any], t: float) -> None:
        self.event, self.stamp, self.values, self.t = event, stamp, values, t
        self.actions: list[tuple[str, bool, str, float]] = []  # (name, success, outcome, latency s)


class Probe:
    """``Probe("demo_probe")``: make it before the system starts, `close()` it after."""

    def __init__(self, name: str) -> None:
        self.t0 = time.monotonic()
        self.timeline: list[Entry] = []
        self._changed = threading.Condition(threading.RLock())
        self.levels: dict[str, list[str]] = {}  # component -> its status levels, repeats collapsed
        self.heard: dict[str, float] = {}  # component -> when its last status arrived (probe time)
        self.firings: list[Firing] = []
        self.logs: list[tuple[str, str]] = []  # (logger name, line)
        self.series: dict[str, list[tuple[float, float]]] = {}  # topic (or key) -> (probe time, value)
        self.episodes: list[Episode] = []  # recovery episodes, in the order they started
        self._topics: set[str] = set()  # the data topics watched
        self._log_marks: dict[str, tuple[str, ...]] = {}  # logger -> the substrings that put a line on the timeline
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(name, context=self.context)
        self.node.create_subscription(EventTrace, EVENTS_TOPIC, self._on_trace, 100)
        self.node.create_subscription(Log, "/rosout", self._on_log, _ROSOUT_QOS)
        self.node.create_subscription(RecoveryEpisode, f"/{RECOVERIES_TOPIC}", self._on_recovery, _RECOVERIES_QOS)
        self._spin = SpinThread(self.context, self.node, name=name)

    def now(self) -> float:
        return time.monotonic() - self.t0

    # --- what it watches --------------------------------------------------------------------------
    def watch_status(self, component: str) -> None:
        self.levels[component] = []
        self.node.create_subscription(ComponentStatus, f"/{component}/status",
                                      lambda msg: self._on_status(component, msg), 100)

    def watch_data(self, topic: str, msg_type: Any, field: str = "data", *, key: str | None = None) -> None:
        """Record `field` (a dotted path) of every message on `topic` in `series[key]` (default: the topic)."""
        key = key or topic
        self.series[key] = []
        self._topics.add(topic)
        get = operator.attrgetter(field)
        self.node.create_subscription(msg_type, topic, lambda msg: self._on_data(key, float(get(msg))), 100)

    def watch_log(self, logger: str, *marks: str) -> None:
        """Put `logger`'s lines that contain one of `marks` on the timeline (all are kept in `logs`)."""
        self._log_marks[logger] = marks

    def note(self, text: str, kind: str = "note", **fields: Any) -> None:
        with self._changed:
            self.timeline.append(Entry(self.now(), kind, text, fields))
            self._changed.notify_all()

    def log_line(self, name: str, line: str, kind: str = "log") -> None:
        """A log line of `name` (from ``/rosout``, or handed in by the caller: the Launcher logs in this process)."""
        with self._changed:
            self.logs.append((name, line))
            if any(mark in line for mark in self._log_marks.get(name, ())):
                text = line if line.startswith(f"{name}: ") else f"{name}: {line}"
                self.note(text, kind, logger=name, line=line)
            self._changed.notify_all()

    def _on_status(self, component: str, msg: Any) -> None:
        level = LEVELS.get(int(msg.status), f"status {msg.status}")
        with self._changed:
            now = self.now()
            last = self.heard.get(component)
            self.heard[component] = now
            if last is not None and now - last > SILENCE:
                self.note(f"{component} status: heard again after {now - last:.1f} s of silence", "status",
                          component=component, level=level, silence_s=round(now - last, 3))
            seen = self.levels[component]
            if seen and seen[-1] == level:
                return
            seen.append(level)
            detail = msg.msg or ", ".join(msg.src_algorithms)
            self.note(f"{component} status: {level}" + (f" ({detail})" if detail else ""), "status",
                      component=component, level=level)

    def _on_trace(self, msg: Any) -> None:
        stamp = (int(msg.trigger_stamp.sec), int(msg.trigger_stamp.nanosec))
        with self._changed:
            firing = next((f for f in self.firings if (f.event, f.stamp) == (msg.event_name, stamp)), None)
            if firing is None:
                values = json.loads(msg.values_json or "{}")
                firing = Firing(str(msg.event_name), stamp, values, self.now())
                self.firings.append(firing)
                text = ", ".join(f"{k} = {_short(v)}" for k, v in values.items())
                self.note(f"event '{firing.event}' fired: {text}", "event", event=firing.event, values=values)
            firing.actions.append((str(msg.action_name), bool(msg.success), str(msg.outcome), float(msg.latency_s)))
            verdict = "done" if msg.success else f"FAILED ({msg.outcome})"
            self.note(f"  action {msg.action_name}: {verdict}, {msg.latency_s * 1e3:.1f} ms after the trigger",
                      "action", event=firing.event, action=str(msg.action_name), success=bool(msg.success),
                      latency_ms=round(msg.latency_s * 1e3, 3))

    def _on_recovery(self, msg: Any) -> None:
        """A record of a recovery episode: what changed since its last one goes on the timeline."""
        key = (str(msg.component), str(msg.source), str(msg.instance_id), int(msg.episode))
        with self._changed:
            now = self.now()
            episode = next((e for e in self.episodes if e.key == key), None)
            name = f"{key[0]} recovery {key[3]}" + ("" if key[1] == "fallbacks" else f" ({key[1]})")
            fields = {"component": key[0], "source": key[1], "episode": key[3]}
            if episode is None:
                started = msg.started.sec + msg.started.nanosec * 1e-9
                episode = Episode(*key, t0=now - min(max(0.0, time.time() - started), now), trigger=str(msg.trigger))
                self.episodes.append(episode)
                self.note(f"{name} starts: {_clip(episode.trigger)}", "recovery", **fields, state="recovering")
            episode.records += 1
            for i, attempt in enumerate(msg.attempts):
                action, outcome, detail = str(attempt.action), str(attempt.outcome), str(attempt.detail)
                old = episode.attempts[i][1] if i < len(episode.attempts) else None
                entry = (action, outcome, episode.t0 + float(attempt.started_s), detail)
                if old is None:
                    episode.attempts.append(entry)
                else:
                    episode.attempts[i] = entry
                if outcome != old and outcome == "verifying":  # it returned True: judged by what follows
                    self.note(f"{name}: attempt {i + 1} {action} verifying" + (f" ({_clip(msg.detail)})"
                                                                               if msg.detail else ""),
                              "recovery", **fields, attempt=i + 1, action=action, outcome=outcome)
                elif outcome != old and outcome not in _PENDING:
                    self.note(f"{name}: attempt {i + 1} {action} {outcome}" + (f" ({_clip(detail)})" if detail else ""),
                              "recovery", **fields, attempt=i + 1, action=action, outcome=outcome)
            for line in list(msg.escalations)[len(episode.escalations):]:
                episode.escalations.append(str(line))
                self.note(f"{name}: escalation: {line}", "recovery", **fields, escalation=str(line))
            state = str(msg.state)
            if state != episode.state and state in _SHOWN_STATES:
                self.note(f"{name}: {state.replace('_', ' ')}" + (f" ({_clip(msg.detail)})" if msg.detail else ""),
                          "recovery", **fields, state=state)
            episode.state, episode.detail = state, str(msg.detail)
            if msg.closed and not episode.closed:
                episode.closed, episode.t_closed = True, now
            self._changed.notify_all()

    def _on_log(self, msg: Any) -> None:
        self.log_line(str(msg.name), str(msg.msg))

    def _on_data(self, key: str, value: float) -> None:
        with self._changed:
            self.series[key].append((self.now(), value))
            self._changed.notify_all()

    # --- waiting and asking ---------------------------------------------------------------------------
    def until(self, predicate: Callable[[], bool], timeout: float, what: str) -> str | None:
        """Wait until `predicate()` holds (checked at each message); None, or what did not happen in time."""
        with self._changed:
            if self._changed.wait_for(predicate, max(0.0, timeout)):
                return None
        return f"{what}: not seen within {max(0.0, timeout):.1f} s"

    def go(self, topic: str, msg: Any, timeout: float, *, starters: int) -> str | None:
        """Publish the scenario's start `msg` on `topic` once the run can be watched whole: every watched
        component's status arrives, the Monitor's traces have a publisher, every watched data topic has
        data and a second reader, and `starters` nodes read `topic`. None, or what was missing."""
        publisher = self.node.create_publisher(type(msg), topic, 1)

        def ready() -> bool:
            return (all(self.levels.values()) and all(self.series.values())
                    and self.node.count_publishers(EVENTS_TOPIC) >= 1
                    and all(self.node.count_subscribers(t) >= 2 for t in self._topics)
                    and publisher.get_subscription_count() >= starters)

        problem = self.until(ready, timeout, "everything watched, and the Monitor, found before the start")
        if problem is None:
            publisher.publish(msg)
            self.note(f"the scenario starts (a message on {topic})")
        return problem

    def lifecycle_state(self, component: str, timeout: float = 5.0) -> str:
        """`component`'s lifecycle state label, asked over ``/<component>/get_state``."""
        result = self.call_service(GetState, f"/{component}/get_state", GetState.Request(), timeout)
        return str(result.current_state.label) if not isinstance(result, str) else f"unknown ({result})"

    def execute_method(self, component: str, name: str, kwargs: dict[str, Any], timeout: float = 10.0) -> Any:
        """Call `component`'s @component_action `name` over ``/<component>/execute_method``: the response
        (``success``, ``error_msg``, ``response_json``), or a str saying why there was none."""
        request = ExecuteMethod.Request(name=name, kwargs_json=json.dumps(kwargs))
        return self.call_service(ExecuteMethod, f"/{component}/execute_method", request, timeout)

    def call_service(self, srv_type: Any, service: str, request: Any, timeout: float) -> Any:
        """One call of `service`: the response, or a str saying why there was none within `timeout`.
        A client not matched within `_MATCH` seconds is made anew (seen here: one that never matched)."""
        deadline = time.monotonic() + timeout
        while True:
            client = self.node.create_client(srv_type, service)
            try:
                left = deadline - time.monotonic()
                if client.wait_for_service(timeout_sec=max(0.0, min(_MATCH, left))):
                    result = call_once(client, request, deadline, graph_wait=0.0)
                    return result if result is not None else f"no answer from {service} in {timeout:g} s"
                if left <= _MATCH:
                    return f"{service} not available in {timeout:g} s"
            finally:
                self.node.destroy_client(client)

    # --- the end -------------------------------------------------------------------------------------
    def close(self) -> None:
        if self._spin.close(5.0):  # the node is destroyed only once its spin has ended (else left, logged)
            try_shutdown(context=self.context)


def _clip(text: str, limit: int = 90) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _short(value: Any) -> str:
    return f"{value:.2f}" if isinstance(value, float) else str(value)
