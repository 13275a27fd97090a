"""(a) publish -> action called through the Monitor, (g) a 2 kHz soak, both against raw rclpy across processes.

The recipe (`_latency_recipe.py`, in a process of its own, in threaded and in multi-process mode): an
event on every message of ``/bench/local_ping`` -> a plain function in the Monitor's process (it appends
``value monotonic-time`` to a file), and one on ``/bench/remote_ping`` -> ``sink.record`` (a component
method: on the local instance in threaded mode, through ``execute_method`` in multi-process mode).
Every latency is from just before ``publish()`` in the bench to the call in the other process, on the
machine's monotonic clock.

Baselines, measured in the same run while the recipe's processes are up: the floor, a raw rclpy
subscriber in another process (`_raw_listener.py`), same rates and QoS; for a component method, the
floor plus a raw rclpy service round trip to another process (`_raw_node.py`'s ``get_state``, from
the bench's node, its executor kept).

- (a) p50 and p99 at 100 Hz and 1 kHz, 2 s each; a call not made is a loss (the target is then missed).
- (g) an event that fires on every message at 2 kHz for 10 s: every firing made, p99 <= 5 ms, and the
  last second's p50 against the first second's (latency not growing over the run).
"""

from __future__ import annotations

import os
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from _common import (
    BENCH_DIR,
    WAIT,
    Figure,
    Observer,
    RawListener,
    children_logged,
    cmdline,
    cpu_seconds,
    descendants,
    figure,
    median_figures,
    paced,
    percentile,
    runs,
)

SECTION = "a latency"
SOAK = "g soak 2 kHz"
RATES = (100, 1000)
SECONDS = 2.0
SOAK_RATE, SOAK_SECONDS = 2000, 10.0
MODES = ("threaded", "multi-process")
_WARM = 1e6  # warm-up values are >= this; measured ones below


def _latencies(sent: dict[float, float], got: dict[float, float]) -> list[float]:
    return [got[v] - t for v, t in sent.items() if v in got]


def _send(pub: Any, msg_type: type, rate: int, seconds: float, offset: float) -> dict[float, float]:
    sent: dict[float, float] = {}
    msg = msg_type()

    def send(i: int) -> None:
        value = offset + i
        msg.data = value
        sent[value] = time.monotonic()
        pub.publish(msg)

    paced(int(rate * seconds), rate, send)
    return sent


def raw_service_rtt(obs: Observer, supervisor: Any, calls: int = 300) -> list[float]:
    """Round trips (s) of a raw rclpy service call to another process: `_raw_node.py`'s get_state."""
    from lifecycle_msgs.srv import GetState

    from ros_sugar.testing import wait_for

    proc = supervisor.start([sys.executable, str(BENCH_DIR / "_raw_node.py"), "bench_raw_server"],
                            name="raw_server")
    client = obs.node.create_client(GetState, "/bench_raw_server/get_state")
    try:
        wait_for(lambda: client.wait_for_service(timeout_sec=0.2), WAIT, what="the raw service")
        obs.state("bench_raw_server")  # one answered: matched both ways
        times = []
        for _ in range(calls):
            done = threading.Event()
            began = time.monotonic()
            future = client.call_async(GetState.Request())
            future.add_done_callback(lambda _f, done=done: done.set())  # type: ignore[misc]
            if not done.wait(2.0):
                client.remove_pending_request(future)
                continue
            times.append(time.monotonic() - began)
            time.sleep(0.002)
        return times
    finally:
        obs.node.destroy_client(client)
        proc.send_signal(signal.SIGINT)
        proc.stop(timeout=10.0)


def _wait_stamps(path: Path, sent: dict[float, float], patience: float) -> dict[float, float]:
    from _recipe import stamps

    deadline = time.monotonic() + patience
    while True:
        got = stamps(str(path))
        if len([v for v in sent if v in got]) >= len(sent) or time.monotonic() >= deadline:
            return got
        time.sleep(0.05)  # a lost action is a result here, not an error: wait a while, then count


