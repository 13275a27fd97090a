"""Built-in actions: ``actions.log(msg=...)``, ``actions.stop(component=navigator)``, ...

Each function validates its arguments and returns an `Action` that serializes by name with
JSON arguments; `BUILTINS`, the table at the end, maps each name to its run function and to
that same constructor, and registers them in `ros_sugar.core.builtin_registry`, where JSON
loading finds them (importing ``ros_sugar`` imports this module). A built-in runs with an
`ActionContext` whose node does the ROS I/O. Lifecycle actions (`start`, `stop`, `restart`,
`shutdown`) drive the lifecycle itself, whatever methods a component's class defines: a
component in the same process and context through ``drive_lifecycle``, any other through its
standard ``lifecycle_msgs`` services; `update_parameter` likewise uses ``<name>/set_parameters``.
A component's services are named relative to the acting node: ``<name>/change_state`` is
``/<namespace>/<name>/change_state`` for a node in ``/<namespace>`` (the Monitor, the Launcher and the
components of one recipe share its namespace), so a namespaced recipe acts on its own components.

Process-level actions (`respawn`, `shutdown_all`) are requests to the `Launcher` (Sugarcoat's
InternalEvent): a ``std_msgs/String`` on `RESPAWN_TOPIC` (a component's name) or `SHUTDOWN_TOPIC`
(the reason), reliable, depth 10. Both names are relative: they resolve in the namespace of the node
that publishes (the Monitor's, the Launcher's), so systems in different namespaces keep apart. A node
of a recipe tags its request with the recipe's id (``"<text> @<recipe id>"``; `ros_sugar.core.recipe_id`,
whose `recipe_of` knows a node's recipe in either mode), and a Launcher ignores a request of another
recipe, so two recipes that share a namespace do not act on each other. One succeeds when it was
published to a listening Launcher, and fails, saying so, when nothing listens.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from typing import Any

from ._shown import shown
from .core import builtin_registry
from .core.action import Action, ActionContext
from .core.builtin_registry import Builtin
from .core.condition_builder import MsgConditionBuilder
from .core.recipe_id import recipe_of, tagged
from .core.service_call import call_once, silence
from .errors import InvalidAction, InvalidState, ServiceTimeout, UnknownServiceType
from .io.fields import Kind
from .io.msg_json import dict_to_message, message_to_dict
from .io.msg_types import import_srv_type, is_service_class
from .io.names import node_name_error, topic_name_error
from .io.topic import Topic
from .io.values import text_error
from .limits import INT64_MAX, INT64_MIN


# --- helpers --------------------------------------------------------------------------------------
def _component_name(component: Any) -> str:
    name = component if isinstance(component, str) else getattr(component, "component_name", None)
    if not isinstance(name, str):
        raise InvalidAction(f"expected a component (or its name), got {shown(component)}")
    problem = node_name_error(name)
    if problem is not None:
        raise InvalidAction(f"component name {shown(name)} is not a ROS node name: {problem}")
    return name


def _local(component: Any, context: ActionContext) -> Any:
    """The component instance if it runs in this process, in the context's ROS context. A name is the
    running node itself when it is that component's own (a component acting on itself goes through its own
    lifecycle, not its own services: a recovery then knows the restart was its own)."""
    if isinstance(component, str):
        node = context.node
        return node if node is not None and getattr(node, "component_name", None) == component else None
    if not getattr(component, "_node_started", False):
        return None
    if context.node is not None and component.context is not context.node.context:
        return None
    return component


def _srv_type(srv_type: Any, where: str) -> tuple[str, Any]:
    """(``pkg/srv/Type``, the class) of a service class or name, resolved through the ament index now."""
    if is_service_class(srv_type):
        name = f"{srv_type.__module__.split('.')[0]}/srv/{srv_type.__name__}"
    elif isinstance(srv_type, str):
        name = srv_type
    else:
        raise InvalidAction(f"{where}: srv_type must be a service class or 'pkg/srv/Type', got {shown(srv_type)}")
    try:
        return name, import_srv_type(name)
    except UnknownServiceType as exc:
        raise InvalidAction(f"{where}: {exc}") from exc


def call_service(context: ActionContext, srv_type: Any, srv_name: str, request: Any) -> Any:
    """Call `srv_name` once and wait for the answer, ``context.timeout`` in all (the node must be spinning
    elsewhere; `ros_sugar.core.service_call`: the graph is waited for half of that at most); ServiceTimeout
    naming the service without an answer."""
    if context.node is None:
        raise InvalidAction(f"calling '{srv_name}' needs a node in the action context")
    client = context.client(srv_type, srv_name)
    response = call_once(client, request, time.monotonic() + context.timeout)
    if response is None:
        raise ServiceTimeout(silence(client, context.timeout))
    return response


# --- log ------------------------------------------------------------------------------------------
def _log(context: ActionContext, *, msg: str, logger_name: str | None = None) -> bool:
    if logger_name:
        from rclpy.logging import get_logger

        get_logger(logger_name).info(msg)
    else:
        context.logger.info(msg)
    return True


def log(*, msg: str, logger_name: str | None = None) -> Action:
    """Log `msg` at INFO (on `logger_name`, or the running node's logger)."""
    if not isinstance(msg, str):
        raise InvalidAction(f"log: msg must be a str, got {shown(msg)}")
    problem = text_error(msg)
    if problem is not None:
        raise InvalidAction(f"log: msg cannot be logged: {problem}")
    if logger_name is not None and (not isinstance(logger_name, str) or not logger_name):
        raise InvalidAction(f"log: logger_name must be a non-empty str or None, got {shown(logger_name)}")
    return Action.builtin_action(BUILTINS["log"], msg=msg, logger_name=logger_name)


# --- publish_message ------------------------------------------------------------------------------
def _publisher(context: ActionContext, topic: Topic) -> Any:
    key = ("publisher", topic.name)
    if key not in context.resources:
        context.resources[key] = context.node.create_publisher(topic.msg_type, topic.name,
                                                               topic.qos_profile.to_profile())
    return context.resources[key]


def _prepare_publish(context: ActionContext, *, topic: Topic, msg: Any) -> None:
    if context.node is not None:
        _publisher(context, topic)


def _publish(context: ActionContext, *, topic: Topic, msg: Any) -> bool:
    if context.node is None:
        raise InvalidAction(f"publish_message on '{topic.name}' needs a node in the action context")
    _publisher(context, topic).publish(msg)
    return True


def publish_message(*, topic: Topic, msg: Any) -> Action:
    """Publish `msg` on `topic` (its publisher is created when the action is prepared)."""
    if not isinstance(topic, Topic):
        raise InvalidAction(f"publish_message: topic must be a Topic, got {shown(topic)}")
    if not isinstance(msg, topic.msg_type):
        raise InvalidAction(f"publish_message on '{topic.name}': msg must be a {topic.type_name}, "
                            f"got {type(msg).__name__}")
    return Action.builtin_action(BUILTINS["publish_message"], topic=topic, msg=msg)


# --- lifecycle ------------------------------------------------------------------------------------
def _remote(context: ActionContext, name: str, verb: str) -> bool:
    """`verb` on the lifecycle node `name` in another process, through its lifecycle_msgs services
    (`LifecycleClient`: the lost-answer check included), ``context.timeout`` in all."""
    if context.node is None:
        raise InvalidAction(f"the lifecycle of '{name}' needs a node in the action context")
    from .core.lifecycle_client import LifecycleClient

    key = ("lifecycle", name)
    if key not in context.resources:
        context.resources[key] = LifecycleClient(context.node, name)
    client: LifecycleClient = context.resources[key]
    deadline = time.monotonic() + context.timeout
    if not client.wait_ready(deadline):  # a query, sent again until answered: a fresh client's first may be lost
        raise ServiceTimeout(client.silence(context.timeout))
    if verb == "start":
        done = client.bring_to("active", deadline)
    elif verb == "stop":
        done = client.deactivate(deadline)
    else:
        done = client.restart(deadline) if verb == "restart" else client.shut_down(deadline, deactivate_first=False)
    if not done and time.monotonic() >= deadline:  # a refusal is answered at once: this is silence
        raise ServiceTimeout(f"lifecycle {verb} of '{name}': no answer within {context.timeout:g}s")
    return done


def _lifecycle(verb: str) -> Callable[..., bool]:
    def run(context: ActionContext, *, component: Any) -> bool:
        local = _local(component, context)
        if local is not None:  # the lifecycle itself: never a same-named method of the subclass
            return bool(local.drive_lifecycle(verb))
        return _remote(context, _component_name(component), verb)

    return run


def _lifecycle_action(verb: str, component: Any) -> Action:
    _component_name(component)  # validate now, not when the event fires
    return Action.builtin_action(BUILTINS[verb], component=component)


def start(*, component: Any) -> Action:
    """Bring `component` (an instance or a name) to ACTIVE, configuring it first if needed."""
    return _lifecycle_action("start", component)


def stop(*, component: Any) -> Action:
    """Bring `component` to INACTIVE (the lifecycle transition, not a `stop` method of its class)."""
    return _lifecycle_action("stop", component)


def restart(*, component: Any) -> Action:
    """Deactivate, clean up, configure and activate `component` again."""
    return _lifecycle_action("restart", component)


def shutdown(*, component: Any) -> Action:
    """Shut `component` down (lifecycle FINALIZED) from whatever state it is in."""
    return _lifecycle_action("shutdown", component)


# --- update_parameter -------------------------------------------------------------------------------
def _update_parameter(context: ActionContext, *, component: Any, param_name: str, new_value: Any) -> bool:
    local = _local(component, context)
    if local is not None:
        return bool(local.set_param(param_name, new_value))
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    request = SetParameters.Request(parameters=[Parameter(param_name, value=new_value).to_parameter_msg()])
    name = _component_name(component)
    results = call_service(context, SetParameters, f"{name}/set_parameters", request).results
    if not results or not results[0].successful:
        reason = results[0].reason if results else "no result"
        context.logger.error(f"update_parameter: '{name}' refused '{param_name}'={shown(new_value)}: {reason}")
        return False
    return True


def parameter_value_error(value: Any) -> str | None:
    """Why no ROS parameter can hold `value`, or None.

    A parameter is a bool, an int64, a float64 (finite here: JSON has no NaN), a str (UTF-8 text
    without NUL), or a list of one of those, or of single bytes (byte[], which JSON cannot carry).
    A ``topic.msg.field`` of such a type is read when the action runs.
    """
    if isinstance(value, MsgConditionBuilder):
        field = value.field_type
        element = field.element if field.kind is Kind.SEQUENCE else field
        if element is None or element.kind not in _PARAMETER_KINDS:
            return f"field {shown(value)} is no parameter type"
        return None
    if not isinstance(value, (list, tuple)):
        return _parameter_scalar_error(value)
    if value and all(isinstance(v, bytes) for v in value):
        return None if all(len(v) == 1 for v in value) else "a byte[] parameter is a list of single bytes"
    kinds = {type(v) for v in value}
    if len(kinds) > 1:
        return f"a list mixing {', '.join(sorted(k.__name__ for k in kinds))}: an array parameter holds one type"
    return next((f"[{i}]: {e}" for i, e in enumerate(map(_parameter_scalar_error, value)) if e), None)


_PARAMETER_KINDS = (Kind.BOOL, Kind.INT, Kind.FLOAT, Kind.STRING)


def _parameter_scalar_error(value: Any) -> str | None:
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        return None if INT64_MIN <= value <= INT64_MAX else "an integer parameter is an int64"
    if isinstance(value, float):
        return None if math.isfinite(value) else "a float parameter is finite (JSON has no NaN or Infinity)"
    if isinstance(value, str):
        return text_error(value)
    return f"{type(value).__name__} is no parameter type"


def update_parameter(*, component: Any, param_name: str, new_value: Any) -> Action:
    """Set ROS parameter `param_name` of `component` to `new_value` (see `parameter_value_error`)."""
    _component_name(component)
    if not isinstance(param_name, str) or not param_name:
        raise InvalidAction(f"update_parameter: param_name must be a non-empty str, got {shown(param_name)}")
    problem = parameter_value_error(new_value)
    if problem is not None:
        raise InvalidAction(f"update_parameter '{param_name}': new_value {shown(new_value)} is not a value a "
                            f"ROS parameter can hold: {problem}")
    return Action.builtin_action(BUILTINS["update_parameter"], component=component, param_name=param_name,
                                 new_value=new_value)


# --- send_srv_request -------------------------------------------------------------------------------
def _prepare_srv(context: ActionContext, *, srv_name: str, srv_type: str, srv_request_msg: dict[str, Any]) -> None:
    if context.node is not None:
        context.client(import_srv_type(srv_type), srv_name)


def _send_srv(context: ActionContext, *, srv_name: str, srv_type: str, srv_request_msg: dict[str, Any]) -> bool:
    cls: Any = import_srv_type(srv_type)
    msg = dict_to_message(cls.Request, srv_request_msg, f"send_srv_request '{srv_name}' request")
    call_service(context, cls, srv_name, msg)
    return True


def send_srv_request(*, srv_name: str, srv_type: Any, srv_request_msg: Any = None) -> Action:
    """Call service `srv_name` of `srv_type` with `srv_request_msg` (a Request or a dict of its fields)."""
    problem = topic_name_error(srv_name)
    if problem is not None:
        raise InvalidAction(f"send_srv_request: srv_name must be a ROS service name, got {shown(srv_name)}: {problem}")
    where = f"send_srv_request '{srv_name}'"
    type_name, cls = _srv_type(srv_type, where)
    if srv_request_msg is None:
        fields: dict[str, Any] = {}
    elif isinstance(srv_request_msg, dict):
        dict_to_message(cls.Request, srv_request_msg, f"{where} request")  # validate now
        fields = srv_request_msg
    elif isinstance(srv_request_msg, cls.Request):
        fields = message_to_dict(srv_request_msg)
    else:
        raise InvalidAction(f"{where}: srv_request_msg must be a {type_name} Request "
                            f"or a dict, got {type(srv_request_msg).__name__}")
    return Action.builtin_action(BUILTINS["send_srv_request"], srv_name=srv_name, srv_type=type_name,
                                 srv_request_msg=fields)


# --- broadcast_status -------------------------------------------------------------------------------
def _broadcast(context: ActionContext, *, component: Any) -> None:
    local = _local(component, context)
    if local is not None:
        local.broadcast_status()
        return
    from ros_sugar_msgs.srv import ExecuteMethod

    name = _component_name(component)
    response = call_service(context, ExecuteMethod, f"{name}/execute_method",
                            ExecuteMethod.Request(name="broadcast_status", kwargs_json="{}"))
    if not response.success:
        raise InvalidAction(f"broadcast_status on '{name}' failed: {response.error_msg}")


def broadcast_status(*, component: Any) -> Action:
    """Make `component` publish its health now (a report, not a recovery: returns None)."""
    _component_name(component)  # validate now, not when the event fires
    return Action.builtin_action(BUILTINS["broadcast_status"], component=component)


# --- process-level requests to the Launcher ----------------------------------------------------------
RESPAWN_TOPIC = "sugar/respawn"  # relative: /<namespace>/sugar/respawn
SHUTDOWN_TOPIC = "sugar/shutdown"
_REQUEST_DEPTH = 10


def request_publisher(context: ActionContext, topic_name: str) -> Any:
    """The context's publisher of requests on `topic_name`, made once: make it early, so that the Launcher
    has matched it before the first request."""
    key = ("publisher", topic_name)
    if key not in context.resources:
        from std_msgs.msg import String

        context.resources[key] = context.node.create_publisher(String, topic_name, _REQUEST_DEPTH)
    return context.resources[key]


def request_launcher(context: ActionContext, topic_name: str, text: str, wait: float = 0.0) -> bool:
    """Publish `text` to the Launcher on `topic_name` (`RESPAWN_TOPIC`, `SHUTDOWN_TOPIC`); True once sent
    to a listener, InvalidState when nothing listens there after `wait` seconds (discovery may still be
    matching the Launcher's subscription just after bring-up)."""
    from std_msgs.msg import String

    if context.node is None:
        raise InvalidAction(f"a request on '{topic_name}' needs a node in the action context")
    publisher = request_publisher(context, topic_name)
    deadline = time.monotonic() + wait
    while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.01)  # the graph has no wait for a subscriber; a short poll with a deadline
    if publisher.get_subscription_count() == 0:
        raise InvalidState(f"nothing listens on '{publisher.topic_name}': a process-level action needs the "
                           "recipe started by a Launcher")
    publisher.publish(String(data=tagged(text, recipe_of(context.node))))
    return True


