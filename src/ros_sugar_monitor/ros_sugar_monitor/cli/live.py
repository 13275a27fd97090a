"""``sugar status`` and ``sugar events``: live views of a running system, until Ctrl-C (exit 0).

- `StatusView`: every component found, from its ``<name>/status`` heartbeat (``ComponentStatus``:
  level, message, heartbeat age as seen here), the Monitor's ``/diagnostics`` (its verdict and
  restarts of each component) and the component's ``get_state`` (lifecycle state), asked in the
  background at each refresh. A component is any node publishing a ``ComponentStatus`` on
  ``<name>/status``, or named in the Monitor's diagnostics. The table is redrawn every
  ``interval`` seconds (in place on a terminal, appended otherwise). Its ``recovery`` column: the
  component's current or last recovery episode, from the latest ``RecoveryEpisode`` heard on
  ``sugar/recoveries`` (any source): ``recovering 2 attempts (fallbacks)``, ``given up
  (launcher)``, ``recovered (monitor)``; else what the Monitor's diagnostics say; else ``-``.
- `EventsView`: one readable line per ``EventTrace`` on ``/sugar/events``, and one per closed
  ``RecoveryEpisode`` on ``sugar/recoveries`` (`recovery_line`).

``--namespace NS`` (both): the view's node is in ``/NS``, so it reads the recipe of ``Launcher(namespace=NS)``:
its components (``/NS/<name>/status``, shown as ``<name>``), its Monitor's diagnostics (``sugar/NS/<name>``),
``/NS/sugar/recoveries`` and ``/NS/sugar/events``. Without it: every component of the domain, a namespaced
one shown as ``NS/<name>``; the recoveries and traces of the root namespace.

Both are ordinary nodes on a single-threaded executor (`spin_node`): SIGINT or SIGTERM ends them
cleanly.
"""

from __future__ import annotations

import functools
import json
import sys
import time
from datetime import datetime
from typing import Any, TextIO

from rclpy.context import Context
from rclpy.node import Node

from ros_sugar.core.recovery_record import RECOVERIES_TOPIC
from ros_sugar.core.status import StatusLevel

from ..monitor_topics import DIAGNOSTICS_TOPIC, EVENTS_QOS, EVENTS_TOPIC
from ..recovery_tally import episode_text

__all__ = ["EventsView", "StatusView", "recovery_line", "trace_line"]

_STATUS_TYPE = "ros_sugar_msgs/msg/ComponentStatus"


STALE_AFTER = 3.0  # seconds without a heartbeat (or /diagnostics) after which `sugar status` shows it as gone


def _level_name(value: int) -> str:
    """A ComponentStatus level by its `StatusLevel` name (as the Monitor's diagnostics name it)."""
    try:
        return StatusLevel(value).name
    except ValueError:
        return str(value)


def _cut(text: str, width: int) -> str:
    return text if len(text) <= width else text[: width - 1] + "~"


def _namespace(namespace: str) -> str:
    """``/NS`` (``/`` for none) of a ``--namespace`` value."""
    return "/" + namespace.strip("/")


