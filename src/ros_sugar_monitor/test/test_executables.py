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


@pytest.mark.parametrize("executable", ["monitor", "component"])
@pytest.mark.parametrize("flag", ["--help", "-h"])
def test_help_prints_the_usage_and_starts_no_node(executable: str, flag: str, processes: ProcessSupervisor) -> None:
    proc = processes.run_ros("ros_sugar_monitor", executable, flag)
    assert proc.wait(20.0) == 0, proc.output()
    assert f"``{executable} --ros-args" in proc.output() and "ready" not in proc.output(), proc.output()


@pytest.mark.parametrize(("args", "params_file", "said"), [
    (["--ros-args", "-r", "__node:=1bad"], None, "component: error: failed to initialize rcl: Couldn't parse remap "
                                                "rule: '-r __node:=1bad'"),
    (["--ros-args"], "/**:\n  ros__parameters:\n    config: []\n", "an empty list (events: []) has no type: give "
                                                                   "the JSON as text, in quotes"),
])
def test_what_rcl_or_rclpy_refuse_is_one_line(args: list[str], params_file: str | None, said: str,
                                              processes: ProcessSupervisor, tmp_path: os.PathLike[str]) -> None:
    """An argument rcl refuses, an empty list in a params file: exit 1, one line naming it, no traceback."""
    if params_file is not None:
        path = os.path.join(tmp_path, "p.yaml")
        with open(path, "w") as out:
            out.write(params_file)
        args = [*args, "--params-file", path]
    proc = processes.run_ros("ros_sugar_monitor", "component", *args)
    assert proc.wait(20.0) == 1, proc.output()
    assert said in proc.output() and "Traceback" not in proc.output(), proc.output()


def test_a_json_parameter_typed_as_users_type_it_is_taken(ros_context: Context, processes: ProcessSupervisor) -> None:
    """`-p config:={"loop_rate": 10}` (the shell ate the quotes: YAML would read a mapping, which rcl refuses) is
    taken as the JSON text it is: the component starts with that loop_rate."""
    from rcl_interfaces.srv import GetParameters

    from ros_sugar.testing import Spinning, call_service

    proc = processes.run_ros("ros_sugar_monitor", "component", "--ros-args", "-r", "__node:=typed",
                             "-p", 'config:={"loop_rate": 10}')
    probe = Node("probe_typed", context=ros_context)
    try:
        wait_for(lambda: "typed" in _node_names(probe) or proc.poll() is not None, 20.0, what="the component up")
        assert proc.poll() is None, proc.output()
        with Spinning(ros_context, probe):
            request = GetParameters.Request(names=["config"])
            answer = call_service(probe, GetParameters, "/typed/get_parameters", request, 20.0, retry=True)
        assert answer.values[0].string_value == '{"loop_rate": 10}'
    finally:
        probe.destroy_node()
    assert proc.stop(signal.SIGINT) == 0, proc.output()


def test_yaml_safe_quotes_only_json_parameters_that_yaml_would_not_read_as_text() -> None:
    from ros_sugar_monitor.executables._command_line import yaml_safe

    argv = ["x", "--ros-args", "-p", 'config:={"a": 1}', "-p", "events:=[]", "-p", "loop:=5", "-p", "config:='{}'",
            "--param", "inputs:=[{\"name\": \"o'k\"}]", "-r", "__node:={n}"]
    assert yaml_safe(argv, ("config", "events", "inputs")) == [
        "x", "--ros-args", "-p", "config:='{\"a\": 1}'", "-p", "events:='[]'", "-p", "loop:=5", "-p", "config:='{}'",
        "--param", "inputs:='[{\"name\": \"o''k\"}]'", "-r", "__node:={n}"]
    assert yaml_safe(["x", "-p", "config:={}"], ("config",)) == ["x", "-p", "config:={}"]  # not a ROS argument
