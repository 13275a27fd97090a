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

    def node_of(context: Context) -> Node:
        node = Node("mh_observer", context=context)
        node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: [write(
            {"diag": s.name, "message": s.message}) for s in m.status], 10)
        node.create_subscription(EventTrace, "/sugar/events", lambda m: write(
            {"event": m.event_name, "action": m.action_name, "success": m.success, "outcome": m.outcome}), 100)
        node.create_subscription(RecoveryEpisode, "/sugar/recoveries", lambda m: write(
            {"recovery": m.component, "source": m.source, "state": m.state, "closed": m.closed,
             "detail": m.detail, "trigger": m.trigger}),
            QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        return node

    return node_of


if __name__ == "__main__":
    with open(sys.argv[1], "a", encoding="utf-8") as f:
        raise SystemExit(spin_node(make(f), [sys.argv[0]]))
