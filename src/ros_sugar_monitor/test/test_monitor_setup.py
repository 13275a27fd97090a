"""Pure: the Monitor's parameters and where each action runs, decided before any node exists."""

from __future__ import annotations

import json
from typing import Any

import pytest

from ros_sugar import actions
from ros_sugar.core import Action, Event
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.errors import InvalidAction, SerializationError, SugarError
from ros_sugar.io import Topic
from ros_sugar.utils import component_action
from ros_sugar_monitor import Monitor
from ros_sugar_monitor._monitor_params import monitor_arguments
from ros_sugar_monitor.health import RestartPolicy

LEVEL = Topic(name="/level", msg_type="std_msgs/msg/Float32")


class Nav(BaseComponent):
    @component_action
    def go(self, x: float, y: float = 0.0) -> bool:
        return True


def notify(value: float) -> bool:
    return True


def _params(events_actions: dict[Event, list[Action]], **extra: Any) -> dict[str, str]:
    return {"events": json.dumps([e.to_dict() for e in events_actions]),
            "actions": json.dumps({e.id: [a.to_dict() for a in acts] for e, acts in events_actions.items()}),
            **{k: json.dumps(v) for k, v in extra.items()}}


def test_parameters_load_events_actions_components_and_policy() -> None:
    """The documented parameters give the Monitor's arguments: events with their actions by id, the
    allowlist, heartbeat timeouts and a RestartPolicy (with its back-off)."""
    low = Event(LEVEL.msg.data < 5.0, name="low")
    quiet = Event(LEVEL, name="quiet")
    values = _params({low: [Action(notify), actions.log(msg="low")], quiet: []},
                     allowed_functions=["test_monitor_setup:notify"],
                     components={"nav": {"heartbeat_timeout": 0.5}},
                     health_policy={"max_retries": 1, "backoff": {"initial": 0.5, "factor": 1.0, "max_delay": 1.0}})
    args = monitor_arguments(values)
    (e1, a1), (e2, a2) = args["events_actions"].items()
    assert (e1.id, e1.name, [a.label for a in a1]) == (low.id, "low", ["test_monitor_setup:notify", "log"])
    assert (e2.id, a2) == (quiet.id, [])
    assert args["components"] == {"nav": 0.5}
    policy = args["options"].health_policy
    assert policy is not None and policy.max_retries == 1 and policy.backoff.initial == 0.5
    monitor = Monitor("m", **args)
    assert monitor.routes(e1)[0].action.kwargs["value"].topic.name == "/level"  # converted for the one topic


@pytest.mark.parametrize(("values", "fragment"), [
    ({"events": "[{"}, "events: malformed JSON"),
    ({"events": "{}"}, "events: expected a JSON list of events"),
    ({"actions": '{"nope": []}'}, "actions: 'nope' is not the id of an event"),
    ({"components": '{"nav": {"heartbeat_timeout": 1, "x": 2}}'}, "components.nav: unknown field(s) 'x'"),
    ({"components": '{"nav": {"heartbeat_timeout": -1}}'}, "heartbeat_timeout must be a finite number"),
    ({"health_policy": '{"max_retry": 1}'}, "health_policy: unknown field(s) 'max_retry'"),
    ({"health_policy": '{"backoff": {"initial": 0}}'}, "health_policy: initial must be"),
    ({"health_policy": '{"failure_window": -2}'},
     "health_policy: RestartPolicy.failure_window must be a finite number of seconds > 0, got -2"),
    ({"health_policy": '{"failure_timeout": 1, "failure_window": 0.5}'},
     "health_policy: RestartPolicy.failure_window must be at least failure_timeout (1 s), got 0.5"),
    ({"health_policy": '{"max_retries": -1}'}, "health_policy: RestartPolicy.max_retries must be an int >= 0"),
    ({"allowed_functions": '"os:system"'}, "allowed_functions: allowed_functions must be a list"),
    ({"events": ["not", "a", "string"]}, "parameter 'events' must be a string holding JSON"),
])
def test_bad_parameters_are_refused_naming_the_field(values: dict[str, Any], fragment: str) -> None:
    """Each unusable parameter is a SugarError naming the parameter and the field."""
    with pytest.raises(SugarError, match=None) as caught:
        Monitor("m", **monitor_arguments(values))
    assert fragment in str(caught.value)


def test_a_function_not_in_the_allowlist_is_refused() -> None:
    """A `kind: function` action loads only from the allowlist."""
    low = Event(LEVEL.msg.data < 5.0, name="low")
    with pytest.raises(SerializationError, match="not in the allowlist"):
        monitor_arguments(_params({low: [Action(notify)]}))


def test_remote_component_method_gets_keyword_arguments() -> None:
    """A method known here has its positional arguments bound to names at start-up; a reference loaded from
    JSON with positional arguments is refused, naming the event, the action and the way out."""
    nav = Nav("nav")
    low = Event(LEVEL.msg.data < 5.0, name="low")
    monitor = Monitor(events_actions={low: Action(nav.go, args=(1.5,), kwargs={"y": LEVEL.msg.data})})
    (r,) = monitor.routes(low)
    assert r.remote == "nav" and r.service == "nav/execute_method"
    assert r.action.args == () and r.action.kwargs["x"] == 1.5 and r.action.kwargs["y"].path == ("data",)
    with pytest.raises(InvalidAction, match=r"event 'low': action 'nav\.go': positional arguments .* as kwargs"):
        Monitor(events_actions={low: Action.component_method("nav", "go", args=(1.0,))})


def test_local_component_method_binds_to_the_instance() -> None:
    """In threaded mode a method reference binds to the local instance; a method that is not a
    @component_action is refused at construction."""
    nav = Nav("nav")
    low = Event(LEVEL.msg.data < 5.0, name="low")
    monitor = Monitor(events_actions={low: Action.component_method("nav", "go", kwargs={"x": 1.0})},
                      component_instances={"nav": nav})
    (r,) = monitor.routes(low)
    assert r.remote is None and getattr(r.action.method, "__self__", None) is nav
    with pytest.raises(InvalidAction, match="no @component_action 'fly'"):
        Monitor(events_actions={low: Action.component_method("nav", "fly")}, component_instances={"nav": nav})


def test_constructor_refuses_what_is_not_a_recipe() -> None:
    """Non-Event keys, non-Action values, a bad policy and a bad allowlist are refused by name."""
    low = Event(LEVEL.msg.data < 5.0, name="low")
    with pytest.raises(InvalidAction, match="keys must be Events"):
        Monitor(events_actions={"low": Action(notify)})
    with pytest.raises(InvalidAction, match="event 'low': expected an Action"):
        Monitor(events_actions={low: [notify]})
    with pytest.raises(SugarError, match="heartbeat_timeout"):
        Monitor(components={"nav": 0.0})
    with pytest.raises(SugarError, match="health_policy must be a RestartPolicy"):
        Monitor(health_policy="fast")
    assert Monitor(health_policy=RestartPolicy(max_retries=0)).events == ()