class StatusView(Node):
    def __init__(self, context: Context, *, out: TextIO, interval: float = 1.0, namespace: str = "",
                 node_name: str = "sugar_status") -> None:
        super().__init__(f"{node_name}_{time.monotonic_ns() % 10**9}", context=context, enable_rosout=False,
                         start_parameter_services=False, namespace=_namespace(namespace))
        ns = namespace.strip("/")
        self._topic_prefix = f"/{ns}/" if ns else "/"  # status topics read: /<prefix><name>/status
        self._diag_prefix = f"sugar/{ns}/" if ns else "sugar/"  # diagnostics read: <prefix><name>
        from diagnostic_msgs.msg import DiagnosticArray

        from ros_sugar_msgs.msg import RecoveryEpisode

        self._view_out = out
        self._tty = out.isatty()
        self._heard: dict[str, tuple[float, Any]] = {}  # name -> (monotonic, ComponentStatus)
        self._diag: dict[str, tuple[float, dict[str, str]]] = {}  # name -> (monotonic, key values + "message")
        self._state: dict[str, str] = {}
        self._subscribed: set[str] = set()
        self._state_clients: dict[str, Any] = {}
        self._state_pending: dict[str, Any] = {}
        self._recovery: dict[str, str] = {}  # name -> its latest episode, one phrase
        self.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diagnostics, 10)
        self.create_subscription(RecoveryEpisode, RECOVERIES_TOPIC, self._on_recovery, 100)
        self.create_timer(interval, self._refresh)
        self._discover()

    def _discover(self) -> None:
        from ros_sugar_msgs.msg import ComponentStatus

        for topic, types in self.get_topic_names_and_types():
            name = topic[len(self._topic_prefix): -len("/status")]
            if (_STATUS_TYPE in types and topic.startswith(self._topic_prefix) and topic.endswith("/status")
                    and name and (self._topic_prefix == "/" or "/" not in name) and topic not in self._subscribed):
                self._subscribed.add(topic)
                self.create_subscription(ComponentStatus, topic, functools.partial(self._on_status, name), 10)

    def _on_status(self, name: str, msg: Any) -> None:
        self._heard[name] = (time.monotonic(), msg)

    def _on_diagnostics(self, msg: Any) -> None:
        for status in msg.status:
            name = status.name[len(self._diag_prefix):]
            if not status.name.startswith(self._diag_prefix) or (self._diag_prefix != "sugar/" and "/" in name):
                continue
            values = {kv.key: kv.value for kv in status.values}
            if "health" in values:  # a component's status (the Monitor's own has none)
                self._diag[name] = (time.monotonic(), {**values, "message": status.message})

    def _on_recovery(self, msg: Any) -> None:
        text = episode_text(str(msg.state), len(msg.attempts), bool(msg.closed))
        self._recovery[str(msg.component)] = f"{text} ({msg.source})"

    def _ask_state(self, name: str) -> None:
        from lifecycle_msgs.srv import GetState

        client = self._state_clients.get(name)
        if client is None:
            client = self._state_clients[name] = self.create_client(GetState, f"{name}/get_state")
        if name in self._state_pending and not self._state_pending[name].done():
            return
        if not client.service_is_ready():
            self._state[name] = "?"  # gone (or not up yet): its last state is no longer known
            return
        future = client.call_async(GetState.Request())
        self._state_pending[name] = future
        future.add_done_callback(functools.partial(self._on_state, name))

    def _on_state(self, name: str, future: Any) -> None:
        answer = future.result()
        if answer is not None:
            self._state[name] = str(answer.current_state.label)

    def names(self) -> list[str]:
        return sorted(set(self._heard) | set(self._diag) | set(self._recovery))

    def components(self) -> list[dict[str, Any]]:
        """Every component now, one dict each (what `rows` shows, and ``sugar web``): name, lifecycle, level,
        verdict, heartbeat_age (seconds or None), restarts, recovery, message, stale."""
        now = time.monotonic()
        out = []
        for name in self.names():
            heard = self._heard.get(name)
            diag_at, diag = self._diag.get(name, (now, {}))
            if diag and now - diag_at > STALE_AFTER:  # the Monitor is gone or silent: its verdict is old
                diag = {**diag, "health": f"{diag.get('health', '-')} (stale)"}
            level = _level_name(heard[1].status) if heard else diag.get("status_level", "-")
            message = heard[1].msg if heard else ""
            state = self._state.get(name, "?")
            stale = bool(heard and now - heard[0] > STALE_AFTER)
            if heard and stale:  # a gone component is not shown as it last said
                state, level, message = "?", "SILENT", f"no heartbeat for {now - heard[0]:.0f} s"
            age = now - heard[0] if heard else (float(diag["heartbeat_age_s"]) if diag.get("heartbeat_age_s")
                                                else None)
            out.append({"name": name, "lifecycle": state, "level": level, "verdict": diag.get("health", "-"),
                        "heartbeat_age": age, "restarts": diag.get("restarts", "-"),
                        "recovery": self._recovery.get(name) or diag.get("last_recovery") or "-",
                        "message": message, "stale": stale})
        return out

    def rows(self) -> list[list[str]]:
        return [[c["name"], c["lifecycle"], c["level"], c["verdict"],
                 "never" if c["heartbeat_age"] is None else f"{c['heartbeat_age']:.1f} s", c["restarts"],
                 c["recovery"], c["message"]] for c in self.components()]

    def table(self) -> str:
        header = ["component", "lifecycle", "health", "monitor verdict", "heartbeat", "restarts", "recovery",
                  "message"]
        rows = [[_cut(c, 40) for c in r] for r in self.rows()]
        widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
        lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in [header, *rows]]
        stamp = datetime.now().strftime("%H:%M:%S")
        if not rows:
            lines.append("(no component heard yet)")
        return f"sugar status  {stamp}  ({len(rows)} component(s); Ctrl-C to quit)\n" + "\n".join(lines)

    def _refresh(self) -> None:
        self._discover()
        for name in self.names():
            self._ask_state(name)
        self._show()

    def _show(self) -> None:
        text = self.table()
        if self._tty:
            self._view_out.write("\x1b[H\x1b[2J")
        self._view_out.write(text + "\n\n")
        self._view_out.flush()


