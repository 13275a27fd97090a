"""Built-in actions: ``actions.log(msg=...)``, ``actions.stop(component=navigator)``, ...

Each function returns an `Action` that serializes by name with JSON arguments. A built-in
runs with an `ActionContext` whose node does the ROS I/O. Lifecycle actions act directly on a
component that lives in the same process and context, and otherwise through its standard
``lifecycle_msgs`` services; `update_parameter` likewise uses ``<name>/set_parameters``.
"""

from __future__ import annotations

import importlib
import re
import threading
from typing import Any

from .core.action import Action, ActionContext, Builtin, register_builtin
from .errors import InvalidAction
from .io.msg_json import dict_to_message, message_to_dict
from .io.topic import Topic

_SRV_TYPE = re.compile(r"^([a-z][a-z0-9_]*)/srv/([A-Z][A-Za-z0-9]*)$")


# --- helpers --------------------------------------------------------------------------------------
def _component_name(component: Any) -> str:
    name = component if isinstance(component, str) else getattr(component, "component_name", None)
    if not isinstance(name, str):
        raise InvalidAction(f"expected a component (or its name), got {component!r}")
    return name


def _local(component: Any, context: ActionContext) -> Any:
    """The component instance if it runs in this process, in the context's ROS context."""
    if isinstance(component, str) or not getattr(component, "_node_started", False):
        return None
    if context.node is not None and component.context is not context.node.context:
        return None
    return component


def import_srv_type(name: str) -> Any:
    """The service class named ``pkg/srv/Type``; imports nothing but ``pkg.srv``."""
    match = _SRV_TYPE.match(name) if isinstance(name, str) else None
    if match is None:
        raise InvalidAction(f"service type {name!r} is not of the form 'pkg/srv/Type'")
    package, cls_name = match.groups()
    try:
        module = importlib.import_module(f"{package}.srv")
    except ImportError:
        raise InvalidAction(f"service type {name!r}: no service package '{package}'") from None
    cls = getattr(module, cls_name, None)
    if cls is None or not hasattr(cls, "Request"):
        raise InvalidAction(f"service type {name!r}: '{package}.srv' has no service '{cls_name}'")
    return cls


def _srv_type_name(srv_type: Any) -> str:
    if isinstance(srv_type, str):
        import_srv_type(srv_type)
        return srv_type
    if isinstance(srv_type, type) and hasattr(srv_type, "Request"):
        return f"{srv_type.__module__.split('.')[0]}/srv/{srv_type.__name__}"
    raise InvalidAction(f"srv_type must be a service class or 'pkg/srv/Type', got {srv_type!r}")


def _client(context: ActionContext, srv_type: Any, srv_name: str) -> Any:
    key = ("client", srv_name)
    if key not in context.resources:
        context.resources[key] = context.node.create_client(srv_type, srv_name)
    return context.resources[key]


def call_service(context: ActionContext, srv_type: Any, srv_name: str, request: Any) -> Any:
    """Call `srv_name` and wait up to ``context.timeout`` (the node must be spinning elsewhere)."""
    if context.node is None:
        raise InvalidAction(f"calling '{srv_name}' needs a node in the action context")
    client = _client(context, srv_type, srv_name)
    if not client.wait_for_service(timeout_sec=context.timeout):
        raise TimeoutError(f"service '{srv_name}' not available after {context.timeout}s")
    done = threading.Event()
    future = client.call_async(request)
    future.add_done_callback(lambda _f: done.set())
    if not done.wait(context.timeout):
        future.cancel()
        raise TimeoutError(f"service '{srv_name}' did not answer within {context.timeout}s")
    return future.result()


# --- log ------------------------------------------------------------------------------------------
def _log(context: ActionContext, *, msg: str, logger_name: str | None = None) -> bool:
    if logger_name:
        from rclpy.logging import get_logger

        get_logger(logger_name).info(msg)
    else:
        context.logger.info(msg)
    return True


register_builtin(Builtin("log", _log))


def log(*, msg: str, logger_name: str | None = None) -> Action:
    """Log `msg` at INFO (on `logger_name`, or the running node's logger)."""
    if not isinstance(msg, str):
        raise InvalidAction(f"log: msg must be a str, got {msg!r}")
    return Action.builtin_action("log", msg=msg, logger_name=logger_name)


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


register_builtin(Builtin("publish_message", _publish, _prepare_publish))


def publish_message(*, topic: Topic, msg: Any) -> Action:
    """Publish `msg` on `topic` (its publisher is created when the action is prepared)."""
    if not isinstance(topic, Topic):
        raise InvalidAction(f"publish_message: topic must be a Topic, got {topic!r}")
    if not isinstance(msg, topic.msg_type):
        raise InvalidAction(f"publish_message on '{topic.name}': msg must be a {topic.type_name}, "
                            f"got {type(msg).__name__}")
    return Action.builtin_action("publish_message", topic=topic, msg=msg)


# --- lifecycle ------------------------------------------------------------------------------------
def _remote_state(context: ActionContext, name: str) -> str:
    from lifecycle_msgs.srv import GetState

    return str(call_service(context, GetState, f"/{name}/get_state", GetState.Request()).current_state.label)


def _remote_transition(context: ActionContext, name: str, label: str) -> bool:
    from lifecycle_msgs.srv import ChangeState

    request = ChangeState.Request()
    request.transition.label = label
    return bool(call_service(context, ChangeState, f"/{name}/change_state", request).success)


