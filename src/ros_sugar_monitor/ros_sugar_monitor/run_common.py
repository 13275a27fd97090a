"""`Run`: what the two runs of a recipe share (`run_threaded.ThreadedRun`, `run_processes.ProcessRun`).

The launcher's own node (``sugar_launcher``: process-level requests on ``sugar/respawn`` and
``sugar/shutdown``, announcements on ``sugar/started``, episode records on ``sugar/recoveries``),
the Contexts it makes (every node made before any of them spins: `SpinThread`), the recipe id
that tells this recipe's requests from another's, and the ordered stop. A run is made by
`Launcher.start` and used once: ``run.start()``, then ``run.stop()``.
"""

# mypy: disallow-untyped-calls=False

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown
from std_msgs.msg import String

from ros_sugar.actions import RESPAWN_TOPIC, SHUTDOWN_TOPIC
from ros_sugar.core.base_component import RECOVERIES_QOS
from ros_sugar.core.recipe_id import register, split_tag
from ros_sugar.core.recovery_record import RECOVERIES_TOPIC, EpisodeRecord
from ros_sugar.core.spin_thread import SpinThread
from ros_sugar.errors import SugarError
from ros_sugar_msgs.msg import RecoveryEpisode

from ._process_episodes import ProcessEpisodes
from .monitor_topics import STARTED_QOS, STARTED_TOPIC
from .recipe import Recipe

__all__ = ["LaunchError", "Run", "Shutdown", "all_up"]

_log = logging.getLogger("ros_sugar_monitor.launcher")
WIND_DOWN_TIMEOUT = 5.0  # seconds for the lifecycle deactivate + shutdown of all components at stop
SPIN_STOP_TIMEOUT = 5.0  # seconds for all the spin threads to end at stop (a callback in progress finishes)


class LaunchError(SugarError, RuntimeError):
    """The system could not be brought up (a component did not become ACTIVE in time, ...); `causes`: one line each."""

    def __init__(self, causes: str | Sequence[str]) -> None:
        self.causes = [causes] if isinstance(causes, str) else list(causes)
        super().__init__("; ".join(self.causes))


def all_up(jobs: Sequence[tuple[str, Callable[[], list[str]]]]) -> None:
    """Run the bring-up `jobs` (name, job returning its problems) in parallel; LaunchError naming every problem."""
    failures: list[str] = []
    threads = [threading.Thread(target=lambda job=job: failures.extend(job()), name=f"sugar-up-{name}")
               for name, job in jobs]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    if failures:
        raise LaunchError(failures)


class Shutdown:
    """A shutdown asked (a signal, a ``shutdown_all`` request), and why: asked once, the first reason kept."""

    def __init__(self) -> None:
        self.asked = threading.Event()
        self.reason: str | None = None
        self._lock = threading.Lock()

    def ask(self, reason: str) -> None:
        with self._lock:
            if not self.asked.is_set():
                self.reason = reason
                self.asked.set()


