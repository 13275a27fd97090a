"""Helpers for component authors."""

from .component_action import component_action, describe_action, find_component_action, is_component_action

__all__ = ["component_action", "describe_action", "find_component_action", "is_component_action"]
