"""`parameter_reader`: the throwaway node that reads an executable's start-up parameters."""

from __future__ import annotations

from typing import Any

from rclpy.node import Node

from ros_sugar.errors import InvalidConfig

__all__ = ["parameter_reader"]


def parameter_reader(context: Any, name: str) -> Node:
    """A node named `name` holding every parameter given (command line, params file), declared from the
    overrides. rclpy cannot declare one whose value has no type (``events: []`` in a params file): that is
    refused in one line naming the fix, instead of rclpy's traceback."""
    try:
        return Node(name, context=context, allow_undeclared_parameters=True, start_parameter_services=False,
                    enable_rosout=False, automatically_declare_parameters_from_overrides=True)
    except ValueError as exc:
        raise InvalidConfig(f"a parameter has a value rclpy cannot type ({exc}); an empty list "
                            "(events: []) has no type: give the JSON as text, in quotes: events: '[]'") from exc
