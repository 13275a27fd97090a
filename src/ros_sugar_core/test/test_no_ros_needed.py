"""The event language needs no ROS graph: importing and evaluating it loads no rclpy."""

from __future__ import annotations

import subprocess
import sys

SCRIPT = """
import sys
from ros_sugar.core import Event, TopicCache
from ros_sugar.io import Topic
from ros_sugar.io.supported_types import Odometry
from nav_msgs.msg import Odometry as Msg
topic = Topic(name="/odom", msg_type=Odometry)
event = Event.from_json(Event((topic.msg.pose.pose.position.x > 1) | ~topic.msg.child_frame_id.contains("x")).to_json())
cache = TopicCache()
cache.put("/odom", Msg())
assert event.evaluate(cache) is True
print(sorted(m for m in sys.modules if m.split(".")[0] == "rclpy"))
"""


def test_event_language_imports_no_rclpy() -> None:
    """Building, serializing and evaluating events in a fresh interpreter imports no rclpy module."""
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout + out.stderr