def measure(mode: str) -> dict[str, list[float]]:
    """Every sample of one mode: {"raw 100": [...], "local 100": [...], "local 100 n": [n], ...}."""
    from _recipe import STAMPS_ENV
    from std_msgs.msg import Float64

    from ros_sugar.testing import wait_for
    from ros_sugar_monitor.processes import ProcessSupervisor

    stamps_file = Path(tempfile.mkdtemp(prefix="sugar-bench-")) / "stamps.txt"
    os.environ[STAMPS_ENV] = str(stamps_file)
    rows: dict[str, list[float]] = {}
    arg = "multi" if mode == "multi-process" else "threaded"
    with Observer(f"bench_latency_{arg}") as obs, ProcessSupervisor() as supervisor, children_logged("latency"):
        recipe = supervisor.start([sys.executable, str(BENCH_DIR / "_latency_recipe.py"), arg], name="recipe")
        try:
            wait_for(lambda: recipe.poll() is not None or obs.state("sink") == "active", 60.0 + WAIT,
                     what="the sink ACTIVE")
            if recipe.poll() is not None:
                raise RuntimeError(f"the recipe exited with {recipe.poll()}: {recipe.output()[-2000:]}")
            rows["service"] = raw_service_rtt(obs, supervisor)
            sink_pid = int(obs.call("sink", "pid"))
            monitor_pid = next((p for p in descendants(recipe.pid) if "lib/ros_sugar_monitor/monitor" in cmdline(p)),
                               recipe.pid)  # threaded: the recipe's own process
            raw = RawListener(supervisor, obs, "/bench/raw_ping")
            local_pub = obs.publisher(Float64, "/bench/local_ping")
            remote_pub = obs.publisher(Float64, "/bench/remote_ping")
            obs.wait_subscribed(local_pub)
            obs.wait_subscribed(remote_pub)
            from _recipe import stamps

            warm = iter(range(10**6))
            wait_for(lambda: (local_pub.publish(Float64(data=_WARM + next(warm))), stamps(str(stamps_file)))[1],
                     WAIT, what="a first local_ping action", poll=0.2)
            wait_for(lambda: (remote_pub.publish(Float64(data=_WARM + next(warm))),
                              obs.call("sink", "recorded"))[1], WAIT, what="a first remote_ping call", poll=0.2)
            for rate in RATES:
                offset = 10_000.0 * rate
                sent = _send(raw.pub, Float64, rate, SECONDS, offset)
                rows[f"raw {rate}"] = _latencies(sent, raw.collect() or {})

                sent = _send(local_pub, Float64, rate, SECONDS, offset)
                rows[f"local {rate}"] = _latencies(sent, _wait_stamps(stamps_file, sent, 5.0))
                rows[f"local {rate} n"] = [len(sent)]

                cpu = cpu_seconds(sink_pid)
                sent = _send(remote_pub, Float64, rate, SECONDS, offset)
                rows[f"remote {rate} cpu"] = [cpu_seconds(sink_pid) - cpu]  # the calls' time in the sink's process
                called: dict[float, float] = {}
                deadline = time.monotonic() + 10.0
                while len(called) < len(sent) and time.monotonic() < deadline:
                    batch = {float(v): float(t) for v, t in obs.call("sink", "recorded")}
                    called.update(batch)
                    if not batch:
                        time.sleep(0.1)
                rows[f"remote {rate}"] = _latencies(sent, called)
                rows[f"remote {rate} n"] = [len(sent)]
            # (g) the soak: raw first, then the event on every message
            offset = 1e5 * SOAK_RATE
            sent = _send(raw.pub, Float64, SOAK_RATE, SOAK_SECONDS, offset)
            rows["soak raw"] = _latencies(sent, raw.collect(timeout=10.0) or {})
            cpu = cpu_seconds(monitor_pid)
            sent = _send(local_pub, Float64, SOAK_RATE, SOAK_SECONDS, 2 * offset)
            rows["soak cpu"] = [cpu_seconds(monitor_pid) - cpu]
            got = _wait_stamps(stamps_file, sent, 10.0)
            rows["soak"] = _latencies(sent, got)
            rows["soak n"] = [len(sent)]
            began = min(sent.values())
            for name, window in (("first", (0.0, 1.0)), ("last", (SOAK_SECONDS - 1.0, SOAK_SECONDS))):
                rows[f"soak {name}"] = [got[v] - t for v, t in sent.items()
                                        if v in got and window[0] <= t - began < window[1]]
        finally:
            recipe.send_signal(signal.SIGINT)
            recipe.wait(30.0)
            recipe.stop(timeout=5.0)
    stamps_file.unlink(missing_ok=True)
    stamps_file.parent.rmdir()
    return rows


