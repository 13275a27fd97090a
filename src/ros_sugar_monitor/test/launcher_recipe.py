"""A recipe run as a script by test_launcher_process.py: two components in multi-process mode, one of
them of a class defined here (its process imports this file by path), bring-up guarded."""

from __future__ import annotations

import sys
import threading
from typing import Any

from ros_sugar.core.base_component import BaseComponent
from ros_sugar_monitor import Launcher


class Beacon(BaseComponent):
    """A component class defined in the recipe file itself."""

    def _execution_step(self) -> None:
        pass


class StuckConfigure(BaseComponent):
    """Its configure never ends (a device that never answers): the bring-up cannot finish."""

    def on_configure(self, state: Any) -> Any:
        print("stuck: configuring for ever", flush=True)
        threading.Event().wait()


class RefusesActivation(BaseComponent):
    """Its activation fails (its process lives on): the bring-up fails as a whole."""

    def on_activate(self, state: Any) -> Any:
        from rclpy.lifecycle import TransitionCallbackReturn

        return TransitionCallbackReturn.FAILURE


def main() -> None:
    """``--stuck``: the second component never configures (and the activation timeout is a minute);
    ``--refuses-activation``: the second component refuses to activate."""
    stuck = "--stuck" in sys.argv[1:]
    launcher = Launcher(activation_timeout=60.0 if stuck else None)
    if "--refuses-activation" in sys.argv[1:]:
        second: BaseComponent = RefusesActivation("refuser")
    else:
        second = StuckConfigure("stuck") if stuck else BaseComponent("navigator")
    launcher.add_pkg(components=[Beacon("beacon"), second], multiprocessing=True)
    launcher.on_process_fail(max_retries=3)
    launcher.bringup()


if __name__ == "__main__":
    main()
