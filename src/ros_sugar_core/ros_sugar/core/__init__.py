"""Sugar's core types: conditions, events, actions, fallbacks and the lifecycle BaseComponent.

`BaseComponent` (which needs rclpy) is imported on first use, so that the event language
stays importable and testable without a ROS graph.
"""

from typing import Any

from .action import Action, ActionContext
from .condition import Condition
from .condition_builder import MsgConditionBuilder
from .config import Backoff, BaseComponentConfig
from .dispatch import EventDispatcher, Firing
from .event import Event
from .event_index import EventIndex
from .event_trigger import EventTrigger
from .fallbacks import ComponentFallbacks, Fallback, FallbackChain
from .operators import ConditionLogicOp
from .status import HealthStatus, StatusLevel
from .topic_cache import TopicCache

__all__ = [
    "Action", "ActionContext", "Backoff", "BaseComponent", "BaseComponentConfig", "ComponentFallbacks",
    "Condition", "ConditionLogicOp", "Event", "EventDispatcher", "EventIndex", "EventTrigger", "Fallback",
    "FallbackChain", "Firing", "HealthStatus", "MsgConditionBuilder", "StatusLevel", "TopicCache",
]


def __getattr__(name: str) -> Any:
    if name == "BaseComponent":
        from .base_component import BaseComponent

        return BaseComponent
    raise AttributeError(f"module 'ros_sugar.core' has no attribute {name!r}")
