"""The Monitor's names and numbers that other modules share (the Launcher, the CLI, the web page): topics,
their QoS, periods and limits."""

# mypy: disallow-untyped-calls=False

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["ACTION_QUEUE", "DIAGNOSTICS_PERIOD", "DIAGNOSTICS_TOPIC", "EVENTS_DEPTH", "EVENTS_QOS", "EVENTS_TOPIC",
           "HEARTBEAT_RATE", "LAG_WARN", "STARTED_QOS", "STARTED_TOPIC"]

EVENTS_TOPIC = "sugar/events"  # relative: /sugar/events, /<namespace>/sugar/events in a namespace
EVENTS_DEPTH = 100
# /sugar/events is durable, as rcl's /rosout is: a tool that joins late (sugar events, ros2 topic echo, a web page)
# still gets the last EVENTS_DEPTH firings
EVENTS_QOS = QoSProfile(depth=EVENTS_DEPTH, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                        reliability=ReliabilityPolicy.RELIABLE)
STARTED_TOPIC = "sugar/started"  # relative, like the requests to the Launcher: /<namespace>/sugar/started
# durable: a Monitor respawned while a component is respawned still gets the announcement of the new process
# (its subscription may match after it was sent); the announcements come in order, so the latest one counts
STARTED_QOS = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         reliability=ReliabilityPolicy.RELIABLE)
DIAGNOSTICS_TOPIC = "/diagnostics"
DIAGNOSTICS_PERIOD = 1.0  # seconds
ACTION_QUEUE = 256  # fired actions waiting for a worker; past it they are dropped (counted, traced, told)
LAG_WARN = 1.0  # seconds the oldest queued action may wait before /diagnostics says the Monitor lags
HEARTBEAT_RATE = 5.0  # Hz: the Monitor's own ComponentStatus on <monitor name>/status
