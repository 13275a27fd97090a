"""The floor: a raw rclpy subscriber in a process of its own (rclpy.spin, a single-threaded executor).

``_raw_listener.py <topic> <depth>``: keeps (data, time.monotonic()) of every std_msgs/Float64 on
<topic> (reliable, keep last <depth>); a message with data -k (k >= 1) prints ``dump k <json>``
of what it kept since the last dump, then forgets it. Exits 0 on SIGINT/SIGTERM.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from _raw_spin import spin
from std_msgs.msg import Float64


def main() -> int:
    topic, depth = sys.argv[1], int(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node("sugar_bench_raw_listener")
    got: list[tuple[float, float]] = []

    def on_message(msg: Float64) -> None:
        now = time.monotonic()
        if msg.data < 0:
            print(f"dump {int(-msg.data)} {json.dumps(got)}", flush=True)
            got.clear()
        else:
            got.append((msg.data, now))

    node.create_subscription(Float64, topic, on_message, depth)
    return spin(node)


if __name__ == "__main__":
    raise SystemExit(main())
