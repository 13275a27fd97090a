"""(f) Messages delivered to the Monitor and to a component's inputs at 1 kHz and 2 kHz, as a
fraction of those published; the floor is a raw rclpy subscriber in another process, same bursts.

A multi-process Launcher: the Monitor, with one event on /bench/flow (it never fires: every
message is evaluated), and a `Sink` component with /bench/flow as an input (it counts each
message its input subscription takes). std_msgs/Float64, reliable, keep last 100. Bursts of 2 s;
the Monitor's count is ``messages`` of its /diagnostics status, the sink's its ``received``.
"""

from __future__ import annotations

import time

from _common import WAIT, Figure, Observer, RawListener, children_logged, figure, paced

SECTION = "f delivery"
RATES = (1000, 2000)
SECONDS = 2.0


def run() -> list[Figure]:
    from _recipe import Sink
    from std_msgs.msg import Float64

    from ros_sugar import actions
    from ros_sugar.core import Event
    from ros_sugar.io import Topic
    from ros_sugar.io.qos import QoSConfig
    from ros_sugar_monitor import Launcher
    from ros_sugar_monitor.processes import ProcessSupervisor

    topic = Topic(name="/bench/flow", msg_type="std_msgs/msg/Float64", qos_profile=QoSConfig(depth=100),
                  data_timeout=None)
    launcher = Launcher(activation_timeout=WAIT)
    launcher.add_pkg(components=[Sink("sink", inputs=[topic])], multiprocessing=True,
                     events_actions={Event(topic.msg.data < -1.0, name="flow"): actions.log(msg="never")})
    results: dict[str, float] = {}
    with Observer("bench_delivery") as obs, ProcessSupervisor() as supervisor, children_logged("delivery"):
        obs.watch_diagnostics()
        launcher.start()
        try:
            raw = RawListener(supervisor, obs, "/bench/raw_flow")
            pub = obs.publisher(Float64, topic.name)
            obs.wait_subscribed(pub, count=2)  # the Monitor and the sink
            pub.publish(Float64(data=0.0))
            monitor_count = obs.wait_monitor_counter("messages", 1, timeout=WAIT)
            sink_count = _sink_count(obs, topic.name, 1)
            for rate in RATES:
                count = int(rate * SECONDS)
                paced(count, rate, lambda i: raw.publish(float(i)))
                results[f"raw {rate}"] = len(raw.collect() or {}) / count

                paced(count, rate, lambda i: pub.publish(Float64(data=float(i))))
                got = obs.wait_monitor_counter("messages", monitor_count + count, timeout=3.0)
                results[f"monitor {rate}"] = (got - monitor_count) / count
                monitor_count = got
                got = _sink_count(obs, topic.name, sink_count + count)
                results[f"sink {rate}"] = (got - sink_count) / count
                sink_count = got
        finally:
            launcher.stop()
    figures = []
    for rate in RATES:
        for who, label in (("monitor", "to the Monitor"), ("sink", "to a component's input")):
            kwargs = {"value_at_least": 100.0} if rate == 1000 else {"target": ""}
            figures.append(figure(SECTION, f"delivered {label} at {rate} Hz, fraction of published",
                                  100 * results[f"{who} {rate}"], 100 * results[f"raw {rate}"], "%", **kwargs))
    return figures


def _sink_count(obs: Observer, topic: str, at_least: int, timeout: float = 3.0) -> int:
    """The sink's count of `topic` once it is >= `at_least`, or what it is at `timeout`."""
    deadline = time.monotonic() + timeout
    while True:
        count = int(obs.call("sink", "received").get(topic, 0))
        if count >= at_least or time.monotonic() >= deadline:
            return count
        time.sleep(0.05)