def figures_of(mode: str, rows: dict[str, list[float]]) -> list[Figure]:
    figures = []
    service = percentile(rows["service"], 0.5) * 1e3
    for rate in RATES:
        raw_s = rows[f"raw {rate}"]
        raw_lost = int(rate * SECONDS) - len(raw_s)
        for kind, where, limit in (("local", "in-process action (Monitor)", 1.5),
                                   ("remote", "component method", 3.0)):
            ours = rows[f"{kind} {rate}"]
            n = int(rows[f"{kind} {rate} n"][0])
            lost = f", {n - len(ours)} of {n} not called" if len(ours) < n else ""
            extra = f" (raw: {raw_lost} lost)" if raw_lost else ""
            for q, name in ((0.5, "p50"), (0.99, "p99")):
                ours_q, raw_q = percentile(ours, q) * 1e3, percentile(raw_s, q) * 1e3
                base, base_name = (raw_q, "floor") if kind == "local" else (raw_q + service, "floor + service call")
                label = f"{mode}: publish -> {where} {name} at {rate} Hz vs {base_name}{lost}{extra}"
                if name == "p50":
                    figures.append(figure(SECTION, label, ours_q, base, "ms", ratio_at_most=limit,
                                          **({"met": False} if lost else {})))
                else:
                    figures.append(figure(SECTION, label, ours_q, base, "ms", target=""))
        if mode == "multi-process":
            n = int(rows[f"remote {rate} n"][0])
            figures.append(figure(SECTION, f"{mode}: CPU of the component's process per call sent at {rate} Hz",
                                  rows[f"remote {rate} cpu"][0] / n * 1e6, 1e6 / rate, "us", target=""))
    n = int(rows["soak n"][0])
    made = len(rows["soak"])
    figures.append(figure(SOAK, f"{mode}: CPU of the Monitor's process per message vs the period",
                          rows["soak cpu"][0] / n * 1e6, 1e6 / SOAK_RATE, "us", target=""))
    figures.append(figure(SOAK, f"{mode}: firings made of {n} (event on every message, {SOAK_SECONDS:g} s)",
                          made, n, "", ratio_at_least=1.0))
    figures.append(figure(SOAK, f"{mode}: publish -> action p99 vs raw p99", percentile(rows["soak"], 0.99) * 1e3,
                          percentile(rows["soak raw"], 0.99) * 1e3, "ms", value_below=5.0 + 1e-9))
    figures.append(figure(SOAK, f"{mode}: last second's p50 vs first second's",
                          percentile(rows["soak last"], 0.5) * 1e3, percentile(rows["soak first"], 0.5) * 1e3, "ms",
                          ratio_at_most=2.0))
    return figures


def run() -> list[Figure]:
    figures: list[Figure] = []
    for mode in MODES:
        figures.extend(median_figures([figures_of(mode, measure(mode)) for _ in range(runs())]))
    return figures


if __name__ == "__main__":
    from _common import ros_environment

    ros_environment()
    import run as runner

    runner.print_table(run())
