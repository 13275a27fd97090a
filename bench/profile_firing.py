"""Where a firing's time goes: ``scripts/env.sh python bench/profile_firing.py [RATE] [SECONDS] [RUNS]``.

A Monitor in this process (its own Context, spun as the Launcher spins it) with one event that fires on
every message of ``/bench/profile`` (std_msgs/Float64) and a plain function as its action. A raw rclpy
process (`_raw_publisher.py`) publishes at RATE Hz (default 1000) for SECONDS (default 3), each message
holding its monotonic send time. Instrumentation is in this script only: the Monitor's stages are
wrapped (on the instance, before its node is made) with ``time.perf_counter_ns`` timers that count
each stage's own time (a nested stage's time is not its parent's), and the CPU of each thread of the
process is read from ``/proc/self/task/<tid>/schedstat``. What no wrapper covers on the executor thread
is rclpy's own work (wait set, take, deserialize, callback dispatch); on the worker threads, the
queue's locks and wake-ups. The same publisher feeds a raw rclpy subscriber on its own context first
(the floor: its executor thread's CPU per message, and the publish -> callback latency).

Variants (the levers), each a fresh Monitor on a fresh Context, median of RUNS (default 3) runs:
``default`` (the Monitor as configured by default), ``no-inline`` (every action handed to a worker
thread), ``log warn`` (the Monitor's logger at WARN), ``events-executor`` (rclpy's EventsExecutor,
spun on the main thread). ``run()`` returns them as bench figures (`make bench` section "profile").
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import BENCH_DIR, Figure, figure, percentile, ros_environment, runs

SECTION = "profile"
TOPIC = "/bench/profile"


class Stages:
    """Own (exclusive) wall time per stage, per thread: a stage's nested stages are subtracted from it."""

    def __init__(self) -> None:
        self.ns: dict[str, int] = defaultdict(int)
        self.on_workers: dict[str, int] = defaultdict(int)  # the part of ns spent off the executor thread
        self.calls: dict[str, int] = defaultdict(int)
        self._local = threading.local()
        self._lock = threading.Lock()

    def wrap(self, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        local, ns, calls, lock, on_workers = self._local, self.ns, self.calls, self._lock, self.on_workers
        clock = time.perf_counter_ns

        def timed(*args: Any, **kwargs: Any) -> Any:
            stack = getattr(local, "stack", None)
            if stack is None:
                stack = local.stack = []
            stack.append(0)
            began = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                took = clock() - began
                nested = stack.pop()
                if stack:
                    stack[-1] += took
                with lock:
                    ns[name] += took - nested
                    calls[name] += 1
                    if threading.current_thread().name != "sugar-spin-monitor":
                        on_workers[name] += took - nested

        return timed

    def reset(self) -> None:
        with self._lock:
            self.ns.clear()
            self.calls.clear()
            self.on_workers.clear()


def thread_cpu_ns() -> dict[str, int]:
    """CPU ns used so far by each live thread of this process, by thread name."""
    names = {t.native_id: t.name for t in threading.enumerate()}
    out: dict[str, int] = {}
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/schedstat") as f:
                ns = int(f.read().split()[0])
        except OSError:
            continue
        name = names.get(int(tid), "native")
        out[name] = out.get(name, 0) + ns
    return out


def _publish(rate: int, count: int) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, str(BENCH_DIR / "_raw_publisher.py"), TOPIC, str(rate), str(count)],
                            stdout=subprocess.PIPE, text=True)


def _context() -> Any:
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    return context


def _wait(proc: subprocess.Popen[str], done: Callable[[], bool], spin: Callable[[], None] | None = None) -> None:
    deadline = time.monotonic() + 60.0
    while proc.poll() is None and time.monotonic() < deadline:
        if spin is not None:
            spin()
        else:
            time.sleep(0.05)
    settle = time.monotonic() + 2.0
    while not done() and time.monotonic() < settle:
        if spin is not None:
            spin()
        else:
            time.sleep(0.01)
    proc.communicate(timeout=10)


def floor(rate: int, seconds: float) -> dict[str, float]:
    """Raw rclpy: a subscription on a SingleThreadedExecutor in a thread; CPU per message, latency."""
    from rclpy.node import Node
    from rclpy.utilities import try_shutdown
    from std_msgs.msg import Float64

    from ros_sugar.core.spin_thread import SpinThread

    count = int(rate * seconds)
    context = _context()
    node = Node("bench_profile_floor", context=context)
    lat: list[float] = []
    node.create_subscription(Float64, TOPIC, lambda m: lat.append(time.monotonic() - m.data), 100)
    spin = SpinThread(context, node, name="floor")
    proc = _publish(rate, count)
    while proc.poll() is None and not lat:
        time.sleep(0.01)
    before = thread_cpu_ns()
    _wait(proc, lambda: len(lat) >= count)
    after = thread_cpu_ns()
    spin.close(10.0)
    try_shutdown(context=context)
    cpu = after.get("sugar-spin-floor", 0) - before.get("sugar-spin-floor", 0)
    return {"n": len(lat), "cpu_us": cpu / 1e3 / max(1, len(lat)), "p50_ms": percentile(lat, 0.5) * 1e3,
            "p99_ms": percentile(lat, 0.99) * 1e3}


