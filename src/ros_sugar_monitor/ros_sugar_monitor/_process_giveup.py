"""`GiveupHook`: the recipe's process-level ``on_giveup``, run once when a process's respawn budget is spent.

``Launcher.on_process_fail(..., on_giveup=...)`` takes an `Action` (run as it is, in the Launcher's
process: ``action.execute()``) or a callable (called with the name of the process given up). It
runs on a thread of its own, so that a slow hook holds back no other process's supervision; its
outcome (its result, or the exception it raised) is logged in one line.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

from ros_sugar.core.action import Action

__all__ = ["GiveupHook"]

_log = logging.getLogger("ros_sugar_monitor.launcher")


class GiveupHook:
    def __init__(self, hook: Action | Callable[[str], Any], where: str) -> None:
        if not (isinstance(hook, Action) or callable(hook)):
            raise TypeError(f"{where}: on_giveup must be an Action or a callable taking the process name, "
                            f"got {hook!r:.80} ({type(hook).__name__})")
        self.hook = hook
        self.label = hook.label if isinstance(hook, Action) else getattr(hook, "__qualname__", repr(hook))

    def run(self, name: str) -> threading.Thread:
        """Run the hook for process `name` on a thread of its own (returned, started)."""
        def run() -> None:
            try:
                result = self.hook.execute() if isinstance(self.hook, Action) else self.hook(name)
            except Exception as exc:  # the recipe's code: logged, never kills the supervision
                _log.error("launcher: on_giveup '%s' for '%s' raised %s: %s", self.label, name, type(exc).__name__,
                           exc)
                return
            _log.warning("launcher: on_giveup '%s' for '%s' ran: %r", self.label, name, result)

        thread = threading.Thread(target=run, name=f"sugar-giveup-{name}", daemon=True)
        thread.start()
        return thread
