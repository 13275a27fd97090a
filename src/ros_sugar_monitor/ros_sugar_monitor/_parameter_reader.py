"""`parameter_reader`: the throwaway node that reads an executable's start-up parameters; `misspelled_parameters`."""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence
from typing import Any

from rclpy.node import Node

from ros_sugar.errors import InvalidConfig

__all__ = ["misspelled_parameters", "parameter_reader"]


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


def misspelled_parameters(given: Iterable[str], known: Sequence[str]) -> list[str]:
    """One line for each of the `given` parameter names that looks like a misspelling of a `known` one
    (``fallbaks`` for ``fallbacks``): it would be ignored, and the process run without what it meant.

    A warning, not a refusal: a params file given to every process (the Launcher's ``config_file``)
    also carries the parameters a component declares for itself, which the executables cannot know.
    """
    lines = []
    for name in sorted(set(given) - set(known)):
        close = difflib.get_close_matches(name, known, n=1, cutoff=0.8)
        if close:
            lines.append(f"parameter '{name}' is not one this node reads (did you mean '{close[0]}'?); it is ignored")
    return lines