def monitor_run(rate: int, seconds: float, variant: str) -> dict[str, Any]:
    """One Monitor, instrumented; the stages' µs per firing and the threads' CPU per firing."""
    import rclpy
    from rclpy.utilities import try_shutdown

    from ros_sugar.core import Action, Event
    from ros_sugar.core.spin_thread import SpinThread
    from ros_sugar.io import Topic
    from ros_sugar.io.qos import QoSConfig
    from ros_sugar_monitor import Monitor
    from ros_sugar_monitor import monitor as monitor_module

    count = int(rate * seconds)
    stages = Stages()
    lat: list[float] = []

    def action(sent: float) -> bool:
        lat.append(time.monotonic() - sent)
        return True

    topic = Topic(name=TOPIC, msg_type="std_msgs/msg/Float64", qos_profile=QoSConfig(depth=100), data_timeout=None)
    options: dict[str, Any] = {}
    if variant == "no-inline":
        options["inline_budget"] = 0.0
    monitor = Monitor("bench_profile_monitor", action_timeout=5.0, **options,
                      events_actions={Event(topic.msg.data >= 0.0, name="every"):
                                      Action(stages.wrap("the action (a plain function)", action),
                                             args=(topic.msg.data,))})
    w = stages.wrap
    plain_on_message_of = monitor._on_message_of
    monitor._on_message_of = lambda name: w("subscription callback (own)", plain_on_message_of(name))  # type: ignore[method-assign]
    d = monitor._dispatcher
    d.on_message = w("dispatcher: index, wakes, cache put", d.on_message)  # type: ignore[method-assign]
    d._evaluate = w("evaluation + trigger + snapshot", d._evaluate)  # type: ignore[method-assign]
    monitor._fired = w("firing: log decision, ActionContext", monitor._fired)  # type: ignore[method-assign]
    monitor._trigger_stamp = w("trigger stamp (node clock)", monitor._trigger_stamp)  # type: ignore[method-assign]
    monitor._run_from = w("hand-off: run / submit", monitor._run_from)  # type: ignore[method-assign]
    monitor._action_done = w("done callback", monitor._action_done)  # type: ignore[method-assign]
    monitor._outcome = w("outcome: counts, EventTrace built", monitor._outcome)  # type: ignore[method-assign]
    plain_values = monitor_module._values_json
    monitor_module._values_json = w("trace: values_json", plain_values)  # type: ignore[assignment]
    context = _context()
    try:
        monitor.init_node(context=context)
        if variant == "log warn":
            rclpy.logging.set_logger_level(monitor.get_logger().name, rclpy.logging.LoggingSeverity.WARN)
        monitor._trace_pub.publish = w("trace: publish", monitor._trace_pub.publish)  # type: ignore[method-assign]
        monitor._hot_log._log = w("log lines", monitor._hot_log._log)  # type: ignore[method-assign]
        proc = _publish(rate, count)
        if variant == "events-executor":
            from rclpy.experimental import EventsExecutor

            executor = EventsExecutor(context=context)
            executor.add_node(monitor)
            threading.current_thread().name = "sugar-spin-monitor"
            spin_once: Callable[[], None] | None = lambda: executor.spin_once(timeout_sec=0.05)  # noqa: E731
            while proc.poll() is None and not lat:
                spin_once()  # type: ignore[misc]
            spin = None
        else:
            spin = SpinThread(context, monitor, name="monitor")
            spin_once = None
            while proc.poll() is None and not lat:
                time.sleep(0.01)
        stages.reset()
        lat.clear()
        before = thread_cpu_ns()
        _wait(proc, lambda: len(lat) >= count * 0.98 and monitor._runner.queued == 0, spin_once)
        after = thread_cpu_ns()
        own, off = dict(stages.ns), dict(stages.on_workers)
        ran = monitor.actions_run
        if spin is not None:
            spin.close(10.0)
        else:
            executor.remove_node(monitor)
            executor.shutdown()
            monitor.destroy_node()
            threading.current_thread().name = "MainThread"
    finally:
        monitor_module._values_json = plain_values  # type: ignore[assignment]
        try_shutdown(context=context)
    n = max(1, len(lat))  # the firings measured (from the first one's return on)
    cpu = {k: (after.get(k, 0) - before.get(k, 0)) / 1e3 / n for k in after}
    executor_cpu = cpu.get("sugar-spin-monitor", 0.0)
    workers_cpu = sum(v for k, v in cpu.items() if k.startswith("bench_profile_monitor-actions"))
    return {"n": ran, "sent": count, "stages_us": {k: v / 1e3 / n for k, v in own.items()},
            "workers_stages_us": sum(off.values()) / 1e3 / n,
            "executor_cpu_us": executor_cpu, "workers_cpu_us": workers_cpu,
            "p50_ms": percentile(lat, 0.5) * 1e3, "p99_ms": percentile(lat, 0.99) * 1e3}


