"""`Recipe`: what a Launcher is asked to run, as a description (nothing runs here).

``add_pkg``, ``on``, ``on_fail``, ``on_process_fail`` and ``fallback_rate`` build it; `check` says
everything a start would refuse, without starting anything, and is what ``sugar check`` reads. The
two runs (`ros_sugar_monitor.run_threaded`, `ros_sugar_monitor.run_processes`) take it as it is.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import attrs

from ros_sugar.core.action import Action
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import Backoff
from ros_sugar.core.event import Event
from ros_sugar.errors import InvalidConfig, SugarError
from ros_sugar.io.names import topic_name_error
from ros_sugar.limits import MAX_SECONDS, finite_real

from ._process_giveup import GiveupHook
from .health import RestartPolicy
from .monitor import Monitor
from .monitor_options import MonitorOptions, log_level
from .processes import RespawnPolicy
from .recipe_hosts import DEFAULT_HOST_TIMEOUT, LOCAL_HOST, check_host_timeout, check_package_host, check_remote
from .recipe_params import (
    MONITOR_NODE,
    InvalidRecipe,
    RecipeParams,
    check_actions,
    check_components,
    merge_events_actions,
    normalize_events_actions,
    recipe_params,
)
from .recording import record_path

__all__ = ["DEFAULT_ACTIVATION_TIMEOUT", "MONITOR_FAIL_CHOICES", "Package", "Recipe"]

_log = logging.getLogger("ros_sugar_monitor.launcher")
DEFAULT_ACTIVATION_TIMEOUT = 30.0  # seconds for a component to become ACTIVE when activation_timeout is None
DEFAULT_MONITOR_HEARTBEAT_TIMEOUT = 3.0  # seconds of Monitor silence before it is killed and respawned
MONITOR_FAIL_CHOICES = ("respawn", "shutdown")
DEFAULT_PACKAGE, COMPONENT_EXE = "ros_sugar_monitor", "component"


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


def checked_log_level(value: Any, what: str) -> str | None:
    """A ROS log level (`monitor_options.log_level`), its refusal an `InvalidRecipe` naming `what`."""
    try:
        return log_level(value, what)
    except InvalidConfig as exc:
        raise InvalidRecipe(str(exc)) from exc


@attrs.frozen
class Package:
    """One `add_pkg` call: its components and how to run them."""

    components: tuple[BaseComponent, ...]
    multiprocessing: bool
    package: str
    executable: str
    activate: frozenset[str]
    log_level: str | None
    host: str | None = None  # the host agent that runs them (None: this host)


class Recipe:
    """``Recipe(namespace="", config_file=None, activation_timeout=None, monitor=MonitorOptions(), ...)``:
    the `Launcher`'s arguments (see there), checked as they are given."""

    def __init__(self, namespace: str = "", config_file: str | None = None,
                 activation_timeout: float | None = None, *, monitor: MonitorOptions | None = None,
                 monitor_heartbeat_timeout: float = DEFAULT_MONITOR_HEARTBEAT_TIMEOUT,
                 on_monitor_fail: str = "respawn", host_timeout: float = DEFAULT_HOST_TIMEOUT) -> None:
        self.host_timeout = check_host_timeout(host_timeout)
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
        if monitor is not None and not isinstance(monitor, MonitorOptions):
            raise InvalidRecipe(f"Launcher: monitor must be a MonitorOptions, got {monitor!r:.80}")
        self.monitor = monitor or MonitorOptions()
        self.monitor_heartbeat_timeout, self.on_monitor_fail = beat, on_monitor_fail
        self.namespace = _namespace(namespace)
        self.config_file = config_file
        self.activation_timeout = float(activation_timeout or DEFAULT_ACTIVATION_TIMEOUT)
        self.packages: list[Package] = []
        self._pairs: list[tuple[Event, list[Action]]] = []
        self.process_policy = RespawnPolicy()
        self.giveup: GiveupHook | None = None
        self._on_fail: tuple[str, int | None] | None = None  # Sugarcoat's Launcher.on_fail, for components added later
        self._fallback_rate: float | None = None
        self.sealed = False  # started: nothing more can be added

    # --- building it -----------------------------------------------------------------------------
    def add_pkg(self, components: Sequence[BaseComponent], *, events_actions: dict[Event, Any] | None = None,
                multiprocessing: bool = False, package_name: str | None = None,
                executable_entry_point: str | None = None, activate_all_components_on_start: bool = True,
                components_to_activate_on_start: Sequence[BaseComponent | str] | None = None,
                ros_log_level: str | None = None, host: str | None = None) -> None:
        """Add components (and the events that drive them). All packages of a launcher run in one mode.
        `host`: the name of the host agent that runs them (``sugar host --name NAME`` there; multi-process
        only); None: this host."""
        if self.sealed:
            raise InvalidRecipe("Launcher.add_pkg: the system is already up")
        components = list(components)
        check_components([*self.components, *components])
        if self.packages and self.packages[0].multiprocessing != bool(multiprocessing):
            raise InvalidRecipe("Launcher.add_pkg: every package of a launcher runs in the same mode "
                                f"(multiprocessing={self.packages[0].multiprocessing} so far)")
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
        level = checked_log_level(ros_log_level, "Launcher.add_pkg: ros_log_level")
        host = check_package_host(host, bool(multiprocessing))
        self._pairs.extend(normalize_events_actions(events_actions))
        self.packages.append(Package(tuple(components), bool(multiprocessing), package_name or DEFAULT_PACKAGE,
                                     executable_entry_point or COMPONENT_EXE, frozenset(activate), level, host))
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
        process's name), in the launcher's process."""
        try:
            policy = RespawnPolicy(max_retries=max_retries, stable_after=stable_after,
                                   **({"backoff": backoff} if backoff is not None else {}))
            hook = None if on_giveup is None else GiveupHook(on_giveup, "Launcher.on_process_fail")
        except SugarError as exc:
            raise InvalidRecipe(f"Launcher.on_process_fail: {exc}") from exc
        except TypeError as exc:
            raise InvalidRecipe(str(exc)) from exc
        self.process_policy, self.giveup = policy, hook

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

    # --- reading it ------------------------------------------------------------------------------
    @property
    def events_actions(self) -> list[tuple[Event, list[Action]]]:
        """The recipe's events, each with its actions in order (a description: nothing runs)."""
        return merge_events_actions(self._pairs)

    @property
    def components(self) -> list[BaseComponent]:
        return [c for p in self.packages for c in p.components]

    @property
    def hosts(self) -> dict[str, str]:
        """Component name -> the host that runs it, for the components of another host."""
        return {c.component_name: p.host for p in self.packages if p.host is not None for c in p.components}

    def components_by_host(self) -> dict[str, list[str]]:
        """Host name (``"local"``: this host) -> its components' names, in order."""
        out: dict[str, list[str]] = {}
        for p in self.packages:
            out.setdefault(p.host or LOCAL_HOST, []).extend(c.component_name for c in p.components)
        return out

    @property
    def multiprocessing(self) -> bool:
        return bool(self.packages and self.packages[0].multiprocessing)

    def check(self) -> RecipeParams | None:
        """Everything a start refuses, without starting anything (`InvalidRecipe`, or another `SugarError`
        naming the entity); the parameters of every process in multi-process mode."""
        if not self.components:
            raise InvalidRecipe("Launcher: no components to bring up (add_pkg(components=[...]) first)")
        if self.multiprocessing:
            if self.monitor.record is not None:
                try:
                    record_path(self.monitor.record, "Launcher")  # still writable (a probe file, removed)
                except SugarError as exc:
                    raise InvalidRecipe(str(exc)) from exc
            params = recipe_params(self.components, self.events_actions,
                                   options=attrs.evolve(self.monitor, hosts=self.hosts) if self.hosts else self.monitor)
            check_remote(self, params)
            return params
        check_actions(self.events_actions, {c.component_name: c for c in self.components})
        self.threaded_monitor()  # the Monitor's own refusals (no node is made)
        return None

    def threaded_monitor(self, recipe_id: str = "") -> Monitor:
        """The threaded run's Monitor, described (its node not made yet): given the recipe's objects as they
        are (so local functions and lambdas work) and the components' instances (their methods called
        directly); one process, so its health restarts are lifecycle restarts only (no respawn)."""
        policy = attrs.evolve(self.monitor.health_policy or RestartPolicy(), respawn=False)
        return Monitor(MONITOR_NODE, events_actions=dict(self.events_actions),
                       components={c.component_name: c.config.heartbeat_timeout for c in self.components},
                       component_instances={c.component_name: c for c in self.components},
                       options=attrs.evolve(self.monitor, health_policy=policy), recipe_id=recipe_id)