def _remote_start(context: ActionContext, name: str) -> bool:
    state = _remote_state(context, name)
    if state == "unconfigured" and not _remote_transition(context, name, "configure"):
        return False
    if _remote_state(context, name) == "inactive" and not _remote_transition(context, name, "activate"):
        return False
    return _remote_state(context, name) == "active"


def _remote_stop(context: ActionContext, name: str) -> bool:
    if _remote_state(context, name) == "active" and not _remote_transition(context, name, "deactivate"):
        return False
    return _remote_state(context, name) == "inactive"


def _remote_restart(context: ActionContext, name: str) -> bool:
    return (_remote_stop(context, name) and _remote_transition(context, name, "cleanup")
            and _remote_start(context, name))


_REMOTE = {"start": _remote_start, "stop": _remote_stop, "restart": _remote_restart}


def _lifecycle(verb: str) -> Builtin:
    def run(context: ActionContext, *, component: Any) -> bool:
        local = _local(component, context)
        if local is not None:
            return bool(getattr(local, verb)())
        return _REMOTE[verb](context, _component_name(component))

    return register_builtin(Builtin(verb, run))


for _verb in ("start", "stop", "restart"):
    _lifecycle(_verb)


def start(*, component: Any) -> Action:
    """Bring `component` (an instance or a name) to ACTIVE, configuring it first if needed."""
    _component_name(component)  # validate now, not when the event fires
    return Action.builtin_action("start", component=component)


def stop(*, component: Any) -> Action:
    """Bring `component` to INACTIVE."""
    _component_name(component)  # validate now, not when the event fires
    return Action.builtin_action("stop", component=component)


def restart(*, component: Any) -> Action:
    """Deactivate, clean up, configure and activate `component` again."""
    _component_name(component)  # validate now, not when the event fires
    return Action.builtin_action("restart", component=component)


# --- update_parameter -------------------------------------------------------------------------------
def _update_parameter(context: ActionContext, *, component: Any, param_name: str, new_value: Any) -> bool:
    local = _local(component, context)
    if local is not None:
        return bool(local.set_param(param_name, new_value))
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    request = SetParameters.Request(parameters=[Parameter(param_name, value=new_value).to_parameter_msg()])
    name = _component_name(component)
    results = call_service(context, SetParameters, f"/{name}/set_parameters", request).results
    if not results or not results[0].successful:
        reason = results[0].reason if results else "no result"
        context.logger.error(f"update_parameter: '{name}' refused '{param_name}'={new_value!r}: {reason}")
        return False
    return True


register_builtin(Builtin("update_parameter", _update_parameter))


def update_parameter(*, component: Any, param_name: str, new_value: Any) -> Action:
    """Set ROS parameter `param_name` of `component` to `new_value`."""
    _component_name(component)
    if not isinstance(param_name, str) or not param_name:
        raise InvalidAction(f"update_parameter: param_name must be a non-empty str, got {param_name!r}")
    return Action.builtin_action("update_parameter", component=component, param_name=param_name,
                                 new_value=new_value)


# --- send_srv_request -------------------------------------------------------------------------------
def _prepare_srv(context: ActionContext, *, srv_name: str, srv_type: str, request: dict[str, Any]) -> None:
    if context.node is not None:
        _client(context, import_srv_type(srv_type), srv_name)


def _send_srv(context: ActionContext, *, srv_name: str, srv_type: str, request: dict[str, Any]) -> bool:
    cls = import_srv_type(srv_type)
    msg = dict_to_message(cls.Request, request, f"send_srv_request '{srv_name}' request")
    call_service(context, cls, srv_name, msg)
    return True


register_builtin(Builtin("send_srv_request", _send_srv, _prepare_srv))


def send_srv_request(*, srv_name: str, srv_type: Any, srv_request_msg: Any = None) -> Action:
    """Call service `srv_name` of `srv_type` with `srv_request_msg` (a Request or a dict of its fields)."""
    type_name = _srv_type_name(srv_type)
    cls = import_srv_type(type_name)
    if srv_request_msg is None:
        fields: dict[str, Any] = {}
    elif isinstance(srv_request_msg, dict):
        dict_to_message(cls.Request, srv_request_msg, f"send_srv_request '{srv_name}' request")  # validate now
        fields = srv_request_msg
    elif isinstance(srv_request_msg, cls.Request):
        fields = message_to_dict(srv_request_msg)
    else:
        raise InvalidAction(f"send_srv_request '{srv_name}': srv_request_msg must be a {type_name} Request "
                            f"or a dict, got {type(srv_request_msg).__name__}")
    return Action.builtin_action("send_srv_request", srv_name=srv_name, srv_type=type_name, request=fields)


# --- broadcast_status -------------------------------------------------------------------------------
def _broadcast(context: ActionContext, *, component: Any) -> None:
    local = _local(component, context)
    if local is not None:
        local.broadcast_status()
        return
    from ros_sugar_msgs.srv import ExecuteMethod

    name = _component_name(component)
    response = call_service(context, ExecuteMethod, f"/{name}/execute_method",
                            ExecuteMethod.Request(name="broadcast_status", kwargs_json="{}"))
    if not response.success:
        raise InvalidAction(f"broadcast_status on '{name}' failed: {response.error_msg}")


register_builtin(Builtin("broadcast_status", _broadcast))


def broadcast_status(*, component: Any) -> Action:
    """Make `component` publish its health now (a report, not a recovery: returns None)."""
    _component_name(component)  # validate now, not when the event fires
    return Action.builtin_action("broadcast_status", component=component)


__all__ = ["broadcast_status", "call_service", "log", "publish_message", "restart", "send_srv_request",
           "start", "stop", "update_parameter"]
