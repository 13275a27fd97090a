"""`SpinThread`: spin nodes on a single-threaded executor in a thread, and end it so that nothing is
destroyed under it.

The rule, for every place that spins a node in a thread (the Launcher, the component and Monitor
processes, the test helpers): **a node is destroyed, and its context shut down, only once the
thread that spins it has ended.** A spin that does not end within its bound is left running with
its node (logged), never destroyed under.

Why not rclpy's own ``executor.shutdown(timeout_sec)`` then ``join``: in rclpy 7.1 (Jazzy)
`Executor.shutdown` tests ``if not self._is_shutdown`` right after setting it, so it never waits
for the callback in progress; it then destroys the executor's guard condition and drops its nodes
while the spin thread may still be inside a callback or about to build its next wait set. Callers
that trusted it went on to destroy nodes and shut contexts down under a live spin. Here the stop is
asked by a flag and a wake-up, the spin thread itself shuts its executor down after its last
``spin_once``, and `stop` reports whether the thread really ended.
"""

from __future__ import annotations

import logging
import threading
import time
import weakref
from typing import Any

_log = logging.getLogger(__name__)


_live: weakref.WeakSet[SpinThread] = weakref.WeakSet()  # spins whose thread has not ended
_live_lock = threading.Lock()


def is_spun(node: Any) -> bool:
    """True while a live `SpinThread` spins `node` (one it was not removed from with the executor's
    ``remove_node``): destroying `node` now would be under it."""
    with _live_lock:
        spins = list(_live)
    return any(node in spin.executor.get_nodes() for spin in spins)


class SpinThread:
    """``SpinThread(context, node_a, node_b, name="x")``: spun from construction until `stop`."""

    def __init__(self, context: Any, *nodes: Any, name: str = "spin") -> None:
        from rclpy.executors import SingleThreadedExecutor

        self.context = context
        self.nodes = list(nodes)
        self.name = name
        self.executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            self.executor.add_node(node)
        self._stopping = threading.Event()
        with _live_lock:
            _live.add(self)
        self.error: BaseException | None = None  # what ended the spin, if not a stop or a shutdown
        self._thread = threading.Thread(target=self._run, name=f"sugar-spin-{name}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        from rclpy.executors import ExternalShutdownException, ShutdownException

        try:
            # No timeout (a wait with one builds an rcl timer per callback). The stop flag is the wait's
            # condition, checked after every wake-up, so `stop`'s wake-up is never lost inside rclpy's
            # wait loop; `spin_until_future_complete` would do the same but adds a done-callback to the
            # future per spin_once (unbounded growth at 1 kHz).
            while not self._stopping.is_set() and self.context.ok():
                self.executor._spin_once_impl(None, self._stopping.is_set)
        except (ExternalShutdownException, ShutdownException, KeyboardInterrupt):
            pass
        except BaseException as exc:  # a callback raised: the spin is over; the owner is told by `error`
            self.error = exc
            _log.error("spin '%s' ended: %s: %s", self.name, type(exc).__name__, exc)
        finally:
            # in this thread, after the last spin_once: nothing waits on the executor's guard condition
            self.executor.shutdown(timeout_sec=0)
            with _live_lock:
                _live.discard(self)

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def stop(self, timeout: float) -> bool:
        """Ask the spin to end and wait for its thread up to `timeout` s; True once it has ended."""
        self._stopping.set()
        self._wake()
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def _wake(self) -> None:
        try:
            self.executor.wake()
        except Exception:  # the guard condition is already gone: the spin thread has shut its executor down
            pass

    def close(self, timeout: float, *, destroy: bool = True) -> bool:
        """`stop`, then destroy the nodes, but only if the spin ended; True if it did. A spin still
        running after `timeout` (a callback that does not return) keeps its nodes: logged, left."""
        began = time.monotonic()
        if not self.stop(timeout):
            _log.warning("spin '%s' still in a callback %.1f s after its stop: its node(s) %s are left, not destroyed "
                         "under it", self.name, time.monotonic() - began,
                         ", ".join(repr(_name_of(n)) for n in self.nodes))
            return False
        if destroy:
            for node in self.nodes:
                node.destroy_node()
        return True


def _name_of(node: Any) -> str:
    try:
        return str(node.get_name())
    except Exception:
        return "?"
