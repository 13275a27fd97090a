"""``_bringup_recipe.py N``: N `BaseComponent`s, one process each, with the Monitor; `bringup()` until SIGINT.

The Launcher logs ``launcher: N component(s) up in T s`` once every component is ACTIVE.
"""

from __future__ import annotations

import sys

from ros_sugar.core.base_component import BaseComponent
from ros_sugar_monitor import Launcher


def main() -> None:
    count = int(sys.argv[1])
    launcher = Launcher(activation_timeout=60.0)
    launcher.add_pkg(components=[BaseComponent(f"bringup_{i}") for i in range(count)], multiprocessing=True)
    launcher.bringup()


if __name__ == "__main__":
    main()
