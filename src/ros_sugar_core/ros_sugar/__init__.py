"""Sugar: event-action orchestration for ROS 2.

`ros_sugar.io` describes topics and builds conditions on their messages, `ros_sugar.core`
holds events, actions, fallbacks and the lifecycle `BaseComponent`, `ros_sugar.actions`
the built-in actions.
"""

__version__ = "0.1.0"
