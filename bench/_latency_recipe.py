"""``_latency_recipe.py threaded|multi``: the recipe of bench/latency.py, brought up until SIGINT.

Two events fire on every message of their topic (std_msgs/Float64, reliable, keep last 100):
``local_ping`` -> `_recipe.stamp` (a plain function: runs in the Monitor's process) and ``remote_ping``
-> ``sink.record`` (a component method: in threaded mode a call on the local instance, in multi-process
mode through the sink process's ``execute_method``). The Monitor's log level is WARN (no line per
firing; the bench reads the stamps and the sink's records, not the log).
"""

from __future__ import annotations

import sys

from _recipe import Sink, stamp

from ros_sugar.core import Action, Event
from ros_sugar.io import Topic
from ros_sugar.io.qos import QoSConfig
from ros_sugar_monitor import Launcher


def main() -> None:
    multiprocessing = sys.argv[1] == "multi"
    qos = QoSConfig(depth=100)
    local = Topic(name="/bench/local_ping", msg_type="std_msgs/msg/Float64", qos_profile=qos, data_timeout=None)
    remote = Topic(name="/bench/remote_ping", msg_type="std_msgs/msg/Float64", qos_profile=qos, data_timeout=None)
    sink = Sink("sink")
    launcher = Launcher(activation_timeout=60.0, monitor_log_level="warn")
    launcher.add_pkg(components=[sink], multiprocessing=multiprocessing, events_actions={
        Event(local.msg.data >= 0.0, name="local_ping"): Action(stamp, args=(local.msg.data,)),
        Event(remote.msg.data >= 0.0, name="remote_ping"): Action(sink.record, args=(remote.msg.data,)),
    })
    launcher.bringup()


if __name__ == "__main__":
    main()
