"""Topics and their message types."""

from .qos import QoSConfig
from .topic import Topic

__all__ = ["QoSConfig", "Topic"]
