"""Sugar: event-action orchestration for ROS 2.

`ros_sugar.io` describes topics and builds conditions on their messages, `ros_sugar.core`
holds events, actions, fallbacks and the lifecycle `BaseComponent`, `ros_sugar.actions`
the built-in actions.

Importing the package imports `ros_sugar.actions`, which registers the built-ins in the core's
registry (`ros_sugar.core.builtin_registry`) and, through `ros_sugar.core`, the condition
builders of `ros_sugar.io.topic.Topic`: each layer plugs into the one below it, so whatever
module of Sugar is imported first, JSON loading finds every built-in and ``topic.msg`` works.
"""

__version__ = "0.1.0"

from . import actions as actions  # (after the version: a module of the package may read it)
