"""Where each of the Monitor's actions runs, decided once at start-up (`route`), and how (`Route.run`).

- A plain function, a coroutine or a built-in runs in the Monitor, with the Monitor node's
  `ActionContext` (built-ins' publishers and clients made in `prepare`, before any firing).
- A component method runs in its component: on the local instance when the component is in
  this process (threaded mode, ``component_instances``), else through
  ``<component>/execute_method``, relative: in the Monitor's namespace, which is the recipe's.
  Arguments cross as kwargs JSON: positional arguments are
  bound to parameter names here when the method is known (a bound method of an instance),
  and refused when it is not (a reference loaded from JSON).
- For an event over one topic, an action with one unfilled parameter gets it from that topic
  (`Action.converted_for`, Sugarcoat's ``_setup_conversions``).

`Route.run` reads topic-filled arguments from the context it is given: the Monitor passes
one whose ``topics`` is the firing's snapshot, so an action sees the data that made it fire.
"""

from __future__ import annotations

import inspect
import json
from collections.abc import Mapping
from typing import Any

import attrs

from ros_sugar.core import Action, ActionContext, Event, MsgConditionBuilder
from ros_sugar.core.action import ActionKind, MissingActionArgument
from ros_sugar.core.action_runner import Pending
from ros_sugar.errors import InvalidAction, SugarError
from ros_sugar.io.msg_json import to_json_value


class RemoteActionFailed(SugarError, RuntimeError):
    """A component method called through execute_method did not run, raised or timed out there."""


@attrs.frozen
class Route:
    """`action` as it runs here; `remote`: the component whose execute_method runs it, or None (here)."""

    action: Action
    remote: str | None = None

    @property
    def label(self) -> str:
        return self.action.label

    @property
    def service(self) -> str | None:
        return None if self.remote is None else f"{self.remote}/execute_method"

    def run(self, context: ActionContext) -> Any:
        if self.remote is None:
            return self.action.execute(context)
        return _call_remote(self.action, self.remote, context)


def _call_remote(action: Action, component: str, context: ActionContext) -> Pending:
    """Send the execute_method request and return at once: the `Pending` is told the answer (no thread
    waits for it; the ActionRunner times it out at the action's deadline and drops the request)."""
    from ros_sugar_msgs.srv import ExecuteMethod

    kwargs = {k: to_json_value(_resolved(action, v, context)) for k, v in action.kwargs.items()}
    try:
        text = json.dumps(kwargs, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise InvalidAction(f"action '{action.label}': arguments cannot be sent as JSON: {exc}") from exc
    if context.node is None:
        raise InvalidAction(f"action '{action.label}': calling component '{component}' needs a node")
    client = context.client(ExecuteMethod, f"{component}/execute_method")
    future = client.call_async(ExecuteMethod.Request(name=action.name, kwargs_json=text))
    pending = Pending(cancel=lambda: client.remove_pending_request(future))

    def answered(done: Any) -> None:
        try:
            response = done.result()
            if response.success:
                pending.resolve(json.loads(response.response_json) if response.response_json else None)
            elif response.error_msg == f"'{action.name}' returned False":
                pending.resolve(False)
            else:
                pending.fail(RemoteActionFailed(f"component '{component}': {response.error_msg}"))
        except Exception as exc:  # a cancelled future, a bad answer: the action failed, the executor goes on
            pending.fail(exc)

    future.add_done_callback(answered)
    return pending


def _resolved(action: Action, value: Any, context: ActionContext) -> Any:
    if not isinstance(value, MsgConditionBuilder):
        return value
    msg = context.topics.get(value.topic.name)
    if msg is None:
        raise MissingActionArgument(f"action '{action.label}': argument {value!r} has no data: "
                                    f"no message on '{value.topic.name}' yet")
    return value.read(msg)


def route(event: Event, action: Action, component_instances: Mapping[str, Any]) -> Route:
    """Where `action` of `event` runs (see the module doc); InvalidAction, naming both, if it cannot."""
    where = f"event '{event.name}': action '{action.label}'"
    try:
        if action.kind is ActionKind.COMPONENT:
            assert action.component is not None
            local = component_instances.get(action.component)
            if local is not None:
                bound = Action.component_method(action.component, action.name, action.args, action.kwargs).bind(local)
                return Route(_converted(event, bound))
            return Route(as_kwargs(_converted(event, action)), remote=action.component)
        return Route(_converted(event, action))
    except InvalidAction as exc:
        raise InvalidAction(f"{where}: {exc}") from exc


def _converted(event: Event, action: Action) -> Action:
    topics = list(event.topics.values())
    return action.converted_for(topics[0]) if len(topics) == 1 else action


def as_kwargs(action: Action) -> Action:
    """A reference to the component method with every argument a keyword argument."""
    assert action.component is not None
    kwargs = dict(action.kwargs)
    if action.args:
        if action.method is None:
            raise InvalidAction(f"positional arguments {list(action.args)!r:.80} cannot be sent to component "
                                f"'{action.component}': its method '{action.name}' is not known here to name "
                                "them; pass them as kwargs")
        try:
            bound = inspect.signature(action.method).bind_partial(*action.args)
        except TypeError as exc:
            raise InvalidAction(f"positional arguments do not fit '{action.name}': {exc}") from exc
        clash = sorted(set(bound.arguments) & set(kwargs))
        if clash:
            raise InvalidAction(f"argument(s) {', '.join(clash)} given both by position and by keyword")
        kwargs = {**bound.arguments, **kwargs}
    return Action.component_method(action.component, action.name, (), kwargs)
