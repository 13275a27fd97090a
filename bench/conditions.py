"""Condition evaluation vs a hand-written lambda doing the same lookup and comparison on the same
message (the floor for Python evaluation); best of 7 timeit repeats, on a plain dict cache (and
once more on a `TopicCache`, where the staleness check is added)."""

from __future__ import annotations

import timeit
from collections.abc import Callable
from typing import Any

from _common import Figure, figure

SECTION = "conditions"


def per_call(fn: Callable[[], Any], number: int) -> float:
    """Best-of-7 seconds per call."""
    return min(timeit.repeat(fn, number=number, repeat=7)) / number


def messages() -> dict[str, Any]:
    """The cache the condition figures (and the dispatch figures) read: one message per topic."""
    from nav_msgs.msg import Odometry as RosOdometry
    from sensor_msgs.msg import LaserScan as RosLaserScan
    from std_msgs.msg import Float32 as RosFloat32

    odom_msg = RosOdometry()
    odom_msg.pose.pose.position.x = 6.0
    return {
        "/battery_level": RosFloat32(data=9.5),
        "/temperature": RosFloat32(data=70.0),
        "/odom": odom_msg,
        "/scan": RosLaserScan(ranges=[float(i) / 10 for i in range(720)]),
    }


def run() -> list[Figure]:
    from ros_sugar.core import TopicCache
    from ros_sugar.io import Topic
    from ros_sugar.io.supported_types import Float32, LaserScan, Odometry

    battery = Topic(name="/battery_level", msg_type=Float32)
    odom = Topic(name="/odom", msg_type=Odometry)
    scan = Topic(name="/scan", msg_type=LaserScan)
    temp = Topic(name="/temperature", msg_type=Float32)
    cache = messages()
    timed = TopicCache(clock=lambda: 0.0)
    for name, msg in cache.items():
        timed.put(name, msg, received_at=0.0)
    refs = [float(i) / 10 for i in (100, 200, 300, 710)]  # present, found late in the scan

    leaf = battery.msg.data < 10.0
    nested = odom.msg.pose.pose.position.x > 5.0
    tree = ((battery.msg.data < 10.0) & (odom.msg.pose.pose.position.x > 5.0)) | ~(
        (temp.msg.data > 80.0) | (battery.msg.data > 99.0))
    arr = scan.msg.ranges.contains_all(refs)

    n = 200_000
    cases: list[tuple[str, Any, Callable[[dict[str, Any]], bool], float, int]] = [
        ("leaf Float32.data < 10.0", leaf, lambda c: c["/battery_level"].data < 10.0, 3.0, n),
        ("nested Odometry.pose.pose.position.x > 5.0", nested,
         lambda c: c["/odom"].pose.pose.position.x > 5.0, 3.0, n),
        ("4-leaf AND/OR/NOT tree", tree,
         lambda c: (c["/battery_level"].data < 10.0 and c["/odom"].pose.pose.position.x > 5.0)
         or not (c["/temperature"].data > 80.0 or c["/battery_level"].data > 99.0), 3.0, n),
        ("contains_all on 720-element LaserScan.ranges", arr,
         lambda c: all(r in c["/scan"].ranges for r in refs), 1.0, 2_000),
    ]
    figures = []
    for label, cond, fn, target, number in cases:
        assert cond.evaluate(cache) is fn(cache) is True, label
        base = per_call(lambda fn=fn: fn(cache), number)
        ours = per_call(lambda cond=cond: cond.evaluate(cache), number)
        figures.append(figure(SECTION, f"{label} vs a lambda", ours * 1e9, base * 1e9, "ns", ratio_at_most=target))
        stale = per_call(lambda cond=cond: cond.evaluate(timed, 0.5), number)
        figures.append(figure(SECTION, f"{label} on a TopicCache (staleness checked) vs a lambda", stale * 1e9,
                              base * 1e9, "ns", target=""))
    return figures
