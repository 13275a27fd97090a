"""The ROS side of ``sugar web``: `WebNode` reads the system into a `WebState`; `RosActor` does what a button asks.

`WebNode` is `cli.live.StatusView` (the same discovery of components, ``<name>/status``, ``/diagnostics``,
``get_state`` and ``sugar/recoveries`` as ``sugar status``), refreshed every `REFRESH` s into the state
instead of a terminal; it also reads ``sugar/events`` (``EventTrace``, durable: the recent firings too) and
``sugar/event_states`` (the Monitor's snapshot, `ros_sugar_monitor.event_states`). It runs on a Context of
its own, spun by `ros_sugar.core.spin_thread.SpinThread` (`serve`), single-threaded: its callbacks only
convert a message into a dict and hand it to the state.

`RosActor` runs on the web server's worker threads, never on the executor: a restart is the ``restart``
built-in (`ros_sugar.actions.restart`: ``LifecycleClient``, the lost-answer check included), a method call
is the component's ``execute_method`` service through `ros_sugar.actions.call_service` (one call, a
deadline), as the Monitor's actions do.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from datetime import datetime
from typing import Any

from rclpy.context import Context

from ros_sugar.core.action import ActionContext

from ..cli.live import StatusView, recovery_line, trace_line
from ..event_states import EVENT_STATES_QOS, EVENT_STATES_TOPIC, to_wall_times
from ..monitor_topics import EVENTS_QOS, EVENTS_TOPIC
from ..recovery_tally import episode_text
from .state import WebState

__all__ = ["REFRESH", "RosActor", "WebNode", "record_dict", "trace_dict"]

REFRESH = 0.5  # seconds between the components' refreshes
ACTION_TIMEOUT = 10.0  # seconds a button's action has


def _wall(stamp: Any) -> float:
    return float(stamp.sec) + float(stamp.nanosec) / 1e9


def trace_dict(trace: Any) -> dict[str, Any]:
    """An ``EventTrace`` as `WebState.on_trace` takes it."""
    try:
        values = json.loads(trace.values_json) if trace.values_json else {}
    except ValueError:
        values = {}
    return {"event": str(trace.event_name), "action": str(trace.action_name), "success": bool(trace.success),
            "outcome": str(trace.outcome), "values": values if isinstance(values, dict) else {},
            "latency_s": float(trace.latency_s), "t": _wall(trace.header.stamp), "text": trace_line(trace)}


def record_dict(record: Any) -> dict[str, Any]:
    """A ``RecoveryEpisode`` as `WebState.on_recovery` takes it."""
    attempts = [{"action": str(a.action), "outcome": str(a.outcome), "started_s": float(a.started_s)}
                for a in record.attempts]
    closed = bool(record.closed)
    if closed:
        text = recovery_line(record)
    else:
        when = datetime.fromtimestamp(_wall(record.header.stamp)).strftime("%H:%M:%S.%f")[:-3]
        text = (f"{when}  recovery  {record.component} ({record.source}, episode {record.episode})  "
                f"{episode_text(str(record.state), len(attempts), False)}  trigger: {record.trigger}")
    return {"component": str(record.component), "source": str(record.source), "episode": int(record.episode),
            "state": str(record.state), "closed": closed, "attempts": attempts, "trigger": str(record.trigger),
            "detail": str(record.detail), "t": _wall(record.header.stamp) or time.time(), "text": text}


class WebNode(StatusView):
    def __init__(self, context: Context, state: WebState, *, namespace: str = "", interval: float = REFRESH) -> None:
        import sys

        super().__init__(context, out=sys.stdout, interval=interval, namespace=namespace, node_name="sugar_web")
        from std_msgs.msg import String

        from ros_sugar_msgs.msg import EventTrace

        self.web_state = state
        self._ignored_states = 0
        self.create_subscription(EventTrace, EVENTS_TOPIC, self._on_trace, EVENTS_QOS)
        self.create_subscription(String, EVENT_STATES_TOPIC, self._on_event_states, EVENT_STATES_QOS)

    def _show(self) -> None:  # instead of printing the table
        rows = self.components()
        for row in rows:
            if row["heartbeat_age"] is not None:
                row["heartbeat_age"] = round(row["heartbeat_age"], 1)
        self.web_state.set_components(rows, time.time())

    def _on_trace(self, trace: Any) -> None:
        self.web_state.on_trace(trace_dict(trace))

    def _on_recovery(self, msg: Any) -> None:
        super()._on_recovery(msg)
        self.web_state.on_recovery(record_dict(msg))

    def _on_event_states(self, msg: Any) -> None:
        try:
            snapshot = json.loads(msg.data)
        except ValueError:
            self._ignored_states += 1  # not a Monitor's snapshot: counted, not shown
            return
        if isinstance(snapshot, Mapping) and isinstance(snapshot.get("events"), list):
            self.web_state.on_event_states(to_wall_times(snapshot), time.time())


class RosActor:
    """The buttons' actions, through the node `node` (spun elsewhere); `log` hears each one said."""

    def __init__(self, node: Any, timeout: float = ACTION_TIMEOUT) -> None:
        self._context = ActionContext(node=node, timeout=timeout)
        self._log = node.get_logger()

    def restart(self, component: str) -> tuple[bool, str]:
        from ros_sugar import actions

        try:
            done = bool(actions.restart(component=component).execute(self._context))
        except Exception as exc:
            text = f"restart of '{component}' failed: {type(exc).__name__}: {exc}"
        else:
            text = (f"'{component}' restarted (lifecycle: deactivate, cleanup, configure, activate)" if done
                    else f"restart of '{component}' refused by a transition")
            self._log.info(f"sugar web: {text}")
            return done, text
        self._log.error(f"sugar web: {text}")
        return False, text

    def execute_method(self, component: str, method: str, kwargs: dict[str, Any]) -> tuple[bool, str]:
        from ros_sugar.actions import call_service
        from ros_sugar_msgs.srv import ExecuteMethod

        request = ExecuteMethod.Request(name=method, kwargs_json=json.dumps(kwargs))
        try:
            response = call_service(self._context, ExecuteMethod, f"{component}/execute_method", request)
        except Exception as exc:
            text = f"{component}.{method}: not answered: {type(exc).__name__}: {exc}"
            self._log.error(f"sugar web: {text}")
            return False, text
        if response.success:
            text = f"{component}.{method}({json.dumps(kwargs)}) returned {response.response_json}"
        else:
            text = f"{component}.{method}({json.dumps(kwargs)}) failed: {response.error_msg}"
        self._log.info(f"sugar web: {text}")
        return bool(response.success), text
