"""Run by test_multihost.py on host A: /diagnostics, /sugar/events and /sugar/recoveries as JSON lines (with
their receive wall time) in the file given, until SIGINT."""

from __future__ import annotations

import json
import sys
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ros_sugar_monitor._spin import spin_node
from ros_sugar_msgs.msg import EventTrace, RecoveryEpisode


def make(out: Any) -> Any:
    def write(record: dict[str, Any]) -> None:
        out.write(json.dumps({**record, "t": time.time()}) + "\n")
        out.flush()

    def diagnostics(msg: Any) -> None:
        for status in msg.status:
            write({"diag": status.name, "message": status.message})

    def event(msg: Any) -> None:
        write({"event": msg.event_name, "action": msg.action_name, "success": msg.success, "outcome": msg.outcome})

    def recovery(msg: Any) -> None:
        write({"recovery": msg.component, "source": msg.source, "state": msg.state, "closed": msg.closed,
               "detail": msg.detail, "trigger": msg.trigger})

    def node_of(context: Context) -> Node:
        node = Node("mh_observer", context=context)
        node.create_subscription(DiagnosticArray, "/diagnostics", diagnostics, 10)
        node.create_subscription(EventTrace, "/sugar/events", event, 100)
        node.create_subscription(RecoveryEpisode, "/sugar/recoveries", recovery, QoSProfile(
            depth=20, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        return node

    return node_of


if __name__ == "__main__":
    with open(sys.argv[1], "a", encoding="utf-8") as f:
        raise SystemExit(spin_node(make(f), [sys.argv[0]]))
