"""`Launcher`: runs a recipe as a ROS 2 system, in this process (threaded) or one process per component.

``launcher.add_pkg(components=[...], events_actions={event: action | [actions]}, multiprocessing=...)``
collects a recipe (`Recipe`); `bringup()` starts it, blocks until SIGINT/SIGTERM or a ``shutdown_all``
action, shuts it down in order and returns. `start()` / `stop()` are the two halves, for a caller (a
test) that drives the wait itself. `start()` checks the recipe first (`Recipe.check`: nothing starts if
it is refused), then runs it as a `ThreadedRun` or a `ProcessRun`; docs/design.md ("Processes") tells
both runs, the crash respawn, the Monitor's supervision and the ordered stop.

A component class must be importable by its process: a class of a module (``pkg.mod:Class``), or one
defined in the recipe file itself, which the process then imports *by path*; such a recipe must guard
its bring-up under ``if __name__ == "__main__":``, and one that does not is refused before anything
starts. `bringup()` of a system that could not be brought up logs one line per cause and exits with
code 1 (`SystemExit`), without a traceback.
"""

# mypy: disallow-untyped-calls=False

from __future__ import annotations

import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from types import FrameType
from typing import Any

import attrs

from ros_sugar.core.action import Action
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import Backoff
from ros_sugar.core.event import Event
from ros_sugar.core.fastdds import disable_intraprocess_delivery
from ros_sugar.core.recipe_id import new_recipe_id

from .health import RestartPolicy
from .monitor_options import MonitorOptions
from .processes import ManagedProcess, Respawn
from .recipe import DEFAULT_MONITOR_HEARTBEAT_TIMEOUT, Recipe, checked_log_level
from .recipe_hosts import DEFAULT_HOST_TIMEOUT
from .recipe_params import InvalidRecipe, RecipeParams, guard_against_child_bringup
from .run_common import LaunchError, Run, Shutdown
from .run_processes import ProcessRun
from .run_remote import MultiHostRun
from .run_threaded import ThreadedRun

__all__ = ["LaunchError", "Launcher"]

