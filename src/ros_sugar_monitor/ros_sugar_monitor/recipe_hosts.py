"""What a recipe says of its hosts: ``add_pkg(..., host=NAME)``, checked before anything starts.

A package with a `host` runs on that host, started by its agent (``sugar host --name NAME``:
`ros_sugar_monitor.host_agent`); the run is `ros_sugar_monitor.run_remote.MultiHostRun`. What
cannot cross to another host is refused here, naming the component: a class (or a fallback
function) that only this host can import (defined in the recipe file, imported by path), and a
``config_file`` (a file of this host).
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, Any

from ros_sugar.limits import MAX_SECONDS, finite_real

from .recipe_params import InvalidRecipe, RecipeParams

if TYPE_CHECKING:
    from .recipe import Recipe

__all__ = ["DEFAULT_HOST_TIMEOUT", "LOCAL_HOST", "check_host_timeout", "check_package_host", "check_remote"]

DEFAULT_HOST_TIMEOUT = 10.0  # seconds start() waits for an agent; its silence past this is "host lost"
LOCAL_HOST = "local"  # how `check` and ``sugar check`` name the Launcher's own host
_HOST = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,39}")


def check_host_timeout(value: Any) -> float:
    seconds = finite_real(value)
    if seconds is None or not 0 < seconds <= MAX_SECONDS:
        raise InvalidRecipe(f"Launcher: host_timeout must be a finite number of seconds > 0, got {value!r:.60}")
    return seconds


def check_package_host(host: Any, multiprocessing: bool) -> str | None:
    """`host` of an ``add_pkg`` call (None: this host); InvalidRecipe naming the field."""
    if host is None:
        return None
    if not isinstance(host, str) or not _HOST.fullmatch(host) or host == LOCAL_HOST:
        raise InvalidRecipe(f"Launcher.add_pkg: host {host!r:.60} is not a host name (a letter, then letters, "
                            f"digits or '_', at most 40; not {LOCAL_HOST!r})")
    if not multiprocessing:
        raise InvalidRecipe(f"Launcher.add_pkg: host={host!r} needs multiprocessing=True (a component of another "
                            "host runs in a process of its own there)")
    return host


def check_remote(recipe: Recipe, params: RecipeParams) -> None:
    """What another host cannot run of `recipe` (its `params`, from `recipe_params`): InvalidRecipe."""
    hosts = recipe.hosts
    if not hosts:
        return
    if recipe.config_file is not None:
        raise InvalidRecipe(f"Launcher: config_file {recipe.config_file!r} is a file of this host; the components "
                            f"of host(s) {', '.join(sorted(set(hosts.values())))} cannot read it: give their "
                            "parameters in the recipe")
    for name, host in hosts.items():
        path = params.component(name).python_path
        if path:
            raise InvalidRecipe(f"component '{name}' (host {host!r}): its class or a function of its fallbacks is "
                                f"defined in the recipe file, imported by path ({', '.join(path)}), which host "
                                f"{host!r} cannot do: define it in a module installed there (or on the PYTHONPATH "
                                "of its agent)")
