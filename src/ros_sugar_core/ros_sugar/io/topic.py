"""`Topic`: a named, typed ROS topic whose messages conditions are written on."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

import attrs

from .. import _json as J
from .._shown import shown
from ..errors import InvalidTopic, SerializationError, SugarError
from ..limits import finite_real
from .fields import FieldType, message_field_type
from .msg_types import type_name
from .names import topic_name_error
from .qos import QoSConfig
from .supported_types import resolve_msg_type

if TYPE_CHECKING:
    from ..core.condition import Condition
    from ..core.condition_builder import MsgConditionBuilder

def _check_name(_inst: Any, _attribute: Any, value: Any) -> None:
    problem = topic_name_error(value)
    if problem is not None:
        raise InvalidTopic(f"topic name {shown(value)} is not a valid ROS topic name: {problem}")


def _to_qos(value: Any) -> QoSConfig:
    if value is None:
        return QoSConfig()
    if isinstance(value, QoSConfig):
        return value
    return QoSConfig.from_profile(value)


def _check_timeout(inst: Any, _attribute: Any, value: Any) -> None:
    if value is None:
        return
    seconds = finite_real(value)
    if seconds is None or not seconds > 0:
        raise InvalidTopic(f"topic {shown(inst.name)}: data_timeout must be a number of seconds > 0 (finite), "
                           f"or None (never stale), got {shown(value)}")


@attrs.define
class _Conditions:
    """The condition language's two constructors on a topic. It is `ros_sugar.core`, which builds on this
    module, so this module does not import it: `ros_sugar.core.condition_builder` plugs them in
    (`plug_conditions`) when imported, and importing ``ros_sugar`` imports it."""

    msg: Callable[[Topic], MsgConditionBuilder] | None = None  # the root of the message: topic.msg
    any: Callable[[Topic], Condition] | None = None  # the OnAny leaf: topic.any()


_CONDITIONS = _Conditions()


def plug_conditions(*, msg: Callable[[Topic], MsgConditionBuilder], any: Callable[[Topic], Condition]) -> None:
    """Where ``topic.msg`` and ``topic.any()`` get their builder and leaf (called by `ros_sugar.core`)."""
    _CONDITIONS.msg, _CONDITIONS.any = msg, any


_T = TypeVar("_T")


def _plugged(constructor: Callable[[Topic], _T] | None) -> Callable[[Topic], _T]:
    if constructor is None:  # importing any module of ros_sugar plugs them: not seen unless that is undone
        raise InvalidTopic("conditions on topics need ros_sugar.core: import ros_sugar")
    return constructor


@attrs.frozen
class Topic:
    """A topic: `name`, message type, QoS, and `data_timeout`, the age after which its data is stale.

    ``msg_type`` takes a ROS message class, a `ros_sugar.io.supported_types` wrapper or a
    ``pkg/msg/Type`` string; it is stored as the class. ``topic.msg.<field>...`` starts a condition.
    """

    name: str = attrs.field(validator=_check_name)
    msg_type: type = attrs.field(converter=resolve_msg_type)
    qos_profile: QoSConfig = attrs.field(default=None, converter=_to_qos)
    data_timeout: float | None = attrs.field(default=1.0, validator=_check_timeout)

    @property
    def msg(self) -> MsgConditionBuilder:
        """The root of this topic's message: ``topic.msg.data < 10`` builds a Condition."""
        return _plugged(_CONDITIONS.msg)(self)

    def any(self) -> Condition:
        """OnAny as a condition leaf: TRUE while this topic has fresh data (UNKNOWN when it has none, or stale).

        A Topic composes with conditions as this leaf: ``status_topic & (topic.msg.data == 1)``,
        ``topic_a | topic_b``, ``~topic`` (FALSE while fresh, UNKNOWN otherwise: never TRUE).
        """
        return _plugged(_CONDITIONS.any)(self)

    def __and__(self, other: Any) -> Condition:
        composed: Condition = self.any() & other
        return composed

    def __or__(self, other: Any) -> Condition:
        composed: Condition = self.any() | other
        return composed

    def __invert__(self) -> Condition:
        return ~self.any()

    @property
    def field_type(self) -> FieldType:
        return message_field_type(self.msg_type)

    @property
    def type_name(self) -> str:
        """``pkg/msg/Type``."""
        return type_name(self.msg_type)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "msg_type": self.type_name, "qos": self.qos_profile.to_dict(),
                "data_timeout": self.data_timeout}

    @classmethod
    def from_dict(cls, data: Any, where: str = "topic", *, name: str | None = None) -> Topic:
        """Inverse of `to_dict`. `name`: the topic's name where the JSON keys topics by name
        (a condition's ``topics``), so the object itself carries no ``name``."""
        data = J.record(data, where, _KEYS if name is None else _KEYS[1:])
        if name is None:
            name = J.field(data, "name", str, where)
        qos = QoSConfig.from_dict(J.field(data, "qos", dict, where, {}), f"{where}.qos")
        try:
            return cls(name=name, msg_type=J.field(data, "msg_type", str, where), qos_profile=qos,
                       data_timeout=J.field(data, "data_timeout", (int, float, type(None)), where, 1.0))
        except SugarError as exc:
            raise SerializationError(f"{where}: {exc}") from exc

    def __str__(self) -> str:
        return self.name


_KEYS = ("name", "msg_type", "qos", "data_timeout")
