"""The executables resolve as `ros2 run` resolves them, start, and stop cleanly on signals."""

from __future__ import annotations

import signal

import pytest
from rclpy.context import Context
from rclpy.node import Node

from ros_sugar.testing import wait_for
from ros_sugar_monitor.processes import ExecutableNotFound, ProcessSupervisor, resolve_executable


def _node_names(node: Node) -> set[str]:
    return {name for name, _ns in node.get_node_names_and_namespaces()}


@pytest.mark.parametrize("executable", ["monitor", "component"])
def test_executable_resolves_through_ament_index(executable: str) -> None:
    """get_package_prefix + lib/<pkg>/<exe> names an executable file, as for ros2 run."""
    path = resolve_executable("ros_sugar_monitor", executable)
    assert path.parts[-3:] == ("lib", "ros_sugar_monitor", executable)


@pytest.mark.parametrize(("package", "executable", "named"), [
    ("ros_sugar_monitor", "no_such_exe", "no executable 'no_such_exe' in package 'ros_sugar_monitor'"),
    ("no_such_package", "monitor", "no package 'no_such_package' in the ament index"),
])
def test_unknown_executable_is_refused_by_name(package: str, executable: str, named: str,
                                               processes: ProcessSupervisor) -> None:
    """An executable or package that does not exist is named in the error, and nothing starts."""
    with pytest.raises(ExecutableNotFound, match=named) as caught:
        processes.run_ros(package, executable)
    assert isinstance(caught.value, FileNotFoundError)
    assert processes.processes == []


@pytest.mark.parametrize(("executable", "node_name", "sig"), [
    ("monitor", "monitor", signal.SIGINT),
    ("monitor", "monitor", signal.SIGTERM),
    ("component", "lidar_driver", signal.SIGTERM),
])
def test_executable_joins_graph_and_exits_zero_on_signal(
    executable: str, node_name: str, sig: int, ros_context: Context, processes: ProcessSupervisor
) -> None:
    """The node appears in the ROS graph, and SIGINT/SIGTERM end it with exit code 0, no traceback."""
    proc = processes.run_ros("ros_sugar_monitor", executable, "--ros-args", "-r", f"__node:={node_name}")
    probe = Node("probe", context=ros_context)
    try:
        wait_for(lambda: node_name in _node_names(probe) or proc.poll() is not None, 20.0,
                 what=f"node '{node_name}' in the graph")
        assert proc.poll() is None, proc.output()
    finally:
        probe.destroy_node()
    code = proc.stop(sig)
    output = proc.output()
    assert code == 0, output
    assert "Traceback" not in output and "context is not valid" not in output, output
