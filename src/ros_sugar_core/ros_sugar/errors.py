"""Sugar's error hierarchy: every error is a `SugarError` and also the builtin it refines."""

from __future__ import annotations

from ._shown import shown


class SugarError(Exception):
    """Base of every error Sugar raises on purpose."""


class InvalidType(SugarError, TypeError):
    """An argument of the wrong kind of object (not a Condition, not a collection, ...)."""


class UnknownInterfaceType(SugarError, ValueError):
    """A ``pkg/msg/Type`` or ``pkg/srv/Type`` name that does not resolve to a registered ROS interface."""


class UnknownMessageType(UnknownInterfaceType):
    """A message type that cannot be resolved to a ROS message class."""


class UnknownServiceType(UnknownInterfaceType):
    """A service type that cannot be resolved to a ROS service class."""


class UnknownField(SugarError, AttributeError):
    """A path step naming a field the message does not have."""


class InvalidIndex(SugarError, IndexError):
    """An index into a sequence that can never be valid (beyond a fixed size, or beyond int64)."""


class InvalidPathStep(SugarError, TypeError):
    """A path step that is neither a field name nor an int, or an index into a non-sequence."""


class InvalidTopic(SugarError, ValueError):
    """A topic that cannot be built: bad name or data_timeout."""


class InvalidQoS(SugarError, ValueError):
    """A QoS policy value outside its domain."""


class InvalidCondition(SugarError, ValueError):
    """A condition that cannot be built: bad operator, reference, shape or depth."""


class InvalidEventOption(SugarError, ValueError):
    """An event option (delay, hold time, name) outside its domain."""


class InvalidReference(SugarError, TypeError):
    """A reference value that can never match its field: wrong type, out of the field's range, NaN."""


class SerializationError(SugarError, ValueError):
    """JSON that does not describe a Sugar object; the message names the offending field."""


class InvalidAction(SugarError, ValueError):
    """An action that cannot be built, serialized or called as asked."""


class ServiceTimeout(SugarError, TimeoutError):
    """A ROS service that is not available, or did not answer, within the action's timeout."""


class InvalidConfig(SugarError, ValueError):
    """A component configuration outside its domain."""


class InvalidFieldValue(SugarError, ValueError):
    """A value that a message field cannot hold; `expected` says what it can."""

    def __init__(self, value: object, expected: str) -> None:
        super().__init__(f"{shown(value)} ({type(value).__name__}) is not {expected}")
        self.value = value
        self.expected = expected


class InvalidState(SugarError, RuntimeError):
    """An operation asked of an object in a state where it cannot be done (a node made twice)."""
