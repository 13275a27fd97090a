"""A QoS description that needs no rclpy until it meets a node, and serializes to JSON."""

from __future__ import annotations

import importlib
from typing import Any

import attrs

from .. import _json as J
from .._shown import shown
from ..errors import InvalidQoS, InvalidType, SerializationError
from ..limits import MAX_QOS_DEPTH

_HISTORY = ("keep_last", "keep_all", "system_default")
_RELIABILITY = ("reliable", "best_effort", "system_default")
_DURABILITY = ("volatile", "transient_local", "system_default")


def _one_of(choices: tuple[str, ...]) -> Any:
    def check(_inst: Any, attribute: attrs.Attribute[str], value: str) -> None:
        if value not in choices:
            raise InvalidQoS(f"QoS {attribute.name} {shown(value)} is not one of {', '.join(choices)}")

    return check


def _positive_depth(_inst: Any, _attribute: Any, value: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_QOS_DEPTH:
        raise InvalidQoS(f"QoS depth must be an int >= 1 and at most {MAX_QOS_DEPTH} (rmw takes a C int), "
                         f"got {shown(value)}")


@attrs.frozen
class QoSConfig:
    """History, depth, reliability and durability of a topic; defaults: reliable, keep last 10."""

    history: str = attrs.field(default="keep_last", validator=_one_of(_HISTORY))
    depth: int = attrs.field(default=10, validator=_positive_depth)
    reliability: str = attrs.field(default="reliable", validator=_one_of(_RELIABILITY))
    durability: str = attrs.field(default="volatile", validator=_one_of(_DURABILITY))

    @classmethod
    def from_profile(cls, profile: Any) -> QoSConfig:
        """From an rclpy ``QoSProfile`` (or anything with its four policy attributes)."""
        try:
            return cls(
                history=profile.history.name.lower(),
                depth=int(profile.depth) or 1,
                reliability=profile.reliability.name.lower(),
                durability=profile.durability.name.lower(),
            )
        except AttributeError as exc:
            raise InvalidType(f"qos_profile {shown(profile)} is neither a QoSConfig nor an rclpy QoSProfile") from exc

    def to_profile(self) -> Any:
        """The rclpy ``QoSProfile`` (imports rclpy)."""
        rclpy_qos: Any = importlib.import_module("rclpy.qos")
        return rclpy_qos.QoSProfile(
            history=rclpy_qos.QoSHistoryPolicy[self.history.upper()],
            depth=self.depth,
            reliability=rclpy_qos.QoSReliabilityPolicy[self.reliability.upper()],
            durability=rclpy_qos.QoSDurabilityPolicy[self.durability.upper()],
        )

    def to_dict(self) -> dict[str, Any]:
        return attrs.asdict(self)

    @classmethod
    def from_dict(cls, data: Any, where: str = "qos") -> QoSConfig:
        """Inverse of `to_dict`; a missing policy takes its default, an unknown one is refused."""
        data = J.record(data, where, _FIELDS)
        default = cls()
        try:
            return cls(
                history=J.field(data, "history", str, where, default.history),
                depth=J.field(data, "depth", int, where, default.depth),
                reliability=J.field(data, "reliability", str, where, default.reliability),
                durability=J.field(data, "durability", str, where, default.durability),
            )
        except InvalidQoS as exc:
            raise SerializationError(f"{where}: {exc}") from exc


_FIELDS = tuple(a.name for a in attrs.fields(QoSConfig))
