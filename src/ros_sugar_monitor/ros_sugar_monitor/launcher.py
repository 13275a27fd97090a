"""`Launcher`: runs a recipe as a ROS 2 system, in this process (threaded) or one process per component.

``launcher.add_pkg(components=[...], events_actions={event: action | [actions]}, multiprocessing=...)``
collects a recipe; `bringup()` starts it, blocks until SIGINT/SIGTERM, shuts it down in order and
returns. `start()` / `stop()` are the two halves, for a caller (a test) that drives the wait itself.

Multi-process mode (``multiprocessing=True``, what the flagship uses): the recipe is checked and
written as ``--params-file`` YAML files (`recipe_params`, docs/parameters.md) before anything
starts; then the `monitor` executable and one `component` executable per component (or the
``package_name``/``executable_entry_point`` given) are started under a `ProcessSupervisor`, their
log lines echoed as ``[name] line``. Each component is brought to ACTIVE through its standard
``lifecycle_msgs`` services (readiness: its services in the graph, then an answered get_state;
``activation_timeout`` seconds for each). A component process that crashes is started again after
the `RespawnPolicy` back-off, up to ``on_process_fail(max_retries)`` crashes in a row, then
configured and activated again; one that crashes more often is given up (logged, a closed
``sugar/recoveries`` record, the ``on_giveup`` hook run). A crash is any exit the Launcher did not ask
for (exit code 0 too), also during the bring-up: a bring-up's waits end as soon as the process they
are for has exited, and each bring-up thread acts on that process instance only. The Monitor
process is supervised the same way (no lifecycle), and also by its heartbeat (``monitor/status``,
`MonitorWatch`): silent for ``monitor_heartbeat_timeout`` it is killed (SIGKILL) and respawned;
``on_monitor_fail="respawn"`` respawns it without a budget, ``"shutdown"`` within the
``on_process_fail`` budget and then shuts the recipe down (a recipe never runs on without a Monitor).
A ``std_msgs/String`` with a component's name on ``sugar/respawn`` (the Monitor's request for a hung
component, or the ``respawn`` action) restarts that process at once; a frozen one (SIGSTOP: it
handles no signal) gets SIGKILL at once, and is gone and reaped before the new one starts.
A component class must be importable by its process: a class of a module (``pkg.mod:Class``), or
one defined in the recipe file itself, which the process then imports *by path* (the file's
directory on its ``PYTHONPATH``); such a recipe must guard its bring-up under
``if __name__ == "__main__":``, and one that does not is refused before anything starts.

Threaded mode: each component on a Context and single-threaded executor thread of its own in this
process, brought up with `BaseComponent.drive_lifecycle`; the Monitor likewise, built from the
recipe's objects as they are (lambdas and local functions work here), calling the components'
methods on their instances.

A component process the Launcher starts (at bring-up, after a crash) gets a fresh ``SUGAR_INSTANCE_ID``
and is announced on ``sugar/started`` (``std_msgs/String``, ``"<name> <instance_id>"``), so that the
Monitor gives the new process its start grace instead of judging it silent before discovery has found
it, and counts that instance's heartbeats only; and a respawn request for a component whose new process
is still being brought up is ignored (logged).

Process-level actions reach the Launcher as requests on topics its own node subscribes to, in both
modes (the seed's InternalEvent; `ros_sugar.actions`): ``actions.respawn(component=)`` as above (in
threaded mode, a lifecycle restart: there is no process to replace), ``actions.shutdown_all(reason=)``
on ``sugar/shutdown``, which ends `wait()` and so `bringup()`, as SIGINT does.

Names and several recipes in one domain: ``Launcher(namespace="robot1")`` runs every node of the recipe
(the components, the Monitor, its own ``sugar_launcher``) in ``/robot1``, and every name they use is
relative, so it resolves there (services, status, request and trace topics; `ros_sugar_monitor.monitor`).
Each run has a recipe id (`recipe_id`, `ros_sugar.core.recipe_id`), given to its processes
(``SUGAR_RECIPE_ID``) and ending every instance id it makes: a request tagged by another recipe (one with
the same names in the same namespace) is ignored, and logged as an ERROR once per kind and recipe, as is the
heartbeat of another recipe's Monitor.

Process-level episodes (crashes, respawns, give-ups) are published on ``sugar/recoveries`` as
``RecoveryEpisode`` records of source ``"launcher"`` (`ProcessEpisodes`).

Shutdown (both modes): each component is deactivated and shut down (lifecycle), then every
process gets SIGINT (a frozen one SIGKILL), what is left after a deadline SIGTERM, then SIGKILL;
everything is reaped. `bringup()` of a system that could not be brought up logs one line per cause
and exits with code 1 (`SystemExit`), without a traceback.
"""

# mypy: disallow-untyped-calls=False

from __future__ import annotations

import functools
import json
import logging
import math
import os
import select
import shutil
import signal
import site
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import FrameType
from typing import Any

import attrs
import rclpy
from rclpy.context import Context
from rclpy.impl.logging_severity import LoggingSeverity
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown
from std_msgs.msg import String

from ros_sugar.actions import RESPAWN_TOPIC, SHUTDOWN_TOPIC
from ros_sugar.core.action import Action
from ros_sugar.core.base_component import RECOVERIES_QOS, BaseComponent
from ros_sugar.core.config import Backoff
from ros_sugar.core.event import Event
from ros_sugar.core.fastdds import disable_intraprocess_delivery
from ros_sugar.core.recipe_id import RECIPE_ENV, instance_id, new_recipe_id, of_recipe, register, split_tag
from ros_sugar.core.recovery_record import RECOVERIES_TOPIC, EpisodeRecord
from ros_sugar.core.spin_thread import SpinThread
from ros_sugar.core.status import INSTANCE_ENV
from ros_sugar.errors import SugarError
from ros_sugar.io.names import topic_name_error
from ros_sugar.limits import MAX_SECONDS, finite_real
from ros_sugar_msgs.msg import ComponentStatus, RecoveryEpisode

