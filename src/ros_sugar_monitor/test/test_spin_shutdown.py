"""Every shutdown step of a spun process is bounded, and the process exits with its code, not by a crash.

Real processes (`spin_node`, what the component and Monitor executables run); a shutdown is a SIGINT."""

from __future__ import annotations

import signal
import sys
import time

from ros_sugar.testing import wait_for
from ros_sugar_monitor._spin import SHUTDOWN_TIMEOUT
from ros_sugar_monitor.processes import ProcessSupervisor

START = 20.0  # seconds for a process to be up
MARGIN = 3.0  # seconds past the bound it is given to exit (process start-up of rclpy's interpreter exit)

_THREAD_LEFT_IN_RCL_WAIT = """
import threading
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String
from ros_sugar_monitor._spin import spin_node

def left_spinning(main_context):
    # a thread still waiting in rcl_wait when the process ends (as a spin that outlived its stop, or one
    # the signal woke but that has not ended yet): it spins a context made after the signal, busy at 500 Hz
    while main_context.ok():
        threading.Event().wait(0.01)
    other = Context()
    rclpy.init(context=other)
    node = Node("left_spinning", context=other)
    pub = node.create_publisher(String, "left", 10)
    node.create_subscription(String, "left", lambda _m: None, 10)
    node.create_timer(0.002, lambda: pub.publish(String()))
    executor = SingleThreadedExecutor(context=other)
    executor.add_node(node)
    print("left thread spinning", flush=True)
    spinning.set()
    executor.spin()

spinning = threading.Event()

class Main(Node):
    def destroy_node(self):
        spinning.wait(5.0)  # the exit comes with the left thread spinning, as it would be in the field
        super().destroy_node()

def make(context):
    threading.Thread(target=left_spinning, args=(context,), daemon=True).start()
    node = Main("main_node", context=context)
    ready = node.create_timer(0.01, lambda: (print("ready", flush=True), ready.cancel()))  # spun: up
    return node

raise SystemExit(spin_node(make, ["x"]))
"""


def test_a_process_with_a_thread_left_in_rcl_wait_exits_with_its_code(processes: ProcessSupervisor) -> None:
    """The interpreter's exit under a thread inside rcl/DDS dies by SIGABRT ("terminate called without an
    active exception", 20 exits of 20 here) or SIGSEGV; spin_node ends such a process itself, code 0."""
    proc = processes.start([sys.executable, "-c", _THREAD_LEFT_IN_RCL_WAIT])
    wait_for(lambda: "ready" in proc.output(), START, what="the process up")
    code = proc.stop(signal.SIGINT, timeout=SHUTDOWN_TIMEOUT + MARGIN)
    assert "left thread spinning" in proc.output()
    assert code == 0, proc.output()
    assert "terminate called" not in proc.output()


_DESTROY_HANGS = """
import threading
from rclpy.node import Node
from ros_sugar_monitor._spin import spin_node

class Stuck(Node):
    def destroy_node(self):
        print("destroy begins", flush=True)
        threading.Event().wait()  # as the Monitor seen hung in destroy_node after its actions timed out

def make(context):
    node = Stuck("stuck_destroy", context=context)
    ready = node.create_timer(0.01, lambda: (print("ready", flush=True), ready.cancel()))  # spun: up
    return node

raise SystemExit(spin_node(make, ["x"]))
"""


def test_a_destroy_that_hangs_does_not_keep_the_process_from_exiting(processes: ProcessSupervisor) -> None:
    """SIGINT; the node's destroy never returns: the process still exits, code 0, within SHUTDOWN_TIMEOUT."""
    proc = processes.start([sys.executable, "-c", _DESTROY_HANGS])
    wait_for(lambda: "ready" in proc.output(), START, what="the process up")
    began = time.monotonic()
    code = proc.stop(signal.SIGINT, timeout=SHUTDOWN_TIMEOUT + MARGIN)
    took = time.monotonic() - began
    assert code == 0, proc.output()
    assert "destroy begins" in proc.output() and "exiting without it" in proc.output()
    assert took < SHUTDOWN_TIMEOUT + MARGIN
