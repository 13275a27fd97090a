"""`ProcessRun`: a recipe as one process per component, plus the Monitor's, supervised.

The recipe's parameters (`recipe_params`) are written as ``--params-file`` YAML files; the ``monitor``
executable and one ``component`` executable per component (or the package's own) are started under a
`ProcessSupervisor`, their lines echoed as ``[name] line``. Each component is brought to ACTIVE through
its ``lifecycle_msgs`` services (`LifecycleClient`: readiness is an answered get_state; each has
``activation_timeout``). One watch thread (`_watch_loop`) waits on the processes' pidfds, a wake pipe and
the next deadline, and acts: a crash is respawned after the `RespawnPolicy` back-off or given up, a
respawn request replaces the process, a silent Monitor is killed and respawned. A bring-up thread acts
on its own process instance only, so a crash during a bring-up is the respawn policy's, never a
hang. The rules are told in docs/design.md (the process model).
"""

# mypy: disallow-untyped-calls=False

from __future__ import annotations

import functools
import logging
import os
import shutil
import signal
import site
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import attrs
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from ros_sugar.core.lifecycle_client import LifecycleClient
from ros_sugar.core.recipe_id import RECIPE_ENV, instance_id, of_recipe
from ros_sugar.core.status import INSTANCE_ENV
from ros_sugar_msgs.msg import ComponentStatus

from ._monitor_watch import MonitorWatch
from .monitor_topics import STARTED_TOPIC
from .processes import (
    ManagedProcess,
    ProcessSupervisor,
    Respawn,
    RespawnPolicy,
    RespawnState,
    resolve_executable,
    wait_exit_or_wake,
)
from .recipe import DEFAULT_PACKAGE, Package
from .recipe_params import CHILD_ENV, MONITOR_NODE, ProcessParams, RecipeParams, node_key, write_params_file
from .run_common import Run, all_up

__all__ = ["ProcessRun"]

_log = logging.getLogger("ros_sugar_monitor.launcher")
SIGINT_TIMEOUT = 5.0  # seconds a process has after SIGINT, then after SIGTERM, before SIGKILL
_MONITOR_EXE = "monitor"


def _child_env(params: ProcessParams) -> dict[str, str]:
    """Our environment, with what the process needs to import the recipe by path (if it does), and our own
    import path: what this process imports (a module beside the recipe script), its processes import too,
    as Python's multiprocessing gives its children the parent's sys.path."""
    env = dict(os.environ)
    inherited = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    known = {os.path.realpath(p) for p in (*inherited, *params.python_path)}
    ours = [p for p in _import_path() if p not in known]
    if params.python_path:
        env[CHILD_ENV] = "1"
    if params.python_path or ours:
        env["PYTHONPATH"] = os.pathsep.join([*params.python_path, *ours, *inherited])
    return env


def _import_path() -> list[str]:
    """The directories on this process's sys.path that are not the interpreter's own (its standard library and
    site-packages): the recipe script's directory, and what the recipe added to sys.path."""
    own = tuple(os.path.realpath(p) + os.sep for p in {sys.prefix, sys.base_prefix, sys.exec_prefix,
                                                       site.getuserbase(), *site.getsitepackages()})
    found: list[str] = []
    for entry in sys.path:
        path = os.path.realpath(entry or os.getcwd())
        if os.path.isdir(path) and not (path + os.sep).startswith(own) and path not in found:
            found.append(path)
    return found


class _Process:
    """A supervised child of the launcher: how to start it, its current process, its respawn state."""

    def __init__(self, name: str, argv: list[str], env: dict[str, str], policy: RespawnPolicy,
                 lifecycle: LifecycleClient | None, activate: bool) -> None:
        self.name, self.argv, self.env = name, argv, env
        self.respawn = Respawn(policy)
        self.lifecycle, self.activate = lifecycle, activate
        self.proc: ManagedProcess | None = None
        self.replacing = False  # stopped on purpose to be started again (a respawn request)
        self.bringing_up: ManagedProcess | None = None  # the process being configured and activated
        self.starts = 0
        self.instance_id = ""  # SUGAR_INSTANCE_ID of the current process


