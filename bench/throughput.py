"""(c) The highest rate the Monitor sustains on one topic with 100 events and no message dropped.

A multi-process Launcher (the Monitor and one idle component); 100 events read /bench/rate
(std_msgs/Float64, reliable, keep last 100), none fires (each is evaluated on every message).
The bench publishes 1-second bursts at rising rates; a rate is sustained when the Monitor's own
count of messages (``messages`` in its /diagnostics status) grew by exactly what was published.
The floor: the same bursts to a raw rclpy subscriber in another process (`_raw_listener.py`).
The rate reported is the step of the ladder, or what the publisher achieved when that is more
than 2% below it (the publisher is itself Python: at the top of the ladder it may fall short).
"""

from __future__ import annotations

from _common import WAIT, Figure, Observer, RawListener, children_logged, figure, paced

SECTION = "c throughput"
LADDER = (1000, 1500, 2000, 2500, 3000, 4000, 5000, 6000, 8000, 12000)
EVENTS = 100


def _sustained(asked: int, achieved: float) -> float:
    return float(asked) if achieved >= 0.98 * asked else achieved


def run() -> list[Figure]:
    from _recipe import Sink
    from std_msgs.msg import Float64

    from ros_sugar import actions
    from ros_sugar.core import Event
    from ros_sugar.io import Topic
    from ros_sugar.io.qos import QoSConfig
    from ros_sugar_monitor import Launcher
    from ros_sugar_monitor.processes import ProcessSupervisor

    topic = Topic(name="/bench/rate", msg_type="std_msgs/msg/Float64", qos_profile=QoSConfig(depth=100),
                  data_timeout=None)
    events = {Event(topic.msg.data < -1.0 - i, name=f"rate_{i}"): actions.log(msg="never")
              for i in range(EVENTS)}
    launcher = Launcher(activation_timeout=WAIT)
    launcher.add_pkg(components=[Sink("idle")], multiprocessing=True, events_actions=events)
    best = {"raw": 0.0, "monitor": 0.0}
    tried: list[str] = []
    with Observer("bench_throughput") as obs, ProcessSupervisor() as supervisor, children_logged("throughput"):
        obs.watch_diagnostics()
        launcher.start()
        try:
            raw = RawListener(supervisor, obs, "/bench/raw_rate")
            pub = obs.publisher(Float64, topic.name)
            obs.wait_subscribed(pub)
            pub.publish(Float64(data=0.0))
            counted = obs.wait_monitor_counter("messages", 1, timeout=WAIT)
            going = {"raw": True, "monitor": True}
            for rate in LADDER:
                if not any(going.values()):
                    break
                count = rate  # one second
                if going["raw"]:
                    achieved = paced(count, rate, lambda i: raw.publish(float(i)))
                    got = raw.collect() or {}
                    ok = len(got) == count
                    tried.append(f"raw {rate} Hz ({achieved:.0f} achieved): {len(got)}/{count}")
                    if ok:
                        best["raw"] = max(best["raw"], _sustained(rate, achieved))
                    going["raw"] = ok
                if going["monitor"]:
                    before = counted
                    achieved = paced(count, rate, lambda i: pub.publish(Float64(data=float(i))))
                    counted = obs.wait_monitor_counter("messages", before + count, timeout=3.0)
                    ok = counted - before == count
                    tried.append(f"monitor {rate} Hz ({achieved:.0f} achieved): {counted - before}/{count}")
                    if ok:
                        best["monitor"] = max(best["monitor"], _sustained(rate, achieved))
                    going["monitor"] = ok
        finally:
            launcher.stop()
    print("  " + "\n  ".join(tried))
    top = "" if best["monitor"] < LADDER[-1] * 0.9 else " (the top of the ladder)"
    return [figure(SECTION, f"highest rate, no message dropped, {EVENTS} events on the topic{top}", best["monitor"],
                   best["raw"], "Hz", value_at_least=2000)]