def _median_run(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The run of median p50 latency (its stages kept together), with medians of the CPU figures."""
    runs = sorted(runs, key=lambda r: r["p50_ms"])
    chosen = dict(runs[len(runs) // 2])
    for key in ("executor_cpu_us", "workers_cpu_us", "cpu_us", "p99_ms"):
        if key in chosen:
            chosen[key] = statistics.median(r[key] for r in runs)
    chosen["lost"] = max(r["sent"] - r["n"] for r in runs)
    return chosen


VARIANTS = tuple(os.environ.get("SUGAR_PROFILE_VARIANTS", "default,no-inline,log warn,events-executor").split(","))


def profile(rate: int = 1000, seconds: float = 3.0, runs: int = 3) -> dict[str, Any]:
    from ros_sugar.core.fastdds import disable_intraprocess_delivery

    disable_intraprocess_delivery()
    result: dict[str, Any] = {"floor": _median_run([{**floor(rate, seconds), "sent": int(rate * seconds)}
                                                    for _ in range(runs)])}
    for variant in VARIANTS:
        result[variant] = _median_run([monitor_run(rate, seconds, variant) for _ in range(runs)])
    return result


def table(result: dict[str, Any], variant: str = "default") -> list[tuple[str, float]]:
    """(stage, µs per firing) of `variant`, with what no wrapper covers on each thread, largest first."""
    r = result[variant]
    stages = dict(r["stages_us"])
    on_workers = r["workers_stages_us"]
    on_executor = sum(stages.values()) - on_workers
    stages["rclpy executor: wait set, take, deserialize, dispatch (not wrapped)"] = max(
        0.0, r["executor_cpu_us"] - on_executor)
    if r["workers_cpu_us"] > 0.5:
        stages["worker threads: queue, locks, wake-ups (not wrapped)"] = max(0.0, r["workers_cpu_us"] - on_workers)
    return sorted(stages.items(), key=lambda kv: -kv[1])


def print_profile(result: dict[str, Any], rate: int) -> None:
    f = result["floor"]
    print(f"floor (raw rclpy subscriber): {f['cpu_us']:.0f} µs CPU per message, p50 {f['p50_ms']:.3f} ms, "
          f"p99 {f['p99_ms']:.3f} ms, {f['sent'] - f['n']} lost")
    for variant in VARIANTS:
        r = result[variant]
        total = r["executor_cpu_us"] + r["workers_cpu_us"]
        print(f"\n{variant} at {rate} Hz: {total:.0f} µs CPU per firing (executor thread {r['executor_cpu_us']:.0f}, "
              f"workers {r['workers_cpu_us']:.0f}); publish -> action p50 {r['p50_ms']:.3f} ms, "
              f"p99 {r['p99_ms']:.3f} ms; {r['lost']} of {r['sent']} not run")
        rows = table(result, variant)
        whole = sum(v for _, v in rows) or 1.0
        for stage, us in rows:
            print(f"  {stage:<58} {us:7.1f} µs  {100 * us / whole:5.1f} %")


def run() -> list[Figure]:
    """The bench figures: each variant's CPU per firing and p50 against the raw subscriber's."""
    rate = 1000
    result = profile(rate, runs=runs())
    print_profile(result, rate)
    f = result["floor"]
    figures = []
    for variant in VARIANTS:
        r = result[variant]
        figures.append(figure(SECTION, f"CPU per firing at {rate} Hz, Monitor '{variant}' vs raw subscriber per msg",
                              r["executor_cpu_us"] + r["workers_cpu_us"], f["cpu_us"], "us", target=""))
        figures.append(figure(SECTION, f"publish -> action p50 at {rate} Hz, Monitor '{variant}' (in this process)",
                              r["p50_ms"], f["p50_ms"], "ms", target=""))
    return figures


if __name__ == "__main__":
    os.environ.setdefault("ROS_DOMAIN_ID", "112")
    ros_environment()
    args = sys.argv[1:]
    rate_arg = int(args[0]) if args else 1000
    out = profile(rate_arg, float(args[1]) if len(args) > 1 else 3.0, int(args[2]) if len(args) > 2 else 3)
    print_profile(out, rate_arg)
