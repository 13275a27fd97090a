"""@component_action: decoration-time checks, descriptions, call-time instance check."""

from __future__ import annotations

import json

import pytest

from ros_sugar.errors import InvalidAction
from ros_sugar.utils import component_action, describe_action, is_component_action


def test_return_annotation_must_be_bool_or_none() -> None:
    """A method annotated -> int, or not annotated, is refused when decorated."""
    with pytest.raises(InvalidAction, match="must return bool or None, annotated 'int'"):
        @component_action
        def bad(self) -> int:  # type: ignore[no-untyped-def]
            return 1

    with pytest.raises(InvalidAction, match="needs a return annotation"):
        @component_action
        def unannotated(self):  # type: ignore[no-untyped-def]
            return True


def test_default_description_comes_from_signature_and_docstring() -> None:
    """Without description=, an OpenAI-style tool description is made from the method."""
    @component_action
    def navigate_to(self, *, x: float, y: float, speed: int = 1) -> bool:  # type: ignore[no-untyped-def]
        """Navigate the robot to the specified coordinates."""
        return True

    desc = describe_action(navigate_to)
    assert is_component_action(navigate_to)
    assert desc["function"]["name"] == "navigate_to"
    assert desc["function"]["description"] == "Navigate the robot to the specified coordinates."
    assert desc["function"]["parameters"]["properties"] == {"x": {"type": "number"}, "y": {"type": "number"},
                                                            "speed": {"type": "integer"}}
    assert desc["function"]["parameters"]["required"] == ["x", "y"]
    json.dumps(desc)


def test_explicit_description_is_kept() -> None:
    """description= is stored as _action_description."""
    description = {"type": "function", "function": {"name": "stop", "description": "Stop now."}}

    @component_action(description=description, active=True)
    def stop(self) -> bool:  # type: ignore[no-untyped-def]
        return True

    assert stop._action_description == description  # type: ignore[attr-defined]
    assert stop._action_active is True  # type: ignore[attr-defined]


def test_call_on_a_non_lifecycle_object_is_refused() -> None:
    """Calling the action on something that is not a lifecycle node is a TypeError."""
    class NotANode:
        @component_action
        def go(self) -> None:
            pass

    with pytest.raises(TypeError, match="must be called on a lifecycle node"):
        NotANode().go()