class Run:
    """A run of `recipe` (see the module docstring); the subclasses start and stop what the mode runs."""

    def __init__(self, recipe: Recipe, recipe_id: str, shutdown: Shutdown) -> None:
        self.recipe, self.recipe_id, self.shutdown = recipe, recipe_id, shutdown
        self.stopping = threading.Event()
        self.lock = threading.Lock()
        self.episodes = ProcessEpisodes()
        self.workers: list[threading.Thread] = []
        self.node: Node | None = None
        self.started_pub: Any = None
        self._recoveries_pub: Any = None
        self._strangers: set[str] = set()  # what of another recipe was logged (once each)
        # (context, node, name, its spin once started): the node is destroyed by stop() only if its spin ended
        self._contexts: list[tuple[Context, Node, str, SpinThread | None]] = []

    # --- to be given by each mode ----------------------------------------------------------------
    def start(self) -> None:
        raise NotImplementedError

    def respawn_requested(self, name: str) -> None:
        """A ``sugar/respawn`` request of this recipe for `name`."""
        raise NotImplementedError

    def stop_mode(self) -> None:
        """The mode's own part of the stop, after the lifecycle wind-down (processes, threads)."""

    def wind_down_jobs(self) -> list[Callable[[float], None]]:
        """The lifecycle wind-down of each component (each given the deadline), run all at once."""
        return []

    # --- shared ------------------------------------------------------------------------------------
    def interrupted(self) -> bool:
        """A shutdown was asked or has begun: a bring-up in progress gives up at once."""
        return self.shutdown.asked.is_set() or self.stopping.is_set()

    def ros_args(self, log_level: str | None = None) -> list[str]:
        args = ["--ros-args"]
        if self.recipe.namespace:
            args += ["-r", f"__ns:=/{self.recipe.namespace}"]
        if log_level is not None:
            args += ["--log-level", log_level.lower()]
        return args

    def init_context(self, extra: Sequence[str] = ()) -> Context:
        context = Context()
        rclpy.init(args=["sugar_launcher", *self.ros_args(), *extra], context=context,
                   signal_handler_options=SignalHandlerOptions.NO)
        register(context, self.recipe_id)  # its nodes' requests are this recipe's (threaded mode)
        return context

    def spin(self, context: Context, node: Node, name: str) -> None:
        """`node` to be spun on a thread of its own, from `start_spins` (all nodes are made before any spins)."""
        self._contexts.append((context, node, name, None))

    def start_spins(self) -> None:
        self._contexts = [(c, n, name, spin or SpinThread(c, n, name=name)) for c, n, name, spin in self._contexts]

    def start_launcher_node(self) -> Node:
        """The launcher's own node: lifecycle clients, and the process-level requests it serves."""
        context = self.init_context()
        self.node = Node("sugar_launcher", context=context)
        self.node.create_subscription(String, RESPAWN_TOPIC, self._on_respawn_request, 10)
        self.node.create_subscription(String, SHUTDOWN_TOPIC, self._on_shutdown_request, 10)
        self.started_pub = self.node.create_publisher(String, STARTED_TOPIC, STARTED_QOS)
        self._recoveries_pub = self.node.create_publisher(RecoveryEpisode, RECOVERIES_TOPIC, RECOVERIES_QOS)
        self.spin(context, self.node, "launcher")
        return self.node

    def stranger(self, key: str, line: str, *args: Any) -> None:
        """One ERROR line per thing of another recipe heard here (`key`): two recipes share this namespace."""
        with self.lock:
            if key in self._strangers:
                return
            self._strangers.add(key)
        _log.error("launcher: " + line + ": another recipe with the same names runs in namespace '/%s' on this "
                   "domain; ignored here, but service calls to its components reach both recipes' nodes: give "
                   "each recipe a namespace of its own", *args, self.recipe.namespace)

    def _own_request(self, msg: String, kind: str) -> str | None:
        """The text of a request of this recipe (or untagged); None for one of another recipe (logged once)."""
        text, recipe = split_tag(str(msg.data))
        if recipe and recipe != self.recipe_id:
            self.stranger(f"{kind} request {recipe}", "a %s request (%r) of recipe %s, not this one (%s)", kind,
                          text[:200], recipe, self.recipe_id)
            return None
        return text

    def publish(self, record: EpisodeRecord | None) -> None:
        """Publish a process-level episode record on sugar/recoveries (nothing before the node, or for None)."""
        if record is None or self._recoveries_pub is None or self.node is None:
            return
        try:
            with self.episodes.lock:  # a bring-up thread may move it meanwhile
                msg = record.to_msg(self.node.get_clock().now().to_msg())
            self._recoveries_pub.publish(msg)
        except Exception as exc:  # the context is going down: the record is lost, the supervision goes on
            _log.warning("launcher: recovery record of '%s' not published: %s", record.component, exc)

    def _on_shutdown_request(self, msg: String) -> None:
        text = self._own_request(msg, "shutdown")
        if text is None:
            return
        reason = f"shutdown_all: {text[:200]!r}"
        _log.warning("launcher: shutdown asked (%s)", reason)
        self.shutdown.ask(reason)

    def _on_respawn_request(self, msg: String) -> None:
        if self.stopping.is_set():
            return
        text = self._own_request(msg, "respawn")
        if text is not None:
            self.respawn_requested(text)

    def keep_worker(self, worker: threading.Thread) -> None:
        """Start `worker` (a bring-up, a restart), joined at stop."""
        self.workers = [w for w in self.workers if w.is_alive()] + [worker]
        worker.start()

    # --- the stop ----------------------------------------------------------------------------------
    def stop(self) -> None:
        """The lifecycle wind-down of every component, the mode's stop, then every spin and context."""
        self.stopping.set()
        self.stop_watching()
        for worker in self.workers:
            worker.join(timeout=self.recipe.activation_timeout)
        for record in self.episodes.cancelled(time.monotonic()):
            self.publish(record)
        deadline = time.monotonic() + WIND_DOWN_TIMEOUT
        threads = [threading.Thread(target=job, args=(deadline,), daemon=True) for job in self.wind_down_jobs()]
        for t in threads:
            t.start()
        for t in threads:
            t.join(max(0.0, deadline - time.monotonic()))
        self.stop_mode()
        self._stop_spins()

    def stop_watching(self) -> None:
        """Before the workers are joined: what watches the processes ends (the multi-process mode)."""

    def _stop_spins(self) -> None:
        """Stop every spin (all asked at once), then destroy each node and shut its context down, but only
        those whose spin ended within SPIN_STOP_TIMEOUT: a node is never destroyed under a live spin."""
        for _, _, _, spin in self._contexts:
            if spin is not None:
                spin.stop(0.0)
        deadline = time.monotonic() + SPIN_STOP_TIMEOUT
        for context, node, _name, spin in reversed(self._contexts):
            if spin is None:  # never spun (a bring-up cut short): nothing can be under it
                node.destroy_node()
            elif not spin.close(max(0.0, deadline - time.monotonic())):
                continue  # logged by close: node and context left as they are
            try_shutdown(context=context)
        self._contexts = []
