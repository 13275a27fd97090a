"""`SpinThread`: a stop waits for the callback in progress, and no node is destroyed under a live spin."""

from __future__ import annotations

import functools
import threading
import time

from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.spin_thread import SpinThread, is_spun
from ros_sugar.testing import wait_for

WAIT = 5.0


def _stuck_timer(node: Node) -> tuple[threading.Event, threading.Event]:
    """A timer whose first call blocks until released: (entered, release)."""
    entered, release = threading.Event(), threading.Event()

    def tick() -> None:
        entered.set()
        release.wait(WAIT * 2)

    node.create_timer(0.01, tick)
    return entered, release


def test_rclpy_executor_shutdown_does_not_wait_for_the_callback_in_progress(ros_context: Context) -> None:
    """The fact SpinThread exists for (rclpy 7.1): `Executor.shutdown(timeout_sec=5)` returns True at once
    while a callback still runs, and has dropped its nodes: a caller trusting it destroys under the spin."""
    node = Node("shutdown_fact", context=ros_context)
    entered, release = _stuck_timer(node)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        assert entered.wait(WAIT)
        began = time.monotonic()
        assert executor.shutdown(timeout_sec=5.0) is True
        assert time.monotonic() - began < 1.0 and thread.is_alive()  # "done", with the callback still running
    finally:
        release.set()
        thread.join(WAIT)
    node.destroy_node()


def test_a_stop_waits_for_the_callback_in_progress_and_the_node_is_left_until_it_ends(ros_context: Context) -> None:
    node = Node("stuck_spin", context=ros_context)
    entered, release = _stuck_timer(node)
    spin = SpinThread(ros_context, node, name="stuck")
    assert entered.wait(WAIT)
    assert not spin.stop(0.2) and spin.alive and is_spun(node)
    assert not spin.close(0.2)  # still in the callback: the node is not destroyed under it
    assert node.handle is not None and node.get_name() == "stuck_spin"
    release.set()
    assert spin.close(WAIT) and not spin.alive and not is_spun(node)


def test_a_stop_ends_an_idle_spin_at_once(ros_context: Context) -> None:
    """No timer, nothing to wake the wait but the stop itself."""
    node = Node("idle_spin", context=ros_context)
    spin = SpinThread(ros_context, node, name="idle")
    began = time.monotonic()
    assert spin.close(WAIT)
    assert time.monotonic() - began < 1.0


class _Comp(BaseComponent):
    pass


def test_a_component_refuses_to_be_destroyed_while_it_is_spun(ros_context: Context) -> None:
    comp = _Comp("spun_comp")
    comp.init_node(context=ros_context)
    entered, release = _stuck_timer(comp)
    spin = SpinThread(ros_context, comp, name="comp")
    assert entered.wait(WAIT)
    comp.destroy_node()  # refused: logged, left
    assert comp.get_name() == "spun_comp"  # the handle is still valid
    release.set()
    assert spin.close(WAIT)  # now destroyed, by close


def _matched(node: Node) -> bool:
    return node.count_subscribers("stress") > 1


def test_nodes_and_contexts_made_and_destroyed_while_spins_run_in_other_threads(ros_domain: int) -> None:
    """Stress (both cores busy: 1 kHz timers publishing to subscriptions in 3 spun contexts): contexts and
    nodes with every kind of entity are made, spun, stopped mid-callback and destroyed, 10 times (a longer
    soak: bench/spin_soak.py). Each round is bounded: a livelock or a crash fails here, not later."""
    import rclpy
    from rclpy.utilities import try_shutdown
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    def busy_node(context: Context, name: str) -> Node:
        node = Node(name, context=context)
        pub = node.create_publisher(String, "stress", 10)
        node.create_subscription(String, "stress", lambda _m: None, 10)
        node.create_timer(0.001, lambda: pub.publish(String(data="x")))
        node.create_service(Trigger, f"{name}_trigger", lambda _q, r: r)
        node.create_client(Trigger, f"{name}_trigger")
        return node

    def context() -> Context:
        c = Context()
        rclpy.init(context=c, domain_id=ros_domain)
        return c

    background: list[tuple[Context, SpinThread]] = []
    for k in range(3):
        c = context()
        background.append((c, SpinThread(c, busy_node(c, f"bg{k}"), name=f"bg{k}")))
    try:
        for i in range(10):
            began = time.monotonic()
            c = context()
            node = busy_node(c, f"round{i}")
            spin = SpinThread(c, node, name=f"round{i}")
            wait_for(functools.partial(_matched, node), WAIT, what="the round's node matched")
            assert spin.close(WAIT), f"round {i}: the spin did not end"
            try_shutdown(context=c)
            assert time.monotonic() - began < WAIT, f"round {i} took {time.monotonic() - began:.1f} s"
    finally:
        for c, spin in background:
            assert spin.close(WAIT)
            try_shutdown(context=c)