_log = logging.getLogger(__name__)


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
    `monitor`: all of the Monitor's options as one `MonitorOptions` (its ``action_timeout`` too), instead of
    `health_policy`, `record`, `record_chunk_seconds` and `monitor_log_level`.
    `monitor_heartbeat_timeout`: seconds without the Monitor's heartbeat before it is killed and started
    again (multi-process mode). `on_monitor_fail`: ``"respawn"`` (a Monitor that keeps failing is
    respawned with the back-off, without a budget) or ``"shutdown"`` (respawned within the
    ``on_process_fail`` budget, then the whole recipe is shut down, in one line saying why).
    `host_timeout`: seconds `start()` waits for the agents of ``add_pkg(host=...)``, and of an agent's
    silence before its host is reported lost (docs/multihost.md).
    """

    def __init__(self, namespace: str = "", config_file: str | None = None,
                 activation_timeout: float | None = None, *, health_policy: RestartPolicy | None = None,
                 record: str | os.PathLike[str] | None = None, record_chunk_seconds: float | None = None,
                 monitor_heartbeat_timeout: float = DEFAULT_MONITOR_HEARTBEAT_TIMEOUT,
                 on_monitor_fail: str = "respawn", monitor_log_level: str | None = None,
                 monitor: MonitorOptions | None = None, host_timeout: float = DEFAULT_HOST_TIMEOUT) -> None:
        given = {k: v for k, v in (("health_policy", health_policy), ("record", record),
                                   ("record_chunk_seconds", record_chunk_seconds)) if v is not None}
        if monitor is None:
            level = checked_log_level(monitor_log_level, "Launcher: monitor_log_level")
            monitor = MonitorOptions.checked("Launcher", InvalidRecipe, log_level=level, **given)
        elif given or monitor_log_level is not None:
            raise InvalidRecipe("Launcher: monitor=MonitorOptions(...) holds health_policy, record, "
                                "record_chunk_seconds and log_level: give them there, not beside it")
        self.recipe = Recipe(namespace, config_file, activation_timeout, monitor=monitor,
                             monitor_heartbeat_timeout=monitor_heartbeat_timeout, on_monitor_fail=on_monitor_fail,
                             host_timeout=host_timeout)
        self.recipe_id = new_recipe_id()  # this run's: its processes' instance ids end in @<recipe_id>
        # before any participant of this process: the threaded mode puts several in it (fastdds.py: why)
        disable_intraprocess_delivery()
        self._shutdown = Shutdown()
        self.run: Run | None = None
        self._stopped = False

    # --- the recipe (`Recipe`) ---------------------------------------------------------------------
    def add_pkg(self, components: Sequence[BaseComponent], *, events_actions: dict[Event, Any] | None = None,
                multiprocessing: bool = False, package_name: str | None = None,
                executable_entry_point: str | None = None, activate_all_components_on_start: bool = True,
                components_to_activate_on_start: Sequence[BaseComponent | str] | None = None,
                ros_log_level: str | None = None, host: str | None = None) -> None:
        """Add components (and the events that drive them). All packages of a launcher run in one mode;
        `host`: the host agent that runs them (docs/multihost.md), None: this host."""
        self.recipe.add_pkg(components, events_actions=events_actions, multiprocessing=multiprocessing,
                            package_name=package_name, executable_entry_point=executable_entry_point,
                            activate_all_components_on_start=activate_all_components_on_start,
                            components_to_activate_on_start=components_to_activate_on_start,
                            ros_log_level=ros_log_level, host=host)

    def on(self, event: Event, action: Action | Sequence[Action]) -> None:
        """Run `action` (or each of a list) when `event` fires, after the actions already given for it."""
        self.recipe.on(event, action)

    def on_fail(self, action_name: str, max_retries: int | None = None) -> None:
        """Sugarcoat's spelling (`Recipe.on_fail`): every component's fallback is its action `action_name`."""
        self.recipe.on_fail(action_name, max_retries)

    def on_process_fail(self, max_retries: int | None = 3, *, backoff: Backoff | None = None,
                        stable_after: float = 10.0, on_giveup: Action | Callable[[str], Any] | None = None) -> None:
        """Respawn a crashed process up to `max_retries` times in a row (None: forever), `backoff` apart;
        when that budget is spent, run `on_giveup` once (an Action, or a callable given the process's name)."""
        self.recipe.on_process_fail(max_retries, backoff=backoff, stable_after=stable_after, on_giveup=on_giveup)

    @property
    def fallback_rate(self) -> float | None:
        """Sugarcoat's rate (Hz) of every component's fallback checks (`Recipe.fallback_rate`)."""
        return self.recipe.fallback_rate

    @fallback_rate.setter
    def fallback_rate(self, value: float) -> None:
        self.recipe.fallback_rate = value

    @property
    def events_actions(self) -> list[tuple[Event, list[Action]]]:
        return self.recipe.events_actions

    @property
    def components(self) -> list[BaseComponent]:
        return self.recipe.components

    @property
    def multiprocessing(self) -> bool:
        return self.recipe.multiprocessing

    def check(self) -> RecipeParams | None:
        """Everything `start()` refuses, without starting anything (`Recipe.check`; ``sugar check`` too)."""
        return self.recipe.check()

    # the recipe's settings, read as the Launcher's
    namespace = property(lambda self: self.recipe.namespace)
    config_file = property(lambda self: self.recipe.config_file)
    activation_timeout = property(lambda self: self.recipe.activation_timeout)
    monitor_heartbeat_timeout = property(lambda self: self.recipe.monitor_heartbeat_timeout)
    on_monitor_fail = property(lambda self: self.recipe.on_monitor_fail)
    health_policy = property(lambda self: self.recipe.monitor.health_policy)
    record = property(lambda self: self.recipe.monitor.record)
    record_chunk_seconds = property(lambda self: self.recipe.monitor.record_chunk_seconds)
    monitor_log_level = property(lambda self: self.recipe.monitor.log_level)

    # --- the run -------------------------------------------------------------------------------------
    @property
    def shutdown_reason(self) -> str | None:
        """Why `wait()` returned: a signal, or a shutdown_all request."""
        return self._shutdown.reason

    def process(self, name: str) -> ManagedProcess | None:
        """The current process of component `name` (or ``monitor``), multi-process mode."""
        return self.run.process(name) if isinstance(self.run, ProcessRun) else None

    def respawn_state(self, name: str) -> Respawn:
        if not isinstance(self.run, ProcessRun):
            raise KeyError(name)
        return self.run.processes[name].respawn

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
            if not self._shutdown.asked.is_set():
                _log.info("launcher: up; SIGINT or SIGTERM shuts it down")
            self.wait()
            _log.info("launcher: shutting down (%s)", self.shutdown_reason)
        finally:
            self.stop()
            for sig, old in previous.items():
                signal.signal(sig, old)

    def wait(self, timeout: float | None = None) -> bool:
        """Block until a shutdown is asked (a signal in `bringup`, a ``shutdown_all`` action); True if it was."""
        return self._shutdown.asked.wait(timeout)

    def _ask_shutdown(self, reason: str) -> None:
        self._shutdown.ask(reason)

    def start(self) -> None:
        """Check the recipe, start every process (or thread), bring each component to ACTIVE; return. A
        shutdown asked meanwhile (a signal in `bringup`, a ``shutdown_all``) cuts the bring-up short: it
        returns at once, without an error, and `wait()` is then over."""
        guard_against_child_bringup()
        if self.run is not None:
            raise InvalidRecipe("Launcher.start: already started")
        recipe = self.recipe
        if recipe.fallback_rate is not None:
            for component in recipe.components:
                component.config = attrs.evolve(component.config, fallback_rate=recipe.fallback_rate)
        params = recipe.check()  # refusals first
        began = time.monotonic()
        recipe.sealed = True
        process_run = MultiHostRun if recipe.hosts else ProcessRun
        self.run = (process_run(recipe, self.recipe_id, self._shutdown, params=params) if params is not None
                    else ThreadedRun(recipe, self.recipe_id, self._shutdown))
        try:
            self.run.start()
        except BaseException:
            self.stop()
            raise
        if self._shutdown.asked.is_set():
            _log.warning("launcher: bring-up cut short after %.2f s: shutdown asked (%s)", time.monotonic() - began,
                         self.shutdown_reason)
            return
        _log.info("launcher: %d component(s) up in %.2f s (%s)", len(recipe.components), time.monotonic() - began,
                  "one process each" if recipe.multiprocessing else "threaded")

    def stop(self) -> None:
        """Deactivate and shut down every component, stop every process (SIGINT, SIGTERM, SIGKILL), reap."""
        if self.run is None or self._stopped:
            return
        self._stopped = True
        self.run.stop()
        _log.info("launcher: stopped")
