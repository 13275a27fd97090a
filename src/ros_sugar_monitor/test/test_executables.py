"""The executables resolve as `ros2 run` resolves them, start, and stop cleanly on signals."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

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


_SUPERVISOR = """
import sys
from ros_sugar_monitor.processes import ProcessSupervisor
supervisor = ProcessSupervisor()
child = supervisor.run_ros("ros_sugar_monitor", sys.argv[1], "--ros-args", "-r", "__node:=orphan_" + sys.argv[1])
print(child.pid, flush=True)
sys.stdin.read()  # until killed
"""


def _gone_or_zombie(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True


@pytest.mark.parametrize("executable", ["monitor", "component"])
def test_a_child_exits_when_its_supervisor_is_killed_9(executable: str, processes: ProcessSupervisor) -> None:
    """kill -9 of the process that supervises an executable (the launcher's case): the child notices
    that its parent is gone and exits by itself, instead of running on as an orphan."""
    supervisor = subprocess.Popen([sys.executable, "-c", _SUPERVISOR, executable], stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, text=True)
    try:
        assert supervisor.stdout is not None
        child = int(supervisor.stdout.readline())
        wait_for(lambda: os.path.exists(f"/proc/{child}"), 10.0, what="the child to start")
        supervisor.kill()
        supervisor.wait(10.0)
        wait_for(lambda: _gone_or_zombie(child), 10.0, what=f"the orphaned {executable} to exit")
    finally:
        if supervisor.poll() is None:
            supervisor.kill()
        supervisor.wait(10.0)
        try:
            os.killpg(child, signal.SIGKILL)  # only if the test failed: never leave it running
        except (ProcessLookupError, UnboundLocalError):
            pass