from ros_sugar.core.lifecycle_client import LifecycleClient
from ._monitor_watch import MonitorWatch
from ._process_episodes import ProcessEpisodes
from ._process_giveup import GiveupHook
from .health import RestartPolicy
from .monitor import STARTED_QOS, STARTED_TOPIC, Monitor
from .processes import ManagedProcess, ProcessSupervisor, Respawn, RespawnPolicy, RespawnState, resolve_executable
from .recipe_params import (
    CHILD_ENV,
    MONITOR_NODE,
    InvalidRecipe,
    ProcessParams,
    RecipeParams,
    check_actions,
    check_components,
    guard_against_child_bringup,
    merge_events_actions,
    node_key,
    normalize_events_actions,
    recipe_params,
    write_params_file,
)
from .recording import CHUNK_SECONDS, check_chunk_seconds, record_path

__all__ = ["LaunchError", "Launcher"]

_log = logging.getLogger(__name__)
DEFAULT_ACTIVATION_TIMEOUT = 30.0  # seconds for a component to become ACTIVE when activation_timeout is None
WIND_DOWN_TIMEOUT = 5.0  # seconds for the lifecycle deactivate + shutdown of all components at stop
SPIN_STOP_TIMEOUT = 5.0  # seconds for all the spin threads to end at stop (a callback in progress finishes)
SIGINT_TIMEOUT = 5.0  # seconds a process has after SIGINT, then after SIGTERM, before SIGKILL
DEFAULT_MONITOR_HEARTBEAT_TIMEOUT = 3.0  # seconds of Monitor silence before it is killed and respawned
MONITOR_FAIL_CHOICES = ("respawn", "shutdown")
_DEFAULT_PACKAGE, _COMPONENT_EXE, _MONITOR_EXE = "ros_sugar_monitor", "component", "monitor"


class LaunchError(SugarError, RuntimeError):
    """The system could not be brought up (a component did not become ACTIVE in time, ...); `causes`: one line each."""

    def __init__(self, causes: str | Sequence[str]) -> None:
        self.causes = [causes] if isinstance(causes, str) else list(causes)
        super().__init__("; ".join(self.causes))


def _namespace(namespace: Any) -> str:
    """A Launcher's namespace (``robot1``, ``/fleet/robot1``) without its outer slashes; InvalidRecipe if it is none."""
    if not isinstance(namespace, str):
        raise InvalidRecipe(f"Launcher: namespace must be a str, got {namespace!r:.60}")
    name = namespace.strip("/")
    problem = ("it holds a substitution" if "{" in name or "~" in name
               else topic_name_error("/" + name) if name else None)
    if problem is not None:
        raise InvalidRecipe(f"Launcher: namespace {namespace!r:.80} is not a ROS namespace: {problem}")
    return name


def _all_up(jobs: Sequence[tuple[str, Callable[[], list[str]]]]) -> None:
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


_SEVERITIES = {"debug": LoggingSeverity.DEBUG, "info": LoggingSeverity.INFO, "warn": LoggingSeverity.WARN,
               "error": LoggingSeverity.ERROR, "fatal": LoggingSeverity.FATAL}


def _log_level(value: str | None, what: str) -> str | None:
    """A ROS log level by name (any case), lower-cased; None stays None."""
    if value is None:
        return None
    if not isinstance(value, str) or value.lower() not in _SEVERITIES:
        raise InvalidRecipe(f"{what} {value!r:.60} is not one of {', '.join(_SEVERITIES)}")
    return value.lower()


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


class _Package:
    """One `add_pkg` call: its components and how to run them."""

    def __init__(self, components: list[BaseComponent], *, multiprocessing: bool, package: str, executable: str,
                 activate: set[str], log_level: str | None) -> None:
        self.components, self.multiprocessing = components, multiprocessing
        self.package, self.executable, self.activate, self.log_level = package, executable, activate, log_level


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


