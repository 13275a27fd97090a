"""What the `monitor` and `component` executables do with their command line before rclpy sees it.

- ``-h`` / ``--help`` (outside ``--ros-args``) prints the executable's help and exits 0, instead
  of starting a node.
- ``-p config:={"loop_rate": 10}`` is what users type for a JSON-valued parameter (the shell has
  eaten the quotes of ``-p config:='{"loop_rate": 10}'``), but rcl reads ``-p`` values as YAML, and
  a YAML mapping or list is no parameter value: rcl refuses it with a traceback. For the
  parameters that take JSON text, such a value is passed on as the YAML string it was meant as.
- What rcl still refuses (``-r __node:=1bad``) ends in one line naming the argument, exit 1.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from pathlib import Path

__all__ = ["run"]


def yaml_safe(argv: Sequence[str], json_params: Sequence[str]) -> list[str]:
    """`argv` with each ``-p NAME:=VALUE`` of a JSON parameter whose VALUE YAML would read as a mapping or a
    list (it starts with ``{`` or ``[``) turned into ``NAME:='VALUE'``, a YAML string."""
    out = list(argv)
    in_ros_args = False
    for i, arg in enumerate(out):
        if arg == "--ros-args":
            in_ros_args = True
        elif arg == "--":
            in_ros_args = False
        elif in_ros_args and i > 0 and out[i - 1] in ("-p", "--param"):
            name, sep, value = arg.partition(":=")
            if sep and name in json_params and value.lstrip()[:1] in ("{", "["):
                out[i] = f"{name}:='" + value.replace("'", "''") + "'"
    return out


def wants_help(argv: Sequence[str]) -> bool:
    """``-h`` or ``--help`` among the arguments before ``--ros-args``."""
    before = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    return any(a in ("-h", "--help") for a in before)


def run(spin: Callable[[Sequence[str]], int], doc: str, json_params: Sequence[str],
        argv: Sequence[str] | None = None) -> int:
    """The executable's main: help, or `spin` with the command line made safe; rcl's refusals in one line."""
    argv = list(sys.argv if argv is None else argv)
    name = Path(argv[0]).name if argv else "sugar"
    if wants_help(argv):
        print(doc.strip())
        return 0
    try:
        return spin(yaml_safe(argv, json_params))
    except Exception as exc:  # rclpy.init's RCLError for arguments rcl refuses
        if type(exc).__name__ != "RCLError":
            raise
        print(f"{name}: error: {str(exc).split(', at ')[0]}", file=sys.stderr)
        return 1
