"""A recipe run as a script by test_launcher_process.py: two components in multi-process mode, one of
them of a class defined here (its process imports this file by path), bring-up guarded."""

from __future__ import annotations

from ros_sugar.core.base_component import BaseComponent
from ros_sugar_monitor import Launcher


class Beacon(BaseComponent):
    """A component class defined in the recipe file itself."""

    def _execution_step(self) -> None:
        pass


def main() -> None:
    launcher = Launcher()
    launcher.add_pkg(components=[Beacon("beacon"), BaseComponent("navigator")], multiprocessing=True)
    launcher.on_process_fail(max_retries=3)
    launcher.bringup()


if __name__ == "__main__":
    main()
