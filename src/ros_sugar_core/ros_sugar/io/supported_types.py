"""Wrappers for the common message types: ``Topic(name=..., msg_type=Float32)``.

Each wrapper names its ROS type; the ROS module is imported only when the type is used.
`resolve_msg_type` takes any of the spellings of a message type, a wrapper's bare name among them.
"""

from __future__ import annotations

from typing import Any, ClassVar

from .._shown import shown
from ..errors import UnknownMessageType
from .msg_types import import_msg_type, is_message_class


class SupportedType:
    """Base of the wrappers: `ros_type()` is the ROS message class."""

    ros_type_name: ClassVar[str]

    @classmethod
    def ros_type(cls) -> type:
        return import_msg_type(cls.ros_type_name)


def _wrapper(name: str, ros_type_name: str) -> type[SupportedType]:
    return type(name, (SupportedType,), {"ros_type_name": ros_type_name, "__doc__": f"Wrapper of {ros_type_name}."})


String = _wrapper("String", "std_msgs/msg/String")
Bool = _wrapper("Bool", "std_msgs/msg/Bool")
Float32 = _wrapper("Float32", "std_msgs/msg/Float32")
Float64 = _wrapper("Float64", "std_msgs/msg/Float64")
Int8 = _wrapper("Int8", "std_msgs/msg/Int8")
Int16 = _wrapper("Int16", "std_msgs/msg/Int16")
Int32 = _wrapper("Int32", "std_msgs/msg/Int32")
Int64 = _wrapper("Int64", "std_msgs/msg/Int64")
UInt8 = _wrapper("UInt8", "std_msgs/msg/UInt8")
Header = _wrapper("Header", "std_msgs/msg/Header")
Float32MultiArray = _wrapper("Float32MultiArray", "std_msgs/msg/Float32MultiArray")
Float64MultiArray = _wrapper("Float64MultiArray", "std_msgs/msg/Float64MultiArray")
Int32MultiArray = _wrapper("Int32MultiArray", "std_msgs/msg/Int32MultiArray")
Point = _wrapper("Point", "geometry_msgs/msg/Point")
Pose = _wrapper("Pose", "geometry_msgs/msg/Pose")
PoseStamped = _wrapper("PoseStamped", "geometry_msgs/msg/PoseStamped")
Twist = _wrapper("Twist", "geometry_msgs/msg/Twist")
TwistStamped = _wrapper("TwistStamped", "geometry_msgs/msg/TwistStamped")
Odometry = _wrapper("Odometry", "nav_msgs/msg/Odometry")
Path = _wrapper("Path", "nav_msgs/msg/Path")
OccupancyGrid = _wrapper("OccupancyGrid", "nav_msgs/msg/OccupancyGrid")
LaserScan = _wrapper("LaserScan", "sensor_msgs/msg/LaserScan")
Image = _wrapper("Image", "sensor_msgs/msg/Image")
CompressedImage = _wrapper("CompressedImage", "sensor_msgs/msg/CompressedImage")
Imu = _wrapper("Imu", "sensor_msgs/msg/Imu")
BatteryState = _wrapper("BatteryState", "sensor_msgs/msg/BatteryState")
PointCloud2 = _wrapper("PointCloud2", "sensor_msgs/msg/PointCloud2")
ComponentStatus = _wrapper("ComponentStatus", "ros_sugar_msgs/msg/ComponentStatus")

__all__ = [
    "BatteryState",
    "Bool",
    "ComponentStatus",
    "CompressedImage",
    "Float32",
    "Float32MultiArray",
    "Float64",
    "Float64MultiArray",
    "Header",
    "Image",
    "Imu",
    "Int8",
    "Int16",
    "Int32",
    "Int32MultiArray",
    "Int64",
    "LaserScan",
    "OccupancyGrid",
    "Odometry",
    "Path",
    "Point",
    "PointCloud2",
    "Pose",
    "PoseStamped",
    "String",
    "SupportedType",
    "Twist",
    "TwistStamped",
    "UInt8",
]


def resolve_msg_type(msg_type: Any) -> type:
    """A message class from a class, a `SupportedType` wrapper or a ``pkg/msg/Type`` string."""
    if is_message_class(msg_type):
        assert isinstance(msg_type, type)
        return msg_type
    ros_type = getattr(msg_type, "ros_type", None)
    if isinstance(msg_type, type) and callable(ros_type):
        resolved = ros_type()
        if is_message_class(resolved):
            return resolved  # type: ignore[no-any-return]
    if isinstance(msg_type, str):
        return import_msg_type(supported_type_name(msg_type) if msg_type.isidentifier() else msg_type)
    raise UnknownMessageType(
        f"unknown message type {shown(msg_type)}: expected a ROS message class, a ros_sugar.io.supported_types "
        "wrapper, the name of one (\"Float32\") or a 'pkg/msg/Type' string"
    )


def supported_type_name(name: str) -> str:
    """``pkg/msg/Type`` of a bare `ros_sugar.io.supported_types` name (Sugarcoat's ``msg_type="Float32"``)."""
    wrapper = globals().get(name) if name in __all__ else None
    if not isinstance(wrapper, type) or not issubclass(wrapper, SupportedType) or wrapper is SupportedType:
        accepted = ", ".join(n for n in __all__ if n != "SupportedType")
        raise UnknownMessageType(f"unknown message type {shown(name)}: a bare name is one of "
                                 f"ros_sugar.io.supported_types ({accepted}); any other type is written 'pkg/msg/Type'")
    return wrapper.ros_type_name
