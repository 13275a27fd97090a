"""Sugar's error hierarchy: every error is a `SugarError` and also the builtin it refines."""

from __future__ import annotations


class SugarError(Exception):
    """Base of every error Sugar raises on purpose."""


class UnknownMessageType(SugarError, ValueError):
    """A message type that cannot be resolved to a ROS message class."""


class InvalidCondition(SugarError, ValueError):
    """A condition that cannot be built: bad operator, reference or shape."""


class InvalidEventOption(SugarError, ValueError):
    """An event option (delay, hold time, name) outside its domain."""


class InvalidReference(SugarError, TypeError):
    """A reference value of the wrong type for the field it is compared with."""


class SerializationError(SugarError, ValueError):
    """JSON that does not describe a Sugar object; the message names the offending field."""


class InvalidAction(SugarError, ValueError):
    """An action that cannot be built, serialized or called as asked."""


class InvalidConfig(SugarError, ValueError):
    """A component configuration outside its domain."""
