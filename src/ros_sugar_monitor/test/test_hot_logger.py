"""`HotLogger` (the Monitor's per-firing lines) writes what the node's own logger writes, on /rosout too."""

from __future__ import annotations

from rcl_interfaces.msg import Log
from rclpy.context import Context
from rclpy.impl.logging_severity import LoggingSeverity
from rclpy.node import Node

from ros_sugar.testing import Recorder, Spinning, wait_for
from ros_sugar_monitor._log import HotLogger


def test_lines_reach_rosout_with_the_node_name_level_and_caller_and_respect_the_level(ros_context: Context) -> None:
    """info/warning/error reach /rosout as the node's logger's would (name, level, caller's function and file);
    below the logger's level nothing is sent."""
    node = Node("hot_logger_test", context=ros_context)
    observer = Node("hot_logger_observer", context=ros_context)
    rosout = Recorder(observer, Log, "/rosout", depth=100)
    log = HotLogger(node.get_logger())

    def mine() -> list[Log]:
        return [m for m in rosout.snapshot() if m.name == "hot_logger_test" and m.msg.startswith("hot ")]

    def probe() -> list[Log]:
        log.info("hot probe")
        return mine()

    with Spinning(ros_context, node, observer):
        wait_for(probe, 10.0, what="a line on /rosout", poll=0.1)
        node.get_logger().set_level(LoggingSeverity.WARN)
        log.info("hot hidden")
        log.warning("hot warning")
        log.error("hot error")
        wait_for(lambda: any(m.msg == "hot error" for m in mine()), 10.0, what="the error line")
    lines = mine()
    assert {m.msg for m in lines} == {"hot probe", "hot warning", "hot error"}, [m.msg for m in lines]
    levels = {m.msg: m.level for m in lines}
    assert levels["hot warning"] == Log.WARN and levels["hot error"] == Log.ERROR and levels["hot probe"] == Log.INFO
    error = next(m for m in lines if m.msg == "hot error")
    assert error.function == "test_lines_reach_rosout_with_the_node_name_level_and_caller_and_respect_the_level"
    assert error.file.endswith("test_hot_logger.py") and error.line > 0
    observer.destroy_node()
    node.destroy_node()
