"""The flagship recipe in threaded mode: every component and the Monitor in this one process.

The same recipe as `make demo` (ros_sugar_examples.demo), with ``multiprocessing=False``. What
differs, and the demo says so: a crashed thread cannot be respawned, so the lidar driver's crash
is an exception in every step (``DeviceLost``) until the Monitor's lifecycle restart (its health
policy: in one process, restarts are lifecycle restarts only) reactivates it. Writes
``demo-output/threaded.json`` and ``threaded.png``; exit codes as for `make demo`.
"""

from __future__ import annotations

import sys

from .demo import recipe
from .harness import run


def main() -> int:
    return run(recipe(multiprocessing=False), argv=sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
