"""`HostAgent`: ``sugar host --name NAME``, the process that starts a recipe's components on its host.

A Launcher on another host (`ros_sugar_monitor.run_remote`) asks it, over the service
``/sugar_host_<NAME>/request`` (``ros_sugar_msgs/srv/HostRequest``), to start, stop or respawn one
component process, and reads ``/sugar_host_<NAME>/status`` (std_msgs/String, JSON, twice a second:
also its heartbeat). What it runs, and how:

- Only an executable the ament index resolves on this host (`resolve_executable`: a package and an
  executable given as plain names, ``<prefix>/lib/<pkg>/<exe>``), with a command line it makes itself
  (``--ros-args``, the node name, the namespace, a params file it writes); never a command line, a
  path or an environment it was sent. The parameters are the component executable's (docs/parameters.md),
  each a string of JSON, checked here (names, sizes, JSON) before anything is written.
- One process per component name and namespace: a start of a name that is already supervised here is
  refused (a second instance is never started, whoever asks).
- Supervised as a local start is (`ProcessSupervisor`, `Respawn`): a process that exits unasked is
  respawned after the `RespawnPolicy` back-off the request gave, announced on ``/<ns>/sugar/started``
  (a new instance id, so the Monitor gives it the start grace), and brought back to ACTIVE (or
  INACTIVE) over ``lifecycle_msgs`` by the agent itself: it works while the Launcher's host is
  unreachable.
- Its children die with it: SIGINT/SIGTERM stops them all before it exits; after a kill -9 each
  Sugar executable sees that its parent is gone (``SUGAR_PARENT_PID``) and shuts down.
- A request it cannot serve is refused (ok false) with one line saying why: an unknown operation or
  executable, a path, a bad name, params too large or not JSON, more than `MAX_COMPONENTS`, more
  than `RATE_BURST` requests at once (`TokenBucket`). The agent goes on serving.
"""

# mypy: disallow-untyped-calls=False

from __future__ import annotations

import functools
import json
import logging
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
import uuid
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import attrs
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from ros_sugar.core.fastdds import disable_intraprocess_delivery
from ros_sugar.core.lifecycle_client import LifecycleClient
from ros_sugar.core.recipe_id import RECIPE_ENV, instance_id
from ros_sugar.core.status import INSTANCE_ENV
from ros_sugar_msgs.srv import HostRequest

from .host_requests import (
    MAX_COMPONENTS,
    MAX_PARAMS_CHARS,
    RATE_BURST,
    RATE_PER_SECOND,
    RequestRefused,
    TokenBucket,
    agent_node,
    check_host_name,
    checked_name,
    checked_start,
    request_service,
    status_topic,
)
from .monitor_topics import STARTED_QOS, STARTED_TOPIC
from .processes import (
    ExecutableNotFound,
    ManagedProcess,
    ProcessSupervisor,
    Respawn,
    RespawnState,
    resolve_executable,
    wait_exit_or_wake,
)
from .recipe_params import node_key, write_params_file

__all__ = ["MAX_COMPONENTS", "MAX_PARAMS_CHARS", "HostAgent", "TokenBucket", "agent_node", "check_host_name",
           "main", "request_service", "status_topic"]

_log = logging.getLogger("ros_sugar_monitor.host")
STATUS_PERIOD = 0.5  # seconds between status messages (the agent's heartbeat)
STATUS_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
STOP_TIMEOUT = 5.0  # seconds after SIGINT, then after SIGTERM, before SIGKILL


@attrs.define
class _Child:
    """One component this agent supervises."""

    name: str
    namespace: str
    recipe_id: str
    argv: list[str]
    respawn: Respawn
    activate: bool
    activation_timeout: float
    proc: ManagedProcess | None = None
    starts: int = 0
    instance_id: str = ""
    replacing: bool = False
    lifecycle: LifecycleClient | None = None

    @property
    def key(self) -> str:
        return node_key(self.name, self.namespace)

    def state(self) -> dict[str, Any]:
        return {"name": self.name, "namespace": self.namespace, "recipe_id": self.recipe_id,
                "pid": self.proc.pid if self.proc is not None and self.proc.poll() is None else None,
                "state": self.respawn.state.value, "respawns": self.respawn.respawns,
                "crashes": self.respawn.crashes, "instance_id": self.instance_id, "starts": self.starts}


