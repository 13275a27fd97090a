"""`ThreadedRun`: a recipe in this process, each node on a Context and executor thread of its own.

Each component is brought up with `BaseComponent.drive_lifecycle`; the Monitor is
`Recipe.threaded_monitor` (the recipe's objects as they are, the components' instances). There is
no process to replace, so a respawn request is a lifecycle restart (one at a time per component).
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

from ros_sugar.core.base_component import BaseComponent

from .monitor import Monitor
from .recipe import Package
from .recipe_params import MONITOR_NODE
from .run_common import Run, all_up

__all__ = ["ThreadedRun"]

_log = logging.getLogger("ros_sugar_monitor.launcher")


class ThreadedRun(Run):
    """See the module docstring."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.monitor_node: Monitor | None = None
        self.local: list[BaseComponent] = []
        self.restarting: set[str] = set()  # components a requested restart is running for

    def start(self) -> None:
        self.start_launcher_node()
        for package in self.recipe.packages:
            for component in package.components:
                context = self.init_context(self.ros_args(package.log_level)[1:])
                component.init_node(context=context)
                self.local.append(component)
                self.spin(context, component, component.component_name)
        monitor = self.recipe.threaded_monitor(self.recipe_id)
        context = self.init_context()
        monitor.init_node(context=context)
        self.monitor_node = monitor
        self.spin(context, monitor, MONITOR_NODE)
        # every node is made before any executor spins: Node() in one context while executors spin in
        # others is where the start-up freeze was seen (docs/design.md, threading)
        self.start_spins()
        all_up([(c.component_name, functools.partial(self._activate, c, p))
                for p in self.recipe.packages for c in p.components])

    def _activate(self, component: BaseComponent, package: Package) -> list[str]:
        if component.component_name not in package.activate:
            return []
        done: list[bool] = []
        worker = threading.Thread(target=lambda: done.append(component.drive_lifecycle("start")), daemon=True)
        worker.start()
        timeout = self.recipe.activation_timeout
        deadline = time.monotonic() + timeout
        while worker.is_alive() and time.monotonic() < deadline and not self.interrupted():
            worker.join(0.05)
        if self.interrupted():
            return []
        if not done:
            return [f"component '{component.component_name}' did not become ACTIVE within {timeout:g} s"]
        if not done[0]:
            return [f"component '{component.component_name}' did not become ACTIVE: "
                    f"{component.last_transition_error}"]
        return []

    def respawn_requested(self, name: str) -> None:
        local = {c.component_name: c for c in self.local}.get(name)
        if local is None:
            _log.warning("launcher: respawn request for %r, which is not a component of this launcher", name[:200])
            return
        with self.lock:
            if name in self.restarting:
                _log.info("launcher: respawn of component '%s' requested while it restarts: not queued", name)
                return
            self.restarting.add(name)
        _log.warning("launcher: respawn of component '%s' requested: one process, so a lifecycle restart", name)

        def restart() -> None:
            try:
                local.drive_lifecycle("restart")
            finally:
                with self.lock:
                    self.restarting.discard(name)

        self.keep_worker(threading.Thread(target=restart, daemon=True, name=f"sugar-restart-{name}"))

    def wind_down_jobs(self) -> list[Callable[[float], None]]:
        def shut_down(component: BaseComponent, _deadline: float) -> None:
            if not component.drive_lifecycle("shutdown"):
                _log.warning("launcher: component '%s' did not shut down cleanly: %s", component.component_name,
                             component.last_transition_error)

        return [functools.partial(shut_down, c) for c in self.local]