def _prepare_request(topic_name: str) -> Callable[..., None]:
    def prepare(context: ActionContext, **_kwargs: Any) -> None:
        if context.node is not None:
            request_publisher(context, topic_name)

    return prepare


def _respawn(context: ActionContext, *, component: Any) -> bool:
    return request_launcher(context, RESPAWN_TOPIC, _component_name(component), wait=context.timeout / 2)


def respawn(*, component: Any) -> Action:
    """Ask the Launcher to restart `component`'s process (multi-process mode; in one process, a lifecycle
    restart), then bring it back to ACTIVE."""
    return Action.builtin_action(BUILTINS["respawn"], component=_component_name(component))


def _shutdown_all(context: ActionContext, *, reason: str) -> bool:
    return request_launcher(context, SHUTDOWN_TOPIC, reason, wait=context.timeout / 2)


def shutdown_all(*, reason: str = "a shutdown_all action") -> Action:
    """Ask the Launcher to shut everything down, as on SIGINT: `bringup()` returns, `Launcher.wait()` too."""
    if not isinstance(reason, str):
        raise InvalidAction(f"shutdown_all: reason must be a str, got {shown(reason)}")
    problem = text_error(reason)
    if problem is not None:
        raise InvalidAction(f"shutdown_all: reason cannot be sent: {problem}")
    return Action.builtin_action(BUILTINS["shutdown_all"], reason=reason)