class Launcher:
    """``Launcher(namespace="", config_file=None, activation_timeout=None)``; see the module docstring.

    `config_file`: a ROS params file given to every process as well (``--params-file``, after the
    generated one). `activation_timeout`: seconds each component has to become ACTIVE at bring-up
    and after a respawn (None: `DEFAULT_ACTIVATION_TIMEOUT`). `health_policy`: the Monitor's
    `RestartPolicy` for silent or failed components (None: its default); in threaded mode a
    process respawn is not possible, so the Monitor's restarts are lifecycle restarts only.
    `record`: the path of an MCAP file the Monitor writes the events' topics and ``/sugar/events``
    to (its ``record`` parameter; `ros_sugar_monitor.recording`), for ``sugar replay`` and Foxglove; a
    respawned Monitor writes the next segment (``run.1.mcap``, ...), never over the last;
    `record_chunk_seconds`: each chunk of it is on disk at most that long after its first message.
    `monitor_log_level`: the Monitor's ROS log level (``"warn"``: no line per firing at all), in both modes.
    `monitor_heartbeat_timeout`: seconds without the Monitor's heartbeat before it is killed and started
    again (multi-process mode). `on_monitor_fail`: ``"respawn"`` (a Monitor that keeps failing is
    respawned with the back-off, without a budget) or ``"shutdown"`` (respawned within the
    ``on_process_fail`` budget, then the whole recipe is shut down, in one line saying why).
    """

    def __init__(self, namespace: str = "", config_file: str | None = None,
                 activation_timeout: float | None = None, *, health_policy: RestartPolicy | None = None,
                 record: str | os.PathLike[str] | None = None, record_chunk_seconds: float = CHUNK_SECONDS,
                 monitor_heartbeat_timeout: float = DEFAULT_MONITOR_HEARTBEAT_TIMEOUT,
                 on_monitor_fail: str = "respawn", monitor_log_level: str | None = None) -> None:
        if activation_timeout is not None and not (isinstance(activation_timeout, (int, float))
                                                   and math.isfinite(activation_timeout) and activation_timeout > 0):
            raise InvalidRecipe(f"Launcher: activation_timeout must be seconds > 0 or None, got {activation_timeout!r}")
        if config_file is not None and not Path(config_file).is_file():
            raise InvalidRecipe(f"Launcher: config_file {config_file!r} is not a file")
        beat = finite_real(monitor_heartbeat_timeout)
        if beat is None or not 0 < beat <= MAX_SECONDS:
            raise InvalidRecipe("Launcher: monitor_heartbeat_timeout must be a finite number of seconds > 0, "
                                f"got {monitor_heartbeat_timeout!r:.60}")
        if on_monitor_fail not in MONITOR_FAIL_CHOICES:
            choices = ", ".join(map(repr, MONITOR_FAIL_CHOICES))
            raise InvalidRecipe(f"Launcher: on_monitor_fail must be one of {choices}, got {on_monitor_fail!r:.60}")
        self.monitor_heartbeat_timeout, self.on_monitor_fail = beat, on_monitor_fail
        self.monitor_log_level = _log_level(monitor_log_level, "Launcher: monitor_log_level")
        if health_policy is not None and not isinstance(health_policy, RestartPolicy):
            raise InvalidRecipe(f"Launcher: health_policy must be a RestartPolicy or None, got {health_policy!r:.80}")
        self.health_policy = health_policy
        try:
            self.record = None if record is None else record_path(record, "Launcher")
            self.record_chunk_seconds = check_chunk_seconds(record_chunk_seconds, "Launcher")
        except SugarError as exc:
            raise InvalidRecipe(str(exc)) from exc
        self.namespace = _namespace(namespace)
        self.recipe_id = new_recipe_id()  # this run's: its processes' instance ids end in @<recipe_id>
        self._strangers: set[str] = set()  # what of another recipe was logged (once each)
        self.config_file = config_file
        # before any participant of this process: the threaded mode puts several in it (fastdds.py: why)
        disable_intraprocess_delivery()
        self.activation_timeout = float(activation_timeout or DEFAULT_ACTIVATION_TIMEOUT)
        self._packages: list[_Package] = []
        self._pairs: list[tuple[Event, list[Action]]] = []
        self._policy = RespawnPolicy()
        self._giveup: GiveupHook | None = None
        self._on_fail: tuple[str, int | None] | None = None  # Sugarcoat's Launcher.on_fail, for components added later
        self._episodes = ProcessEpisodes()
        self._monitor_watch = MonitorWatch(beat)
        self._recoveries_pub: Any = None
        self._fallback_rate: float | None = None
        self._started = False
        self._stopping = threading.Event()
        self._shutdown_asked = threading.Event()
        self.shutdown_reason: str | None = None  # why `wait()` returned: a signal, or a shutdown_all request
        self._lock = threading.Lock()
        # multi-process state
        self._supervisor: ProcessSupervisor | None = None
        self._tmp: Path | None = None
        self._processes: dict[str, _Process] = {}
        self._requests: list[str] = []
        self._restarting: set[str] = set()  # threaded mode: components a requested restart is running for
        self._wake_r, self._wake_w = -1, -1
        self._watch: threading.Thread | None = None
        self._workers: list[threading.Thread] = []
        # ROS state (the launcher's own node, and the threaded mode's components)
        # (context, node, name, its spin once started): the node is destroyed by stop() only if its spin ended
        self._contexts: list[tuple[Context, Node, str, SpinThread | None]] = []
        self._node: Node | None = None
        self._started_pub: Any = None
        self._local: list[BaseComponent] = []
        self._monitor_node: Node | None = None

    # --- the recipe ------------------------------------------------------------------------------
    def add_pkg(self, components: Sequence[BaseComponent], *, events_actions: dict[Event, Any] | None = None,
                multiprocessing: bool = False, package_name: str | None = None,
                executable_entry_point: str | None = None, activate_all_components_on_start: bool = True,
                components_to_activate_on_start: Sequence[BaseComponent | str] | None = None,
                ros_log_level: str | None = None) -> None:
        """Add components (and the events that drive them). All packages of a launcher run in one mode."""
        if self._started:
            raise InvalidRecipe("Launcher.add_pkg: the system is already up")
        components = list(components)
        check_components([c for p in self._packages for c in p.components] + components)
        if self._packages and self._packages[0].multiprocessing != bool(multiprocessing):
            raise InvalidRecipe("Launcher.add_pkg: every package of a launcher runs in the same mode "
                                f"(multiprocessing={self._packages[0].multiprocessing} so far)")
        if (package_name is None) != (executable_entry_point is None):
            raise InvalidRecipe("Launcher.add_pkg: package_name and executable_entry_point go together")
        names = {c.component_name for c in components}
        if activate_all_components_on_start and components_to_activate_on_start is None:
            activate = names
        else:
            activate = {c if isinstance(c, str) else c.component_name for c in components_to_activate_on_start or []}
            unknown = sorted(activate - names)
            if unknown:
                raise InvalidRecipe(f"Launcher.add_pkg: components_to_activate_on_start names "
                                    f"{', '.join(repr(u) for u in unknown)}, not among this package's components")
        ros_log_level = _log_level(ros_log_level, "Launcher.add_pkg: ros_log_level")
        self._pairs.extend(normalize_events_actions(events_actions))
        self._packages.append(_Package(components, multiprocessing=bool(multiprocessing),
                                       package=package_name or _DEFAULT_PACKAGE,
                                       executable=executable_entry_point or _COMPONENT_EXE,
                                       activate=activate, log_level=ros_log_level))
        if self._on_fail is not None:
            for component in components:
                self._set_on_fail(component, *self._on_fail)

    def on(self, event: Event, action: Action | Sequence[Action]) -> None:
        """Run `action` (or each of a list) when `event` fires, after the actions already given for it."""
        self._pairs.extend(normalize_events_actions({event: action}, "Launcher.on"))

    def on_fail(self, action_name: str, max_retries: int | None = None) -> None:
        """Sugarcoat's ``Launcher.on_fail(action_name="restart", max_retries=3)``: the fallback of any failure of
        every component (those added so far and later) is its component action `action_name`. Accepted, with
        a warning naming Sugar's spelling, which is per component: ``component.on_fail(Action(component.restart),
        max_retries=3)``."""
        if not isinstance(action_name, str) or not action_name:
            raise InvalidRecipe(f"Launcher.on_fail: action_name must be the name of a component action, got "
                                f"{action_name!r}")
        _log.warning("Launcher.on_fail(action_name=%r) is Sugarcoat's spelling; Sugar's is per component: "
                     "component.on_fail(Action(component.%s), max_retries=%r) (accepted: set on every component)",
                     action_name, action_name, max_retries)
        for component in self.components:
            self._set_on_fail(component, action_name, max_retries)
        self._on_fail = (action_name, max_retries)

    @staticmethod
    def _set_on_fail(component: BaseComponent, action_name: str, max_retries: int | None) -> None:
        from ros_sugar.utils.component_action import find_component_action

        if find_component_action(type(component), action_name) is None:
            raise InvalidRecipe(f"Launcher.on_fail: component '{component.component_name}' has no @component_action "
                                f"{action_name!r}")
        component.on_fail(Action(getattr(component, action_name)), max_retries=max_retries)

    def on_process_fail(self, max_retries: int | None = 3, *, backoff: Backoff | None = None,
                        stable_after: float = 10.0, on_giveup: Action | Callable[[str], Any] | None = None) -> None:
        """Respawn a crashed process up to `max_retries` times in a row (None: forever), `backoff` apart;
        when that budget is spent, run `on_giveup` once (`GiveupHook`: an Action, or a callable given the
        process's name), in this process."""
        try:
            policy = RespawnPolicy(max_retries=max_retries, stable_after=stable_after,
                                   **({"backoff": backoff} if backoff is not None else {}))
            hook = None if on_giveup is None else GiveupHook(on_giveup, "Launcher.on_process_fail")
        except SugarError as exc:
            raise InvalidRecipe(f"Launcher.on_process_fail: {exc}") from exc
        except TypeError as exc:
            raise InvalidRecipe(str(exc)) from exc
        self._policy, self._giveup = policy, hook

    @property
    def fallback_rate(self) -> float | None:
        """Sugarcoat's rate (Hz) of every component's fallback checks; None: each component's own
        ``config.fallback_rate``. Set, it is written into every component's config at start."""
        return self._fallback_rate

    @fallback_rate.setter
    def fallback_rate(self, value: float) -> None:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
            raise InvalidRecipe(f"Launcher.fallback_rate must be a rate in Hz > 0, got {value!r}")
        self._fallback_rate = float(value)

    @property
    def events_actions(self) -> list[tuple[Event, list[Action]]]:
        """The recipe's events, each with its actions in order (a description: nothing runs)."""
        return merge_events_actions(self._pairs)

    def check(self) -> RecipeParams | None:
        """Everything `start()` refuses, without starting anything (`InvalidRecipe`, or another
        `SugarError` naming the entity); the parameters of every process in multi-process mode.
        ``sugar check`` calls it too."""
        if not self.components:
            raise InvalidRecipe("Launcher: no components to bring up (add_pkg(components=[...]) first)")
        if self.multiprocessing:
            recipe = recipe_params(self.components, self.events_actions, health_policy=self.health_policy)
            if self.record is None:
                return recipe
            try:
                record_path(self.record, "Launcher")  # still writable (a probe file, removed)
            except SugarError as exc:
                raise InvalidRecipe(str(exc)) from exc
            monitor = attrs.evolve(recipe.monitor, params={**recipe.monitor.params, "record": json.dumps(
                str(self.record)), "record_chunk_seconds": json.dumps(self.record_chunk_seconds)})
            return attrs.evolve(recipe, monitor=monitor)
        check_actions(self.events_actions, {c.component_name: c for c in self.components})
        self._local_monitor()  # the Monitor's own refusals (no node is made)
        return None

    @property
    def components(self) -> list[BaseComponent]:
        return [c for p in self._packages for c in p.components]

    @property
    def multiprocessing(self) -> bool:
        return bool(self._packages and self._packages[0].multiprocessing)

    def process(self, name: str) -> ManagedProcess | None:
        """The current process of component `name` (or ``monitor``), multi-process mode."""
        entry = self._processes.get(name)
        return entry.proc if entry is not None else None

    def respawn_state(self, name: str) -> Respawn:
        return self._processes[name].respawn

    # --- bring-up ----------------------------------------------------------------------------------
    def bringup(self) -> None:
        """Start the system, block until SIGINT/SIGTERM, then shut it down in order and return."""
        if not logging.getLogger().handlers:
            logging.basicConfig(level=logging.INFO, format="[launcher] %(message)s", stream=sys.stdout)
        previous: dict[signal.Signals, Any] = {}
        if threading.current_thread() is threading.main_thread():
            def handler(signum: int, _frame: FrameType | None) -> None:
                self._ask_shutdown(signal.Signals(signum).name)

            for sig in (signal.SIGINT, signal.SIGTERM):
                previous[sig] = signal.signal(sig, handler)
        try:
            try:
                self.start()
            except LaunchError as exc:  # one line per cause, exit code 1, no traceback
                for cause in exc.causes:
                    _log.error("launcher: bring-up failed: %s", cause)
                raise SystemExit(1) from None
            if not self._shutdown_asked.is_set():
                _log.info("launcher: up; SIGINT or SIGTERM shuts it down")
            self.wait()
            _log.info("launcher: shutting down (%s)", self.shutdown_reason)
        finally:
            self.stop()
            for sig, old in previous.items():
                signal.signal(sig, old)

    def wait(self, timeout: float | None = None) -> bool:
        """Block until a shutdown is asked (a signal in `bringup`, a ``shutdown_all`` action); True if it was."""
        return self._shutdown_asked.wait(timeout)

    def _ask_shutdown(self, reason: str) -> None:
        with self._lock:
            if not self._shutdown_asked.is_set():
                self.shutdown_reason = reason
                self._shutdown_asked.set()

    def _interrupted(self) -> bool:
        """A shutdown was asked or has begun: a bring-up in progress gives up at once."""
        return self._shutdown_asked.is_set() or self._stopping.is_set()

    def start(self) -> None:
        """Check the recipe, start every process (or thread), bring each component to ACTIVE; return. A
        shutdown asked meanwhile (a signal in `bringup`, a ``shutdown_all``) cuts the bring-up short: it
        returns at once, without an error, and `wait()` is then over."""
        guard_against_child_bringup()
        if self._started:
            raise InvalidRecipe("Launcher.start: already started")
        if self._fallback_rate is not None:
            for component in self.components:
                component.config = attrs.evolve(component.config, fallback_rate=self._fallback_rate)
        recipe = self.check()  # refusals first
        began = time.monotonic()
        self._started = True
        try:
            self._start_launcher_node()
            if recipe is not None:
                self._start_spins()
                self._start_processes(recipe)
            else:
                self._start_threads()
        except BaseException:
            self.stop()
            raise
        if self._shutdown_asked.is_set():
            _log.warning("launcher: bring-up cut short after %.2f s: shutdown asked (%s)", time.monotonic() - began,
                         self.shutdown_reason)
            return
        _log.info("launcher: %d component(s) up in %.2f s (%s)", len(self.components), time.monotonic() - began,
                  "one process each" if self.multiprocessing else "threaded")

    def _ros_args(self, log_level: str | None = None) -> list[str]:
        args = ["--ros-args"]
        if self.namespace:
            args += ["-r", f"__ns:=/{self.namespace}"]
        if log_level is not None:
            args += ["--log-level", log_level.lower()]
        return args

    def _init_context(self, extra: Sequence[str] = ()) -> Context:
        context = Context()
        rclpy.init(args=["sugar_launcher", *self._ros_args(), *extra], context=context,
                   signal_handler_options=SignalHandlerOptions.NO)
        register(context, self.recipe_id)  # its nodes' requests are this recipe's (threaded mode)
        return context

    def _spin(self, context: Context, node: Node, name: str) -> None:
        """`node` to be spun on a thread of its own, from `_start_spins` (all nodes are made before any spins)."""
        self._contexts.append((context, node, name, None))

    def _start_spins(self) -> None:
        self._contexts = [(c, n, name, spin or SpinThread(c, n, name=name)) for c, n, name, spin in self._contexts]

    def _start_launcher_node(self) -> None:
        """The launcher's own node: lifecycle clients, and the process-level requests it serves."""
        context = self._init_context()
        self._node = Node("sugar_launcher", context=context)
        self._node.create_subscription(String, RESPAWN_TOPIC, self._on_respawn_request, 10)
        self._node.create_subscription(String, SHUTDOWN_TOPIC, self._on_shutdown_request, 10)
        self._started_pub = self._node.create_publisher(String, STARTED_TOPIC, STARTED_QOS)
        self._recoveries_pub = self._node.create_publisher(RecoveryEpisode, RECOVERIES_TOPIC, RECOVERIES_QOS)
        if self.multiprocessing:  # best effort: matches the Monitor's heartbeat whatever its reliability
            self._node.create_subscription(ComponentStatus, f"{MONITOR_NODE}/status", self._on_monitor_status,
                                           QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        self._spin(context, self._node, "launcher")

    def _stranger(self, key: str, line: str, *args: Any) -> None:
        """One ERROR line per thing of another recipe heard here (`key`): two recipes share this namespace."""
        with self._lock:
            if key in self._strangers:
                return
            self._strangers.add(key)
        _log.error("launcher: " + line + ": another recipe with the same names runs in namespace '/%s' on this "
                   "domain; ignored here, but service calls to its components reach both recipes' nodes: give "
                   "each recipe a namespace of its own", *args, self.namespace)

    def _own_request(self, msg: String, kind: str) -> str | None:
        """The text of a request of this recipe (or untagged); None for one of another recipe (logged once)."""
        text, recipe = split_tag(str(msg.data))
        if recipe and recipe != self.recipe_id:
            self._stranger(f"{kind} request {recipe}", "a %s request (%r) of recipe %s, not this one (%s)", kind,
                           text[:200], recipe, self.recipe_id)
            return None
        return text

    def _on_monitor_status(self, msg: ComponentStatus) -> None:
        if msg.instance_id and not of_recipe(str(msg.instance_id), self.recipe_id):
            self._stranger(f"monitor {msg.instance_id}", "a heartbeat on %s of monitor instance '%s', not of "
                           "this recipe (%s)", f"{MONITOR_NODE}/status", str(msg.instance_id)[:200], self.recipe_id)
            return
        if self._monitor_watch.heard(str(msg.instance_id), time.monotonic()):
            _log.info("launcher: the monitor's heartbeat is in (instance %s): watched, %g s of silence is a freeze",
                      msg.instance_id or "?", self.monitor_heartbeat_timeout)
            self._wake()  # the watch loop now has a deadline to keep

    def _publish(self, record: EpisodeRecord | None) -> None:
        """Publish a process-level episode record on sugar/recoveries (nothing before the node, or for None)."""
        if record is None or self._recoveries_pub is None or self._node is None:
            return
        try:
            with self._episodes.lock:  # a bring-up thread may move it meanwhile
                msg = record.to_msg(self._node.get_clock().now().to_msg())
            self._recoveries_pub.publish(msg)
        except Exception as exc:  # the context is going down: the record is lost, the supervision goes on
            _log.warning("launcher: recovery record of '%s' not published: %s", record.component, exc)

    def _on_shutdown_request(self, msg: String) -> None:
        text = self._own_request(msg, "shutdown")
        if text is None:
            return
        reason = f"shutdown_all: {text[:200]!r}"
        _log.warning("launcher: shutdown asked (%s)", reason)
        self._ask_shutdown(reason)

    def _on_respawn_request(self, msg: String) -> None:
        if self._stopping.is_set():
            return
        text = self._own_request(msg, "respawn")
        if text is None:
            return
        msg = String(data=text)
        if self.multiprocessing:
            if self._watch is None:  # no process is supervised yet: every process is about to be new
                _log.info("launcher: respawn request for %r before the processes started: ignored", str(msg.data)[:200])
                return
            with self._lock:
                self._requests.append(str(msg.data))
            self._wake()
            return
        local = {c.component_name: c for c in self._local}.get(str(msg.data))
        if local is None:
            _log.warning("launcher: respawn request for %r, which is not a component of this launcher",
                         str(msg.data)[:200])
            return
        name = local.component_name
        with self._lock:
            if name in self._restarting:
                _log.info("launcher: respawn of component '%s' requested while it restarts: not queued", name)
                return
            self._restarting.add(name)
        _log.warning("launcher: respawn of component '%s' requested: one process, so a lifecycle restart", name)

        def restart() -> None:
            try:
                local.drive_lifecycle("restart")
            finally:
                with self._lock:
                    self._restarting.discard(name)

        worker = threading.Thread(target=restart, daemon=True, name=f"sugar-restart-{name}")
        self._workers = [w for w in self._workers if w.is_alive()] + [worker]
        worker.start()

    # --- multi-process mode ----------------------------------------------------------------------------
    def _start_processes(self, recipe: Any) -> None:
        assert self._node is not None  # _start_launcher_node first
        self._tmp = Path(tempfile.mkdtemp(prefix="sugar-launch-"))
        self._supervisor = ProcessSupervisor()
        self._wake_r, self._wake_w = os.pipe()
        extra = ["--params-file", self.config_file] if self.config_file else []
        monitor_file = write_params_file(self._tmp / "monitor.yaml", MONITOR_NODE, recipe.monitor.params,
                                         self.namespace)
        monitor_argv = [str(resolve_executable(_DEFAULT_PACKAGE, _MONITOR_EXE)),
                        *self._ros_args(self.monitor_log_level),
                        "--params-file", str(monitor_file), *extra]
        monitor_policy = (attrs.evolve(self._policy, max_retries=None) if self.on_monitor_fail == "respawn"
                          else self._policy)  # a Monitor is never given up silently
        entries = [_Process(MONITOR_NODE, monitor_argv, _child_env(recipe.monitor), monitor_policy, None, False)]
        for package in self._packages:
            exe = str(resolve_executable(package.package, package.executable))
            for component in package.components:
                name = component.component_name
                params = recipe.component(name)
                path = write_params_file(self._tmp / f"{name}.yaml", name, params.params, self.namespace)
                argv = [exe, *self._ros_args(package.log_level), "-r", f"__node:={name}",
                        "--params-file", str(path), *extra]
                env = _child_env(params)
                client = LifecycleClient(self._node, node_key(name, self.namespace), self._interrupted)
                entries.append(_Process(name, argv, env, self._policy, client, name in package.activate))
        for entry in entries:
            self._processes[entry.name] = entry
            self._launch(entry)
            if entry.lifecycle is not None:
                entry.bringing_up = entry.proc
        # the watch first: a process that exits during the bring-up is a crash, respawned by its policy
        self._watch = threading.Thread(target=self._watch_loop, name="sugar-launcher-watch", daemon=True)
        self._watch.start()
        _all_up([(e.name, functools.partial(self._bring_up if e.lifecycle is not None else self._monitor_up, e, p))
                 for e in entries if (p := e.proc) is not None])

    def _launch(self, entry: _Process) -> None:
        assert self._supervisor is not None
        entry.starts += 1
        entry.instance_id = instance_id(entry.name, entry.starts, self.recipe_id)
        env = {**entry.env, INSTANCE_ENV: entry.instance_id, RECIPE_ENV: self.recipe_id}
        entry.proc = self._supervisor.start(entry.argv, name=entry.name, echo=True, env=env)
        now = time.monotonic()
        entry.respawn.started(now)
        self._publish(self._episodes.respawning(entry.name, now, entry.instance_id))
        if entry.lifecycle is not None:  # the Monitor: start grace for the new process, and its instance
            self._started_pub.publish(String(data=f"{entry.name} {entry.instance_id}"))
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
        deadline = time.monotonic() + self.activation_timeout
        target = "active" if entry.activate else "inactive"
        alive = lambda: proc.poll() is None  # noqa: E731  (this instance only: never its successor)
        if not entry.lifecycle.wait_ready(deadline, alive):
            if self._interrupted():
                return []
            code = proc.poll()
            if code is not None:
                return self._exited_in_bring_up(entry, proc, code)
            return [f"component '{entry.name}' did not come up: it did not answer within {self.activation_timeout:g} s"]
        if not entry.lifecycle.bring_to(target, deadline, alive):
            if self._interrupted():
                return []
            code = proc.poll()
            if code is not None:
                return self._exited_in_bring_up(entry, proc, code)
            return [f"component '{entry.name}' did not become {target.upper()} within {self.activation_timeout:g} s"]
        _log.info("launcher: component '%s' %s (pid %d)", entry.name, target, proc.pid)
        if entry.proc is proc:
            self._publish(self._episodes.up(entry.name, time.monotonic()))
        return []

    def _monitor_up(self, entry: _Process, proc: ManagedProcess) -> list[str]:
        """Wait for the Monitor to be ready (it has no lifecycle): its subscription to ``sugar/started``, the
        last one it makes, once its event and status subscriptions exist, is in the graph; [] or [why not]."""
        assert self._node is not None
        key = node_key(entry.name, self.namespace)
        deadline = time.monotonic() + self.activation_timeout
        while not self._interrupted():
            code = proc.poll()
            if code is not None:
                return self._exited_in_bring_up(entry, proc, code)
            readers = self._node.get_subscriptions_info_by_topic(self._node.resolve_topic_name(STARTED_TOPIC))
            if any(node_key(r.node_name, r.node_namespace) == key for r in readers):
                return []
            if time.monotonic() >= deadline:
                return [f"the monitor did not come up within {self.activation_timeout:g} s"]
            self._stopping.wait(0.02)  # the graph has no wait for a node name; a short poll with a deadline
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
        times = [t for e in self._processes.values() for t in (e.respawn.respawn_at, e.respawn.stable_at)
                 if t is not None]
        beat = self._monitor_watch.deadline()
        return min([*times, *([beat] if beat is not None else [])], default=None)

    def _watch_loop(self) -> None:
        """Wait for a process to exit, a respawn to be due, a respawn request, or stop; act on it."""
        while not self._stopping.is_set():
            fds: list[int] = []
            try:
                for entry in self._processes.values():
                    if entry.proc is not None and entry.proc.poll() is None and not entry.replacing:
                        fds.append(os.pidfd_open(entry.proc.pid))
                at = self._wake_at()
                timeout = max(0.0, at - time.monotonic()) if at is not None else None
                ready, _, _ = select.select([self._wake_r, *fds], [], [], timeout)
            finally:
                for fd in fds:
                    os.close(fd)
            if self._wake_r in ready:
                os.read(self._wake_r, 4096)
            if self._stopping.is_set():
                return
            self._handle_requests()
            self._handle_exits()
            self._watch_monitor()

    def _watch_monitor(self) -> None:
        """A Monitor silent for `monitor_heartbeat_timeout` is frozen: SIGKILL its group, then it is a crash."""
        entry = self._processes.get(MONITOR_NODE)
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
        with self._lock:
            requests, self._requests = self._requests, []
        for name in requests:
            if self._stopping.is_set():
                return  # no process is started once stop() has begun
            entry = self._processes.get(name)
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
                           "(on_process_fail max_retries=%s)", name, entry.respawn.crashes, self._policy.max_retries)
                continue
            proc, frozen = entry.proc, entry.proc.frozen()
            _log.warning("launcher: respawn of component '%s' requested (pid %d%s): respawn %d of %s", name,
                         proc.pid, ", stopped: SIGKILL" if frozen else "", entry.respawn.crashes,
                         self._policy.max_retries)
            self._publish(self._episodes.crashed(name, "respawn requested" + (" (process stopped)" if frozen else ""),
                                                 now, entry.instance_id))
            entry.replacing = True
            proc.stop(signal.SIGTERM, timeout=2.0, kill_timeout=2.0)  # a frozen one: SIGKILL, reaped before the new one
            entry.replacing = False
            self._respawn(entry)

    def _handle_exits(self) -> None:
        now = time.monotonic()
        for entry in self._processes.values():
            proc = entry.proc
            if proc is not None and entry.respawn.state is RespawnState.RUNNING:
                code = proc.poll()
                if code is None:
                    if entry.respawn.settled(now):
                        ran = f"ran {entry.respawn.policy.stable_after:g} s"
                        self._publish(self._episodes.recovered(entry.name, now, ran))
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
        self._publish(self._episodes.crashed(entry.name, why, now, entry.instance_id))
        what = "component" if entry.lifecycle is not None else "process"
        limit = entry.respawn.policy.max_retries
        if at is not None:
            _log.warning("launcher: %s '%s' %s: respawn %d of %s in %.2f s", what, entry.name, why.replace(
                "process ", ""), entry.respawn.crashes, "unlimited" if limit is None else limit, at - now)
            return
        _log.error("launcher: %s '%s' %s, crash %d in a row: giving up (on_process_fail max_retries=%s)", what,
                   entry.name, why.replace("process ", ""), entry.respawn.crashes, limit)
        self._publish(self._episodes.gave_up(entry.name, now, f"{entry.respawn.crashes} crashes in a row "
                                                                f"(on_process_fail max_retries={limit})"))
        if self._giveup is not None:
            self._workers.append(self._giveup.run(entry.name))
        if entry.lifecycle is None:  # on_monitor_fail="shutdown": never run on without a Monitor
            _log.error("launcher: the monitor was given up: shutting the recipe down (on_monitor_fail='shutdown')")
            self._ask_shutdown(f"the monitor crashed {entry.respawn.crashes} times in a row "
                               "(on_monitor_fail='shutdown')")

    def _respawn(self, entry: _Process) -> None:
        if self._stopping.is_set():
            return  # no process is started once stop() has begun
        self._launch(entry)
        proc = entry.proc
        assert proc is not None
        _log.info("launcher: respawned '%s' (pid %d)", entry.name, proc.pid)
        if entry.lifecycle is not None:
            entry.bringing_up = proc  # from now: a respawn request handled before the worker runs sees it
            worker = threading.Thread(target=self._bring_up_logged, args=(entry, proc), name=f"sugar-up-{entry.name}",
                                      daemon=True)
            self._workers = [w for w in self._workers if w.is_alive()] + [worker]
            worker.start()

    def _bring_up_logged(self, entry: _Process, proc: ManagedProcess) -> None:
        """A respawned component's bring-up, of process `proc` only: one that fails is a crash (that process
        killed, respawned by the budget); one whose process exited is left to the watch loop."""
        problems = self._bring_up(entry, proc)
        for problem in problems:
            _log.error("launcher: %s", problem)
        if problems and not self._stopping.is_set() and proc.poll() is None:
            _log.error("launcher: component '%s' (pid %d) did not come up after a respawn: killed, counted as a "
                       "crash", entry.name, proc.pid)
            proc.send_signal(signal.SIGKILL)

    # --- threaded mode -------------------------------------------------------------------------------
    def _start_threads(self) -> None:
        for package in self._packages:
            for component in package.components:
                context = self._init_context(self._ros_args(package.log_level)[1:])
                component.init_node(context=context)
                self._local.append(component)
                self._spin(context, component, component.component_name)
        self._start_local_monitor()
        # every node is made before any executor spins: Node() in one context while executors spin in
        # others is where the start-up freeze was seen (issue 17)
        self._start_spins()
        _all_up([(c.component_name, functools.partial(self._activate_local, c, p))
                 for p in self._packages for c in p.components])

    def _activate_local(self, component: BaseComponent, package: _Package) -> list[str]:
        verb = "start" if component.component_name in package.activate else None
        if verb is None:
            return []
        done: list[bool] = []
        worker = threading.Thread(target=lambda: done.append(component.drive_lifecycle(verb)), daemon=True)
        worker.start()
        deadline = time.monotonic() + self.activation_timeout
        while worker.is_alive() and time.monotonic() < deadline and not self._interrupted():
            worker.join(0.05)
        if self._interrupted():
            return []
        if not done:
            return [f"component '{component.component_name}' did not become ACTIVE within "
                    f"{self.activation_timeout:g} s"]
        if not done[0]:
            return [f"component '{component.component_name}' did not become ACTIVE: "
                    f"{component.last_transition_error}"]
        return []

    def _start_local_monitor(self) -> None:
        """Threaded mode: the Monitor in this process, given the recipe's objects as they are (so local
        functions and lambdas work here) and the components' instances (their methods are called directly)."""
        monitor = self._local_monitor()
        context = self._init_context()
        monitor.init_node(context=context)
        if self.monitor_log_level is not None:  # its own logger only: this process's components keep theirs
            rclpy.logging.set_logger_level(monitor.get_logger().name, _SEVERITIES[self.monitor_log_level])
        self._monitor_node = monitor
        self._spin(context, monitor, MONITOR_NODE)

    def _local_monitor(self) -> Monitor:
        """The threaded mode's Monitor, described (its node not made yet)."""
        policy = attrs.evolve(self.health_policy or RestartPolicy(), respawn=False)  # one process: no respawn
        return Monitor(MONITOR_NODE, events_actions=dict(self.events_actions),
                       components={c.component_name: c.config.heartbeat_timeout for c in self.components},
                       health_policy=policy, component_instances={c.component_name: c for c in self.components},
                       record=None if self.record is None else str(self.record),
                       record_chunk_seconds=self.record_chunk_seconds, recipe_id=self.recipe_id)

    # --- shutdown --------------------------------------------------------------------------------------
    def stop(self) -> None:
        """Deactivate and shut down every component, stop every process (SIGINT, SIGTERM, SIGKILL), reap."""
        if not self._started or self._stopping.is_set():
            return
        self._stopping.set()
        self._wake()
        if self._watch is not None:
            self._watch.join(timeout=10.0)
        for worker in self._workers:
            worker.join(timeout=self.activation_timeout)
        for entry in self._processes.values():
            entry.respawn.stopped()
        self._monitor_watch.forget()
        for record in self._episodes.cancelled(time.monotonic()):
            self._publish(record)
        self._wind_down()
        self._stop_processes()
        self._stop_spins()
        for fd in (self._wake_r, self._wake_w):
            if fd >= 0:
                os.close(fd)
        self._wake_r = self._wake_w = -1
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
        _log.info("launcher: stopped")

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

    def _wind_down(self) -> None:
        """The lifecycle part of the shutdown: deactivate, then shutdown, all components at once."""
        deadline = time.monotonic() + WIND_DOWN_TIMEOUT
        def remote(entry: _Process) -> None:
            assert entry.lifecycle is not None
            if not entry.lifecycle.shut_down(deadline):
                _log.warning("launcher: component '%s' did not shut down cleanly (lifecycle)", entry.name)

        def local(component: BaseComponent) -> None:
            if not component.drive_lifecycle("shutdown"):
                _log.warning("launcher: component '%s' did not shut down cleanly: %s", component.component_name,
                             component.last_transition_error)

        threads = [threading.Thread(target=remote, args=(e,), daemon=True) for e in self._processes.values()
                   if e.lifecycle is not None and e.proc is not None and e.proc.poll() is None]
        threads += [threading.Thread(target=local, args=(c,), daemon=True) for c in self._local]
        for t in threads:
            t.start()
        for t in threads:
            t.join(max(0.0, deadline - time.monotonic()))

    def _stop_processes(self) -> None:
        if self._supervisor is None:
            return
        procs = [e.proc for e in self._processes.values() if e.proc is not None]
        for proc in procs:
            if proc.poll() is None:  # a stopped process would not handle SIGINT: no deadline to wait for it
                proc.send_signal(signal.SIGKILL if proc.frozen() else signal.SIGINT)
        deadline = time.monotonic() + SIGINT_TIMEOUT
        for proc in procs:
            proc.wait(max(0.0, deadline - time.monotonic()))
        for proc in procs:
            if proc.poll() is None:
                _log.warning("launcher: '%s' (pid %d) still running %.0f s after SIGINT: SIGTERM", proc.name,
                             proc.pid, SIGINT_TIMEOUT)
            proc.stop(signal.SIGTERM, timeout=SIGINT_TIMEOUT)  # SIGKILL after that; reaps the group
        self._supervisor.stop_all()
