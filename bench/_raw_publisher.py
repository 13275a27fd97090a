"""``_raw_publisher.py <topic> <rate> <count>``: a raw rclpy process that waits for a subscriber of <topic>,
then publishes <count> std_msgs/Float64 at <rate> Hz, each holding ``time.monotonic()`` just before its
``publish()`` (CLOCK_MONOTONIC is the machine's: the receiver's latency is its own monotonic time minus it),
reliable, keep last 100; prints ``sent <count> <achieved rate>`` and exits 0."""

from __future__ import annotations

import sys
import time

import rclpy
from std_msgs.msg import Float64


def main() -> int:
    topic, rate, count = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
    rclpy.init()
    node = rclpy.create_node("sugar_bench_raw_publisher")
    pub = node.create_publisher(Float64, topic, 100)
    deadline = time.monotonic() + 30.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.5)  # the subscriber's side of the match, too
    period = 1.0 / rate
    msg = Float64()
    began = time.monotonic()
    for i in range(count):
        delay = began + i * period - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        msg.data = time.monotonic()
        pub.publish(msg)
    took = time.monotonic() - began
    print(f"sent {count} {count / took:.0f}", flush=True)
    time.sleep(0.5)  # reliable: let the last ones be acknowledged
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
