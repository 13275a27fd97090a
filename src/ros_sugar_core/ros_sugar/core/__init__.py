"""Sugar's core types: conditions, events, actions, fallbacks and the lifecycle BaseComponent."""

from .condition import Condition
from .condition_builder import MsgConditionBuilder
from .event import Event
from .event_index import EventIndex
from .event_trigger import EventTrigger
from .operators import ConditionLogicOp
from .topic_cache import TopicCache

__all__ = [
    "Condition", "ConditionLogicOp", "Event", "EventIndex", "EventTrigger", "MsgConditionBuilder", "TopicCache",
]
