"""Sugar benchmarks: every figure is a ratio against a baseline measured in the same run.

Condition evaluation is compared with a hand-written lambda doing the same lookup and
comparison on the same message (the floor for Python evaluation). Run with `make bench`.
"""

from __future__ import annotations

import timeit
from collections.abc import Callable
from typing import Any

from nav_msgs.msg import Odometry as RosOdometry
from sensor_msgs.msg import LaserScan as RosLaserScan
from std_msgs.msg import Float32 as RosFloat32

from ros_sugar.core import Event, EventIndex, TopicCache
from ros_sugar.core.dispatch import EventDispatcher
from ros_sugar.io import Topic
from ros_sugar.io.supported_types import Float32, LaserScan, Odometry


def per_call(fn: Callable[[], Any], number: int) -> float:
    """Best-of-7 seconds per call."""
    return min(timeit.repeat(fn, number=number, repeat=7)) / number


def row(label: str, ours: float, base: float, target: float) -> bool:
    ratio = ours / base
    ok = ratio <= target
    print(f"{label:<52} {ours * 1e9:9.0f} ns  lambda {base * 1e9:8.0f} ns  {ratio:5.2f}x  "
          f"(target <= {target}x) {'ok' if ok else 'MISSED'}")
    return ok


def main() -> int:
    battery = Topic(name="/battery_level", msg_type=Float32)
    odom = Topic(name="/odom", msg_type=Odometry)
    scan = Topic(name="/scan", msg_type=LaserScan)
    temp = Topic(name="/temperature", msg_type=Float32)

    odom_msg = RosOdometry()
    odom_msg.pose.pose.position.x = 6.0
    ranges = [float(i) / 10 for i in range(720)]
    cache: dict[str, Any] = {
        "/battery_level": RosFloat32(data=9.5),
        "/temperature": RosFloat32(data=70.0),
        "/odom": odom_msg,
        "/scan": RosLaserScan(ranges=ranges),
    }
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
    results = []
    print("condition evaluation (plain dict cache; TopicCache adds the staleness check)")
    cases: list[tuple[str, Any, Callable[[dict[str, Any]], bool], float, int]] = [
        ("leaf  Float32.data < 10.0", leaf, lambda c: c["/battery_level"].data < 10.0, 3.0, n),
        ("nested  Odometry.pose.pose.position.x > 5.0", nested,
         lambda c: c["/odom"].pose.pose.position.x > 5.0, 3.0, n),
        ("4-leaf AND/OR/NOT tree", tree,
         lambda c: (c["/battery_level"].data < 10.0 and c["/odom"].pose.pose.position.x > 5.0)
         or not (c["/temperature"].data > 80.0 or c["/battery_level"].data > 99.0), 3.0, n),
        ("contains_all on 720-element LaserScan.ranges", arr,
         lambda c: all(r in c["/scan"].ranges for r in refs), 1.0, 2_000),
    ]
    for label, cond, fn, target, number in cases:
        assert cond.evaluate(cache) is fn(cache) is True, label
        base = per_call(lambda fn=fn: fn(cache), number)
        ours = per_call(lambda cond=cond: cond.evaluate(cache), number)
        results.append(row(label, ours, base, target))
        with_staleness = per_call(lambda cond=cond: cond.evaluate(timed, 0.5), number)
        print(f"{'  ... on a TopicCache (staleness checked)':<52} {with_staleness * 1e9:9.0f} ns  "
              f"{with_staleness / base:5.2f}x")

    print("\ndispatch of one message through the topic index (index lookup + evaluate + trigger)")

    def dispatch_cost(total_events: int) -> float:
        events = [Event(battery.msg.data < 10.0, name="reads_battery")]
        events += [Event(Topic(name=f"/other_{i}", msg_type=Float32).msg.data > float(i), name=f"other_{i}")
                   for i in range(total_events - 1)]
        index = EventIndex(events)
        triggers = {e.id: e.trigger() for e in events}

        def on_message() -> int:
            timed.put("/battery_level", cache["/battery_level"], received_at=0.0)
            fired = 0
            for event in index.events_for("/battery_level"):
                fired += triggers[event.id].update(0.0, event.condition.truth(timed, 0.0))
            return fired

        return per_call(on_message, n)

    one = dispatch_cost(1)
    many = dispatch_cost(10_000)
    ratio = many / one
    ok = ratio <= 1.2
    results.append(ok)
    print(f"{'10,000 events, 1 reads the topic, vs 1 event':<52} {many * 1e9:9.0f} ns  1-event {one * 1e9:7.0f} ns"
          f"  {ratio:5.2f}x  (target <= 1.2x) {'ok' if ok else 'MISSED'}")

    print("\nEventDispatcher.on_message (catch-up check + index + cache + evaluate + trigger + firing snapshot)")

    def on_message_cost(total_events: int) -> float:
        events = [Event(battery.msg.data < 10.0, name="reads_battery")]
        events += [Event(Topic(name=f"/other_{i}", msg_type=Float32).msg.data > float(i), name=f"other_{i}")
                   for i in range(total_events - 1)]
        dispatcher = EventDispatcher(events, clock=lambda: 0.0)
        msg = cache["/battery_level"]
        assert len(dispatcher.on_message("/battery_level", msg, 0.0)) == 1
        return per_call(lambda: dispatcher.on_message("/battery_level", msg, 0.0), n)

    base = on_message_cost(1)
    for total in (1, 100, 1_000, 10_000):
        cost = base if total == 1 else on_message_cost(total)
        ratio = cost / base
        ok = ratio <= 1.2
        results.append(ok)
        print(f"{f'{total:,} events, 1 reads the topic, vs 1 event':<52} {cost * 1e9:9.0f} ns  1-event "
              f"{base * 1e9:7.0f} ns  {ratio:5.2f}x  (target <= 1.2x) {'ok' if ok else 'MISSED'}")
    unread = EventDispatcher([Event(battery.msg.data < 10.0)], clock=lambda: 0.0)
    skip = per_call(lambda: unread.on_message("/nobody_reads_this", cache["/battery_level"], 0.0), n)
    print(f"{'  ... a message on a topic no event reads':<52} {skip * 1e9:9.0f} ns")
    print(f"\n{sum(results)} of {len(results)} targets met")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
