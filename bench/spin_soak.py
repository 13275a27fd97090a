"""Soak of the shutdown paths (not a `make bench` figure):
``scripts/env.sh python bench/spin_soak.py [SECONDS] [--intraprocess]``.

For SECONDS (default 60) per part, with 1 kHz publishers spun in three other contexts meanwhile:
  1. contexts and nodes (publisher, subscription, 1 kHz timer, service, client) made, spun, stopped
     mid-callback and destroyed (`SpinThread`), as test_spin_thread's stress does 10 times;
  2. a threaded Launcher (two components and its Monitor) started and stopped;
  3. a Monitor whose action outlives its time-out, torn down while the action still runs, the action
     then returning onto the destroyed node.
Fast DDS's intra-process delivery is off, as the Launcher and the test fixtures set it
(`ros_sugar.core.fastdds`); ``--intraprocess`` keeps Fast DDS's default, for a before/after count.
On a tree without `ros_sugar.core.spin_thread` (before it), the spins are torn down as they were then
(rclpy's ``executor.shutdown(2)``, ``join(5)``, destroy), for a before/after count.
Each cycle is bounded (CYCLE s): one that overruns is a hang, and the process dumps every thread's stack
and exits 2. A crash is the process dying (run it under ``gdb -batch -ex run -ex "thread apply all bt"
--args python bench/spin_soak.py`` for native stacks). Prints the cycles done per part.
"""

from __future__ import annotations

import faulthandler
import os
import sys
import threading
import time
from typing import Any

CYCLE = 30.0  # seconds one cycle may take before it counts as hung


class _Legacy:
    """The teardown before SpinThread: rclpy's Executor.shutdown (which does not wait), a join, destroy."""

    def __init__(self, context: Any, *nodes: Any, name: str = "") -> None:
        from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

        self.nodes = nodes
        self.executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            self.executor.add_node(node)

        def spin() -> None:
            try:
                self.executor.spin()
            except ExternalShutdownException:
                pass

        self._thread = threading.Thread(target=spin, daemon=True)
        self._thread.start()

    def close(self, _timeout: float) -> bool:
        self.executor.shutdown(timeout_sec=2.0)
        self._thread.join(5.0)
        for node in self.nodes:
            node.destroy_node()
        return True


def _spin_thread() -> Any:
    try:
        from ros_sugar.core.spin_thread import SpinThread
    except ImportError:
        return _Legacy
    return SpinThread


def _context() -> Any:
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    return context


def _busy_node(context: Any, name: str) -> Any:
    from rclpy.node import Node
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    node = Node(name, context=context)
    pub = node.create_publisher(String, "soak", 10)
    node.create_subscription(String, "soak", lambda _m: None, 10)
    node.create_timer(0.001, lambda: pub.publish(String(data="x")))
    node.create_service(Trigger, f"{name}_trigger", lambda _q, r: r)
    node.create_client(Trigger, f"{name}_trigger")
    return node


def _nodes(i: int) -> None:
    from rclpy.utilities import try_shutdown

    SpinThread = _spin_thread()
    context = _context()
    node = _busy_node(context, f"soak{i}")
    spin = SpinThread(context, node, name=f"soak{i}")
    time.sleep(0.02 * (i % 5))  # the passage of time is the input: stopped at a different point each cycle
    assert spin.close(CYCLE), "the spin did not end"
    try_shutdown(context=context)


def _launcher(i: int) -> None:
    from ros_sugar.core import BaseComponentConfig
    from ros_sugar.core.base_component import BaseComponent
    from ros_sugar_monitor import Launcher

    config = BaseComponentConfig(loop_rate=100.0, status_rate=50.0)
    launcher = Launcher(activation_timeout=20.0)
    launcher.add_pkg(components=[BaseComponent(f"soak_a{i}", config=config),
                                 BaseComponent(f"soak_b{i}", config=config)])
    try:
        launcher.start()
    finally:
        launcher.stop()


def _monitor(i: int) -> None:
    from rclpy.node import Node
    from rclpy.utilities import try_shutdown
    from std_msgs.msg import Float32

    from ros_sugar.core import Action, Event
    from ros_sugar.io import Topic
    from ros_sugar_monitor import Monitor

    SpinThread = _spin_thread()
    release, ran = threading.Event(), threading.Event()

    def outlives() -> bool:
        ran.set()
        release.wait(CYCLE)
        return True

    context = _context()
    level = Topic(name=f"/soak_level{i}", msg_type="std_msgs/msg/Float32")
    monitor = Monitor(events_actions={Event(level, name="any"): Action(outlives)}, action_timeout=0.05)
    monitor.init_node(context=context)
    source = Node(f"soak_source{i}", context=context)
    spin = SpinThread(context, monitor, source, name=f"soak_monitor{i}")
    pub = source.create_publisher(Float32, level.name, 10)
    deadline = time.monotonic() + CYCLE
    while not ran.is_set() and time.monotonic() < deadline:
        if pub.get_subscription_count() > 0:
            pub.publish(Float32(data=1.0))
        ran.wait(0.05)
    assert ran.is_set(), "the action never ran"
    time.sleep(0.1)  # past its time-out
    assert spin.close(CYCLE), "the spin did not end"
    try_shutdown(context=context)
    release.set()  # the action returns now, onto a destroyed node


def main() -> int:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    seconds = float(args[0]) if args else 60.0
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if "--intraprocess" not in sys.argv:
        try:
            from ros_sugar.core.fastdds import disable_intraprocess_delivery
        except ImportError:  # a tree before it
            pass
        else:
            disable_intraprocess_delivery()
    from rclpy.utilities import try_shutdown

    SpinThread = _spin_thread()
    background = []
    for k in range(3):
        context = _context()
        background.append((context, SpinThread(context, _busy_node(context, f"soak_bg{k}"), name=f"bg{k}")))
    for name, cycle in (("nodes", _nodes), ("launcher", _launcher), ("monitor", _monitor)):
        end, n = time.monotonic() + seconds, 0
        while time.monotonic() < end:
            faulthandler.dump_traceback_later(CYCLE, exit=True)  # a hang: every stack, then exit
            cycle(n)
            n += 1
        faulthandler.cancel_dump_traceback_later()
        print(f"spin_soak: {name}: {n} cycles in {seconds:g} s, none hung or crashed", flush=True)
    for context, spin in background:
        spin.close(CYCLE)
        try_shutdown(context=context)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