def trace_line(trace: Any) -> str:
    """``12:00:01.250  low_battery  /battery_level.data=9.5  -> stop(navigator) ok  (1.8 ms)``."""
    stamp = trace.header.stamp
    when = datetime.fromtimestamp(stamp.sec + stamp.nanosec / 1e9).strftime("%H:%M:%S.%f")[:-3]
    try:
        values = json.loads(trace.values_json) if trace.values_json else {}
    except ValueError:
        values = {}
    shown = ", ".join(f"{k}={json.dumps(v)}" for k, v in values.items())
    verdict = "ok" if trace.success else "FAILED"
    outcome = "" if trace.success else f": {trace.outcome}"
    return (f"{when}  {trace.event_name}" + (f"  {shown}" if shown else "")
            + f"  -> {trace.action_name} {verdict}{outcome}  ({trace.latency_s * 1e3:.1f} ms)")


def recovery_line(record: Any) -> str:
    """``12:00:09.500  recovery  worker (fallbacks, episode 1)  trigger: step raised  attempts: worker.restart
    unverified (0.0 s), worker.shutdown failed (3.1 s)  -> gave_up: restart x3 spent`` (a closed record)."""
    stamp = record.header.stamp
    when = datetime.fromtimestamp(stamp.sec + stamp.nanosec / 1e9).strftime("%H:%M:%S.%f")[:-3]
    attempts = ", ".join(f"{a.action} {a.outcome} ({a.started_s:.1f} s)" for a in record.attempts) or "none"
    escalations = f"  escalations: {'; '.join(record.escalations)}" if record.escalations else ""
    return (f"{when}  recovery  {record.component} ({record.source}, episode {record.episode})  "
            f"trigger: {record.trigger}  attempts: {attempts}{escalations}  -> {record.state}"
            + (f": {record.detail}" if record.detail else ""))


class EventsView(Node):
    def __init__(self, context: Context, *, out: TextIO, namespace: str = "") -> None:
        super().__init__(f"sugar_events_{time.monotonic_ns() % 10**9}", context=context, enable_rosout=False,
                         start_parameter_services=False, namespace=_namespace(namespace))
        from ros_sugar_msgs.msg import EventTrace, RecoveryEpisode

        self._view_out = out
        traces = self.create_subscription(EventTrace, EVENTS_TOPIC, self._on_trace, EVENTS_QOS)  # the recent ones too
        records = self.create_subscription(RecoveryEpisode, RECOVERIES_TOPIC, self._on_recovery, 100)
        out.write(f"sugar events: tailing {traces.topic_name} and {records.topic_name} (Ctrl-C to quit)\n")
        out.flush()

    def _on_trace(self, trace: Any) -> None:
        self._view_out.write(trace_line(trace) + "\n")
        self._view_out.flush()

    def _on_recovery(self, record: Any) -> None:
        if record.closed:
            self._view_out.write(recovery_line(record) + "\n")
            self._view_out.flush()


def run_status(interval: float, args: list[str], namespace: str = "") -> int:
    from .._spin import spin_node

    return spin_node(lambda context: StatusView(context, out=sys.stdout, interval=interval, namespace=namespace),
                     ["sugar", *args])


def run_events(args: list[str], namespace: str = "") -> int:
    from .._spin import spin_node

    return spin_node(lambda context: EventsView(context, out=sys.stdout, namespace=namespace), ["sugar", *args])