class ProcessRun(Run):
    """See the module docstring. `params`: the recipe's, from `Recipe.check`."""

    def __init__(self, *args: Any, params: RecipeParams, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.params = params
        self.processes: dict[str, _Process] = {}
        self._supervisor: ProcessSupervisor | None = None
        self._tmp: Path | None = None
        self._requests: list[str] = []
        self._wake_r, self._wake_w = -1, -1
        self._watch: threading.Thread | None = None
        self._monitor_watch = MonitorWatch(self.recipe.monitor_heartbeat_timeout)

    def process(self, name: str) -> ManagedProcess | None:
        entry = self.processes.get(name)
        return entry.proc if entry is not None else None

    def start(self) -> None:
        node = self.start_launcher_node()  # best effort: matches the Monitor's heartbeat whatever its reliability
        node.create_subscription(ComponentStatus, f"{MONITOR_NODE}/status", self._on_monitor_status,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.start_spins()
        self._start_processes(self.params)

    def respawn_requested(self, name: str) -> None:
        if self._watch is None:  # no process is supervised yet: every process is about to be new
            _log.info("launcher: respawn request for %r before the processes started: ignored", name[:200])
            return
        with self.lock:
            self._requests.append(name)
        self._wake()

    def _on_monitor_status(self, msg: ComponentStatus) -> None:
        if msg.instance_id and not of_recipe(str(msg.instance_id), self.recipe_id):
            self.stranger(f"monitor {msg.instance_id}", "a heartbeat on %s of monitor instance '%s', not of "
                           "this recipe (%s)", f"{MONITOR_NODE}/status", str(msg.instance_id)[:200], self.recipe_id)
            return
        if self._monitor_watch.heard(str(msg.instance_id), time.monotonic()):
            _log.info("launcher: the monitor's heartbeat is in (instance %s): watched, %g s of silence is a freeze",
                      msg.instance_id or "?", self.recipe.monitor_heartbeat_timeout)
            self._wake()  # the watch loop now has a deadline to keep

    def _start_processes(self, recipe: RecipeParams) -> None:
        assert self.node is not None  # _start_launcher_node first
        self._tmp = Path(tempfile.mkdtemp(prefix="sugar-launch-"))
        self._supervisor = ProcessSupervisor()
        self._wake_r, self._wake_w = os.pipe()
        extra = ["--params-file", self.recipe.config_file] if self.recipe.config_file else []
        monitor_file = write_params_file(self._tmp / "monitor.yaml", MONITOR_NODE, recipe.monitor.params,
                                         self.recipe.namespace)
        monitor_argv = [str(resolve_executable(DEFAULT_PACKAGE, _MONITOR_EXE)),
                        *self.ros_args(self.recipe.monitor.log_level),
                        "--params-file", str(monitor_file), *extra]
        policy = self.recipe.process_policy
        monitor_policy = (attrs.evolve(policy, max_retries=None) if self.recipe.on_monitor_fail == "respawn"
                          else policy)  # a Monitor is never given up silently
        entries = [_Process(MONITOR_NODE, monitor_argv, _child_env(recipe.monitor), monitor_policy, None, False)]
        for package in self.local_packages():
            exe = str(resolve_executable(package.package, package.executable))
            for component in package.components:
                name = component.component_name
                params = recipe.component(name)
                path = write_params_file(self._tmp / f"{name}.yaml", name, params.params, self.recipe.namespace)
                argv = [exe, *self.ros_args(package.log_level), "-r", f"__node:={name}",
                        "--params-file", str(path), *extra]
                env = _child_env(params)
                client = LifecycleClient(self.node, node_key(name, self.recipe.namespace), self.interrupted)
                entries.append(_Process(name, argv, env, self.recipe.process_policy, client, name in package.activate))
        for entry in entries:
            self.processes[entry.name] = entry
            self._launch(entry)
            if entry.lifecycle is not None:
                entry.bringing_up = entry.proc
        # the watch first: a process that exits during the bring-up is a crash, respawned by its policy
        self._watch = threading.Thread(target=self._watch_loop, name="sugar-launcher-watch", daemon=True)
        self._watch.start()
        all_up([(e.name, functools.partial(self._bring_up if e.lifecycle is not None else self._monitor_up, e, p))
                 for e in entries if (p := e.proc) is not None] + self.other_bring_ups())

    def local_packages(self) -> list[Package]:
        """The packages whose processes run here (`run_remote.MultiHostRun`: not those of another host)."""
        return list(self.recipe.packages)

    def other_bring_ups(self) -> list[tuple[str, Callable[[], list[str]]]]:
        """Bring-ups to run beside the local ones (`run_remote.MultiHostRun`: the other hosts' components)."""
        return []

    def _launch(self, entry: _Process) -> None:
        assert self._supervisor is not None
        entry.starts += 1
        entry.instance_id = instance_id(entry.name, entry.starts, self.recipe_id)
        env = {**entry.env, INSTANCE_ENV: entry.instance_id, RECIPE_ENV: self.recipe_id}
        entry.proc = self._supervisor.start(entry.argv, name=entry.name, echo=True, env=env)
        now = time.monotonic()
        entry.respawn.started(now)
        self.publish(self.episodes.respawning(entry.name, now, entry.instance_id))
        if entry.lifecycle is not None:  # the Monitor: start grace for the new process, and its instance
            self.started_pub.publish(String(data=f"{entry.name} {entry.instance_id}"))
        else:
            self._monitor_watch.expect(entry.instance_id, now)

    def _bring_up(self, entry: _Process, proc: ManagedProcess) -> list[str]:
        """Bring `entry`'s component, in process `proc`, to ACTIVE (or INACTIVE if not activated on start);
        [] or [why not]. A `proc` that exits meanwhile is left to the respawn policy: [] at once."""
        if entry.proc is proc:
            entry.bringing_up = proc
        try:
            return self._bring_up_now(entry, proc)
        finally:
            if entry.bringing_up is proc:
                entry.bringing_up = None

    def _exited_in_bring_up(self, entry: _Process, proc: ManagedProcess, code: int) -> list[str]:
        tail = " | ".join(proc.output().strip().splitlines()[-3:])
        _log.error("launcher: '%s' (pid %d) exited with %d during its bring-up%s: a crash, for its respawn policy",
                   entry.name, proc.pid, code, f" (last output: {tail})" if tail else "")
        self._wake()
        return []

    def _bring_up_now(self, entry: _Process, proc: ManagedProcess) -> list[str]:
        assert entry.lifecycle is not None
        timeout = self.recipe.activation_timeout
        deadline = time.monotonic() + timeout
        target = "active" if entry.activate else "inactive"
        alive = lambda: proc.poll() is None  # noqa: E731  (this instance only: never its successor)
        if not entry.lifecycle.wait_ready(deadline, alive):
            if self.interrupted():
                return []
            code = proc.poll()
            if code is not None:
                return self._exited_in_bring_up(entry, proc, code)
            return [f"component '{entry.name}' did not come up: it did not answer within {timeout:g} s"]
        if not entry.lifecycle.bring_to(target, deadline, alive):
            if self.interrupted():
                return []
            code = proc.poll()
            if code is not None:
                return self._exited_in_bring_up(entry, proc, code)
            return [f"component '{entry.name}' did not become {target.upper()} within {timeout:g} s"]
        _log.info("launcher: component '%s' %s (pid %d)", entry.name, target, proc.pid)
        if entry.proc is proc:
            self.publish(self.episodes.up(entry.name, time.monotonic()))
        return []

    def _monitor_up(self, entry: _Process, proc: ManagedProcess) -> list[str]:
        """Wait for the Monitor to be ready (it has no lifecycle): its subscription to ``sugar/started``, the
        last one it makes, once its event and status subscriptions exist, is in the graph; [] or [why not]."""
        assert self.node is not None
        key = node_key(entry.name, self.recipe.namespace)
        deadline = time.monotonic() + self.recipe.activation_timeout
        while not self.interrupted():
            code = proc.poll()
            if code is not None:
                return self._exited_in_bring_up(entry, proc, code)
            readers = self.node.get_subscriptions_info_by_topic(self.node.resolve_topic_name(STARTED_TOPIC))
            if any(node_key(r.node_name, r.node_namespace) == key for r in readers):
                return []
            if time.monotonic() >= deadline:
                return [f"the monitor did not come up within {self.recipe.activation_timeout:g} s"]
            self.stopping.wait(0.02)  # the graph has no wait for a node name; a short poll with a deadline
        return []

    def _wake(self) -> None:
        if self._wake_w >= 0:
            try:
                os.write(self._wake_w, b"x")
            except OSError:
                pass

    def _wake_at(self) -> float | None:
        """The next time the watch loop has something to do without an event: a respawn due, a run that
        will have lasted (its episode recovered), the Monitor's heartbeat deadline."""
        times = [t for e in self.processes.values() for t in (e.respawn.respawn_at, e.respawn.stable_at)
                 if t is not None]
        beat = self._monitor_watch.deadline()
        return min([*times, *([beat] if beat is not None else [])], default=None)

    def _watch_loop(self) -> None:
        """Wait for a process to exit, a respawn to be due, a respawn request, or stop; act on it."""
        while not self.stopping.is_set():
            wait_exit_or_wake([e.proc for e in self.processes.values() if e.proc is not None and not e.replacing],
                              self._wake_r, self._wake_at())
            if self.stopping.is_set():
                return
            self._handle_requests()
            self._handle_exits()
            self._watch_monitor()

    def _watch_monitor(self) -> None:
        """A Monitor silent for `monitor_heartbeat_timeout` is frozen: SIGKILL its group, then it is a crash."""
        entry = self.processes.get(MONITOR_NODE)
        silent = self._monitor_watch.silent(time.monotonic())
        if entry is None or entry.proc is None or silent is None or entry.respawn.state is not RespawnState.RUNNING:
            return
        proc = entry.proc
        _log.error("launcher: the monitor (pid %d) sent no heartbeat for %.1f s (%s): killed (SIGKILL), a crash",
                   proc.pid, silent, "stopped" if proc.frozen() else "frozen")
        self._monitor_watch.forget()
        proc.stop(signal.SIGKILL, timeout=SIGINT_TIMEOUT)
        self._crashed(entry, f"no heartbeat for {silent:.1f} s: killed", time.monotonic())

    def _handle_requests(self) -> None:
        with self.lock:
            requests, self._requests = self._requests, []
        for name in requests:
            if self.stopping.is_set():
                return  # no process is started once stop() has begun
            entry = self.processes.get(name)
            if entry is None or entry.lifecycle is None or entry.proc is None:
                _log.warning("launcher: respawn request for %r, which is not a component process of this launcher",
                             name[:200])
                continue
            if entry.bringing_up is not None:
                # a new process that the Monitor has not heard yet (after a crash, say): replacing it helps nothing
                _log.info("launcher: respawn of component '%s' requested while its new process (pid %d) is being "
                          "brought up: not replaced", name, entry.proc.pid)
                continue
            if entry.respawn.state is not RespawnState.RUNNING:
                _log.info("launcher: respawn of component '%s' requested: not running (%s), nothing to replace",
                          name, entry.respawn.state.value.replace("_", " "))
                continue
            now = time.monotonic()
            if not entry.respawn.requested(now):
                _log.error("launcher: respawn of component '%s' requested: refused, %d respawn(s) in a row already "
                           "(on_process_fail max_retries=%s)", name, entry.respawn.crashes,
                           self.recipe.process_policy.max_retries)
                continue
            proc, frozen = entry.proc, entry.proc.frozen()
            _log.warning("launcher: respawn of component '%s' requested (pid %d%s): respawn %d of %s", name,
                         proc.pid, ", stopped: SIGKILL" if frozen else "", entry.respawn.crashes,
                         self.recipe.process_policy.max_retries)
            self.publish(self.episodes.crashed(name, "respawn requested" + (" (process stopped)" if frozen else ""),
                                                 now, entry.instance_id))
            entry.replacing = True
            proc.stop(signal.SIGTERM, timeout=2.0, kill_timeout=2.0)  # a frozen one: SIGKILL, reaped before the new one
            entry.replacing = False
            self._respawn(entry)

    def _handle_exits(self) -> None:
        now = time.monotonic()
        for entry in self.processes.values():
            proc = entry.proc
            if proc is not None and entry.respawn.state is RespawnState.RUNNING:
                code = proc.poll()
                if code is None:
                    if entry.respawn.settled(now):
                        ran = f"ran {entry.respawn.policy.stable_after:g} s"
                        self.publish(self.episodes.recovered(entry.name, now, ran))
                    continue
                proc.stop()  # reap it (and whatever it left in its group)
                if entry.lifecycle is None:
                    self._monitor_watch.forget()
                self._crashed(entry, f"process exited with {code}", now, code)
            elif entry.respawn.due(now):
                self._respawn(entry)

    def _crashed(self, entry: _Process, why: str, now: float, code: int = -9) -> None:
        """`entry`'s process ended without being asked (reaped): respawn it after the back-off, or give up."""
        at = entry.respawn.exited(code, now)
        self.publish(self.episodes.crashed(entry.name, why, now, entry.instance_id))
        what = "component" if entry.lifecycle is not None else "process"
        limit = entry.respawn.policy.max_retries
        if at is not None:
            _log.warning("launcher: %s '%s' %s: respawn %d of %s in %.2f s", what, entry.name, why.replace(
                "process ", ""), entry.respawn.crashes, "unlimited" if limit is None else limit, at - now)
            return
        _log.error("launcher: %s '%s' %s, crash %d in a row: giving up (on_process_fail max_retries=%s)", what,
                   entry.name, why.replace("process ", ""), entry.respawn.crashes, limit)
        self.publish(self.episodes.gave_up(entry.name, now, f"{entry.respawn.crashes} crashes in a row "
                                                                f"(on_process_fail max_retries={limit})"))
        if self.recipe.giveup is not None:
            self.workers.append(self.recipe.giveup.run(entry.name))
        if entry.lifecycle is None:  # on_monitor_fail="shutdown": never run on without a Monitor
            _log.error("launcher: the monitor was given up: shutting the recipe down (on_monitor_fail='shutdown')")
            self.shutdown.ask(f"the monitor crashed {entry.respawn.crashes} times in a row "
                               "(on_monitor_fail='shutdown')")

    def _respawn(self, entry: _Process) -> None:
        if self.stopping.is_set():
            return  # no process is started once stop() has begun
        self._launch(entry)
        proc = entry.proc
        assert proc is not None
        _log.info("launcher: respawned '%s' (pid %d)", entry.name, proc.pid)
        if entry.lifecycle is not None:
            entry.bringing_up = proc  # from now: a respawn request handled before the worker runs sees it
            worker = threading.Thread(target=self._bring_up_logged, args=(entry, proc), name=f"sugar-up-{entry.name}",
                                      daemon=True)
            self.workers = [w for w in self.workers if w.is_alive()] + [worker]
            worker.start()

    def _bring_up_logged(self, entry: _Process, proc: ManagedProcess) -> None:
        """A respawned component's bring-up, of process `proc` only: one that fails is a crash (that process
        killed, respawned by the budget); one whose process exited is left to the watch loop."""
        problems = self._bring_up(entry, proc)
        for problem in problems:
            _log.error("launcher: %s", problem)
        if problems and not self.stopping.is_set() and proc.poll() is None:
            _log.error("launcher: component '%s' (pid %d) did not come up after a respawn: killed, counted as a "
                       "crash", entry.name, proc.pid)
            proc.send_signal(signal.SIGKILL)

    # --- the stop ----------------------------------------------------------------------------------
    def stop_watching(self) -> None:
        self._wake()
        if self._watch is not None:
            self._watch.join(timeout=10.0)
        for entry in self.processes.values():
            entry.respawn.stopped()
        self._monitor_watch.forget()

    def wind_down_jobs(self) -> list[Callable[[float], None]]:
        def shut_down(entry: _Process, deadline: float) -> None:
            assert entry.lifecycle is not None
            if not entry.lifecycle.shut_down(deadline):
                _log.warning("launcher: component '%s' did not shut down cleanly (lifecycle)", entry.name)

        return [functools.partial(shut_down, e) for e in self.processes.values()
                if e.lifecycle is not None and e.proc is not None and e.proc.poll() is None]

    def stop_mode(self) -> None:
        """Every process: SIGINT (a frozen one SIGKILL), SIGTERM after `SIGINT_TIMEOUT`, then SIGKILL; reaped."""
        if self._supervisor is not None:
            self._supervisor.stop_all(signal.SIGINT, SIGINT_TIMEOUT, term_timeout=SIGINT_TIMEOUT)
        fds, (self._wake_r, self._wake_w) = (self._wake_r, self._wake_w), (-1, -1)  # -1 first: no write after
        for fd in fds:
            if fd >= 0:
                os.close(fd)
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
