"""The executables resolve as `ros2 run` resolves them, start, and stop cleanly on signals."""

from __future__ import annotations

import signal

import pytest
from rclpy.context import Context
from rclpy.node import Node

from ros_sugar.testing import ChildProcesses, resolve_executable, wait_for


def _node_names(node: Node) -> set[str]:
    return {name for name, _ns in node.get_node_names_and_namespaces()}


@pytest.mark.parametrize("executable", ["monitor", "component"])
def test_executable_resolves_through_ament_index(executable: str) -> None:
    """get_package_prefix + lib/<pkg>/<exe> names an executable file, as for ros2 run."""
    path = resolve_executable("ros_sugar_monitor", executable)
    assert path.parts[-3:] == ("lib", "ros_sugar_monitor", executable)


@pytest.mark.parametrize(("executable", "node_name", "sig"), [
    ("monitor", "monitor", signal.SIGINT),
    ("monitor", "monitor", signal.SIGTERM),
    ("component", "lidar_driver", signal.SIGTERM),
])
def test_executable_joins_graph_and_exits_zero_on_signal(
    executable: str, node_name: str, sig: int, ros_context: Context, processes: ChildProcesses
) -> None:
    """The node appears in the ROS graph, and SIGINT/SIGTERM end it with exit code 0, no traceback."""
    proc = processes.run_ros("ros_sugar_monitor", executable, "--ros-args", "-r", f"__node:={node_name}")
    probe = Node("probe", context=ros_context)
    try:
        wait_for(lambda: node_name in _node_names(probe) or proc.poll() is not None, 20.0,
                 what=f"node '{node_name}' in the graph")
        assert proc.poll() is None, processes.output(proc)
    finally:
        probe.destroy_node()
    code = processes.stop(proc, sig)
    output = processes.output(proc)
    assert code == 0, output
    assert "Traceback" not in output and "context is not valid" not in output, output
