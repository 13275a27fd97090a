"""An LLM-style tool listing: the components' ``@component_action`` descriptions as one JSON document,
and one of those tools called on the running robot through ``<component>/execute_method``.

The components are the flagship recipe's (ros_sugar_examples.demo). The document maps each
component's name to its tools in the OpenAI function-calling format (`BaseComponent.actions_description`:
the description given to ``@component_action``, or one made from the signature and docstring). An
agent would hand it to a model; here a stand-in "model" picks ``navigator``'s ``navigate_to`` and
fills its arguments from the tool's own parameter schema. The navigator and the odometry then run on
the real Launcher (one process each), the call goes over ROS as any client's would, and the robot
drives to the point. Writes the document to ``demo-output/tools.json``; exit code 0 when the call
succeeded and the robot arrived, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from nav_msgs.msg import Odometry as OdometryMsg

from ros_sugar.core.base_component import BaseComponent
from ros_sugar_monitor import Launcher

from .components import Navigator
from .demo import recipe
from .probe import Probe
from .report import InvalidOutput, output_dir

TARGET = (2.0, 1.0)  # where the stand-in model asks the robot to go
ARRIVAL_TIMEOUT = 20.0  # seconds


def tool_document(components: list[BaseComponent]) -> dict[str, list[dict[str, Any]]]:
    """{component name: [its tools]}: every @component_action of each, as OpenAI-style tool descriptions."""
    return {c.component_name: json.loads(type(c).actions_description()) for c in components}


def dumps(document: dict[str, list[dict[str, Any]]]) -> str:
    """`document` as JSON with one tool per line."""
    parts = [f" {json.dumps(name)}: [\n" + ",\n".join(f"  {json.dumps(tool)}" for tool in tools) + "\n ]"
             for name, tools in document.items()]
    return "{\n" + ",\n".join(parts) + "\n}"


def choose(document: dict[str, list[dict[str, Any]]]) -> tuple[str, str, dict[str, Any]]:
    """The stand-in model: (component, tool, arguments) for "go to (2, 1)", the arguments checked
    against the tool's schema (every required parameter given, each a number where it says so)."""
    tool = next(t["function"] for t in document["navigator"] if t["function"]["name"] == "navigate_to")
    parameters = tool["parameters"]
    arguments = dict(zip(("x", "y"), TARGET))
    missing = [p for p in parameters.get("required", []) if p not in arguments]
    wrong = [p for p, v in arguments.items() if parameters["properties"].get(p, {}).get("type") == "number"
             and not isinstance(v, (int, float))]
    if missing or wrong or set(arguments) - set(parameters["properties"]):
        raise SystemExit(f"tool_listing: arguments {arguments} do not fit the schema of 'navigate_to': {parameters}")
    return "navigator", tool["name"], arguments


def _robot(launcher_recipe: Launcher) -> Launcher:
    """The navigator and the odometry of the flagship recipe, alone on a Launcher of their own (multi-process)."""
    parts = [c for c in launcher_recipe.components if c.component_name in ("navigator", "odometry")]
    launcher = Launcher()
    launcher.add_pkg(components=parts, multiprocessing=True)
    return launcher


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0] if __doc__ else None)
    parser.add_argument("--output", default="demo-output", help="directory for tools.json")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        out = output_dir(args.output)
    except InvalidOutput as exc:
        parser.error(str(exc))  # exit 2, before anything starts
    flagship = recipe(multiprocessing=True)
    document = tool_document(flagship.components)
    text = dumps(document)
    (out / "tools.json").write_text(text + "\n", encoding="utf-8")
    print(text)
    count = sum(len(tools) for tools in document.values())
    print(f"tool_listing: {count} tools of {len(document)} components, written to {out / 'tools.json'}")
    component, name, arguments = choose(document)
    print(f"tool_listing: the model calls {component}.{name}({json.dumps(arguments)})")

    probe = Probe("tool_listing_probe")
    probe.watch_data("/odom", OdometryMsg, "pose.pose.position.x")
    probe.watch_data("/odom", OdometryMsg, "pose.pose.position.y", key="/odom.y")
    launcher = _robot(flagship)
    try:
        launcher.start()
        problem = probe.until(lambda: bool(probe.series["/odom"]), ARRIVAL_TIMEOUT,
                              "odometry (the navigator and the odometry found each other)")
        if problem is not None:
            print(f"tool_listing: {problem}")
            return 1
        response = probe.execute_method(component, name, arguments)
        if isinstance(response, str) or not response.success:
            print(f"tool_listing: the call failed: {response if isinstance(response, str) else response.error_msg}")
            return 1
        print(f"tool_listing: {component}/execute_method answered success={response.success}, "
              f"response_json={response.response_json}")

        def pose() -> tuple[float, float] | None:
            xs, ys = probe.series["/odom"], probe.series["/odom.y"]
            return (xs[-1][1], ys[-1][1]) if xs and ys else None

        def arrived() -> bool:  # the navigator says so, and the odometry agrees
            p = pose()
            return (p is not None and math.hypot(p[0] - TARGET[0], p[1] - TARGET[1]) < 2 * Navigator.ARRIVED
                    and ("navigator", "navigator: arrived") in probe.logs)

        problem = probe.until(arrived, ARRIVAL_TIMEOUT, f"the robot at {TARGET}")
        where = pose()
    finally:
        launcher.stop()
        probe.close()
    if problem is not None:
        print(f"tool_listing: {problem}; last pose {where}")
        return 1
    assert where is not None
    print(f"tool_listing: the robot arrived at ({where[0]:.2f}, {where[1]:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
