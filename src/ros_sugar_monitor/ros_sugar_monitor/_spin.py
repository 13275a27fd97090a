"""Run one node in its own context until SIGINT/SIGTERM, then shut down cleanly."""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import FrameType

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown

from ros_sugar.errors import SugarError

from .processes import PARENT_PID_ENV

SHUTDOWN_TIMEOUT = 2.0  # seconds for the node's destroy and the context's shutdown once the spin ended
_SHUTDOWN_POLL = 0.1  # seconds between checks that the context is still valid


def _shut_down(context: Context) -> None:
    """`context` shut down, whoever gets there first: rclpy's signal thread calls rcl_shutdown without the
    lock ``try_shutdown`` takes, so ours can lose the race and hear "rcl_shutdown already called"."""
    try:
        try_shutdown(context=context)
    except RuntimeError as exc:  # rclpy's RCLError
        if "already called" not in str(exc):
            raise


def _wake_when_shut_down(context: Context, executor: Executor, parent: int | None) -> None:
    """Wake `executor` once `context` is shut down; shut it down when the supervising `parent` died.

    rclpy's signal thread wakes the executor and then shuts the context down; when the wake-up
    wins that race, the executor sees a valid context, waits again, and a node with nothing
    else to wake it (no timer) never returns from spin() (seen: 1 SIGTERM in 30). Nothing tells
    Python that the rcl context went down, so a daemon thread checks. The same thread notices
    that the process that started us (`SUGAR_PARENT_PID`, set by `ProcessSupervisor`) is no longer
    our parent: it was killed, and we must not run on as an orphan.
    """
    while context.ok():
        if parent is not None and os.getppid() != parent:
            print(f"{Path(sys.argv[0]).name}: parent process {parent} is gone: shutting down", file=sys.stderr)
            _shut_down(context)
            break
        time.sleep(_SHUTDOWN_POLL)
    executor.wake()


def _supervisor_pid() -> int | None:
    value = os.environ.get(PARENT_PID_ENV, "")
    return int(value) if value.isdigit() else None


_EVENTS_POLL = 0.1  # seconds: the EventsExecutor's spin_once returns at least this often (for context.ok())
EVENTS_EXECUTOR_ENV = "SUGAR_EVENTS_EXECUTOR"  # "0": the Monitor process spins on the SingleThreadedExecutor


def _executor(context: Context, events: bool) -> Executor:
    """rclpy's EventsExecutor when asked and this is the main thread (it holds the GIL when spun on another,
    ENVIRONMENT.md) and $SUGAR_EVENTS_EXECUTOR is not "0"; else a SingleThreadedExecutor."""
    if events and os.environ.get(EVENTS_EXECUTOR_ENV, "1") != "0" and \
            threading.current_thread() is threading.main_thread():
        try:
            from rclpy.experimental.events_executor import EventsExecutor
        except ImportError:  # an rclpy without it
            pass
        else:
            return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def spin_node(make_node: Callable[[Context], Node], args: Sequence[str] | None = None, *,
              events_executor: bool = False) -> int:
    """Init a context from `args` (``--ros-args`` included), spin `make_node`'s node, return 0.

    The node is spun on a single-threaded executor, which keeps up with a 1 kHz topic here
    (rclpy's MultiThreadedExecutor does not); a node with slow work hands it to worker threads.
    rclpy's signal handlers turn SIGINT and SIGTERM into a context shutdown; the spin then
    ends, and the node and context are torn down without rcl's "context is not valid" noise,
    within SHUTDOWN_TIMEOUT even if a callback (a service awaiting a hung action) is pending.
    ``events_executor``: spin on rclpy's EventsExecutor instead (`_executor`): the Monitor process, whose
    executor thread does every firing's work (rclpy's wait-set executor cost 0.45 ms of its 0.68 ms per
    firing, the EventsExecutor 0.04 ms: docs/benchmarks.md).
    """
    context = Context()
    interrupted = _interruptions()  # before rclpy's handlers, which chain to it
    rclpy.init(args=list(sys.argv if args is None else args), context=context,
               signal_handler_options=SignalHandlerOptions.ALL)
    executor = _executor(context, events_executor)
    threading.Thread(target=_wake_when_shut_down, args=(context, executor, _supervisor_pid()), daemon=True,
                     name="wake-on-shutdown").start()
    node: Node | None = None
    code = 0
    try:
        node = make_node(context)
        executor.add_node(node)
        if isinstance(executor, SingleThreadedExecutor):
            executor.spin()  # in this thread: once it returns, nothing spins the node
        else:  # the EventsExecutor's spin() keeps the GIL while it waits (every other thread stalls); spin_once not
            while context.ok():
                executor.spin_once(timeout_sec=_EVENTS_POLL)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SugarError as exc:  # bad start-up configuration: one clear line, not a traceback
        print(f"{Path(sys.argv[0]).name}: error: {exc}", file=sys.stderr)
        code = 1
    except Exception:
        if context.ok() and not interrupted.is_set():
            raise
        # a signal shut the context down while the node was being built, or its KeyboardInterrupt came inside
        # rclpy's C++ (pybind11 then raises "Unable to convert call argument" instead): a clean stop
    finally:
        executor.shutdown(timeout_sec=0)  # the spin ended in this thread: no callback is in progress
        _tear_down(node, context)
    return _leave(code)


def _interruptions() -> threading.Event:
    """Set once SIGINT arrived. rclpy's handler (which chains to this one) shuts the context down, as for
    SIGTERM; no KeyboardInterrupt is raised, since one raised wherever the main thread happens to be (inside
    rclpy's C++, half-way through an rclpy Task) left tracebacks at exit."""
    interrupted = threading.Event()

    def on_sigint(signum: int, frame: FrameType | None) -> None:
        interrupted.set()

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, on_sigint)
    return interrupted


def _tear_down(node: Node | None, context: Context) -> None:
    """Destroy `node`, shut `context` down, within SHUTDOWN_TIMEOUT: on a thread of its own, so that a
    destroy that hangs (seen: a Monitor at 100% CPU in destroy_node after its actions timed out,
    deaf to SIGINT and SIGTERM) cannot keep the process from exiting."""
    def tear_down() -> None:
        if node is not None:
            node.destroy_node()
        _shut_down(context)

    worker = threading.Thread(target=tear_down, name="tear-down", daemon=True)
    worker.start()
    worker.join(SHUTDOWN_TIMEOUT)
    if worker.is_alive():
        print(f"{Path(sys.argv[0]).name}: shutdown still running after {SHUTDOWN_TIMEOUT:g} s: exiting without it",
              file=sys.stderr)


def _leave(code: int) -> int:
    """`code`, or the process ended now with it when other threads are still running.

    The interpreter's exit with a thread inside rcl/DDS (a spin thread, a hung action waiting on a
    service, a teardown that hung) runs the C++ static destructors under it: the process then dies by
    "terminate called without an active exception" (SIGABRT) or SIGSEGV instead of exiting (seen: 20
    exits of 20 with a spin thread left in rcl_wait; the component that exited -11 at shutdown). With
    such threads left, the output is flushed and the process exits at once, with its code."""
    if all(t is threading.current_thread() or t.name == "wake-on-shutdown" for t in threading.enumerate()):
        return code
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # a closed pipe: nothing more can be said
            pass
    os._exit(code)