class HostAgent(Node):
    """``HostAgent(host, context=...)``: the node ``sugar_host_<host>``; see the module docstring."""

    def __init__(self, host: str, *, context: Context | None = None) -> None:
        check_host_name(host, "sugar host --name")
        super().__init__(agent_node(host), context=context)
        self.host = host
        self.boot = uuid.uuid4().hex[:8]  # this run of the agent (a restarted agent has another)
        self._lock = threading.Lock()
        self._children: dict[str, _Child] = {}
        self._started_pubs: dict[str, Any] = {}
        self._bucket = TokenBucket(RATE_PER_SECOND, RATE_BURST, time.monotonic())
        self.refused = 0
        self._tmp = Path(tempfile.mkdtemp(prefix=f"sugar-host-{host}-"))
        self._supervisor = ProcessSupervisor()
        self._stopping = threading.Event()
        self._wake_r, self._wake_w = os.pipe()
        self._workers: list[threading.Thread] = []
        self._status_pub = self.create_publisher(String, status_topic(host), STATUS_QOS)
        self.create_service(HostRequest, request_service(host), self._on_request)
        self.create_timer(STATUS_PERIOD, self._publish_status)
        self._watch = threading.Thread(target=self._watch_loop, name="sugar-host-watch", daemon=True)
        self._watch.start()
        self.get_logger().info(f"host agent '{host}' up (pid {os.getpid()}): {request_service(host)}")

    # --- requests -------------------------------------------------------------------------------------
    def _on_request(self, request: Any, response: Any) -> Any:
        try:
            if not self._bucket.take(time.monotonic()):
                raise RequestRefused(f"too many requests (more than {RATE_BURST} at once, {RATE_PER_SECOND:g}/s)")
            detail = self._serve(request)
            response.ok, response.reason, response.detail_json = True, "", json.dumps(detail)
        except RequestRefused as exc:
            self.refused += 1
            response.ok, response.reason = False, str(exc)[:300]
            self.get_logger().warning(f"refused a {str(request.op)[:20]!r} request: {response.reason}")
        except Exception as exc:  # never into the executor: the agent goes on serving
            self.refused += 1
            response.ok, response.reason = False, f"internal error: {type(exc).__name__}: {str(exc)[:200]}"
            self.get_logger().error(response.reason)
        return response

    def _serve(self, request: Any) -> dict[str, Any]:
        op = str(request.op)
        if op == HostRequest.Request.OP_STATUS:
            return self.status(str(request.recipe_id))
        if self._stopping.is_set():
            raise RequestRefused("the agent is shutting down")
        if op == HostRequest.Request.OP_START:
            return self._start(request)
        if op == HostRequest.Request.OP_STOP:
            return self._stop(str(request.recipe_id), str(request.name), str(request.node_namespace))
        if op == HostRequest.Request.OP_RESPAWN:
            return self._respawn_request(str(request.recipe_id), self._named(request))
        raise RequestRefused(f"unknown op {op[:40]!r} (start, stop, respawn, status)")

    def _named(self, request: Any) -> _Child:
        name, namespace = self._name(request)
        with self._lock:
            child = self._children.get(node_key(name, namespace))
        if child is None or child.recipe_id != str(request.recipe_id):
            raise RequestRefused(f"component '{node_key(name, namespace)}' of recipe {str(request.recipe_id)[:20]!r} "
                                 "is not supervised here")
        return child

    @staticmethod
    def _name(request: Any) -> tuple[str, str]:
        return checked_name(request)

    def _start(self, request: Any) -> dict[str, Any]:
        start = checked_start(request)
        name, namespace, level, timeout = start.name, start.namespace, start.log_level, start.timeout
        try:
            exe = resolve_executable(start.package, start.executable)
        except ExecutableNotFound as exc:
            raise RequestRefused(f"not run: {exc}") from None
        key = node_key(name, namespace)
        with self._lock:
            known = self._children.get(key)
            if known is not None:
                pid = known.proc.pid if known.proc is not None else None
                raise RequestRefused(f"component '{key}' is already supervised here (recipe {known.recipe_id}, "
                                     f"{known.respawn.state.value}, pid {pid}): no second instance")
            if len(self._children) >= MAX_COMPONENTS:
                raise RequestRefused(f"this agent supervises {MAX_COMPONENTS} components already")
            path = write_params_file(self._tmp / f"{key.strip('/').replace('/', '.')}.yaml", name, start.params,
                                     namespace)
            argv = [str(exe), "--ros-args", *(["-r", f"__ns:=/{namespace}"] if namespace else []),
                    *(["--log-level", level] if level else []), "-r", f"__node:={name}", "--params-file", str(path)]
            child = _Child(name, namespace, start.recipe_id, argv, Respawn(start.policy), start.activate, timeout)
            child.lifecycle = LifecycleClient(self, key, self._stopping.is_set)
            self._children[key] = child
            self._launch(child)
        self._wake()
        assert child.proc is not None
        return {"pid": child.proc.pid, "instance_id": child.instance_id}

    def _launch(self, child: _Child) -> None:
        child.starts += 1
        child.instance_id = instance_id(child.name, child.starts, child.recipe_id)
        env = {**os.environ, INSTANCE_ENV: child.instance_id, RECIPE_ENV: child.recipe_id}
        child.proc = self._supervisor.start(child.argv, name=child.name, echo=True, env=env)
        child.respawn.started(time.monotonic())
        self.get_logger().info(f"started '{child.key}' (pid {child.proc.pid}, instance {child.instance_id})")

    def _stop(self, recipe: str, name: str, namespace: str) -> dict[str, Any]:
        with self._lock:
            if name:
                key = node_key(*self._name_of(name, namespace))
                chosen = [c for k, c in self._children.items() if k == key and c.recipe_id == recipe]
                if not chosen:
                    raise RequestRefused(f"component '{key}' of recipe {recipe[:20]!r} is not supervised here")
            else:
                chosen = [c for c in self._children.values() if c.recipe_id == recipe]
            for child in chosen:
                child.respawn.stopped()
        for child in chosen:
            self._in_worker(f"stop-{child.name}", functools.partial(self._stop_child, child))
        return {"stopping": [c.key for c in chosen]}

    def _name_of(self, name: str, namespace: str) -> tuple[str, str]:
        request = HostRequest.Request(name=name, node_namespace=namespace)
        return self._name(request)

    def _stop_child(self, child: _Child) -> None:
        if child.proc is not None:
            child.proc.stop(signal.SIGINT, STOP_TIMEOUT, term_timeout=STOP_TIMEOUT)
        with self._lock:
            if self._children.get(child.key) is child:
                del self._children[child.key]
                if child.lifecycle is not None:
                    child.lifecycle.destroy()
        self.get_logger().info(f"stopped '{child.key}'")

    def _respawn_request(self, recipe: str, child: _Child) -> dict[str, Any]:
        if not child.respawn.requested(time.monotonic()):
            raise RequestRefused(f"respawn of '{child.key}' refused: {child.respawn.state.value}, "
                                 f"{child.respawn.crashes} respawn(s) in a row already")
        child.replacing = True

        def replace() -> None:
            proc = child.proc
            if proc is not None:
                proc.stop(signal.SIGTERM, timeout=2.0, kill_timeout=2.0)
            child.replacing = False
            if not self._stopping.is_set() and child.respawn.state is RespawnState.RUNNING:
                self._launch(child)
                self._announce(child)
                self._bring_up(child, child.proc)
            self._wake()

        self._in_worker(f"respawn-{child.name}", replace)
        return {"respawning": child.key}

    def status(self, recipe: str = "") -> dict[str, Any]:
        with self._lock:
            children = {k: c.state() for k, c in self._children.items() if not recipe or c.recipe_id == recipe}
        return {"host": self.host, "pid": os.getpid(), "boot": self.boot, "refused": self.refused,
                "components": children}

    def _publish_status(self) -> None:
        self._status_pub.publish(String(data=json.dumps(self.status())))

    # --- supervision ----------------------------------------------------------------------------------
    def _in_worker(self, name: str, job: Callable[[], None]) -> None:
        worker = threading.Thread(target=job, name=f"sugar-host-{name}", daemon=True)
        with self._lock:
            self._workers = [w for w in self._workers if w.is_alive()] + [worker]
        worker.start()

    def _wake(self) -> None:
        try:
            os.write(self._wake_w, b"x")
        except OSError:
            pass

    def _announce(self, child: _Child) -> None:
        """The new instance on ``/<ns>/sugar/started``: the Monitor gives it the start grace."""
        topic = f"/{child.namespace}/{STARTED_TOPIC}" if child.namespace else f"/{STARTED_TOPIC}"
        with self._lock:
            pub = self._started_pubs.get(topic)
            if pub is None:
                pub = self._started_pubs[topic] = self.create_publisher(String, topic, STARTED_QOS)
        pub.publish(String(data=f"{child.name} {child.instance_id}"))

    def _bring_up(self, child: _Child, proc: ManagedProcess | None) -> None:
        """A respawned process to ACTIVE (or INACTIVE); one that does not get there is killed: a crash."""
        if proc is None or child.lifecycle is None:
            return
        target = "active" if child.activate else "inactive"
        deadline = time.monotonic() + child.activation_timeout
        def alive() -> bool:
            return proc.poll() is None

        if child.lifecycle.wait_ready(deadline, alive) and child.lifecycle.bring_to(target, deadline, alive):
            self.get_logger().info(f"'{child.key}' {target} again (pid {proc.pid})")
        elif not self._stopping.is_set() and proc.poll() is None:
            self.get_logger().error(f"'{child.key}' (pid {proc.pid}) did not become {target} after its respawn: "
                                    "killed, a crash")
            proc.send_signal(signal.SIGKILL)

    def _watch_loop(self) -> None:
        """Wait for a child to exit, a respawn to be due, or stop; act on it."""
        while not self._stopping.is_set():
            with self._lock:
                children = list(self._children.values())
            times = [t for c in children for t in (c.respawn.respawn_at, c.respawn.stable_at) if t is not None]
            wait_exit_or_wake([c.proc for c in children if c.proc is not None and not c.replacing], self._wake_r,
                              min(times, default=None))
            if self._stopping.is_set():
                return
            self._handle_exits(children)

    def _handle_exits(self, children: Sequence[_Child]) -> None:
        now = time.monotonic()
        for child in children:
            proc = child.proc
            if proc is None or child.replacing:
                continue
            if child.respawn.state is RespawnState.RUNNING:
                code = proc.poll()
                if code is None:
                    child.respawn.settled(now)
                    continue
                proc.stop()  # reap it and its group
                at = child.respawn.exited(code, now)
                if at is None:
                    self.get_logger().error(f"'{child.key}' exited with {code}, crash {child.respawn.crashes} in a "
                                            "row: given up")
                else:
                    self.get_logger().warning(f"'{child.key}' exited with {code}: respawn in {at - now:.2f} s")
            elif child.respawn.due(now):
                self._launch(child)
                self._announce(child)
                self._in_worker(f"up-{child.name}", functools.partial(self._bring_up, child, child.proc))

    # --- the end --------------------------------------------------------------------------------------
    def stop_all(self) -> None:
        """Every child stopped (SIGINT, SIGTERM, SIGKILL) and reaped; the watch ended."""
        if self._stopping.is_set():
            return
        self._stopping.set()
        self._wake()
        self._watch.join(timeout=5.0)
        with self._lock:
            for child in self._children.values():
                child.respawn.stopped()
        self._supervisor.stop_all(signal.SIGINT, STOP_TIMEOUT, term_timeout=STOP_TIMEOUT)
        for worker in list(self._workers):
            worker.join(timeout=STOP_TIMEOUT)
        for fd in (self._wake_r, self._wake_w):
            os.close(fd)
        shutil.rmtree(self._tmp, ignore_errors=True)

    def destroy_node(self) -> None:
        self.stop_all()
        super().destroy_node()


def main(name: str, ros_args: Sequence[str] = ()) -> int:
    """``sugar host --name NAME``: run the agent until SIGINT/SIGTERM (its children stopped first)."""
    from ._spin import spin_node

    try:
        host = check_host_name(name, "--name")
    except RequestRefused as exc:
        print(f"sugar host: error: {exc}", file=sys.stderr)
        return 2
    if not logging.getLogger().handlers:
        logging.basicConfig(level=logging.INFO, format="[host] %(message)s", stream=sys.stdout)
    disable_intraprocess_delivery()

    def make(context: Context) -> Node:
        return HostAgent(host, context=context)

    return spin_node(make, ["sugar_host", *ros_args])