# --- the table: name -> run, its validating constructor (used by JSON loading), prepare; registered -------
BUILTINS: Mapping[str, Builtin] = builtin_registry.register((
    Builtin("log", _log, log),
    Builtin("publish_message", _publish, publish_message, _prepare_publish),
    Builtin("start", _lifecycle("start"), start),
    Builtin("stop", _lifecycle("stop"), stop),
    Builtin("restart", _lifecycle("restart"), restart),
    Builtin("shutdown", _lifecycle("shutdown"), shutdown),
    Builtin("update_parameter", _update_parameter, update_parameter),
    Builtin("send_srv_request", _send_srv, send_srv_request, _prepare_srv),
    Builtin("broadcast_status", _broadcast, broadcast_status),
    Builtin("respawn", _respawn, respawn, _prepare_request(RESPAWN_TOPIC)),
    Builtin("shutdown_all", _shutdown_all, shutdown_all, _prepare_request(SHUTDOWN_TOPIC)),
))

__all__ = ["BUILTINS", "RESPAWN_TOPIC", "SHUTDOWN_TOPIC", "broadcast_status", "call_service", "log", "publish_message",
           "request_launcher", "request_publisher", "respawn", "restart", "send_srv_request",
           "shutdown", "shutdown_all", "start", "stop", "update_parameter"]
