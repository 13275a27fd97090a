"""`monitor` executable: the Sugar Monitor in its own process.

``monitor --ros-args [-r __node:=<name>] --params-file <file.yaml>``: evaluates the events of
the parameters ``events``, ``actions``, ``allowed_functions``, ``components`` and
``health_policy`` (docs/parameters.md; start-up configuration, trusted like a launch file,
read once and read-only), until SIGINT/SIGTERM (exit 0). Parameters that cannot be used end
it with one line naming the problem and exit code 1.
"""

from __future__ import annotations

from rclpy.context import Context
from rclpy.node import Node

from .._monitor_params import PARAMETERS
from .._spin import spin_node
from ..monitor import Monitor
from ._command_line import run


def _make_monitor(context: Context) -> Node:
    return Monitor.from_parameters(context)


def main() -> int:
    return run(lambda argv: spin_node(_make_monitor, argv, events_executor=True), __doc__ or "", PARAMETERS)


if __name__ == "__main__":
    raise SystemExit(main())
