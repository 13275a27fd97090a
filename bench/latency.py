"""(a) publish -> action called, through the Monitor, vs raw rclpy publish -> subscribe across processes.

One multi-process Launcher: the Monitor and a `Sink` component, each in its own process. Two events
fire on every message of their topic (std_msgs/Float64, reliable, keep last 100):
- ``local_ping`` -> `_recipe.stamp` (a plain function: runs in the Monitor's process);
- ``remote_ping`` -> ``sink.record`` (a component method: runs in the sink's process, through
  its ``execute_method``).
The floor: the bench publishes to a raw rclpy subscriber in another process (`_raw_listener.py`),
at the same rates, while the same processes are up. Every latency is from just before
``publish()`` in the bench to the call (or the subscriber callback) in the other process, on the
machine's monotonic clock. p50 and p99 at 100 Hz (2 s) and 1 kHz (2 s).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from _common import WAIT, Figure, Observer, RawListener, children_logged, figure, paced, percentile

SECTION = "a latency"
RATES = (100, 1000)
SECONDS = 2.0
_WARM = 1e6  # warm-up values are >= this; measured ones below


def _latencies(sent: dict[float, float], got: dict[float, float]) -> list[float]:
    return [got[v] - t for v, t in sent.items() if v in got]


def _send(pub: object, msg_type: type, rate: int, offset: float) -> dict[float, float]:
    sent: dict[float, float] = {}
    count = int(rate * SECONDS)

    def send(i: int) -> None:
        value = offset + i
        sent[value] = time.monotonic()
        pub.publish(msg_type(data=value))  # type: ignore[attr-defined]

    paced(count, rate, send)
    return sent


def run() -> list[Figure]:
    from _recipe import STAMPS_ENV, Sink, stamp, stamps
    from std_msgs.msg import Float64

    from ros_sugar.core import Action, Event
    from ros_sugar.io import Topic
    from ros_sugar.io.qos import QoSConfig
    from ros_sugar.testing import wait_for
    from ros_sugar_monitor import Launcher
    from ros_sugar_monitor.processes import ProcessSupervisor

    qos = QoSConfig(depth=100)
    local = Topic(name="/bench/local_ping", msg_type="std_msgs/msg/Float64", qos_profile=qos, data_timeout=None)
    remote = Topic(name="/bench/remote_ping", msg_type="std_msgs/msg/Float64", qos_profile=qos, data_timeout=None)
    sink = Sink("sink")
    launcher = Launcher(activation_timeout=WAIT)
    launcher.add_pkg(components=[sink], multiprocessing=True, events_actions={
        Event(local.msg.data >= 0.0, name="local_ping"): Action(stamp, args=(local.msg.data,)),
        Event(remote.msg.data >= 0.0, name="remote_ping"): Action(sink.record, args=(remote.msg.data,)),
    })
    stamps_file = Path(tempfile.mkdtemp(prefix="sugar-bench-")) / "stamps.txt"
    os.environ[STAMPS_ENV] = str(stamps_file)
    rows: dict[str, list[float]] = {}
    with Observer("bench_latency") as obs, ProcessSupervisor() as supervisor, children_logged("latency"):
        launcher.start()
        try:
            raw = RawListener(supervisor, obs, "/bench/raw_ping")
            local_pub = obs.publisher(Float64, local.name)
            remote_pub = obs.publisher(Float64, remote.name)
            obs.wait_subscribed(local_pub)
            obs.wait_subscribed(remote_pub)
            # warm-up: one message through each path (discovery complete, service client matched)
            warm = iter(range(10**6))
            wait_for(lambda: (local_pub.publish(Float64(data=_WARM + next(warm))), stamps(str(stamps_file)))[1],
                     WAIT, what="a first local_ping action", poll=0.2)
            wait_for(lambda: (remote_pub.publish(Float64(data=_WARM + next(warm))),
                              obs.call("sink", "recorded"))[1], WAIT, what="a first remote_ping call", poll=0.2)
            for rate in RATES:
                offset = 10_000.0 * rate
                sent = _send(raw.pub, Float64, rate, offset)
                rows[f"raw {rate}"] = _latencies(sent, raw.collect() or {})

                sent = _send(local_pub, Float64, rate, offset)
                deadline = time.monotonic() + 5.0
                while len([v for v in stamps(str(stamps_file)) if v in sent]) < len(sent) \
                        and time.monotonic() < deadline:
                    time.sleep(0.05)  # a lost action is a result here, not an error: wait a while, then count
                rows[f"local {rate}"] = _latencies(sent, stamps(str(stamps_file)))
                rows[f"local {rate} n"] = [len(sent)]

                sent = _send(remote_pub, Float64, rate, offset)
                called: dict[float, float] = {}
                deadline = time.monotonic() + 10.0
                while len(called) < len(sent) and time.monotonic() < deadline:
                    batch = {float(v): float(t) for v, t in obs.call("sink", "recorded")}
                    called.update(batch)
                    if not batch:
                        time.sleep(0.1)
                rows[f"remote {rate}"] = _latencies(sent, called)
                rows[f"remote {rate} n"] = [len(sent)]
        finally:
            launcher.stop()
    stamps_file.unlink(missing_ok=True)
    stamps_file.parent.rmdir()

    figures = []
    for rate in RATES:
        raw_s = rows[f"raw {rate}"]
        raw_lost = int(rate * SECONDS) - len(raw_s)
        for kind, where, limit in (("local", "in-process action (Monitor)", 1.5),
                                   ("remote", "component method (other process)", 3.0)):
            ours = rows[f"{kind} {rate}"]
            n = int(rows[f"{kind} {rate} n"][0])
            lost = f", {n - len(ours)} of {n} not called" if len(ours) < n else ""
            for q, name in ((0.5, "p50"), (0.99, "p99")):
                ours_q, raw_q = percentile(ours, q) * 1e3, percentile(raw_s, q) * 1e3
                label = f"publish -> {where} {name} at {rate} Hz{lost}" + (
                    f" (raw: {raw_lost} lost)" if raw_lost else "")
                if name == "p50":
                    figures.append(figure(SECTION, label, ours_q, raw_q, "ms", ratio_at_most=limit,
                                          **({"met": False} if lost else {})))
                else:
                    figures.append(figure(SECTION, label, ours_q, raw_q, "ms", target=""))
    return figures
